# Actor and critic MLPs (same sizes for every loss).
hidden_sizes: [256, 256]
activation: relu              # relu | tanh | elu | leaky_relu
default_policy_scale: 1.0     # policy std at zero pre-activation (biased softplus)
scale_lb: 1.0e-4              # lower bound of the policy std
