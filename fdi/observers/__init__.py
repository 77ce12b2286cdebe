"""Fault diagnosis: the paper's PI observer (its records, compiled step, discrete-time
coefficients and sampled-data bound, thresholds, fault set, gain design, streaming
wrapper), the generalized-momentum observer and the diagnosis of a sensor fault against a
contact, and the interface every streaming observer meets.
"""
