# Pendulum-v1: seconds-long runs and tests.
defaults:
  - /schema/env/gym@_here_
  - _self_
task: Pendulum
version: v1
max_episode_steps: 200
