"""The arm: Pinocchio's model of any URDF arm (``Robot``: M, C, g, J), how it is found and
built (``load_robot``), the compiled rigid-body terms, a working posture, the plant's time
scale under friction, and the wrist force/torque sensor's frame and conventions.
"""
