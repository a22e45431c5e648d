"""Reusable ``nn.Module`` pieces for TorchRL actors and critics.

* :class:`OpaqueReLU`: ``nn.ReLU`` for ``torch.compile``d updates on CPU (see its docstring).
* :class:`TanhLogStdNormalParams`: ``(loc, scale)`` from a network output, with the log-std
  squashed into bounds, a drop-in alternative to ``tensordict.nn.NormalParamExtractor``.
* :class:`EnsembleLinear` and :class:`EnsembleMLP`: K independent networks in one module, run
  with batched matmuls on inputs whose leading dim is the member (population training).
* :func:`tanh_normal_mode` and :class:`TanhNormalMode`: the mode of a tanh-squashed Gaussian, the
  mode-corrected deterministic action of a ``TanhNormal`` policy.
* :class:`MixedPrecision` and :func:`native_bf16`: a network whose matmuls run in bf16 while its
  parameters, gradients and outputs stay float32, and whether the hardware multiplies bf16 natively.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

__all__ = [
    "EnsembleLinear", "EnsembleMLP", "MixedPrecision", "OpaqueReLU", "TanhLogStdNormalParams", "TanhNormalMode",
    "native_bf16", "tanh_normal_mode",
]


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


class EnsembleLinear(nn.Module):
    """``num_members`` independent ``nn.Linear`` layers applied at once: ``y[k] = x[k] W[k]ᵀ + b[k]``.

    The input's leading dim is the member, any dims between it and the features are batch dims:
    ``[K, *batch, in_features] -> [K, *batch, out_features]``. One ``baddbmm`` runs all members,
    so a population of K networks pays the per-operation overhead of one. Each member is
    initialised as ``nn.Linear`` initialises itself (uniform in ``±1/sqrt(in_features)``), and no
    member's output or gradient depends on another member's input or weights.

    Args:
        num_members (int): K, the number of independent layers.
        in_features (int): input features.
        out_features (int): output features.
        device (torch.device, optional): where the parameters live. Defaults to ``None``.
        dtype (torch.dtype, optional): parameter dtype. Defaults to ``None`` (torch's default).
    """

    def __init__(self, num_members: int, in_features: int, out_features: int, *, device=None, dtype=None):
        super().__init__()
        if num_members < 1:
            raise ValueError(f"num_members must be >= 1, got {num_members}")
        self.num_members, self.in_features, self.out_features = num_members, in_features, out_features
        factory = {"device": device, "dtype": dtype}
        self.weight = nn.Parameter(torch.empty(num_members, out_features, in_features, **factory))
        self.bias = nn.Parameter(torch.empty(num_members, 1, out_features, **factory))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        bound = 1.0 / math.sqrt(self.in_features)
        with torch.no_grad():
            self.weight.uniform_(-bound, bound)
            self.bias.uniform_(-bound, bound)

    def forward(self, x: Tensor) -> Tensor:
        if x.shape[0] != self.num_members:
            raise ValueError(
                f"EnsembleLinear expects the member dim ({self.num_members}) first, got input shape {tuple(x.shape)}"
            )
        lead = x.shape[:-1]
        out = torch.baddbmm(self.bias, x.reshape(self.num_members, -1, self.in_features), self.weight.mT)
        return out.reshape(*lead, self.out_features)

    def extra_repr(self) -> str:
        return f"num_members={self.num_members}, in_features={self.in_features}, out_features={self.out_features}"


class EnsembleMLP(nn.Sequential):
    """K independent MLPs (``EnsembleLinear`` layers with an activation between them), the
    population counterpart of ``torchrl.modules.MLP`` with the same ``num_cells`` and
    ``activation_class``. Several inputs (``observation``, ``action``) are concatenated on the
    feature dim first, as ``torchrl.modules.MLP`` does.

    Args:
        num_members (int): K.
        in_features (int): input features (all inputs together).
        out_features (int): output features.
        num_cells (sequence of int): hidden sizes. Defaults to ``(256, 256)``.
        activation_class (type): the activation. Defaults to ``nn.ReLU``.
        device (torch.device, optional): where the parameters live. Defaults to ``None``.

    Examples:
        >>> import torch
        >>> from torchrl_csac.modules import EnsembleMLP
        >>> net = EnsembleMLP(5, in_features=3, out_features=2, num_cells=[32])
        >>> net(torch.randn(5, 8, 3)).shape
        torch.Size([5, 8, 2])
    """

    def __init__(
        self,
        num_members: int,
        in_features: int,
        out_features: int,
        num_cells: Sequence[int] = (256, 256),
        activation_class: type[nn.Module] = nn.ReLU,
        *,
        device=None,
    ):
        sizes = [in_features, *num_cells]
        layers: list[nn.Module] = []
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            layers += [EnsembleLinear(num_members, fan_in, fan_out, device=device), activation_class()]
        layers.append(EnsembleLinear(num_members, sizes[-1], out_features, device=device))
        super().__init__(*layers)
        self.num_members = num_members

    def forward(self, *inputs: Tensor) -> Tensor:
        x = inputs[0] if len(inputs) == 1 else torch.cat(inputs, -1)
        return super().forward(x)


def tanh_normal_mode(loc: Tensor, scale: Tensor, *, grid: int = 65, newton_steps: int = 6) -> Tensor:
    r"""The mode of :math:`\tanh(u)`, :math:`u \sim \mathcal{N}(\mathrm{loc}, \mathrm{scale}^2)`, per dim.

    :math:`\tanh` of the mean is not the mode of the squashed density (Chen et al., 2024, "Mode
    correction for tanh-Gaussian policies"): the density of :math:`a = \tanh u` is
    :math:`\mathcal{N}(u) / (1 - a^2)`, whose log, :math:`g(u) = -(u - \mu)^2 / 2\sigma^2 + 2 \log\cosh u`,
    peaks where :math:`u = \mu + 2\sigma^2 \tanh u`, so every stationary point lies in
    :math:`[\mu - 2\sigma^2, \mu + 2\sigma^2]`. This evaluates :math:`g` on ``grid`` points of that
    interval and refines the best one with ``newton_steps`` Newton steps (each kept within one grid
    spacing), all vectorised. A wide policy can have two modes, one on each side: the higher
    density wins (either on an exact tie).

    The dims of a diagonal Gaussian are independent, so the joint mode is the per-dim mode. For
    TorchRL's ``TanhNormal(low, high)`` (``tanh_loc=False``) the action's mode is
    ``low + (high - low) * (mode + 1) / 2``, as :class:`TanhNormalMode` computes.

    Returns:
        The mode in ``(-1, 1)``, shaped as ``loc``.
    """
    loc, scale = torch.broadcast_tensors(loc, scale)
    var2 = 2 * scale.square()
    steps = torch.linspace(-1.0, 1.0, grid, dtype=loc.dtype, device=loc.device)
    u = loc.unsqueeze(-1) + var2.unsqueeze(-1) * steps  # [..., grid]
    best = _squashed_log_density(u, loc.unsqueeze(-1), scale.unsqueeze(-1)).argmax(-1, keepdim=True)
    u = u.gather(-1, best).squeeze(-1)
    spacing = var2 * (2.0 / (grid - 1))
    for _ in range(newton_steps):
        t = torch.tanh(u)
        grad = (loc - u) / scale.square() + 2 * t
        curvature = -1 / scale.square() + 2 * (1 - t.square())
        # A Newton step where g is concave, else a gradient step of one spacing towards the rise.
        step = torch.where(curvature < 0, -grad / curvature.clamp_max(-1e-12), grad.sign() * spacing)
        u = u + step.clamp(-spacing, spacing)
    return torch.tanh(u)


def _squashed_log_density(u: Tensor, loc: Tensor, scale: Tensor) -> Tensor:
    """``log N(u; loc, scale) - log(1 - tanh(u)^2)``, without the constant, stable for large ``|u|``."""
    log_cosh = u.abs() + torch.log1p(torch.exp(-2 * u.abs())) - math.log(2.0)
    return -(u - loc).square() / (2 * scale.square()) + 2 * log_cosh


class TanhNormalMode(nn.Module):
    """``(loc, scale) -> action``: the mode of TorchRL's ``TanhNormal(loc, scale, low, high)``
    (with ``tanh_loc=False``), by :func:`tanh_normal_mode`. A deterministic evaluation policy that
    acts with the most likely action instead of the tanh of the mean.

    Args:
        low, high (Tensor or float): the action bounds of the ``TanhNormal``.
        grid (int, optional): points of the search grid. Defaults to ``65``.
        newton_steps (int, optional): refinement steps. Defaults to ``6``.
    """

    def __init__(self, low: Tensor | float = -1.0, high: Tensor | float = 1.0, *, grid: int = 65,
                 newton_steps: int = 6) -> None:
        super().__init__()
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.get_default_dtype()))
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.get_default_dtype()))
        self.grid, self.newton_steps = grid, newton_steps

    def forward(self, loc: Tensor, scale: Tensor) -> Tensor:
        mode = tanh_normal_mode(loc, scale, grid=self.grid, newton_steps=self.newton_steps)
        return self.low + (self.high - self.low) * (mode + 1) / 2


class MixedPrecision(nn.Module):
    """Run ``module`` under ``torch.autocast`` and hand its floating outputs back in float32.

    Inside, autocast runs the matmuls (``linear``, ``matmul``, ``baddbmm``, ...) on ``dtype``
    copies of their inputs and weights, and the activations between them in ``dtype``; the
    parameters, their gradients and the optimiser state stay float32. The outputs leave as float32,
    so everything a loss computes from them (log-probabilities, TD targets, the KL, the temperature
    and its gradient) is float32 arithmetic, whichever loss reads them: wrap the networks, not the
    loss. Wrap the part that is matmuls (the MLP), not the distribution head after it.

    Parameter names gain the ``module.`` prefix of the wrapper, so a state dict saved with and
    without the wrapper do not load into each other.

    Args:
        module (nn.Module): the network, typically a ``torchrl.modules.MLP`` or an
            :class:`EnsembleMLP`.
        dtype (torch.dtype, optional): the matmul dtype. Defaults to ``torch.bfloat16``.

    Examples:
        >>> import torch
        >>> from torchrl.modules import MLP
        >>> from torchrl_csac.modules import MixedPrecision
        >>> net = MixedPrecision(MLP(in_features=3, out_features=1, num_cells=[32]))
        >>> out = net(torch.randn(8, 3))
        >>> out.dtype, net.module[0].weight.dtype
        (torch.float32, torch.float32)
    """

    def __init__(self, module: nn.Module, dtype: torch.dtype = torch.bfloat16) -> None:
        super().__init__()
        if dtype not in (torch.bfloat16, torch.float16):
            raise ValueError(f"MixedPrecision needs dtype torch.bfloat16 or torch.float16, got {dtype}")
        self.module, self.dtype = module, dtype

    def forward(self, *inputs: Tensor) -> Tensor | tuple[Tensor, ...]:
        device_type = inputs[0].device.type if inputs else "cpu"
        with torch.autocast(device_type, dtype=self.dtype):
            out = self.module(*inputs)
        if isinstance(out, tuple):
            return tuple(_float32(t) for t in out)
        return _float32(out)

    def extra_repr(self) -> str:
        return f"dtype={self.dtype}"


def _float32(t):
    return t.float() if isinstance(t, Tensor) and t.is_floating_point() else t


def native_bf16(device: str | torch.device = "cpu") -> bool:
    """Whether ``device`` multiplies bf16 matrices in hardware: a CUDA device that supports bf16
    (compute capability 8.0 and later), or a CPU with AVX512-BF16 or AMX. Elsewhere bf16 matmuls
    are emulated, far slower than float32. ``"auto"`` means CUDA when it is available."""
    device = str(device)
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda"):
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported(including_emulation=False)
    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())
