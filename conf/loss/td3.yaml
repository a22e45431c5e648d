# TorchRL's TD3Loss: the deterministic off-policy baseline (same MLPs, optimiser and budget).
name: td3
gamma: 0.99
value_estimator: td0
lmbda: 0.95
num_qvalue_nets: 2
loss_function: l2
target_update_eps: 0.995
policy_noise: 0.2             # target policy smoothing noise
noise_clip: 0.5
exploration_noise: 0.1        # std of the Gaussian noise added to collected actions
policy_delay: 2               # actor and target updates every policy_delay critic updates
deactivate_vmap: null         # null: loop over the critics in eager (~8% faster on CPU), vmap when compiled
extra_kwargs: {}
