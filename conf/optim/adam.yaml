# One Adam, one parameter group per role.
defaults:
  - /schema/optim/default@_here_
  - _self_
