# TorchRL RayCollector: num_workers remote Collector actors (a local Ray instance, or a cluster);
# weights are pushed to them after every round of updates. Needs `pip install -e ".[scale]"`.
type: ray
frames_per_batch: 1000
num_workers: 2
envs_per_worker: 1
init_random_frames: 5000      # split evenly across the workers
utd_ratio: 1.0
ray:
  address: null               # null: start a local Ray instance; "auto", "host:port" or "ray://host:port": join a cluster
  sync: false                 # false: batches first-come first-served; true: one batch from every worker per round
  cpus_per_worker: 1
  gpus_per_worker: 0          # > 0 to run the worker policies on device=cuda
  object_store_mb: 256        # local instance only
  timeout_s: 300              # a batch that takes longer (or a dead worker) stops the run with an error
