# One Collector in the training process.
defaults:
  - /schema/collector/default@_here_
  - _self_
