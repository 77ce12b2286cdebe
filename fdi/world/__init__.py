"""What the observers do not know: the true arm (the plant, with its friction and mass
error), the person's force at the tool, a person touching another link, and the sensor's
faults. The world, the observers and the control are independent; they meet only in the
control loop (``fdi.sim.loop``).
"""
