# panda-gym's PandaReach-v3 (PyBullet, headless): dict observation flattened to 12 dims.
# Logged: train/success_rate, eval/success_rate. Needs the `robots` extra.
defaults:
  - /schema/env/pandareach@_here_
  - _self_
