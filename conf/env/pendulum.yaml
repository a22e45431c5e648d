# Pendulum-v1: seconds-long runs and tests.
task: Pendulum
version: v1
max_episode_steps: 200
kwargs: {}
