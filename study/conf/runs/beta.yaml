# The runs of set `beta`: `python study/run.py beta` trains each one as
# `python recipes/train.py +experiment=beta <its overrides>` (study/README.md).
beta_halfcheetah_csac_beta0.001_seed2: [env=halfcheetah, loss=csac, seed=2, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.001, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_halfcheetah_csac_beta0.001_seed3: [env=halfcheetah, loss=csac, seed=3, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.001, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_halfcheetah_csac_beta0.001_seed4: [env=halfcheetah, loss=csac, seed=4, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.001, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_halfcheetah_csac_beta0.1_seed2: [env=halfcheetah, loss=csac, seed=2, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_halfcheetah_csac_beta0.1_seed3: [env=halfcheetah, loss=csac, seed=3, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_halfcheetah_csac_beta0.1_seed4: [env=halfcheetah, loss=csac, seed=4, compile.enabled=true, compile.module_guards=false,
  env.task=HalfCheetah, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_hopper_csac_beta0.1_seed0: [env=hopper, loss=csac, seed=0, compile.enabled=true, compile.module_guards=false,
  env.task=Hopper, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_hopper_csac_beta0.1_seed1: [env=hopper, loss=csac, seed=1, compile.enabled=true, compile.module_guards=false,
  env.task=Hopper, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_hopper_csac_beta0.1_seed2: [env=hopper, loss=csac, seed=2, compile.enabled=true, compile.module_guards=false,
  env.task=Hopper, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_hopper_csac_beta0.1_seed3: [env=hopper, loss=csac, seed=3, compile.enabled=true, compile.module_guards=false,
  env.task=Hopper, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
beta_hopper_csac_beta0.1_seed4: [env=hopper, loss=csac, seed=4, compile.enabled=true, compile.module_guards=false,
  env.task=Hopper, loss.beta=0.1, loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005,
  loss.prior_update=soft, loss.target_kl=null]
halfcheetah_csac_seed2: [env=halfcheetah, loss=csac, seed=2, compile.enabled=false, env.task=HalfCheetah, loss.beta=0.01,
  loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
halfcheetah_csac_seed3: [env=halfcheetah, loss=csac, seed=3, compile.enabled=false, env.task=HalfCheetah, loss.beta=0.01,
  loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
halfcheetah_csac_seed4: [env=halfcheetah, loss=csac, seed=4, compile.enabled=false, env.task=HalfCheetah, loss.beta=0.01,
  loss.kl_estimator=exact, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft,
  loss.target_kl=null]
halfcheetah_sac_seed2: [env=halfcheetah, loss=sac, seed=2, compile.enabled=false, env.task=HalfCheetah, loss.name=sac]
halfcheetah_sac_seed3: [env=halfcheetah, loss=sac, seed=3, compile.enabled=false, env.task=HalfCheetah, loss.name=sac]
halfcheetah_sac_seed4: [env=halfcheetah, loss=sac, seed=4, compile.enabled=false, env.task=HalfCheetah, loss.name=sac]
hopper_csac_seed2: [env=hopper, loss=csac, seed=2, compile.enabled=false, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_csac_seed3: [env=hopper, loss=csac, seed=3, compile.enabled=false, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_csac_seed4: [env=hopper, loss=csac, seed=4, compile.enabled=false, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_sac_seed2: [env=hopper, loss=sac, seed=2, compile.enabled=false, env.task=Hopper, loss.name=sac]
hopper_sac_seed3: [env=hopper, loss=sac, seed=3, compile.enabled=false, env.task=Hopper, loss.name=sac]
hopper_sac_seed4: [env=hopper, loss=sac, seed=4, compile.enabled=false, env.task=Hopper, loss.name=sac]
