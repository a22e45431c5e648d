# panda-gym's PandaReach-v3 (PyBullet, headless): dict observation flattened to 12 dims.
# Logged: train/success_rate, eval/success_rate. Needs the `robots` extra.
builder: pandareach
task: PandaReach              # a label: the builder makes PandaReach-v3 (PandaReachDense-v3 if dense)
version: v3
dense: false                  # true: reward is minus the distance to the goal (PandaReachDense-v3)
max_episode_steps: 50         # panda-gym's time limit (a truncation); success terminates
kwargs: {}                    # extra gymnasium.make arguments, e.g. {control_type: joints}
