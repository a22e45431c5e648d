# No logging.
defaults:
  - /schema/logger/default@_here_
  - _self_
backend: none
subdir: logs
exp_name: run
