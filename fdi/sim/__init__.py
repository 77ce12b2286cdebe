"""The closed loop: one control period (sense, diagnose, act), the arrays of one run, the
compiled and the Pinocchio engines around the same step, the experiment's scenarios,
batches, metrics, what a run says about itself, and the minimum detectable bias.
"""

from typing import Any


def __getattr__(name: str) -> Any:
    # fdi 0.2's module fdi.sim had names this package holds in its modules now
    from .._legacy import package_attribute

    return package_attribute(__name__, name)
