# TensorDictReplayBuffer over a LazyTensorStorage (in memory).
defaults:
  - /schema/replay_buffer/default@_here_
  - _self_
