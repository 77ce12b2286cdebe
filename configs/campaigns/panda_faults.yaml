# Panda at its shipped posture over fault sizes and directions (docs/campaigns.md): a bias
# drawn uniformly in a 60 N cube, under the shipped person's force and uncertainty.
#   fdi-campaign configs/campaigns/panda_faults.yaml
base: ../panda.yaml                # relative to this file
runs: 500
seed: 0
chunk: 5                           # runs per task
scenarios: [healthy, fault, accommodated]
vary:
  fault.value: {uniform: [[-30.0, -30.0, -30.0], [30.0, 30.0, 30.0]]}   # [N]
