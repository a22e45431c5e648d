# The runs of set `main`: `python study/run.py main` trains each one as
# `python recipes/train.py +experiment=main <its overrides>` (study/README.md).
hc_sac_qlr1e-3_pop5: [env=halfcheetah, loss=sac, seed=0, env.task=HalfCheetah, loss.name=sac]
hc_csac_qlr1e-3_pop5: [env=halfcheetah, loss=csac, seed=0, env.task=HalfCheetah, loss.beta=0.01, loss.kl_estimator=exact,
  loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
hopper_sac_qlr1e-3_pop5: [env=hopper, loss=sac, seed=0, env.task=Hopper, loss.name=sac]
hopper_csac_qlr1e-3_pop5: [env=hopper, loss=csac, seed=0, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact,
  loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
