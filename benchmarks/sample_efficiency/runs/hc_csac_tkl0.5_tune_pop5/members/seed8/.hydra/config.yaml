seed: 8
population: 1
device: auto
total_frames: 100000
resume: null
threads: 1
progress_bar: false
compile:
  enabled: true
  mode: null
  cudagraphs: false
  module_guards: false
debug:
  nan_at_frame: null
env:
  task: HalfCheetah
  version: v4
  max_episode_steps: 1000
  kwargs: {}
  shift:
    at_frames: null
    friction_scale: 2.5
    ramp_frames: 0
loss:
  name: csac
  gamma: auto
  value_estimator: td0
  lmbda: 0.95
  n_steps: 1
  num_qvalue_nets: 2
  loss_function: l2
  target_update_eps: 0.995
  deactivate_vmap: null
  extra_kwargs: {}
  alpha_init: 0.01
  min_alpha: null
  max_alpha: null
  fixed_alpha: false
  target_entropy: auto
  target_entropy_per_action_dim: -0.5
  alpha_tuning: target_entropy
  meta_lr: ${optim.lr_actor}
  beta: 0.01
  target_kl: 0.5
  prior_update: soft
  prior_tau: 0.005
  prior_period: 1000
  kl_estimator: exact
  kl_prior_grad: true
collector:
  type: single
  frames_per_batch: 1000
  num_workers: 1
  envs_per_worker: 1
  init_random_frames: 5000
  utd_ratio: 1.0
replay_buffer:
  storage: lazy_tensor
  size: 1000000
  batch_size: 256
  prefetch: 0
  prioritized: false
  alpha: 0.6
  beta: 0.4
  emphasize_recent: false
  recent_eta: 0.996
  recent_min: 5000
optim:
  lr_actor: 0.0003
  lr_critic: 0.001
  lr_alpha: 0.0003
  lr_beta: 0.0003
  eps: 1.0e-08
  weight_decay: 0.0
  clip_grad_norm: null
  fused: true
network:
  hidden_sizes:
  - 256
  - 256
  activation: relu
  scale_mapping: biased_softplus
  default_policy_scale: 1.0
  scale_lb: 0.0001
  log_std_bounds:
  - -5.0
  - 2.0
logger:
  backend: tensorboard
  subdir: tb
  exp_name: ${loss.name}_${env.task}-${env.version}_seed${seed}
  every_frames: 1000
eval:
  every_frames: 5000
  episodes: 5
  action: mean
checkpoint:
  every_frames: 50000
  keep_last: 2
  include_replay_buffer: true
member_of:
  run_dir: /work/main/runs/sample_efficiency/hc_csac_tkl0.5_tune_pop5
  index: 3
  population: 5
