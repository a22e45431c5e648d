# PandaReachDense-v3: PandaReach with a dense reward (minus the distance to the goal).
defaults:
  - pandareach
  - _self_
dense: true
