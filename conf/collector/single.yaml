# One Collector in the training process.
type: single
frames_per_batch: 1000        # env steps between rounds of updates
num_workers: 1
envs_per_worker: 1            # >1 steps several envs in series (SerialEnv)
init_random_frames: 5000      # warm-up with uniformly random actions, no updates
utd_ratio: 1.0                # gradient updates per env step
