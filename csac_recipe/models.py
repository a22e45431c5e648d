"""Actor and critic builders: the same MLPs for CSAC, SAC and TD3 so comparisons are fair.

* stochastic actor (CSAC, SAC): ``MLP -> (loc, scale) -> TanhNormal`` rescaled to the action box;
  deterministic actions (evaluation) are the tanh of the mean.
* deterministic actor (TD3): ``MLP -> tanh`` rescaled to the action box; exploration adds
  Gaussian noise (``AdditiveGaussianModule``), switched off under ``ExplorationType.DETERMINISTIC``.
* critic: ``MLP([observation, action]) -> state_action_value``; the losses make the
  ``num_qvalue_nets`` copies themselves.
* discrete actions (``loss=discrete_csac|discrete_sac``): ``MLP -> logits -> OneHotCategorical``
  actor (deterministic actions: the most likely one) and ``MLP(observation) -> action_value``,
  one value per action.

Networks for a compiled update (``compiled=True``) use :class:`OpaqueReLU` in place of
``nn.ReLU``: the same function and gradient, hidden from inductor (see its docstring for why).
With ``precision="bf16"`` each MLP is wrapped in :class:`~torchrl_csac.modules.MixedPrecision`:
bf16 matmuls, float32 parameters and outputs.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from tensordict.nn.distributions import NormalParamExtractor
from torch import nn
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import (
    MLP,
    AdditiveGaussianModule,
    ProbabilisticActor,
    TanhModule,
    ValueOperator,
)
from torchrl.modules.distributions import OneHotCategorical, TanhNormal

from torchrl_csac.modules import EnsembleMLP, MixedPrecision, OpaqueReLU, TanhLogStdNormalParams, TanhNormalMode

__all__ = ["ACTIVATIONS", "EVAL_ACTIONS", "PRECISIONS", "SCALE_MAPPINGS", "evaluation_policy", "make_actor_critic"]

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
#: How the actor's output becomes the policy std: TorchRL's NormalParamExtractor, or a tanh-squashed log-std.
SCALE_MAPPINGS = ("biased_softplus", "tanh_log_std")
#: The deterministic action of the evaluation: tanh of the mean, or the squashed density's mode.
EVAL_ACTIONS = ("mean", "mode")
#: The dtype of the networks' matmuls (``auto`` is resolved to one of the others before the build).
PRECISIONS = {"fp32": None, "bf16": torch.bfloat16}


def _normal_params(net_cfg: Mapping[str, Any]) -> nn.Module:
    if net_cfg.get("scale_mapping", SCALE_MAPPINGS[0]) == "tanh_log_std":
        low, high = net_cfg.get("log_std_bounds", (-5.0, 2.0))
        return TanhLogStdNormalParams(low, high)
    return NormalParamExtractor(
        scale_mapping=f"biased_softplus_{float(net_cfg['default_policy_scale'])}",
        scale_lb=float(net_cfg["scale_lb"]),
    )


def _mlp(net_cfg: Mapping[str, Any], out_features: int, device, compiled: bool = False, *,
         members: int = 1, in_features: int | None = None, precision: str = "fp32") -> nn.Module:
    activation = ACTIVATIONS[net_cfg["activation"]]
    if compiled and activation is nn.ReLU:
        activation = OpaqueReLU
    if members > 1:
        net = EnsembleMLP(members, in_features, out_features, list(net_cfg["hidden_sizes"]), activation,
                          device=device)
    else:
        net = MLP(num_cells=list(net_cfg["hidden_sizes"]), out_features=out_features, activation_class=activation,
                  device=device)
    dtype = PRECISIONS[precision]
    return net if dtype is None else MixedPrecision(net, dtype)


def make_actor_critic(
    net_cfg: Mapping[str, Any],
    env: EnvBase,
    *,
    stochastic: bool = True,
    exploration_noise: float = 0.1,
    device: str | torch.device = "cpu",
    compiled: bool = False,
    members: int = 1,
    precision: str = "fp32",
) -> tuple[nn.Module, nn.Module, nn.Module]:
    """Build ``(actor, qvalue, exploration_policy)`` for ``env``.

    ``exploration_policy`` is what the collector runs: the actor itself for the stochastic
    policy, the actor followed by Gaussian noise for the deterministic (TD3) one.
    ``compiled=True`` builds the networks for a ``torch.compile``d update (:class:`OpaqueReLU`
    for ReLU); the parameters and their names are the same either way. ``members=K > 1`` builds
    K-member ensembles (:class:`~torchrl_csac.modules.EnsembleMLP`) for a population; ``env`` is
    then the population's env, batched over the K members. ``precision``: ``"fp32"``, or ``"bf16"``
    for bf16 matmuls (:class:`~torchrl_csac.modules.MixedPrecision`).
    """
    action_spec = env.action_spec_unbatched.to(device)
    if action_spec.domain == "discrete":
        return _categorical_actor_critic(net_cfg, env, action_spec, device, compiled, precision)
    action_dim = action_spec.shape[-1]
    obs_dim = env.observation_spec_unbatched["observation"].shape[-1]
    ensemble = {"members": members, "precision": precision}
    actor_in, critic_in = ({"in_features": obs_dim}, {"in_features": obs_dim + action_dim}) if members > 1 else ({}, {})
    if stochastic:
        body = nn.Sequential(_mlp(net_cfg, 2 * action_dim, device, compiled, **ensemble, **actor_in),
                             _normal_params(net_cfg))
        actor = ProbabilisticActor(
            TensorDictModule(body, in_keys=["observation"], out_keys=["loc", "scale"]),
            in_keys=["loc", "scale"],
            spec=action_spec,
            distribution_class=TanhNormal,
            distribution_kwargs={
                "low": action_spec.space.low,
                "high": action_spec.space.high,
                "tanh_loc": False,
            },
            default_interaction_type=InteractionType.RANDOM,
            return_log_prob=False,
        )
        exploration_policy = actor
    else:
        actor = TensorDictSequential(
            TensorDictModule(
                _mlp(net_cfg, action_dim, device, compiled, **ensemble, **actor_in),
                in_keys=["observation"],
                out_keys=["param"],
            ),
            TanhModule(in_keys=["param"], out_keys=["action"], spec=action_spec),
        )
        exploration_policy = TensorDictSequential(
            actor,
            AdditiveGaussianModule(
                spec=action_spec,
                sigma_init=1.0,
                sigma_end=1.0,
                mean=0.0,
                std=float(exploration_noise),
                device=device,
            ),
        )
    qvalue = ValueOperator(_mlp(net_cfg, 1, device, compiled, **ensemble, **critic_in),
                           in_keys=["observation", "action"])

    # Materialise the lazy layers with one fake step.
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.fake_tensordict().to(device)
        actor(td)
        qvalue(td)
    return actor, qvalue, exploration_policy


def evaluation_policy(actor, action: str = "mean"):
    """The deterministic policy of the evaluation episodes. ``"mean"``: the actor itself under
    ``ExplorationType.DETERMINISTIC`` (a ``TanhNormal``'s tanh of the mean; the actor of a
    deterministic or discrete loss). ``"mode"``: the mode of the actor's ``TanhNormal``
    (:class:`~torchrl_csac.modules.TanhNormalMode`), from the same ``(loc, scale)`` network, so
    it always acts with the actor's current weights."""
    if action == "mean":
        return actor
    params_module, dist_module = actor.module[0], actor.module[-1]
    if getattr(dist_module, "distribution_class", None) is not TanhNormal:
        raise ValueError(f"eval.action={action!r} needs a TanhNormal actor (loss=csac or sac)")
    kwargs = dist_module.distribution_kwargs
    mode = TanhNormalMode(kwargs["low"], kwargs["high"]).to(kwargs["low"].device)
    return TensorDictSequential(params_module, TensorDictModule(mode, in_keys=["loc", "scale"], out_keys=["action"]))


def _categorical_actor_critic(net_cfg, env, action_spec, device, compiled, precision):
    """The discrete actor (logits -> ``OneHotCategorical``, the action spec's one-hot layout) and a
    critic with one Q value per action; the actor is also the exploration policy."""
    num_actions = action_spec.space.n
    actor = ProbabilisticActor(
        TensorDictModule(_mlp(net_cfg, num_actions, device, compiled, precision=precision),
                         in_keys=["observation"], out_keys=["logits"]),
        in_keys=["logits"],
        spec=action_spec,
        distribution_class=OneHotCategorical,
        default_interaction_type=InteractionType.RANDOM,
        return_log_prob=False,
    )
    qvalue = ValueOperator(_mlp(net_cfg, num_actions, device, compiled, precision=precision), in_keys=["observation"],
                           out_keys=["action_value"])
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.fake_tensordict().to(device)
        actor(td)
        qvalue(td)
    return actor, qvalue, actor
