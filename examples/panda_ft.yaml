# An observer-only config for a Franka Panda with a wrist F/T sensor between the flange and
# the hand: what fdi-diagnose needs for a real arm's log (docs/integrators.md). Nothing here
# is about simulation. The log beside it is examples/logs/panda_ft_fault.csv.gz.
robot:
  source: panda                  # example-robot-data name
  ee_frame: panda_hand_tcp       # the task frame's origin: where the person's force acts
  task: xyz
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  gravity: [0.0, 0.0, -9.81]
  viscous_friction: urdf

sensor:
  frame: panda_hand              # the sensor's frame in the URDF: at the flange, turned -45 deg
  reports: wrench_on_sensor      # what the tool side applies to the sensor (most sensors)
  tool:                          # what hangs below the sensor: the hand and its two fingers,
    mass: 0.76                   # 0.73 + 2 x 0.015 kg (the URDF's inertials) [kg]
    com: [-0.0096, 0.0, 0.0311]  # their centre of mass in the sensor frame [m]
  tare: [0.8, -0.5, 1.2, 0.02, -0.01, 0.015]   # the sensor's offset, from its bias routine [N, N m]

log:
  torque: without_gravity        # libfranka: the commanded torque, the robot adds g(q) itself

observer:                        # the same observer as configs/panda.yaml
  posture: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # where the gains are designed [rad]
  period: 1.0e-3                 # the control period they are designed for [s]
  lambda: {minimum: 300.0}
  gamma: {time_constant: 0.01}
  dead_zone: {kind: constant, value: 0.0}
  detection: {kind: bound, margin: 0.1, test: componentwise}
  uncertainty:
    torque_bound: [0.87, 0.87, 0.87, 0.87, 0.12, 0.12, 0.12]
    mass_error: 0.05
    force_rate: 2000.0
  gate: detection
  projection: {kind: box, lower: -50.0, upper: 50.0}
  isolation: 1.0
  stream: {max_gap: 0.01, invalid_limit: 10}   # the defaults, written out [s], [samples]
