# The runs of set `ere`: `python study/run.py ere` trains each one as
# `python recipes/train.py +experiment=ere <its overrides>` (study/README.md).
hc_sac_qlr1e-3_pop5: [loss=sac, replay_buffer=tensor, seed=0, loss.name=sac, replay_buffer.emphasize_recent=false]
hc_csac_qlr1e-3_pop5: [loss=csac, replay_buffer=tensor, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, replay_buffer.emphasize_recent=false]
hc_sac_ere_pop5: [loss=sac, replay_buffer=ere, seed=0, loss.name=sac, replay_buffer.emphasize_recent=true]
hc_csac_ere_pop5: [loss=csac, replay_buffer=ere, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, replay_buffer.emphasize_recent=true]
