# TorchRL's DiscreteSACLoss: the baseline for discrete actions (env=cartpole).
defaults:
  - /schema/loss/discrete_sac@_here_
  - _self_
