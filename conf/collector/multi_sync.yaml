# MultiSyncCollector: num_workers processes, one batch gathered from all of them.
defaults:
  - /schema/collector/default@_here_
  - _self_
type: multi_sync
num_workers: 2
