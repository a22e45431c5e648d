# The runs of set `pilot`: `python study/run.py pilot` trains each one as
# `python recipes/train.py +experiment=pilot <its overrides>` (study/README.md). No run kept a folder.
halfcheetah_csac_seed0: {overrides: [loss=csac, seed=0], recorded: false}
halfcheetah_sac_seed0: {overrides: [loss=sac, seed=0], recorded: false}
