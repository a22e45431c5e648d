# MultiSyncCollector: num_workers processes, one batch gathered from all of them.
type: multi_sync
frames_per_batch: 1000
num_workers: 2
envs_per_worker: 1
init_random_frames: 5000
utd_ratio: 1.0
