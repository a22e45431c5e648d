# The runs of set `n_steps`: `python study/run.py n_steps` trains each one as
# `python recipes/train.py +experiment=n_steps <its overrides>` (study/README.md).
hc_sac_qlr1e-3_pop5: [loss=sac, seed=0, loss.n_steps=1, loss.name=sac]
hc_csac_qlr1e-3_pop5: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.n_steps=1,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hc_sac_nstep3_pop5: [loss=sac, seed=0, loss.n_steps=3, loss.name=sac]
hc_csac_nstep3_pop5: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.n_steps=3,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
