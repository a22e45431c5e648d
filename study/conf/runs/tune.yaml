# The runs of set `tune`: `python study/run.py tune` trains each one as
# `python recipes/train.py +experiment=tune <its overrides>` (study/README.md).
hc_csac_tune_pop5: [env=halfcheetah, seed=5, env.task=HalfCheetah, loss.beta=0.01]
hc_csac_beta0.1_tune_pop5: [env=halfcheetah, seed=5, env.task=HalfCheetah, loss.beta=0.1]
hopper_csac_tune_pop5: [env=hopper, seed=5, env.task=Hopper, loss.beta=0.01]
hopper_csac_beta0.1_tune_pop5: [env=hopper, seed=5, env.task=Hopper, loss.beta=0.1]
