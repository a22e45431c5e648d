"""``loss=csac`` for TorchRL's config-based trainers (``torchrl.trainers.algorithms.configs``).

Importing this module adds :class:`CSACTrainerLossConfig` to the ``loss`` group of Hydra's ConfigStore,
next to TorchRL's ``sac``, ``td3``, ... entries. A user of TorchRL's config-only SAC recipe
(``sota-implementations/sac_trainer``) then gets CSAC by importing this module and switching the
loss: ``loss@loss: csac`` in the defaults list, or ``loss@loss=csac`` on the command line; every
``SACLoss`` field keeps working and CSAC's keyword arguments are added, read off ``CSACLoss``'s
signature.
"""
from __future__ import annotations

import dataclasses
import typing
from typing import Any

from torchrl.trainers.algorithms.configs.objectives import SACLossConfig

from csac_recipe.losses import own_keywords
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


def _csac_fields() -> list[tuple[str, Any, Any]]:
    """CSACLoss's keyword arguments that SACLoss lacks, with their types and defaults (the
    population's ``num_members`` left out: TorchRL's trainers train one run)."""
    base = {f.name for f in dataclasses.fields(SACLossConfig)}
    return [(name, _omegaconf_type(hint), dataclasses.field(default=default))
            for name, hint, default in own_keywords(CSACLoss) if name not in base and name != "num_members"]


def _omegaconf_type(hint: Any) -> Any:
    """OmegaConf has no ``Literal``: a choice of strings is typed ``str``."""
    return str if typing.get_origin(hint) is typing.Literal else hint


#: Hydra config for :class:`torchrl_csac.CSACLoss`: every ``SACLoss`` field plus CSAC's, with
#: ``CSACLoss``'s defaults, read off its signature.
CSACTrainerLossConfig = dataclasses.make_dataclass(
    "CSACTrainerLossConfig",
    [*_csac_fields(), ("_target_", str, dataclasses.field(default=f"{__name__}._make_csac_loss"))],
    bases=(SACLossConfig,),
    namespace={"__doc__": "Hydra config for :class:`torchrl_csac.CSACLoss`: every ``SACLoss`` field plus "
                          "CSAC's, with ``CSACLoss``'s defaults."},
)


def register_configs() -> None:
    """Store ``CSACTrainerLossConfig`` as ``loss/csac`` in Hydra's ConfigStore (idempotent)."""
    import torchrl.trainers.algorithms.configs  # noqa: F401  (fills the store first)
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="loss", name="csac", node=CSACTrainerLossConfig)


register_configs()
