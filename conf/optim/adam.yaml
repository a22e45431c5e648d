# One Adam, one parameter group per role.
lr_actor: 3.0e-4
lr_critic: 3.0e-4
lr_alpha: 3.0e-4
lr_beta: 3.0e-4               # only used when loss.target_kl is set
eps: 1.0e-8
weight_decay: 0.0
clip_grad_norm: null          # null: no clipping
fused: true                   # fused Adam kernel (measured 2.4x faster optimizer step on CPU)
