# MultiAsyncCollector: workers keep stepping while the learner updates; weights are pushed
# to them after every round of updates.
defaults:
  - /schema/collector/default@_here_
  - _self_
type: multi_async
num_workers: 2
