# The runs of set `sample_efficiency`: `python study/run.py sample_efficiency` trains each one as
# `python recipes/train.py +experiment=sample_efficiency <its overrides>` (study/README.md).
hc_a001te05_seed0: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=-3,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hc_alpha0.01_seed0: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=50000]
hc_alpha0.01_seed1: [env=halfcheetah, loss=sac, seed=1, collector.frames_per_batch=1000, env.task=HalfCheetah, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hc_alpha0.01_seed2: [env=halfcheetah, loss=sac, seed=2, collector.frames_per_batch=1000, env.task=HalfCheetah, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hc_csac_paper_pop5: [env=halfcheetah, loss=csac_paper, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.2, loss.alpha_tuning=target_entropy, loss.beta=0.5, loss.fixed_alpha=true,
  loss.gamma=auto, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.max_alpha=null, loss.min_alpha=null,
  loss.n_steps=1, loss.name=csac_paper, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=step, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.001,
  population=5, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000,
  total_frames=100000]
hc_csac_pop5: [env=halfcheetah, loss=csac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah, eval.action=mean,
  loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.fixed_alpha=false, loss.gamma=auto,
  loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hc_csac_qlr1e-3_50k_pop5: [env=halfcheetah, loss=csac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.fixed_alpha=false,
  loss.gamma=auto, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.001,
  population=5, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000,
  total_frames=50000]
hc_csac_qlr1e-3_pop5: [env=halfcheetah, loss=csac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.fixed_alpha=false,
  loss.gamma=auto, loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.001,
  population=5, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000,
  total_frames=100000]
hc_interleaved_seed0: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1, env.task=HalfCheetah, loss.alpha_init=1.0,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=50000]
hc_plain_seed0:
  plain: [--env, HalfCheetah-v4, --frames, '100000', --warmup, '5000', --eval-every, '5000', --compile, --seed,
    '0']
hc_plain_seed1:
  plain: [--env, HalfCheetah-v4, --frames, '50000', --warmup, '5000', --eval-every, '5000', --compile, --seed, '1']
hc_sac_a001te05_pop5: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  loss.alpha_init=0.01, loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac,
  loss.target_entropy=-3, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5, total_frames=100000]
hc_sac_alpha0.2_pop5: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.2, loss.alpha_tuning=target_entropy, loss.fixed_alpha=true, loss.gamma=auto,
  loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hc_sac_alpha0.7_pop5: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.7, loss.alpha_tuning=target_entropy, loss.fixed_alpha=true, loss.gamma=auto,
  loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hc_sac_g0995_pop5: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.995, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5,
  total_frames=100000]
hc_sac_qlr1e-3_50k_pop3: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.fixed_alpha=false, loss.gamma=auto,
  loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=3, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=50000]
hc_sac_qlr1e-3_pop5: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.fixed_alpha=false, loss.gamma=auto,
  loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hc_tanhlogstd_seed0: [env=halfcheetah, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  loss.alpha_init=1.0, loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac,
  loss.target_entropy=auto, loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=tanh_log_std, optim.lr_critic=0.0003,
  total_frames=50000]
hc_tanhlogstd_seed1: [env=halfcheetah, loss=sac, seed=1, collector.frames_per_batch=1000, env.task=HalfCheetah,
  loss.alpha_init=1.0, loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac,
  loss.target_entropy=auto, loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=tanh_log_std, optim.lr_critic=0.0003,
  total_frames=50000]
hc_td3_g099_qlr3e-4_50k_pop5: [env=halfcheetah, loss=td3, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.exploration_noise=0.1, loss.gamma=0.99, loss.n_steps=1, loss.name=td3, loss.noise_clip=0.5,
  loss.policy_delay=2, loss.policy_noise=0.2, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5,
  replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=50000]
hc_td3_qlr1e-3_50k_pop5: [env=halfcheetah, loss=td3, seed=0, collector.frames_per_batch=1000, env.task=HalfCheetah,
  eval.action=mean, loss.exploration_noise=0.1, loss.gamma=auto, loss.n_steps=1, loss.name=td3, loss.noise_clip=0.5,
  loss.policy_delay=2, loss.policy_noise=0.2, network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5,
  replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=50000]
hopper_a001te05_seed0: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=-1.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hopper_alpha0.01_seed0: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hopper_alpha0.01_seed1: [env=hopper, loss=sac, seed=1, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hopper_alpha0.01_seed2: [env=hopper, loss=sac, seed=2, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-1.0, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, total_frames=100000]
hopper_csac_paper_pop5: [env=hopper, loss=csac_paper, seed=0, collector.frames_per_batch=1000, env.task=Hopper,
  eval.action=mean, loss.alpha_init=0.2, loss.alpha_tuning=target_entropy, loss.beta=0.5, loss.fixed_alpha=true,
  loss.gamma=auto, loss.kl_estimator=sample, loss.kl_prior_grad=false, loss.max_alpha=null, loss.min_alpha=null,
  loss.n_steps=1, loss.name=csac_paper, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=step, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.001,
  population=5, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000,
  total_frames=100000]
hopper_csac_pop5: [env=hopper, loss=csac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, eval.action=mean,
  loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.fixed_alpha=false, loss.gamma=auto,
  loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hopper_csac_qlr1e-3_pop5: [env=hopper, loss=csac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, eval.action=mean,
  loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.fixed_alpha=false, loss.gamma=auto,
  loss.kl_estimator=exact, loss.kl_prior_grad=true, loss.max_alpha=null, loss.min_alpha=null, loss.n_steps=1, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  loss.target_kl=null, network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hopper_sac_a001te05_pop5: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.99, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=-1.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5, total_frames=100000]
hopper_sac_alpha0.2_pop5: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, eval.action=mean,
  loss.alpha_init=0.2, loss.alpha_tuning=target_entropy, loss.fixed_alpha=true, loss.gamma=auto, loss.max_alpha=null,
  loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hopper_sac_alpha0.7_pop5: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, eval.action=mean,
  loss.alpha_init=0.7, loss.alpha_tuning=target_entropy, loss.fixed_alpha=true, loss.gamma=auto, loss.max_alpha=null,
  loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
hopper_sac_g0995_pop5: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, loss.alpha_init=0.01,
  loss.fixed_alpha=false, loss.gamma=0.995, loss.max_alpha=null, loss.min_alpha=null, loss.name=sac, loss.target_entropy=auto,
  loss.target_entropy_per_action_dim=-0.5, network.scale_mapping=biased_softplus, optim.lr_critic=0.0003, population=5,
  total_frames=100000]
hopper_sac_qlr1e-3_pop5: [env=hopper, loss=sac, seed=0, collector.frames_per_batch=1000, env.task=Hopper, eval.action=mean,
  loss.alpha_init=0.01, loss.alpha_tuning=target_entropy, loss.fixed_alpha=false, loss.gamma=auto, loss.max_alpha=null,
  loss.min_alpha=null, loss.n_steps=1, loss.name=sac, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5,
  network.scale_mapping=biased_softplus, optim.lr_critic=0.001, population=5, replay_buffer.emphasize_recent=false,
  replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000, total_frames=100000]
