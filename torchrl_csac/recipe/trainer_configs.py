"""``loss=csac`` for TorchRL's config-based trainers (``torchrl.trainers.algorithms.configs``).

Importing this module adds :class:`CSACTrainerLossConfig` to the ``loss`` group of Hydra's ConfigStore,
next to TorchRL's ``sac``, ``td3``, ... entries. A user of TorchRL's config-only SAC recipe
(``sota-implementations/sac_trainer``) then gets CSAC by importing this module and switching the
loss: ``loss@loss: csac`` in the defaults list, or ``loss@loss=csac`` on the command line; every
``SACLoss`` field keeps working and CSAC's fields (``beta``, ``target_kl``, ``prior_update``,
``prior_tau``, ``prior_period``, ``kl_estimator``) are added.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass

from torchrl.trainers.algorithms.configs.objectives import SACLossConfig

from torchrl_csac.objectives.csac import CSACLoss

__all__ = ["CSACTrainerLossConfig", "register_configs"]


def _make_csac_loss(*args, **kwargs):
    """Factory behind ``CSACTrainerLossConfig`` (mirrors TorchRL's ``_make_sac_loss``)."""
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


#: CSACLoss's own defaults: the config's defaults are the constructor's.
_DEFAULTS = {name: p.default for name, p in inspect.signature(CSACLoss.__init__).parameters.items()}


@dataclass
class CSACTrainerLossConfig(SACLossConfig):
    """Hydra config for :class:`torchrl_csac.CSACLoss`: every ``SACLoss`` field plus CSAC's, with
    ``CSACLoss``'s defaults."""

    beta: float = _DEFAULTS["beta"]
    target_kl: float | None = _DEFAULTS["target_kl"]
    prior_update: str = _DEFAULTS["prior_update"]
    prior_tau: float = _DEFAULTS["prior_tau"]
    prior_period: int = _DEFAULTS["prior_period"]
    kl_estimator: str = _DEFAULTS["kl_estimator"]
    kl_prior_grad: bool = _DEFAULTS["kl_prior_grad"]
    compute_kl: bool | None = _DEFAULTS["compute_kl"]
    _target_: str = "torchrl_csac.recipe.trainer_configs._make_csac_loss"


def register_configs() -> None:
    """Store ``CSACTrainerLossConfig`` as ``loss/csac`` in Hydra's ConfigStore (idempotent)."""
    import torchrl.trainers.algorithms.configs  # noqa: F401  (fills the store first)
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="loss", name="csac", node=CSACTrainerLossConfig)


register_configs()
