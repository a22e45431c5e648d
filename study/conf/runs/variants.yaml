# The runs of set `variants`: `python study/run.py variants` trains each one as
# `python recipes/train.py +experiment=variants <its overrides>` (study/README.md).
hc_sac_qlr1e-3_pop5: [env=halfcheetah, loss=sac, seed=0, env.task=HalfCheetah, loss.alpha_init=0.01, loss.fixed_alpha=false,
  loss.name=sac]
hc_sac_alpha0.2_pop5: [env=halfcheetah, loss=sac, seed=0, env.task=HalfCheetah, loss.alpha_init=0.2, loss.fixed_alpha=true,
  loss.name=sac]
hc_sac_alpha0.7_pop5: [env=halfcheetah, loss=sac, seed=0, env.task=HalfCheetah, loss.alpha_init=0.7, loss.fixed_alpha=true,
  loss.name=sac]
hc_csac_paper_pop5: [env=halfcheetah, loss=csac_paper, seed=0, env.task=HalfCheetah, loss.alpha_init=0.2, loss.beta=0.5,
  loss.fixed_alpha=true, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null]
hc_csac_qlr1e-3_pop5: [env=halfcheetah, loss=csac, seed=0, env.task=HalfCheetah, loss.alpha_init=0.01, loss.beta=0.01,
  loss.fixed_alpha=false, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_sac_qlr1e-3_pop5: [env=hopper, loss=sac, seed=0, env.task=Hopper, loss.alpha_init=0.01, loss.fixed_alpha=false,
  loss.name=sac]
hopper_sac_alpha0.2_pop5: [env=hopper, loss=sac, seed=0, env.task=Hopper, loss.alpha_init=0.2, loss.fixed_alpha=true,
  loss.name=sac]
hopper_sac_alpha0.7_pop5: [env=hopper, loss=sac, seed=0, env.task=Hopper, loss.alpha_init=0.7, loss.fixed_alpha=true,
  loss.name=sac]
hopper_csac_paper_pop5: [env=hopper, loss=csac_paper, seed=0, env.task=Hopper, loss.alpha_init=0.2, loss.beta=0.5,
  loss.fixed_alpha=true, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.name=csac_paper, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=step, loss.target_kl=null]
hopper_csac_qlr1e-3_pop5: [env=hopper, loss=csac, seed=0, env.task=Hopper, loss.alpha_init=0.01, loss.beta=0.01,
  loss.fixed_alpha=false, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.name=csac, loss.prior_period=1000,
  loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
