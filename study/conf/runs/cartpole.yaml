# The runs of set `cartpole`: `python study/run.py cartpole` trains each one as
# `python recipes/train.py +experiment=cartpole <its overrides>` (study/README.md). No run kept a folder.
cartpole_discrete_csac_seed0: {overrides: [loss=discrete_csac, seed=0], recorded: false}
cartpole_discrete_csac_seed1: {overrides: [loss=discrete_csac, seed=1], recorded: false}
cartpole_discrete_csac_seed2: {overrides: [loss=discrete_csac, seed=2], recorded: false}
cartpole_discrete_csac_seed3: {overrides: [loss=discrete_csac, seed=3], recorded: false}
cartpole_discrete_csac_seed4: {overrides: [loss=discrete_csac, seed=4], recorded: false}
cartpole_discrete_sac_seed0: {overrides: [loss=discrete_sac, seed=0], recorded: false}
cartpole_discrete_sac_seed1: {overrides: [loss=discrete_sac, seed=1], recorded: false}
cartpole_discrete_sac_seed2: {overrides: [loss=discrete_sac, seed=2], recorded: false}
cartpole_discrete_sac_seed3: {overrides: [loss=discrete_sac, seed=3], recorded: false}
cartpole_discrete_sac_seed4: {overrides: [loss=discrete_sac, seed=4], recorded: false}
