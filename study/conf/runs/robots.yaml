# The runs of set `robots`: `python study/run.py robots` trains each one as
# `python recipes/train.py +experiment=robots <its overrides>` (study/README.md).
pandadense_sac_pop5: [env=pandareach_dense, loss=sac, seed=0, env.dense=true, loss.alpha_init=0.01, loss.fixed_alpha=false,
  loss.name=sac]
pandadense_csac_paper_pop5: [env=pandareach_dense, loss=csac_paper, seed=0, env.dense=true, loss.alpha_init=0.2,
  loss.beta=0.5, loss.fixed_alpha=true, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null]
pandadense_csac_pop5: [env=pandareach_dense, loss=csac, seed=0, env.dense=true, loss.alpha_init=0.01, loss.beta=0.01,
  loss.fixed_alpha=false, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
pandasparse_sac_pop5: [env=pandareach, loss=sac, seed=0, env.dense=false, loss.alpha_init=0.01, loss.fixed_alpha=false,
  loss.name=sac]
pandasparse_csac_paper_pop5: [env=pandareach, loss=csac_paper, seed=0, env.dense=false, loss.alpha_init=0.2, loss.beta=0.5,
  loss.fixed_alpha=true, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null]
pandasparse_csac_pop5: [env=pandareach, loss=csac, seed=0, env.dense=false, loss.alpha_init=0.01, loss.beta=0.01,
  loss.fixed_alpha=false, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
