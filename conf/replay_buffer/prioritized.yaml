# Prioritized sampling (TD errors as priorities); needs TorchRL's C++ extension.
defaults:
  - /schema/replay_buffer/default@_here_
  - _self_
prioritized: true
