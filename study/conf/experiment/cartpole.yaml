# @package _global_
# Set `cartpole`: the values of the set's documented sweep. Its runs kept no folder, so the keys
# it did not set are not recorded: they took the recipe's defaults of the time.
defaults:
- {override /env: cartpole}
total_frames: 10000
collector: {init_random_frames: 1000, frames_per_batch: 500}
network: {hidden_sizes: [64, 64]}
eval: {every_frames: 1000, episodes: 5}
progress_bar: false
