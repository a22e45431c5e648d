# The runs of set `old_defaults`: `python study/run.py old_defaults` trains each one as
# `python recipes/train.py +experiment=old_defaults <its overrides>` (study/README.md).
halfcheetah_csac_seed2: [env=halfcheetah, loss=csac, seed=2, env.task=HalfCheetah, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
halfcheetah_csac_seed3: [env=halfcheetah, loss=csac, seed=3, env.task=HalfCheetah, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
halfcheetah_csac_seed4: [env=halfcheetah, loss=csac, seed=4, env.task=HalfCheetah, loss.beta=0.01, loss.kl_estimator=exact,
  loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
halfcheetah_sac_seed2: [env=halfcheetah, loss=sac, seed=2, env.task=HalfCheetah, loss.name=sac]
halfcheetah_sac_seed3: [env=halfcheetah, loss=sac, seed=3, env.task=HalfCheetah, loss.name=sac]
halfcheetah_sac_seed4: [env=halfcheetah, loss=sac, seed=4, env.task=HalfCheetah, loss.name=sac]
hopper_csac_seed2: [env=hopper, loss=csac, seed=2, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_csac_seed3: [env=hopper, loss=csac, seed=3, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_csac_seed4: [env=hopper, loss=csac, seed=4, env.task=Hopper, loss.beta=0.01, loss.kl_estimator=exact, loss.name=csac,
  loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null]
hopper_sac_seed2: [env=hopper, loss=sac, seed=2, env.task=Hopper, loss.name=sac]
hopper_sac_seed3: [env=hopper, loss=sac, seed=3, env.task=Hopper, loss.name=sac]
hopper_sac_seed4: [env=hopper, loss=sac, seed=4, env.task=Hopper, loss.name=sac]
halfcheetah_csac_seed0:
  overrides: [env=halfcheetah, loss=csac, seed=0, collector.timeout_s=300, compile.module_guards=false, env.task=HalfCheetah,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
    loss.n_steps=1, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null,
    'network.log_std_bounds=[-5.0,2.0]', network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false,
    replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
  recorded: false
halfcheetah_csac_seed1:
  overrides: [env=halfcheetah, loss=csac, seed=1, collector.timeout_s=300, compile.module_guards=false, env.task=HalfCheetah,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
    loss.n_steps=1, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null,
    'network.log_std_bounds=[-5.0,2.0]', network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false,
    replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
  recorded: false
halfcheetah_sac_seed0:
  overrides: [env=halfcheetah, loss=sac, seed=0, collector.timeout_s=300, compile.module_guards=false, env.task=HalfCheetah,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.n_steps=1, loss.name=sac, 'network.log_std_bounds=[-5.0,2.0]',
    network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
    replay_buffer.recent_min=5000]
  recorded: false
halfcheetah_sac_seed1:
  overrides: [env=halfcheetah, loss=sac, seed=1, collector.timeout_s=300, compile.module_guards=false, env.task=HalfCheetah,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.n_steps=1, loss.name=sac, 'network.log_std_bounds=[-5.0,2.0]',
    network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
    replay_buffer.recent_min=5000]
  recorded: false
hopper_csac_seed0:
  overrides: [env=hopper, loss=csac, seed=0, collector.timeout_s=300, compile.module_guards=false, env.task=Hopper,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
    loss.n_steps=1, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null,
    'network.log_std_bounds=[-5.0,2.0]', network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false,
    replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
  recorded: false
hopper_csac_seed1:
  overrides: [env=hopper, loss=csac, seed=1, collector.timeout_s=300, compile.module_guards=false, env.task=Hopper,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.beta=0.01, loss.kl_estimator=exact, loss.kl_prior_grad=true,
    loss.n_steps=1, loss.name=csac, loss.prior_period=1000, loss.prior_tau=0.005, loss.prior_update=soft, loss.target_kl=null,
    'network.log_std_bounds=[-5.0,2.0]', network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false,
    replay_buffer.recent_eta=0.996, replay_buffer.recent_min=5000]
  recorded: false
hopper_sac_seed0:
  overrides: [env=hopper, loss=sac, seed=0, collector.timeout_s=300, compile.module_guards=false, env.task=Hopper,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.n_steps=1, loss.name=sac, 'network.log_std_bounds=[-5.0,2.0]',
    network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
    replay_buffer.recent_min=5000]
  recorded: false
hopper_sac_seed1:
  overrides: [env=hopper, loss=sac, seed=1, collector.timeout_s=300, compile.module_guards=false, env.task=Hopper,
    eval.action=mean, loss.alpha_tuning=target_entropy, loss.n_steps=1, loss.name=sac, 'network.log_std_bounds=[-5.0,2.0]',
    network.scale_mapping=biased_softplus, population=1, precision=fp32, replay_buffer.emphasize_recent=false, replay_buffer.recent_eta=0.996,
    replay_buffer.recent_min=5000]
  recorded: false
