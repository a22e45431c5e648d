# TorchRL RayCollector: num_workers remote Collector actors (a local Ray instance, or a cluster);
# weights are pushed to them after every round of updates. Needs `pip install -e ".[scale]"`.
defaults:
  - /schema/collector/ray@_here_
  - _self_
