# CartPole-v1: discrete actions (two), for loss=discrete_csac | discrete_sac. A random policy
# balances about 20 steps; 500 is the time limit.
defaults:
  - /schema/env/gym@_here_
  - _self_
task: CartPole
version: v1
max_episode_steps: 500
