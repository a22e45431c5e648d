# torchrl_csac.DiscreteCSACLoss: discrete SAC plus beta * KL(pi || prior policy), exact over actions.
defaults:
  - /schema/loss/discrete_csac@_here_
  - _self_
