# Conservative SAC (torchrl_csac.CSACLoss): SAC plus beta * KL(pi || prior policy).
name: csac
gamma: 0.99
value_estimator: td0          # td0 | td1 | td_lambda
lmbda: 0.95                   # td_lambda only
num_qvalue_nets: 2
loss_function: l2             # l1 | l2 | smooth_l1
target_update_eps: 0.995      # SoftUpdate: target <- eps * target + (1 - eps) * online
alpha_init: 0.01              # initial temperature (SACLoss's own default is 1.0; docs/sample_efficiency.md)
min_alpha: null
max_alpha: null
fixed_alpha: false
target_entropy: auto          # auto: target_entropy_per_action_dim * dim(A); or a number
target_entropy_per_action_dim: -0.5  # SACLoss's own auto target is -1 per action dim
beta: 0.01                    # KL weight (the paper's tau)
target_kl: null               # null: fixed beta; a number: beta adapts toward this KL
prior_update: soft            # soft | hard | step | manual
prior_tau: 0.005              # soft: prior <- (1 - tau) * prior + tau * policy after each update
prior_period: 1000            # hard: prior <- policy every prior_period updates
kl_estimator: exact           # exact | sample
kl_prior_grad: true           # sample only: false scores log pi_0 at the detached sample (csac_paper)
deactivate_vmap: null         # null: loop over the critics in eager (as sac.yaml; about as fast as vmap for CSAC), vmap when compiled
extra_kwargs: {}              # any other CSACLoss / SACLoss keyword argument
