# The runs of set `critics_3e-4`: `python study/run.py critics_3e-4` trains each one as
# `python recipes/train.py +experiment=critics_3e-4 <its overrides>` (study/README.md).
hc_sac_g0995_pop5: [env=halfcheetah, loss=sac, seed=0, env.task=HalfCheetah, loss.gamma=0.995, loss.name=sac]
hopper_sac_g0995_pop5: [env=hopper, loss=sac, seed=0, env.task=Hopper, loss.gamma=0.995, loss.name=sac]
hc_csac_pop5: [env=halfcheetah, loss=csac, seed=0, env.task=HalfCheetah, eval.action=mean, loss.alpha_tuning=target_entropy,
  loss.beta=0.01, loss.gamma=auto, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.n_steps=1, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
hopper_csac_pop5: [env=hopper, loss=csac, seed=0, env.task=Hopper, eval.action=mean, loss.alpha_tuning=target_entropy,
  loss.beta=0.01, loss.gamma=auto, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.n_steps=1, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
