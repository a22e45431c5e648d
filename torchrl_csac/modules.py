"""Reusable ``nn.Module`` pieces for TorchRL actors and critics.

* :class:`OpaqueReLU`: ``nn.ReLU`` for ``torch.compile``d updates on CPU (see its docstring).
* :class:`TanhLogStdNormalParams`: ``(loc, scale)`` from a network output, with the log-std
  squashed into bounds, a drop-in alternative to ``tensordict.nn.NormalParamExtractor``.
"""
from __future__ import annotations

import functools

import torch
from torch import Tensor, nn

__all__ = ["OpaqueReLU", "TanhLogStdNormalParams"]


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
