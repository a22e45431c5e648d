# TorchRL's SACLoss (SAC v2, auto-tuned temperature): the baseline.
defaults:
  - /schema/loss/sac@_here_
  - _self_
