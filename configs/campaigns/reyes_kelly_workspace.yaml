# The paper's arm over its workspace (docs/campaigns.md): at 64 postures of the elbow-up
# half plane, 10 runs each with a random bias and person's force, and the minimum
# detectable bias along each task axis at every posture.
#   fdi-campaign configs/campaigns/reyes_kelly_workspace.yaml
base: ../reyes_kelly.yaml          # relative to this file
runs: 640
seed: 0
chunk: 8                           # runs per task
scenarios: [healthy, fault, accommodated]
vary:
  initial.q: {grid: {low: [-1.0, 0.4], high: [1.0, 2.6], num: [8, 8]}}   # [rad]
  fault.value: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}                  # [N]
  interaction.amplitude: {choice: [10.0, 30.0, 50.0]}                     # [N]
detectability:
  directions: [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
  window: 0.2                      # detected within 200 ms of the onset [s]
  tolerance: 0.05
