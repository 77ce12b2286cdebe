# The seed paper's experiment without model uncertainty: the textbook case in which the
# convergence result of Section 4.2 (LaSalle) applies. Same as reyes_kelly.yaml except
# where marked IDEAL.
# Values the paper gives carry their equation number; every other value is a choice
# documented in docs/paper.md ("Values the paper leaves open").
robot:
  source: ../robots/reyes_kelly.urdf
  ee_frame: ee
  task: xy                       # the plane of motion: x horizontal, y up
  gravity: [0.0, -9.81, 0.0]     # the URDF's world frame has y up (docs/model.md)
  viscous_friction: urdf         # F = diag(2.288, 0.175), Section 5.1, stored as URDF damping

plant:                           # the true arm: nominal model + uncertainty eta
  coulomb:                       # IDEAL: no Coulomb friction
    positive: 0.0
    negative: 0.0
  mass_scale: 1.0
  force_noise_std: 0.0           # [N]
  substeps: 1                    # RK4 substeps per control period (docs/paper.md)

controller:                      # Section 3, Eqs. (9)-(11)
  impedance:
    inertia: 2.0                 # M_d [kg]
    damping: 60.0                # B_d [N s/m]
    stiffness: 500.0             # K_d [N/m]
  kp: 5000.0                     # K_p [N/m]
  kv: 200.0                      # K_v [N s/m]
  potential: {kind: quadratic}   # U_p = 1/2 xi^T K_p xi (Section 3)
  singularity: {sigma_min: 0.02, damping_max: 0.02}

observer:                        # Section 4.2, Eqs. (13), (16)-(18)
  lambda: [450.0, 200.0, 250.0, 350.0]   # Eq. (29)
  gamma: [18585.0, 10510.0]              # Eq. (29)
  dead_zone: {kind: constant, value: 0.0}   # IDEAL: no uncertainty, so no dead zone
  detection: {kind: constant, value: 0.05}  # Section 5.2's constant threshold
  gate: detection
  projection: {kind: box, lower: -50.0, upper: 50.0}   # U [N]
  isolation: 1.0                         # [N]

accommodation:                   # Section 4.3
  activation: after_detection
  correct_feedforward: true

momentum_observer:               # sensor fault or contact (docs/contact.md); on by default
  gain: 100.0                    # K [1/s]: the residual's time constant is 10 ms
  margin: 0.1                    # 10 % over the bound
  hold: 0.02                     # [s] a change of the diagnosis holds after 20 ms
  uncertainty:
    force_rate: 2000.0           # IDEAL is the model, not the person: their force changes

interaction:                     # Section 5.1: f_ext,i = 30 tanh(0.2 t) [N]
  kind: tanh
  amplitude: 30.0
  rate: 0.2

trajectory:
  kind: hold

initial:
  q: [-0.5, 1.5]                 # [rad], from the downward vertical (docs/paper.md: posture)
  v: 0.0

fault:                           # Section 5.2, Eq. (28)
  kind: bias
  onset: 2.0                     # T_fault [s]
  value: [10.0, 8.0]             # [N]

simulation:
  dt: 1.0e-3                     # [s]
  horizon: 10.0                  # [s]
  seed: 0

output:
  plots: true
