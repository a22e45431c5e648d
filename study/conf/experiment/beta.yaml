# @package _global_
# Set `beta`: the protocol every run of the set ran with (its runs' recorded configs).
defaults:
- {override /collector: single}
- {override /replay_buffer: tensor}
- {override /optim: adam}
- {override /network: mlp}
- {override /logger: tensorboard}
- {override /eval: default}
- {override /checkpoint: default}
checkpoint: {every_frames: 50000, include_replay_buffer: false, keep_last: 2}
collector: {envs_per_worker: 1, frames_per_batch: 1000, init_random_frames: 5000, num_workers: 1, type: single,
  utd_ratio: 1.0}
compile: {cudagraphs: false, mode: null}
debug: {nan_at_frame: null}
device: auto
env:
  max_episode_steps: 1000
  shift: {at_frames: null, friction_scale: 2.5, ramp_frames: 0}
  version: v4
eval: {episodes: 5, every_frames: 5000}
logger: {backend: tensorboard, every_frames: 1000, subdir: tb}
loss: {alpha_init: 1.0, deactivate_vmap: null, fixed_alpha: false, gamma: 0.99, lmbda: 0.95, loss_function: l2,
  max_alpha: null, min_alpha: null, num_qvalue_nets: 2, target_entropy: auto, target_entropy_per_action_dim: -1.0,
  target_update_eps: 0.995, value_estimator: td0}
network:
  activation: relu
  default_policy_scale: 1.0
  hidden_sizes: [256, 256]
  scale_lb: 0.0001
optim: {clip_grad_norm: null, eps: 1.0e-08, fused: true, lr_actor: 0.0003, lr_alpha: 0.0003, lr_beta: 0.0003, lr_critic: 0.0003,
  weight_decay: 0.0}
progress_bar: false
replay_buffer: {alpha: 0.6, batch_size: 256, beta: 0.4, prefetch: 0, prioritized: false, size: 1000000, storage: lazy_tensor}
threads: 1
total_frames: 100000
