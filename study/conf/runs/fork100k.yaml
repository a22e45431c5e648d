# The runs of set `fork100k`: `python study/run.py fork100k` trains each one as
# `python recipes/train.py +experiment=fork100k <its overrides>` (study/README.md).
fork100k_halfcheetah_csac_seed2:
  fork: halfcheetah_csac_seed2
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_halfcheetah_csac_seed3:
  fork: halfcheetah_csac_seed3
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_halfcheetah_csac_seed4:
  fork: halfcheetah_csac_seed4
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_halfcheetah_sac_seed2:
  fork: halfcheetah_sac_seed2
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_halfcheetah_sac_seed3:
  fork: halfcheetah_sac_seed3
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_halfcheetah_sac_seed4:
  fork: halfcheetah_sac_seed4
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_csac_seed2:
  fork: hopper_csac_seed2
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_csac_seed3:
  fork: hopper_csac_seed3
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_csac_seed4:
  fork: hopper_csac_seed4
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_sac_seed2:
  fork: hopper_sac_seed2
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_sac_seed3:
  fork: hopper_sac_seed3
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_hopper_sac_seed4:
  fork: hopper_sac_seed4
  at_frames: 100000
  overrides: [total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_csac_seed2:
  fork: halfcheetah_csac_seed2
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_csac_seed3:
  fork: halfcheetah_csac_seed3
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_csac_seed4:
  fork: halfcheetah_csac_seed4
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_sac_seed2:
  fork: halfcheetah_sac_seed2
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_sac_seed3:
  fork: halfcheetah_sac_seed3
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_halfcheetah_sac_seed4:
  fork: halfcheetah_sac_seed4
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_csac_seed2:
  fork: hopper_csac_seed2
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_csac_seed3:
  fork: hopper_csac_seed3
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_csac_seed4:
  fork: hopper_csac_seed4
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_sac_seed2:
  fork: hopper_sac_seed2
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_sac_seed3:
  fork: hopper_sac_seed3
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
fork100k_shift_hopper_sac_seed4:
  fork: hopper_sac_seed4
  at_frames: 100000
  overrides: [env.shift.at_frames=100000, total_frames=150000, compile.enabled=true, eval.every_frames=5000]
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
