# The runs of set `td3`: `python study/run.py td3` trains each one as
# `python recipes/train.py +experiment=td3 <its overrides>` (study/README.md).
hc_td3_qlr1e-3_50k_pop5: [seed=0, loss.gamma=auto, optim.lr_critic=0.001]
hc_td3_g099_qlr3e-4_50k_pop5: [seed=0, loss.gamma=0.99, optim.lr_critic=0.0003]
