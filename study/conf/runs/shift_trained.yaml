# The runs of set `shift_trained`: `python study/run.py shift_trained` trains each one as
# `python recipes/train.py +experiment=shift_trained <its overrides>` (study/README.md).
shift100k_halfcheetah_csac_seed0: [loss=csac, seed=0, loss.beta=0.01, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
shift100k_halfcheetah_sac_seed0: [loss=sac, seed=0, compile.module_guards=false, loss.name=sac]
