# CartPole-v1: discrete actions (two), for loss=discrete_csac | discrete_sac. A random policy
# balances about 20 steps; 500 is the time limit.
task: CartPole
version: v1
max_episode_steps: 500
kwargs: {}
shift:                        # (MuJoCo tasks only)
  at_frames: null
  friction_scale: 2.5
  ramp_frames: 0
