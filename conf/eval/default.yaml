# Deterministic evaluation (tanh of the mean) on a separate env: `episodes` complete episodes
# every `every_frames` frames, and once at the end.
defaults:
  - /schema/eval/default@_here_
  - _self_
