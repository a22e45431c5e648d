# Prioritized sampling (TD errors as priorities); needs TorchRL's C++ extension.
defaults:
  - tensor
  - _self_
prioritized: true
