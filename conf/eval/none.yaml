# No evaluation.
defaults:
  - /schema/eval/default@_here_
  - _self_
every_frames: 0
episodes: 0
