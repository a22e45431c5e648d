# MuJoCo Walker2d (gymnasium). v5: `env.version=v5`; friction shift: e.g. `env.shift.at_frames=300000`.
defaults:
  - /schema/env/gym@_here_
  - _self_
task: Walker2d
