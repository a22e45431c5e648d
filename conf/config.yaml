# CSAC recipe: `python recipes/train.py` trains CSAC on HalfCheetah-v4.
# Every group below is a folder of conf/; pick an option with e.g. `loss=sac env=hopper`,
# change a value with e.g. `loss.beta=0.1`. Values are validated before anything is built.
defaults:
  - env: halfcheetah          # halfcheetah | hopper | walker2d | ant | pendulum | pandareach | pandareach_dense | quadx_waypoints
  - loss: csac                # csac | sac | td3
  - collector: single         # single | multi_sync | multi_async | ray
  - replay_buffer: tensor     # tensor | memmap | prioritized
  - optim: adam
  - network: mlp
  - logger: tensorboard       # tensorboard | csv | none
  - eval: default             # default | none
  - checkpoint: default
  - _self_

seed: 0
population: 1                 # K > 1: train K independent runs (seeds seed..seed+K-1) in one process,
                              # one batched update for all (docs/population.md)
device: auto                  # auto (cuda when available) | cpu | cuda | cuda:N
total_frames: 1_000_000       # env steps (frames) of the whole run
resume: null                  # path of a checkpoint (or of a checkpoints/ folder) to continue
threads: 1                    # torch.set_num_threads (0: torch's default). The small MLP updates run
                              # fastest on 1 thread; 2 threads on a busy 2-core machine ran 10x slower
progress_bar: true

compile:
  enabled: auto               # auto: torch.compile the update when the run learns >= 50k frames
                              # (compiling costs 17-70 s on a CPU, then each update runs faster) | true | false
  mode: null                  # null | default | reduce-overhead | max-autotune
  cudagraphs: false           # CUDA only: TorchRL's CudaGraphModule around the update
  module_guards: false        # true: Dynamo re-checks every nn.Module attribute at each call (slower)

debug:
  nan_at_frame: null          # test hook: poison the sampled rewards from this frame on

hydra:
  run:
    dir: outputs/${env.task}-${env.version}/${loss.name}/seed${seed}_${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${env.task}-${env.version}_${loss.name}_seed${seed}
  job:
    chdir: false
