"""Task-space impedance control (Section 3): the controller's compiled step, the impedance
filter, the potentials, the desired trajectory, the accommodation of Section 4.3, the
null-space gains, and the controller for a user's own loop.
"""
