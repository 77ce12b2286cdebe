"""The vocabulary below everything else: the error family, frozen records, kinds and
their registries, strict readers of config values, the recorded series, the bounds on a
run, sample times, small dense linear algebra and the one kernel decorator. numpy and
numba only.
"""
