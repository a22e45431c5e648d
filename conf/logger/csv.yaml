# TorchRL CSVLogger, one file per scalar in <run folder>/csv/<exp_name>/scalars.
defaults:
  - /schema/logger/default@_here_
  - _self_
backend: csv
subdir: csv
