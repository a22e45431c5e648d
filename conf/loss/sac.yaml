# TorchRL's SACLoss (SAC v2, auto-tuned temperature): the baseline.
name: sac
gamma: 0.99
value_estimator: td0          # td0 | td1 | td_lambda
lmbda: 0.95
num_qvalue_nets: 2
loss_function: l2             # l1 | l2 | smooth_l1
target_update_eps: 0.995
alpha_init: 1.0               # initial temperature (SACLoss's default); 0.01 is the lead of docs/sample_efficiency.md
min_alpha: null
max_alpha: null
fixed_alpha: false
target_entropy: auto
deactivate_vmap: null         # null: loop over the critics in eager (~8% faster on CPU), vmap when compiled
extra_kwargs: {}
