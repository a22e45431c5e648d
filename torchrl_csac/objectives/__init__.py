"""CSAC's loss modules for TorchRL."""

from torchrl_csac.objectives.csac import CSACLoss
from torchrl_csac.objectives.discrete_csac import DiscreteCSACLoss

__all__ = ["CSACLoss", "DiscreteCSACLoss"]
