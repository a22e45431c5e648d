"""``loss=csac`` for TorchRL's config-based trainers (``torchrl.trainers.algorithms.configs``).

Importing this module adds :class:`CSACLossConfig` to the ``loss`` group of Hydra's ConfigStore,
next to TorchRL's ``sac``, ``td3``, ... entries. A user of TorchRL's config-only SAC recipe
(``sota-implementations/sac_trainer``) then gets CSAC by importing this module and switching the
loss: ``loss@loss: csac`` in the defaults list, or ``loss@loss=csac`` on the command line; every
``SACLoss`` field keeps working and CSAC's fields (``beta``, ``target_kl``, ``prior_update``,
``prior_tau``, ``prior_period``, ``kl_estimator``) are added.
"""
from __future__ import annotations

from dataclasses import dataclass

from torchrl.trainers.algorithms.configs.objectives import SACLossConfig

__all__ = ["CSACLossConfig", "register_configs"]


def _make_csac_loss(*args, **kwargs):
    """Factory behind ``CSACLossConfig`` (mirrors TorchRL's ``_make_sac_loss``)."""
    from torchrl_csac import CSACLoss

    gamma = kwargs.pop("gamma", None)
    for key in ("discrete", "action_space", "num_actions", "target_entropy_weight"):
        kwargs.pop(key, None)
    for key in ("actor_network", "qvalue_network", "value_network"):
        net = kwargs.get(key)
        if net is not None and hasattr(net, "_target_"):
            kwargs[key] = net()
    if kwargs.pop("value_network", None) is not None:
        raise ValueError("CSACLoss has no value network (SAC v2 form): leave loss.value_network unset")
    loss = CSACLoss(*args, **kwargs)
    if gamma is not None:
        loss.make_value_estimator(gamma=gamma)
    return loss


@dataclass
class CSACLossConfig(SACLossConfig):
    """Hydra config for :class:`torchrl_csac.CSACLoss`: every ``SACLoss`` field plus CSAC's."""

    beta: float = 0.01
    target_kl: float | None = None
    prior_update: str = "soft"
    prior_tau: float = 0.005
    prior_period: int = 1000
    kl_estimator: str = "exact"
    kl_prior_grad: bool = True
    compute_kl: bool | None = None
    _target_: str = "torchrl_csac.recipe.trainer_configs._make_csac_loss"


def register_configs() -> None:
    """Store ``CSACLossConfig`` as ``loss/csac`` in Hydra's ConfigStore (idempotent)."""
    import torchrl.trainers.algorithms.configs  # noqa: F401  (fills the store first)
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="loss", name="csac", node=CSACLossConfig)


register_configs()
