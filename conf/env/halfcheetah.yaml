# MuJoCo HalfCheetah (gymnasium). v5: `env.version=v5`.
task: HalfCheetah
version: v4
max_episode_steps: 1000       # time limit; reaching it is a truncation, not a termination
kwargs: {}                    # extra gymnasium.make arguments
