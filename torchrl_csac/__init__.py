"""Conservative Soft Actor-Critic (CSAC) for TorchRL."""

from torchrl_csac.objectives import CSACLoss

__all__ = ["CSACLoss"]
__version__ = "0.1.0"
