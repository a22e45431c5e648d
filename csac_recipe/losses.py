"""Loss builders: ``csac`` (ours), ``sac`` (TorchRL's ``SACLoss``) and ``td3`` (TorchRL's ``TD3Loss``);
for discrete actions, ``discrete_csac`` (ours) and ``discrete_sac`` (TorchRL's ``DiscreteSACLoss``).

All three get the same networks, optimiser and value estimator, and their target critics move
with the same ``SoftUpdate``; only the objective differs.
"""
from __future__ import annotations

import inspect
import typing
from collections.abc import Mapping
from typing import Any

import torch
from torch import nn
from torchrl.objectives import DiscreteSACLoss, LossModule, SACLoss, SoftUpdate, TD3Loss, ValueEstimators

__all__ = [
    "LOSSES",
    "VALUE_ESTIMATORS",
    "make_loss",
    "make_optimizer",
    "population_scale",
    "apply_learning_rates",
    "q_means",
    "loss_terms",
    "compile_update",
]

LOSSES = ("csac", "csac_paper", "sac", "td3", "discrete_csac", "discrete_sac")
VALUE_ESTIMATORS = {"td0": ValueEstimators.TD0, "td1": ValueEstimators.TD1, "td_lambda": ValueEstimators.TDLambda}

#: Keys of the loss group that the recipe itself uses (the value estimator, the target-critic
#: updater, the per-action-dim entropy target, TD3's exploration noise and actor delay). Every
#: other key of the group is a keyword argument of the loss class's constructor.
RECIPE_LOSS_KEYS = frozenset({
    "name", "gamma", "value_estimator", "lmbda", "n_steps", "target_update_eps", "target_entropy_per_action_dim",
    "extra_kwargs", "exploration_noise", "policy_delay",
})


def constructor_keywords(cls: type) -> frozenset[str]:
    """The keyword arguments ``cls(...)`` accepts: its ``__init__``'s, and, where that forwards
    ``**kwargs``, its base class's (``CSACLoss`` -> ``SACLoss``)."""
    names: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters.values()
        names.update(p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            break
    return frozenset(names - {"self"})


def own_keywords(cls: type) -> list[tuple[str, Any, Any]]:
    """``(name, type, default)`` of each keyword-only argument of ``cls``'s own ``__init__``, its
    type annotation resolved (the losses' config keys are read off these)."""
    hints = typing.get_type_hints(cls.__init__)
    return [(name, hints[name], p.default) for name, p in inspect.signature(cls.__init__).parameters.items()
            if p.kind is p.KEYWORD_ONLY]


def _kwargs(loss_cfg: Mapping[str, Any], cls: type, action_spec=None) -> dict[str, Any]:
    """The loss group's values that ``cls`` takes, as keyword arguments."""
    accepted = constructor_keywords(cls)
    kwargs = {key: value for key, value in loss_cfg.items() if key in accepted and key not in RECIPE_LOSS_KEYS}
    # target_entropy=auto: the recipe's per-action-dim target (SACLoss's own "auto" is -dim(A)).
    per_dim = loss_cfg.get("target_entropy_per_action_dim")
    if kwargs.get("target_entropy") == "auto" and per_dim is not None and action_spec is not None:
        kwargs["target_entropy"] = float(per_dim) * action_spec.shape[-1]
    kwargs.update(dict(loss_cfg.get("extra_kwargs") or {}))
    return kwargs


def make_loss(
    loss_cfg: Mapping[str, Any], actor: nn.Module, qvalue: nn.Module, action_spec=None, *, members: int = 1
) -> tuple[LossModule, SoftUpdate]:
    """Build the loss module named by ``loss_cfg["name"]`` and its target-critic updater.

    ``loss.alpha_tuning=meta`` (Meta-SAC) builds ``loss=sac`` as ``CSACLoss`` at ``beta=0``, which
    has the meta-gradient temperature.

    ``members=K > 1`` (a population, with K-member ensemble networks): CSAC is ``CSACLoss`` with
    ``num_members=K``, and SAC is the same ``CSACLoss`` at ``beta=0``, which is ``SACLoss``
    exactly, with one temperature per member (``SACLoss``'s own temperature is a single scalar).
    TD3 has no per-member coefficient: ``TD3Loss`` runs on the ``[K, batch]`` batch as it is, and
    :func:`population_scale` gives the factor that restores each member's gradient.
    """
    name = loss_cfg["name"]
    meta_alpha = loss_cfg.get("alpha_tuning") == "meta"
    if name in ("csac", "csac_paper") or (name == "sac" and (members > 1 or meta_alpha)):
        from torchrl_csac import CSACLoss

        kwargs = _kwargs(loss_cfg, CSACLoss, action_spec)
        if name == "sac":
            kwargs.update(beta=0.0, compute_kl=False)
        if members > 1:
            kwargs["num_members"] = members
        loss = CSACLoss(actor, qvalue, delay_qvalue=True, **kwargs)
    elif name == "sac":
        loss = SACLoss(actor, qvalue, delay_qvalue=True, **_kwargs(loss_cfg, SACLoss, action_spec))
    elif name in ("discrete_sac", "discrete_csac"):
        from torchrl_csac import DiscreteCSACLoss

        cls = DiscreteCSACLoss if name == "discrete_csac" else DiscreteSACLoss
        kwargs = _kwargs(loss_cfg, cls)
        loss = cls(actor, qvalue, action_space=action_spec, num_actions=action_spec.space.n, delay_qvalue=True,
                   **kwargs)
    elif name == "td3":
        loss = TD3Loss(
            actor,
            qvalue,
            action_spec=action_spec,
            delay_actor=True,
            delay_qvalue=True,
            **_kwargs(loss_cfg, TD3Loss),
        )
    else:  # validated before, kept for direct callers
        raise ValueError(f"loss.name={name!r}: allowed values are {', '.join(LOSSES)}")
    estimator_kwargs = {"gamma": float(loss_cfg["gamma"])}
    estimator = loss_cfg.get("value_estimator", "td0")
    if estimator == "td_lambda":
        estimator_kwargs["lmbda"] = float(loss_cfg["lmbda"])
    loss.make_value_estimator(VALUE_ESTIMATORS[estimator], **estimator_kwargs)
    return loss, SoftUpdate(loss, eps=float(loss_cfg["target_update_eps"]))


def population_scale(loss: LossModule, members: int) -> float:
    """The factor on a loss module's ``loss_*`` terms that makes a population's objective the sum
    of its members' own objectives: 1 for a loss that reduces per member (``CSACLoss`` with
    ``num_members``), K for one that averages over the whole ``[K, batch]`` batch (``TD3Loss``)."""
    if members == 1 or getattr(loss, "num_members", None) == members:
        return 1.0
    return float(members)


def make_optimizer(optim_cfg: Mapping[str, Any], loss: LossModule) -> torch.optim.Optimizer:
    """One Adam over all trained parameters, one parameter group per role.

    Groups: actor, critic, and (when trained) ``log_alpha`` and ``log_beta``. Prior-policy and
    target parameters take no gradient and are left out.
    """
    common = {"eps": float(optim_cfg["eps"]), "weight_decay": float(optim_cfg["weight_decay"])}
    if optim_cfg.get("fused", False):
        common["fused"] = True  # one kernel per step; on CPU ~0.5 ms instead of ~1.2 ms per update
    groups = [
        {"params": list(loss.actor_network_params.values(True, True)), "lr": float(optim_cfg["lr_actor"]),
         "name": "actor"},
        {"params": list(loss.qvalue_network_params.values(True, True)), "lr": float(optim_cfg["lr_critic"]),
         "name": "critic"},
    ]
    for attr, lr_key in (("log_alpha", "lr_alpha"), ("log_beta", "lr_beta")):
        param = getattr(loss, attr, None)
        if isinstance(param, nn.Parameter) and param.requires_grad:
            groups.append({"params": [param], "lr": float(optim_cfg[lr_key]), "weight_decay": 0.0, "name": attr})
    return torch.optim.Adam(groups, **common)


_LR_KEYS = {"actor": "lr_actor", "critic": "lr_critic", "log_alpha": "lr_alpha", "log_beta": "lr_beta"}


def apply_learning_rates(optimizer: torch.optim.Optimizer, optim_cfg: Mapping[str, Any]) -> None:
    """Set each group's learning rate from the config (after a resume restored the saved ones)."""
    for group in optimizer.param_groups:
        group["lr"] = float(optim_cfg[_LR_KEYS[group["name"]]])


def loss_terms(out) -> list[str]:
    """The ``loss_*`` keys of a loss output: their sum is the full objective."""
    return [key for key in out.keys() if isinstance(key, str) and key.startswith("loss_")]


def compile_update(update, compile_cfg: Mapping[str, Any], loss: LossModule):
    """The recipe's ``compile`` group applied to an update function (loss, backward, optimiser
    and target steps): ``torch.compile`` with ``mode``, then CUDA graphs (TorchRL's
    ``CudaGraphModule``, as its own recipes use) when ``cudagraphs`` is set.

    Without ``module_guards`` Dynamo skips its guards on nn.Module state. The update's
    modules keep their structure for the whole run and their parameters change in place, so
    those guards never fire, and checking them at every call costs time (rows ``compiled`` and
    ``compiled+g`` of ``benchmarks/bench_loss.txt``). What ``loss`` (the module ``update`` runs)
    creates lazily is created first: a compiled update that traced its creation would replay it
    at every call, unguarded.
    """
    if compile_cfg["enabled"]:
        if isinstance(loss, (SACLoss, DiscreteSACLoss)):
            loss.target_entropy  # the SAC losses register this buffer on first access
        from torch._inductor import list_mode_options

        options = dict(list_mode_options(compile_cfg["mode"] or "default"))
        if not compile_cfg["module_guards"]:
            options["guard_filter_fn"] = torch.compiler.skip_guard_on_all_nn_modules_unsafe
        update = torch.compile(update, options=options)
    if compile_cfg["cudagraphs"]:
        from tensordict.nn import CudaGraphModule

        update = CudaGraphModule(update, in_keys=[], out_keys=[], warmup=5)
    return update


@torch.no_grad()
def q_means(loss: LossModule, batch) -> list[float]:
    """Mean Q of each critic on a batch's (observation, action) pairs, for logging."""
    net = loss.qvalue_network
    td = batch.select(*net.in_keys).clone(False)
    means = []
    for i in range(loss.qvalue_network_params.batch_size[0]):
        with loss.qvalue_network_params[i].to_module(net):
            means.append(net(td.clone(False))[net.out_keys[0]].mean().item())
    return means
