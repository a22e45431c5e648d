# The runs of set `tune_50k`: `python study/run.py tune_50k` trains each one as
# `python recipes/train.py +experiment=tune_50k <its overrides>` (study/README.md).
hc_csac_tune_pop5: [env=halfcheetah, seed=5, env.task=HalfCheetah, loss.beta=0.01, loss.target_kl=null]
hc_csac_beta0.1_tune_pop5: [env=halfcheetah, seed=5, env.task=HalfCheetah, loss.beta=0.1, loss.target_kl=null]
hc_csac_tkl0.5_tune_pop5: [env=halfcheetah, seed=5, env.task=HalfCheetah, loss.beta=0.01, loss.target_kl=0.5]
hopper_csac_tune_pop5: [env=hopper, seed=5, env.task=Hopper, loss.beta=0.01, loss.target_kl=null]
hopper_csac_beta0.1_tune_pop5: [env=hopper, seed=5, env.task=Hopper, loss.beta=0.1, loss.target_kl=null]
hopper_csac_tkl0.5_tune_pop5: [env=hopper, seed=5, env.task=Hopper, loss.beta=0.01, loss.target_kl=0.5]
