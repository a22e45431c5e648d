"""Population support of the CSAC losses: K independent runs in one loss (``num_members=K``).

A population's batch has a leading member dim (``[K, *batch]``) and its coefficients (α, β and
their logs) have shape ``[K]``. These overrides of :class:`~torchrl.objectives.LossModule`'s hooks
keep the members apart: each loss is the sum over members of each member's own mean, so that member
k gets the gradient its own run would get, and each metric is one value per member. With
``num_members=None`` (a single run) every hook is the base class's.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import Tensor

__all__ = ["MemberReductions"]


class MemberReductions:
    """Mixin for a SAC-family loss (before it in the bases): the member-aware hooks."""

    num_members: int | None = None  # a single run unless the loss is built with num_members

    def _init_members(self, num_members: int | None) -> None:
        """Set ``num_members`` and give each member its own temperature (``log_alpha`` of shape [K])."""
        self.num_members = num_members
        if num_members is None:
            return
        log_alpha = self.log_alpha.detach().expand(num_members).clone()
        if isinstance(self.log_alpha, torch.nn.Parameter):
            self.log_alpha = torch.nn.Parameter(log_alpha)
        else:
            self.register_buffer("log_alpha", log_alpha)

    def _per_member(self, coef: Tensor, like: Tensor) -> Tensor:
        """A coefficient (α, β, log α, log β) shaped to multiply ``like``: a scalar for a single
        run, ``[K, 1, ...]`` against a ``[K, *batch]`` tensor for a population."""
        return coef if self.num_members is None else coef.reshape(-1, *(1,) * (like.ndim - 1))

    def _reduce_loss(self, loss: Tensor, tensordict: TensorDictBase | None = None, *, mask=None,
                     reduction: str | None = None, weights: Tensor | None = None) -> Tensor:
        if self.num_members is None or (reduction or self.reduction) != "mean" or mask is not None:
            return super()._reduce_loss(loss, tensordict, mask=mask, reduction=reduction, weights=weights)
        # A population's mean loss is each member's mean, summed: member k's gradient is the one
        # its own run would get (a mean over all members would scale it by 1/K).
        per_member = loss.reshape(loss.shape[0], -1)
        if weights is None:
            return per_member.mean(1).sum()
        weights = weights.expand_as(loss).reshape(per_member.shape)
        return ((per_member * weights).sum(1) / weights.sum(1)).sum()

    def _member_mean(self, value: Tensor) -> Tensor:
        """A metric's mean over the batch: a scalar, or one value per member."""
        return value.mean() if self.num_members is None else value.reshape(value.shape[0], -1).mean(1)

    def _alpha_loss(self, log_prob: Tensor) -> Tensor:
        if self.num_members is None:
            return super()._alpha_loss(log_prob)
        return -self._per_member(self.log_alpha, log_prob) * (log_prob + self.target_entropy)
