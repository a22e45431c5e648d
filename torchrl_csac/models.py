"""Actor and critic builders: the same MLPs for CSAC, SAC and TD3 so comparisons are fair.

* stochastic actor (CSAC, SAC): ``MLP -> (loc, scale) -> TanhNormal`` rescaled to the action box;
  deterministic actions (evaluation) are the tanh of the mean.
* deterministic actor (TD3): ``MLP -> tanh`` rescaled to the action box; exploration adds
  Gaussian noise (``AdditiveGaussianModule``), switched off under ``ExplorationType.DETERMINISTIC``.
* critic: ``MLP([observation, action]) -> state_action_value``; the losses make the
  ``num_qvalue_nets`` copies themselves.

Networks for a compiled update (``compiled=True``) use :class:`OpaqueReLU` in place of
``nn.ReLU``: the same function and gradient, hidden from inductor (see its docstring for why).
"""
from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import torch
from tensordict.nn import InteractionType, TensorDictModule, TensorDictSequential
from tensordict.nn.distributions import NormalParamExtractor
from torch import Tensor, nn
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import (
    MLP,
    AdditiveGaussianModule,
    ProbabilisticActor,
    TanhModule,
    ValueOperator,
)
from torchrl.modules.distributions import TanhNormal

__all__ = ["ACTIVATIONS", "OpaqueReLU", "TanhLogStdNormalParams", "make_actor_critic"]

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}


# ReLU and its gradient as custom operators, so that torch.compile treats both as opaque calls.
@torch.library.custom_op("torchrl_csac::relu", mutates_args=())
def _relu(x: Tensor) -> Tensor:
    return torch.relu(x)


@torch.library.custom_op("torchrl_csac::relu_backward", mutates_args=())
def _relu_backward(grad: Tensor, output: Tensor) -> Tensor:
    return torch.ops.aten.threshold_backward(grad, output, 0.0)


@_relu.register_fake
def _(x):
    return torch.empty_like(x)


@_relu_backward.register_fake
def _(grad, output):
    return torch.empty_like(grad)


def _relu_setup_context(ctx, inputs, output):
    ctx.save_for_backward(output)


def _relu_grad(ctx, grad):
    (output,) = ctx.saved_tensors
    return _relu_backward(grad, output)


def _relu_backward_vmap(info, in_dims, grad, output):
    # Elementwise: line both inputs up on a leading batch dim (the critics' ensemble dim).
    grad, output = (
        t.movedim(d, 0) if d is not None else t.expand(info.batch_size, *t.shape)
        for t, d in zip((grad, output), in_dims)
    )
    return _relu_backward(grad, output), 0


_relu.register_autograd(_relu_grad, setup_context=_relu_setup_context)
_relu.register_vmap(lambda info, in_dims, x: (_relu(x), in_dims[0]))
_relu_backward.register_vmap(_relu_backward_vmap)


@functools.cache
def _register_inductor_lowerings() -> None:
    """Let inductor generate both ops as ordinary pointwise code (fused with the neighbouring
    bias add or gradient), after autograd has split the graph around them."""
    from torch._inductor.lowering import lowerings, register_lowering

    aten = torch.ops.aten
    register_lowering(torch.ops.torchrl_csac.relu.default)(lowerings[aten.relu.default])
    register_lowering(torch.ops.torchrl_csac.relu_backward.default)(
        lambda grad, output: lowerings[aten.where.self](lowerings[aten.le.Scalar](output, 0.0), 0.0, grad)
    )


class OpaqueReLU(nn.Module):
    """``nn.ReLU`` for compiled updates on CPU: the same values and gradients, bit for bit.

    Compiling a forward + backward through ``nn.ReLU``, AOTAutograd saves a bool mask ``x <= 0``
    per ReLU for the backward (a 1-byte mask is the cheapest tensor to keep), and inductor's
    vectorised CPU kernels store bool tensors ~45x slower than float ones
    (``benchmarks/bench_inductor_masks.txt``): the compiled update was slower than eager.
    Here ReLU and its gradient are custom operators, so the graph split keeps the ReLU's float
    output for the backward, as eager autograd does; inductor then lowers both to the usual
    fused pointwise code and no mask is ever stored. In eager mode use ``nn.ReLU``: the custom
    operators' dispatch costs more there than it saves.
    """

    def __init__(self) -> None:
        super().__init__()
        _register_inductor_lowerings()

    def forward(self, x: Tensor) -> Tensor:
        if not torch.is_grad_enabled():  # no backward, no mask: plain ReLU (the collector's policy)
            return torch.relu(x)
        return _relu(x)


class TanhLogStdNormalParams(nn.Module):
    """Split the last dim into ``(loc, scale)`` with ``log(scale)`` squashed into ``[low, high]``.

    ``log_scale = low + (high - low) * (tanh(x) + 1) / 2``: the parametrisation of the original
    SAC code and of CleanRL / SB3 (bounds ``[-5, 2]``). At ``x = 0`` the scale is
    ``exp((low + high) / 2)`` (0.22 for the default bounds), a narrower initial policy than
    TorchRL's ``NormalParamExtractor`` (``biased_softplus_1.0``: scale 1 at ``x = 0``, no upper
    bound).
    """

    def __init__(self, low: float = -5.0, high: float = 2.0) -> None:
        super().__init__()
        if not low < high:
            raise ValueError(f"log-std bounds must satisfy low < high, got [{low}, {high}]")
        self.low, self.high = float(low), float(high)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        loc, raw = x.chunk(2, -1)
        log_scale = self.low + 0.5 * (self.high - self.low) * (torch.tanh(raw) + 1.0)
        return loc, log_scale.exp()


def _normal_params(net_cfg: Mapping[str, Any]) -> nn.Module:
    if net_cfg.get("scale_mapping", "biased_softplus") == "tanh_log_std":
        low, high = net_cfg.get("log_std_bounds", (-5.0, 2.0))
        return TanhLogStdNormalParams(low, high)
    return NormalParamExtractor(
        scale_mapping=f"biased_softplus_{float(net_cfg['default_policy_scale'])}",
        scale_lb=float(net_cfg["scale_lb"]),
    )


def _mlp(net_cfg: Mapping[str, Any], out_features: int, device, compiled: bool = False) -> MLP:
    activation = ACTIVATIONS[net_cfg["activation"]]
    if compiled and activation is nn.ReLU:
        activation = OpaqueReLU
    return MLP(
        num_cells=list(net_cfg["hidden_sizes"]),
        out_features=out_features,
        activation_class=activation,
        device=device,
    )


def make_actor_critic(
    net_cfg: Mapping[str, Any],
    env: EnvBase,
    *,
    stochastic: bool = True,
    exploration_noise: float = 0.1,
    device: str | torch.device = "cpu",
    compiled: bool = False,
) -> tuple[nn.Module, nn.Module, nn.Module]:
    """Build ``(actor, qvalue, exploration_policy)`` for ``env``.

    ``exploration_policy`` is what the collector runs: the actor itself for the stochastic
    policy, the actor followed by Gaussian noise for the deterministic (TD3) one.
    ``compiled=True`` builds the networks for a ``torch.compile``d update (:class:`OpaqueReLU`
    for ReLU); the parameters and their names are the same either way.
    """
    action_spec = env.action_spec_unbatched.to(device)
    action_dim = action_spec.shape[-1]
    if stochastic:
        body = nn.Sequential(_mlp(net_cfg, 2 * action_dim, device, compiled), _normal_params(net_cfg))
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
                _mlp(net_cfg, action_dim, device, compiled),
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
    qvalue = ValueOperator(_mlp(net_cfg, 1, device, compiled), in_keys=["observation", "action"])

    # Materialise the lazy layers with one fake step.
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.fake_tensordict().to(device)
        actor(td)
        qvalue(td)
    return actor, qvalue, exploration_policy
