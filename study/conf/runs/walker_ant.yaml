# The runs of set `walker_ant`: `python study/run.py walker_ant` trains each one as
# `python recipes/train.py +experiment=walker_ant <its overrides>` (study/README.md).
walker_sac_pop5: [env=walker2d, loss=sac, seed=0, env.task=Walker2d, loss.alpha_init=0.01, loss.fixed_alpha=false,
  loss.name=sac]
walker_csac_paper_pop5: [env=walker2d, loss=csac_paper, seed=0, env.task=Walker2d, loss.alpha_init=0.2, loss.beta=0.5,
  loss.fixed_alpha=true, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null]
walker_csac_pop5: [env=walker2d, loss=csac, seed=0, env.task=Walker2d, loss.alpha_init=0.01, loss.beta=0.01, loss.fixed_alpha=false,
  loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
ant_sac_pop5: [env=ant, loss=sac, seed=0, env.task=Ant, loss.alpha_init=0.01, loss.fixed_alpha=false, loss.name=sac]
ant_csac_paper_pop5: [env=ant, loss=csac_paper, seed=0, env.task=Ant, loss.alpha_init=0.2, loss.beta=0.5, loss.fixed_alpha=true,
  loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=step, loss.target_kl=null]
ant_csac_pop5: [env=ant, loss=csac, seed=0, env.task=Ant, loss.alpha_init=0.01, loss.beta=0.01, loss.fixed_alpha=false,
  loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
