"""CSAC's loss modules for TorchRL."""

from torchrl_csac.objectives.csac import CSACLoss

__all__ = ["CSACLoss"]
