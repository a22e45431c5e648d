# Conservative SAC (torchrl_csac.CSACLoss): SAC plus beta * KL(pi || prior policy).
defaults:
  - /schema/loss/csac@_here_
  - _self_
