# CSAC recipe: `python recipes/train.py` trains CSAC on HalfCheetah-v4.
# Every group below is a folder of conf/; pick an option with e.g. `loss=sac env=hopper`,
# change a value with e.g. `loss.beta=0.1`. The keys, their defaults and allowed values are
# csac_recipe/config.py's (docs/recipe.md lists them); values are validated before
# anything is built.
defaults:
  - /schema/config@_here_     # seed, population, device, total_frames, resume, threads, progress_bar, compile, debug
  - env: halfcheetah          # halfcheetah | hopper | walker2d | ant | pendulum | cartpole | pandareach | pandareach_dense | quadx_waypoints
  - loss: csac                # csac | csac_paper | sac | td3 | discrete_csac | discrete_sac
  - collector: single         # single | multi_sync | multi_async | ray
  - replay_buffer: tensor     # tensor | memmap | prioritized | ere
  - optim: adam
  - network: mlp
  - logger: tensorboard       # tensorboard | csv | none
  - eval: default             # default | none
  - checkpoint: default
  - _self_

hydra:
  run:
    dir: outputs/${env.task}-${env.version}/${loss.name}/seed${seed}_${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${env.task}-${env.version}_${loss.name}_seed${seed}
  job:
    chdir: false
