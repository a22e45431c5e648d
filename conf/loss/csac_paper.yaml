# CSAC as the first author's public code runs it (Yuan-Xinyi/xhand, peg_hole/csac.py): the prior
# is copied from the actor before every update, log pi and log pi_0 are scored on the same pre-tanh
# sample, log pi_0 takes no gradient, and the weights are constant: sigma = 0.2 (entropy), tau = 0.5
# (KL). With a per-step copy the KL is exactly 0 in the critic target, so this is SAC with a fixed
# temperature of sigma + tau = 0.7 in the actor loss and sigma = 0.2 in the critic target
# (docs/csac.md; tests/test_csac_loss.py checks both). The discount is the recipe's (auto, as for
# every loss), so that a comparison changes the algorithm only; the code's own is loss.gamma=0.99.
defaults:
  - /schema/loss/csac@_here_
  - _self_
name: csac_paper
alpha_init: 0.2               # sigma, fixed
fixed_alpha: true
beta: 0.5                     # tau, fixed
prior_update: step            # a copy of the actor before every update
kl_estimator: sample          # log pi(u) - log pi_0(u) on the same pre-tanh sample u
kl_prior_grad: false          # log pi_0(u) without gradient
