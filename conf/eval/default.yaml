# Deterministic evaluation (tanh of the mean) on a separate env: `episodes` complete episodes
# every `every_frames` frames, and once at the end.
every_frames: 10_000          # 0 disables evaluation
episodes: 5
