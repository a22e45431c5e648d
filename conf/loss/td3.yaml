# TorchRL's TD3Loss: the deterministic off-policy baseline (same MLPs, optimiser and budget).
defaults:
  - /schema/loss/td3@_here_
  - _self_
