# torchrl.checkpoint: atomic, rotated checkpoints in <run folder>/checkpoints.
every_frames: 50_000          # 0: only at the end (and on SIGINT/SIGTERM)
keep_last: 2
include_replay_buffer: false  # true: also save the buffer (1e6 HalfCheetah steps ~ 0.4 GB)
