# The runs of set `ablation`: `python study/run.py ablation` trains each one as
# `python recipes/train.py +experiment=ablation <its overrides>` (study/README.md).
ablation_halfcheetah_hard_seed0:
  overrides: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac,
    loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=hard, loss.target_kl=null, total_frames=30000]
  recorded: false
ablation_halfcheetah_beta0.001_seed0:
  overrides: [loss=csac, seed=0, loss.beta=0.001, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac,
    loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, total_frames=30000]
  recorded: false
halfcheetah_csac_seed0:
  overrides: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac,
    loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, total_frames=100000]
  recorded: false
ablation_halfcheetah_beta0.1_seed0:
  overrides: [loss=csac, seed=0, loss.beta=0.1, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac,
    loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, total_frames=30000]
  recorded: false
ablation_halfcheetah_step_seed0:
  overrides: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac,
    loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null, total_frames=30000]
  recorded: false
halfcheetah_sac_seed0:
  overrides: [loss=sac, seed=0, loss.name=sac, total_frames=100000]
  recorded: false
