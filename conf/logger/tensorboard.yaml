# TorchRL TensorboardLogger, events in <run folder>/tb/<exp_name>.
defaults:
  - /schema/logger/default@_here_
  - _self_
