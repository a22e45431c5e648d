# The runs of set `critic_lr`: `python study/run.py critic_lr` trains each one as
# `python recipes/train.py +experiment=critic_lr <its overrides>` (study/README.md).
hc_sac_g0995_pop5: [env=halfcheetah, seed=0, env.task=HalfCheetah, loss.gamma=0.995, optim.lr_critic=0.0003]
hc_sac_qlr1e-3_pop5: [env=halfcheetah, seed=0, env.task=HalfCheetah, eval.action=mean, loss.alpha_tuning=target_entropy,
  loss.gamma=auto, loss.n_steps=1, optim.lr_critic=0.001, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
  replay_buffer.recent_min=5000]
hopper_sac_g0995_pop5: [env=hopper, seed=0, env.task=Hopper, loss.gamma=0.995, optim.lr_critic=0.0003]
hopper_sac_qlr1e-3_pop5: [env=hopper, seed=0, env.task=Hopper, eval.action=mean, loss.alpha_tuning=target_entropy,
  loss.gamma=auto, loss.n_steps=1, optim.lr_critic=0.001, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
  replay_buffer.recent_min=5000]
