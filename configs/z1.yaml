# Unitree Z1 (example-robot-data), 6 DOF with the gripper locked, 3-D translational task.
# How each value was chosen: docs/arms.md ("Shipped arms").
robot:
  source: z1
  ee_frame: gripperStator
  task: xyz
  locked_joints: [jointGripper]
  gravity: [0.0, 0.0, -9.81]
  viscous_friction: urdf         # the URDF's damping, 1 to 2 N m s/rad

plant:
  coulomb:                       # declared model: 1 % of each joint's URDF effort limit
    positive: [0.3, 0.6, 0.3, 0.3, 0.3, 0.3]
    negative: [0.3, 0.6, 0.3, 0.3, 0.3, 0.3]
    velocity: 0.01
  mass_scale: 1.05               # every link 5 % heavier than the nominal model
  substeps: auto                 # the wrist friction is stiff (39000 1/s): 17 substeps (docs/arms.md)

controller:
  impedance: {inertia: 2.0, damping: 60.0, stiffness: 500.0}
  kp: 5000.0                     # xi dynamics: wn = sqrt(kp / Md) = 50 rad/s,
  kv: 200.0                      # critically damped: kv = 2 Md wn
  singularity: {sigma_min: 0.02, damping_max: 0.02}
  null_space: {stiffness: 25.0, damping: 10.0}   # joint posture = initial posture

observer:
  lambda: {minimum: 300.0}       # fdi.gains.design_lambda: light joints get more (docs/arms.md)
  gamma: {time_constant: 0.01}   # fdi.gains.design_gamma at the initial posture
  dead_zone: {kind: constant, value: 0.0}   # gated: adapt freely once the robust alarm latched (docs/arms.md)
  detection: {kind: bound, margin: 0.1, test: componentwise}   # 10 % over the bound, per component
  uncertainty:
    torque_bound: [0.3, 0.6, 0.3, 0.3, 0.3, 0.3]   # the declared Coulomb model
    mass_error: 0.05
    force_rate: 2000.0           # a person's force changes at most this fast [N/s]
  gate: detection
  projection: {kind: box, lower: -50.0, upper: 50.0}
  isolation: 1.0

accommodation: {activation: after_detection, correct_feedforward: true}

momentum_observer: {gain: 100.0, margin: 0.1, hold: 0.02}   # sensor fault or contact (docs/contact.md)

interaction: {kind: tanh, amplitude: [10.0, 8.0, -5.0], rate: 0.2}

trajectory: {kind: hold}

initial:
  q: [0.0, 1.0, -1.0, 0.0, 0.0, 0.0]
  v: 0.0

fault: {kind: bias, onset: 2.0, value: [16.0, 12.0, -10.0]}   # docs/arms.md: fault size

simulation: {dt: 1.0e-3, horizon: 10.0, seed: 0}

output: {plots: true}
