"""Conservative Soft Actor-Critic (CSAC) for TorchRL."""

from torchrl_csac.objectives import CSACLoss, DiscreteCSACLoss

__all__ = ["CSACLoss", "DiscreteCSACLoss"]
__version__ = "0.1.0"
