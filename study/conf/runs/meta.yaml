# The runs of set `meta`: `python study/run.py meta` trains each one as
# `python recipes/train.py +experiment=meta <its overrides>` (study/README.md).
hc_sac_qlr1e-3_pop5: [loss=sac, seed=0, loss.alpha_tuning=target_entropy, loss.name=sac]
hc_csac_qlr1e-3_pop5: [loss=csac, seed=0, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.kl_estimator=exact,
  loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
hc_sac_meta_pop5: [loss=sac, seed=0, loss.alpha_tuning=meta, loss.name=sac]
hc_csac_meta_pop5: [loss=csac, seed=0, loss.alpha_tuning=meta, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
