# The runs of set `gamma`: `python study/run.py gamma` trains each one as
# `python recipes/train.py +experiment=gamma <its overrides>` (study/README.md).
hc_sac_g0995_pop5: [env=halfcheetah, seed=0, env.task=HalfCheetah, loss.gamma=0.995, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5]
hc_sac_a001te05_pop5: [env=halfcheetah, seed=0, env.task=HalfCheetah, loss.gamma=0.99, loss.target_entropy=-3]
hopper_sac_g0995_pop5: [env=hopper, seed=0, env.task=Hopper, loss.gamma=0.995, loss.target_entropy=auto, loss.target_entropy_per_action_dim=-0.5]
hopper_sac_a001te05_pop5: [env=hopper, seed=0, env.task=Hopper, loss.gamma=0.99, loss.target_entropy=-1.5]
