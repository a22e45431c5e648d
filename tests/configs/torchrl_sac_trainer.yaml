# TorchRL's config-only SAC recipe (sota-implementations/sac_trainer layout), shrunk to Pendulum.
# The only CSAC-specific line is `loss@loss: csac` (after `import csac_recipe.trainer_configs`).
defaults:
  - transform@transform0: step_counter
  - transform@transform1: double_to_float
  - transform@transform2: reward_sum
  - env@training_env: batched_env
  - env@training_env.create_env_fn: transformed_env
  - env@training_env.create_env_fn.base_env: gym
  - transform@training_env.create_env_fn.transform: compose
  - model@models.policy_model: tanh_normal
  - model@models.qvalue_model: value
  - network@networks.policy_network: mlp
  - network@networks.qvalue_network: mlp
  - collector@collector: sync
  - replay_buffer@replay_buffer: base
  - storage@replay_buffer.storage: lazy_tensor
  - writer@replay_buffer.writer: round_robin
  - sampler@replay_buffer.sampler: random
  - trainer@trainer: sac
  - optimizer@optimizer: adam
  - loss@loss: csac
  - target_net_updater@target_net_updater: soft
  - logger@logger: csv
  - _self_

networks:
  policy_network:
    out_features: 2
    in_features: 3
    num_cells: [16, 16]
  qvalue_network:
    out_features: 1
    in_features: 4
    num_cells: [16, 16]

models:
  policy_model:
    return_log_prob: true
    in_keys: ["observation"]
    param_keys: ["loc", "scale"]
    out_keys: ["action"]
    network: ${networks.policy_network}
  qvalue_model:
    in_keys: ["observation", "action"]
    out_keys: ["state_action_value"]
    network: ${networks.qvalue_network}

transform0:
  max_steps: 200
  step_count_key: step_count
transform1:
  in_keys: null
  out_keys: null
transform2:
  in_keys: ["reward"]
  out_keys: ["reward_sum"]

training_env:
  num_workers: 1
  create_env_fn:
    base_env:
      env_name: Pendulum-v1
    transform:
      transforms:
        - ${transform0}
        - ${transform1}
        - ${transform2}
    _partial_: true

loss:
  actor_network: ${models.policy_model}
  qvalue_network: ${models.qvalue_model}
  loss_function: l2
  gamma: 0.99

target_net_updater:
  tau: 0.005

optimizer:
  lr: 3.0e-4

collector:
  create_env_fn: ${training_env}
  policy: ${models.policy_model}
  total_frames: 300
  frames_per_batch: 100
  init_random_frames: 100
  _partial_: true

replay_buffer:
  storage:
    max_size: 1000
    device: cpu
    ndim: 1
  sampler:
  writer:
    compilable: false
  batch_size: 32

logger:
  exp_name: csac_trainer_test

trainer:
  collector: ${collector}
  optimizer: ${optimizer}
  replay_buffer: ${replay_buffer}
  target_net_updater: ${target_net_updater}
  loss_module: ${loss}
  logger: ${logger}
  total_frames: ${collector.total_frames}
  frame_skip: 1
  clip_grad_norm: false
  clip_norm: null
  progress_bar: false
  seed: 0
  save_trainer_interval: 100000
  log_interval: 100000
  save_trainer_file: null
  optim_steps_per_batch: 4
  async_collection: false
