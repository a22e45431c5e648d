# Actor and critic MLPs (same sizes for every loss).
hidden_sizes: [256, 256]
activation: relu              # relu | tanh | elu | leaky_relu
scale_mapping: biased_softplus  # biased_softplus (TorchRL's NormalParamExtractor) | tanh_log_std
default_policy_scale: 1.0     # policy std at zero pre-activation (biased softplus)
scale_lb: 1.0e-4              # lower bound of the policy std
log_std_bounds: [-5.0, 2.0]   # tanh_log_std: log std squashed into [low, high]
