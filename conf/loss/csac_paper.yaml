# CSAC as the first author's public code runs it (Yuan-Xinyi/xhand, peg_hole/csac.py): the prior
# is copied from the actor before every update, log pi and log pi_0 are scored on the same pre-tanh
# sample, log pi_0 takes no gradient, and the weights are constant: sigma = 0.2 (entropy), tau = 0.5
# (KL). With a per-step copy the KL is exactly 0 in the critic target, so this is SAC with a fixed
# temperature of sigma + tau = 0.7 in the actor loss and sigma = 0.2 in the critic target
# (docs/csac.md; tests/test_csac_loss.py checks both).
name: csac_paper
gamma: 0.99
value_estimator: td0
lmbda: 0.95
num_qvalue_nets: 2
loss_function: l2
target_update_eps: 0.995
alpha_init: 0.2               # sigma, fixed
min_alpha: null
max_alpha: null
fixed_alpha: true
target_entropy: auto          # unused with a fixed alpha
target_entropy_per_action_dim: -0.5
beta: 0.5                     # tau, fixed
target_kl: null
prior_update: step            # a copy of the actor before every update
prior_tau: 0.005              # unused
prior_period: 1000            # unused
kl_estimator: sample          # log pi(u) - log pi_0(u) on the same pre-tanh sample u
kl_prior_grad: false          # log pi_0(u) without gradient
deactivate_vmap: null
extra_kwargs: {}
