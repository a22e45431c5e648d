# MultiAsyncCollector: workers keep stepping while the learner updates; weights are pushed
# to them after every round of updates.
type: multi_async
frames_per_batch: 1000
num_workers: 2
envs_per_worker: 1
init_random_frames: 5000
utd_ratio: 1.0
