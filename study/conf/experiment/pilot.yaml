# @package _global_
# Set `pilot`: the values of the set's documented commands (sets/pilot/COMMANDS.md). Its runs kept
# no folder, so the keys they did not set are not recorded: they took the recipe's defaults of the time.
defaults:
- {override /env: halfcheetah}
total_frames: 30000
eval: {every_frames: 5000}
progress_bar: false
