# TorchRL's SACLoss (SAC v2, auto-tuned temperature): the baseline.
name: sac
gamma: 0.99
value_estimator: td0          # td0 | td1 | td_lambda
lmbda: 0.95
num_qvalue_nets: 2
loss_function: l2             # l1 | l2 | smooth_l1
target_update_eps: 0.995
alpha_init: 0.01              # initial temperature (SACLoss's own default is 1.0; docs/sample_efficiency.md)
min_alpha: null
max_alpha: null
fixed_alpha: false
target_entropy: auto          # auto: target_entropy_per_action_dim * dim(A); or a number
target_entropy_per_action_dim: -0.5  # SACLoss's own auto target is -1 per action dim
deactivate_vmap: null         # null: loop over the critics in eager (~8% faster on CPU), vmap when compiled
extra_kwargs: {}
