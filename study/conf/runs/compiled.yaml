# The runs of set `compiled`: `python study/run.py compiled` trains each one as
# `python recipes/train.py +experiment=compiled <its overrides>` (study/README.md).
compiled_halfcheetah_csac_seed0: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
compiled_halfcheetah_sac_seed0: [loss=sac, seed=0, loss.name=sac]
