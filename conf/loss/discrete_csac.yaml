# torchrl_csac.DiscreteCSACLoss: discrete SAC plus beta * KL(pi || prior policy), exact over actions.
name: discrete_csac
gamma: 0.99
value_estimator: td0          # td0 | td1 | td_lambda
lmbda: 0.95                   # td_lambda only
num_qvalue_nets: 2
loss_function: l2             # l1 | l2 | smooth_l1
target_update_eps: 0.995      # SoftUpdate: target <- eps * target + (1 - eps) * online
alpha_init: 1.0               # DiscreteSACLoss's default
min_alpha: null
max_alpha: null
fixed_alpha: false
target_entropy_weight: 0.98   # auto target entropy: this fraction of the uniform policy's, log(num_actions)
target_entropy: auto          # auto or a number
beta: 0.01                    # KL weight
target_kl: null               # null: fixed beta; a number: beta adapts toward this KL
prior_update: soft            # soft | hard | step | manual
prior_tau: 0.005
prior_period: 1000
deactivate_vmap: null
extra_kwargs: {}              # any other DiscreteCSACLoss / DiscreteSACLoss keyword argument
