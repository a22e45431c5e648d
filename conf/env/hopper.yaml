# MuJoCo Hopper (gymnasium). v5: `env.version=v5`.
task: Hopper
version: v4
max_episode_steps: 1000       # time limit; reaching it is a truncation, not a termination
kwargs: {}                    # extra gymnasium.make arguments
shift:                        # friction shift (MuJoCo tasks only), e.g. env.shift.at_frames=300000
  at_frames: null             # null: never; else the frame count at which friction starts to change
  friction_scale: 2.5         # geom friction x this (the paper shifts friction up to 2.5x)
  ramp_frames: 0              # 0: a step change; N: a linear ramp over N frames
