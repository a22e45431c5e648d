# torchrl.checkpoint: atomic, rotated checkpoints in <run folder>/checkpoints.
defaults:
  - /schema/checkpoint/default@_here_
  - _self_
