r"""KL(π‖π₀) between the actor and the prior policy, per state, drawn together with SAC's action.

:func:`rsample_with_kl` is the one entry point of :class:`~torchrl_csac.CSACLoss`: it draws the
reparameterised action exactly as :class:`~torchrl.objectives.SACLoss` does (same random numbers,
same log-probability) and returns the KL next to it, in closed form or as the one-sample estimate
:math:`\log\pi(a|s) - \log\pi_0(a|s)`.

A tanh squashing (and the affine map to the action bounds) is one bijection shared by π and π₀,
which leaves the KL unchanged: the KL is taken between the pre-squash distributions.
"""

from __future__ import annotations

import functools

import torch
import torch.distributions as D
from tensordict import TensorDict
from tensordict.nn import CompositeDistribution
from torch import Tensor
from torchrl.modules.distributions import Delta, IndependentNormal, TanhDelta, TanhNormal, has_analytic_kl
from torchrl.objectives.sac import compute_rsample_log_prob

__all__ = ["categorical_kl", "missing_kl", "rsample_with_kl"]

# Policy classes whose pre-squash law is a Normal: the closed form below applies.
CLOSED_FORM_POLICIES = (TanhNormal, IndependentNormal, D.Normal)
# Policies without a density: no KL to a prior exists, whatever the estimator.
DETERMINISTIC_POLICIES = (Delta, TanhDelta)


def rsample_with_kl(dist: D.Distribution, prior: D.Distribution, estimator: str, *,
                    prior_grad: bool = True) -> tuple:
    """Draw ``a ~ π`` reparameterised; return ``a``, ``log π(a)`` and ``KL(π‖π₀)`` per state.

    Args:
        dist: π at the states, as the actor builds it.
        prior: π₀ at the same states: its full distribution or only its pre-squash one.
        estimator: ``"exact"`` (closed form where it exists, else sampled) or ``"sample"``.
        prior_grad: with a sampled KL, ``False`` takes ``log π₀(a)`` (squashed density, at the same
            sample) as a constant: the KL's value is unchanged and its gradient is that of
            ``log π(a)`` alone (the exact KL ignores it).

    A :class:`~tensordict.nn.CompositeDistribution` is handled head by head, in its own order;
    log-probabilities and KLs are summed over the heads, as TorchRL aggregates log-probabilities.
    """
    if isinstance(dist, CompositeDistribution):
        return _composite_rsample_with_kl(dist, prior, estimator, prior_grad)
    pre, prior_pre = _pre_squash(dist), _pre_squash(prior)
    if estimator == "exact" and _has_closed_form(pre, prior_pre):
        action, log_prob = compute_rsample_log_prob(dist)
        return action, log_prob, _exact_kl(pre, prior_pre, batch_dims=log_prob.ndim)
    prior_pre = _with_event_dims_of(pre, prior_pre)
    if isinstance(dist, D.TransformedDistribution):
        # Score both policies on the pre-squash sample: the Jacobians cancel and no atanh is
        # needed. This is TanhNormal's own rsample_and_log_prob, so SACLoss draws the same.
        transform = dist.transforms[0] if len(dist.transforms) == 1 else D.ComposeTransform(dist.transforms)
        preimage = dist.base_dist.rsample()
        action = transform(preimage)
        base_log_prob = dist.base_dist.log_prob(preimage)
        log_prob = base_log_prob - _sum_rightmost(
            transform.log_abs_det_jacobian(preimage, action), len(dist.event_shape)
        )
        if prior_grad:
            return action, log_prob, base_log_prob - prior_pre.log_prob(preimage)
        # log π(a) − log π₀(a) with log π₀(a), Jacobian included, a constant: the same value, and
        # the gradient of log π(a) alone.
        jacobian = (base_log_prob - log_prob).detach()
        return action, log_prob, log_prob - prior_pre.log_prob(preimage.detach()) + jacobian
    action, log_prob = compute_rsample_log_prob(dist)
    return action, log_prob, log_prob - prior_pre.log_prob(action if prior_grad else action.detach())


def _composite_rsample_with_kl(dist: CompositeDistribution, prior: CompositeDistribution, estimator: str,
                               prior_grad: bool = True):
    samples, log_prob, kl = {}, 0.0, 0.0
    batch_dims = len(dist.batch_shape)
    for name, head in dist.dists.items():
        samples[name], head_log_prob, head_kl = rsample_with_kl(head, prior.dists[name], estimator,
                                                                prior_grad=prior_grad)
        log_prob = log_prob + _per_state(head_log_prob, batch_dims)
        kl = kl + _per_state(head_kl, batch_dims)
    return TensorDict(samples, batch_size=dist.batch_shape), log_prob, kl


def _per_state(value: Tensor, batch_dims: int) -> Tensor:
    # A head without event dims (a plain Normal) scores each action dim: summed, as TorchRL does.
    return value.flatten(batch_dims, -1).sum(-1) if value.ndim > batch_dims else value


def _has_closed_form(dist: D.Distribution, prior: D.Distribution) -> bool:
    if isinstance(_base_normal(dist), D.Normal) and isinstance(_base_normal(prior), D.Normal):
        return True
    return has_analytic_kl(dist, prior)


def missing_kl(distribution_class, estimator: str) -> str | None:
    """Why ``estimator`` gives no KL for a policy of ``distribution_class``; ``None`` if it does.

    A composite policy is judged head by head: a deterministic head leaves no KL, and under
    ``"exact"`` a head without a closed form is sampled. A factory that is not a class is trusted.
    """
    cls = _unwrap(distribution_class)[0]
    for head in _heads(distribution_class):
        if isinstance(head, type) and issubclass(head, DETERMINISTIC_POLICIES):
            return f"{head.__name__} is deterministic: it has no KL to a prior policy"
    if (
        estimator == "exact"
        and isinstance(cls, type)
        and not issubclass(cls, (CompositeDistribution, *CLOSED_FORM_POLICIES))
    ):
        return (
            f"kl_estimator='exact' needs a closed-form KL, which {cls.__name__} has not; "
            f"allowed policies: {[c.__name__ for c in CLOSED_FORM_POLICIES]}, or kl_estimator='sample'"
        )
    return None


def _heads(distribution_class) -> list:
    """The classes (or factories) of a policy's heads: itself, or each entry of a composite's map."""
    cls, keywords = _unwrap(distribution_class)
    if isinstance(cls, type) and issubclass(cls, CompositeDistribution):
        return [head for value in keywords.get("distribution_map", {}).values() for head in _heads(value)]
    return [cls]


def _unwrap(factory) -> tuple:
    # functools.partial(cls, **kwargs), possibly nested: the class and the merged keywords.
    keywords = {}
    while isinstance(factory, functools.partial):
        keywords = {**factory.keywords, **keywords}
        factory = factory.func
    return factory, keywords


def categorical_kl(probs: Tensor, log_probs: Tensor, prior_log_probs: Tensor) -> Tensor:
    """KL(π‖π₀) between two categorical policies over the last dim: ``Σ_a π(a) (log π(a) − log π₀(a))``.

    An action π never takes adds nothing, with a zero gradient (not ``0 · ∞``).
    """
    log_ratio = torch.where(probs > 0, log_probs - prior_log_probs, 0.0)
    return (probs * log_ratio).sum(-1)


def _pre_squash(dist: D.Distribution) -> D.Distribution:
    return dist.base_dist if isinstance(dist, D.TransformedDistribution) else dist


def _base_normal(dist: D.Distribution) -> D.Distribution:
    return dist.base_dist if isinstance(dist, D.Independent) else dist


def _with_event_dims_of(template: D.Distribution, prior: D.Distribution) -> D.Distribution:
    # The tensor pass hands π₀ over as a bare Normal; its log-prob must sum the same dims as π's.
    if isinstance(template, D.Independent) and not isinstance(prior, D.Independent):
        return D.Independent(prior, template.reinterpreted_batch_ndims, validate_args=False)
    return prior


def _exact_kl(dist: D.Distribution, prior: D.Distribution, batch_dims: int) -> Tensor:
    """KL(π‖π₀) per state: summed over the dims after ``batch_dims``, Normal or Independent alike."""
    normal, prior_normal = _base_normal(dist), _base_normal(prior)
    if type(normal) is D.Normal and type(prior_normal) is D.Normal:
        return _normal_kl(normal.loc, normal.scale, prior_normal.loc, prior_normal.scale, batch_dims)
    kl = D.kl_divergence(dist, prior)
    return _sum_rightmost(kl, kl.ndim - batch_dims)


def _normal_kl(loc: Tensor, scale: Tensor, prior_loc: Tensor, prior_scale: Tensor, batch_dims: int) -> Tensor:
    """KL between two Normals given by their parameters, summed over the dims after ``batch_dims``."""
    if torch.is_grad_enabled() and any(t.requires_grad for t in (loc, scale, prior_loc, prior_scale)):
        return _NormalKL.apply(loc, scale, prior_loc, prior_scale, batch_dims)
    kl = _normal_kl_terms(loc, scale, prior_loc, prior_scale)[0]
    return _sum_rightmost(kl, kl.ndim - batch_dims)


def _normal_kl_terms(loc, scale, prior_loc, prior_scale) -> tuple[Tensor, Tensor, Tensor]:
    """The elementwise KL, and σ/σ₀ and (μ − μ₀)/σ₀, which its gradient reuses."""
    ratio = scale / prior_scale
    z = (loc - prior_loc) / prior_scale
    var_ratio = ratio.pow(2)
    return 0.5 * (var_ratio + z.pow(2) - 1 - var_ratio.log()), ratio, z  # torch.distributions' formula


class _NormalKL(torch.autograd.Function):
    r"""Closed-form :math:`\mathrm{KL}(\mathcal N(\mu, \sigma) \| \mathcal N(\mu_0, \sigma_0))`, summed over
    the dims after the first ``batch_dims``, with its gradient written out:
    :math:`\partial_\mu = (\mu - \mu_0)/\sigma_0^2`, :math:`\partial_\sigma = \sigma/\sigma_0^2 - 1/\sigma`.

    One autograd node instead of the dozen that ``torch.distributions`` records, which matters in
    eager mode, where every node of the backward costs a dispatch.
    """

    @staticmethod
    def forward(ctx, loc, scale, prior_loc, prior_scale, batch_dims):
        kl, ratio, z = _normal_kl_terms(loc, scale, prior_loc, prior_scale)
        ctx.save_for_backward(ratio, z, prior_scale)
        ctx.shapes = (loc.shape, scale.shape, prior_loc.shape, prior_scale.shape)
        return _sum_rightmost(kl, kl.ndim - batch_dims)

    @staticmethod
    def backward(ctx, grad):
        ratio, z, prior_scale = ctx.saved_tensors
        grad = grad.reshape(grad.shape + (1,) * (z.ndim - grad.ndim)) / prior_scale
        grad_loc = grad * z  # dKL/dμ = z / σ₀
        grad_scale = grad * (ratio - ratio.reciprocal())  # dKL/dσ = (σ/σ₀ − σ₀/σ) / σ₀
        grads = [grad_loc, grad_scale, None, None, None]
        needs = ctx.needs_input_grad
        if needs[2]:
            grads[2] = -grad_loc
        if needs[3]:
            grads[3] = -grad * (ratio.pow(2) + z.pow(2) - 1)  # dKL/dσ₀ = (1 − σ²/σ₀² − z²) / σ₀
        return tuple(
            g if g is None or g.shape == shape else g.sum_to_size(shape)
            for g, shape in zip(grads, (*ctx.shapes, None))
        )


def _sum_rightmost(value: Tensor, dims: int) -> Tensor:
    # Not value.sum(()) for dims == 0: an empty dim tuple reduces over every dimension.
    return value.sum(tuple(range(-dims, 0))) if dims > 0 else value
