"""Conservative Soft Actor-Critic loss: SAC with a reverse-KL penalty towards a lagging prior policy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.distributions as D
from tensordict import TensorDictBase, TensorDictParams
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModule, dispatch
from torch import Tensor
from torchrl.objectives.sac import SACLoss, compute_rsample_log_prob
from torchrl.objectives.utils import distance_loss

from torchrl_csac.objectives._checks import (
    AlphaTuning,
    KLEstimator,
    PriorUpdate,
    _check_action_shape,
    _check_arguments,
    _check_inputs,
    _check_loss_function,
    _check_members,
    _check_policy,
)
from torchrl_csac.objectives._fast_paths import actor_pass, critic_pass
from torchrl_csac.objectives._members import MemberReductions
from torchrl_csac.objectives._meta_alpha import meta_alpha_gradient
from torchrl_csac.objectives._outputs import fill_kept, loss_output
from torchrl_csac.objectives.kl import rsample_with_kl

__all__ = ["CSACLoss"]


class CSACLoss(MemberReductions, SACLoss):
    r"""Conservative Soft Actor-Critic (CSAC) loss.

    Presented in "Effective Reinforcement Learning Control using Conservative Soft Actor-Critic",
    Yuan et al., 2025, https://arxiv.org/abs/2505.03356.

    CSAC is SAC whose per-step objective is regularised by a relative-entropy term towards a prior
    policy :math:`\pi_0`, a frozen, lagging copy of the actor kept inside the loss:
    :math:`r + \alpha \mathcal{H}(\pi) - \beta\,\mathrm{KL}(\pi \,\|\, \pi_0)`. The penalty enters
    the critic target,

    .. math::

        y = r + \gamma (1 - d) \big[\min_j \bar Q_j(s', a') - \alpha \log \pi(a'|s')
            - \beta\,\mathrm{KL}_{s'}(\pi \,\|\, \pi_0)\big],

    and the actor loss, :math:`\alpha \log \pi(a|s) - \min_i Q_i(s, a) + \beta\,\mathrm{KL}_s(\pi \,\|\, \pi_0)`.
    Everything else is :class:`~torchrl.objectives.SACLoss` (v2, critics only), with its keyword
    arguments and defaults: with ``beta=0`` every output and gradient equals SACLoss's.

    The prior is refreshed by the loss itself at the start of every ``forward`` run with gradients
    enabled (one per optimisation step in a standard loop), so a SAC training loop needs no other
    change. It must lag the actor: a prior equal to the actor has zero KL and zero KL gradient, and
    CSAC then is SAC. The prior is not a ``target_*`` parameter set, so
    :class:`~torchrl.objectives.SoftUpdate` and :class:`~torchrl.objectives.HardUpdate` leave it alone.

    Policies: :class:`~torchrl.modules.TanhNormal`, :class:`~torchrl.modules.IndependentNormal`
    and ``torch.distributions.Normal`` have a closed-form KL; any other reparameterisable policy
    takes ``kl_estimator="sample"``. A composite policy (``distribution_class`` a
    ``functools.partial`` of :class:`~tensordict.nn.CompositeDistribution`) gets the KL summed over
    its heads, each in closed form where it has one under ``"exact"``, sampled otherwise. A policy
    without a KL (``TanhDelta``, or no closed form under ``"exact"``) is accepted with ``beta=0``.

    Args:
        actor_network (ProbabilisticTensorDictSequential): the stochastic actor.
        qvalue_network (TensorDictModule or list of TensorDictModule): the Q(s, a) network, copied
            ``num_qvalue_nets`` times with fresh weights when one module is given.
        value_network (None): SAC v1's V(s) network, which CSAC does not take; must stay ``None``.
            Defaults to ``None``.

    Keyword Args:
        beta (float, optional): weight of the KL penalty (the paper's :math:`\tau`), >= 0; the
            initial value when ``target_kl`` is set. Defaults to ``0.01``.
        target_kl (float, optional): if given (> 0, with ``beta`` > 0), :math:`\log\beta` becomes
            a parameter trained by dual ascent towards this KL (nats per state), through the extra
            ``loss_beta`` output.
            Defaults to ``None`` (fixed :math:`\beta`).
        prior_update (str, optional): how the prior follows the actor. ``"soft"``: a Polyak step
            of weight ``prior_tau`` towards the actor at every update; ``"hard"``: a copy of the
            actor every ``prior_period`` updates; ``"step"``: a copy before every update (the KL is
            then zero: an ablation, not a method); ``"manual"``: only when :meth:`update_prior` is
            called. Defaults to ``"soft"``.
        prior_tau (float, optional): Polyak weight of the actor in the ``"soft"`` schedule, in
            (0, 1]. Defaults to ``0.005``.
        prior_period (int, optional): updates between copies in the ``"hard"`` schedule, >= 1.
            Defaults to ``1000``.
        kl_estimator (str, optional): ``"exact"`` takes the closed form between the pre-squash
            distributions (a tanh squashing shared by both policies leaves the KL unchanged);
            ``"sample"`` uses :math:`\log\pi(a|s) - \log\pi_0(a|s)` at the reparameterised action,
            scored on its pre-squash sample. Defaults to ``"exact"``.
        kl_prior_grad (bool, optional): with ``kl_estimator="sample"``, ``False`` scores
            :math:`\log\pi_0` at the detached sample, so the KL's gradient flows through
            :math:`\log\pi` alone, as in the first author's public code (``loss=csac_paper`` of
            the recipe). Defaults to ``True``.
        compute_kl (bool, optional): ``False`` never computes the KL (no prior pass, no ``kl``
            metric); needs ``beta=0`` without ``target_kl``: the loss is then SACLoss, which is how
            a population of SAC runs is built. Defaults to ``None`` (computed whenever the
            policy has one, as a metric at ``beta=0``).
        alpha_tuning (str, optional): how α adapts (unless ``fixed_alpha``). ``"target_entropy"``:
            SACLoss's dual ascent towards ``target_entropy``; ``"meta"``: Meta-SAC's meta-gradient
            (Wang & Ni, 2020), α follows the change of the critics' value of the deterministic
            action that one actor step with the current α makes (``loss_alpha`` carries it).
            Defaults to ``"target_entropy"``.
        meta_lr (float, optional): with ``alpha_tuning="meta"``, the learning rate of the actor step
            the meta-objective looks through (the actor's own). Defaults to ``3e-4``.
        num_members (int, optional): train a population of K independent runs with one loss:
            batches carry a leading member dim (``[K, *batch]``), the networks are K-member
            ensembles (e.g. :class:`~torchrl_csac.modules.EnsembleMLP`), :math:`\alpha` and
            :math:`\beta` (and their ``log_*`` parameters) have shape ``[K]``, and each ``loss_*``
            is the sum over members of each member's own reduced loss, so that every member
            gets the gradient it would get alone. Metrics are per member (shape ``[K]``).
            ``skip_done_states`` is not supported then. Defaults to ``None`` (a single run).
        **kwargs: every :class:`~torchrl.objectives.SACLoss` keyword argument, with SACLoss's
            defaults: ``num_qvalue_nets=2``, ``loss_function="smooth_l1"``, ``alpha_init=1.0``,
            ``fixed_alpha=False``, ``target_entropy="auto"``, ``action_spec=None``,
            ``delay_qvalue=True``, ``skip_done_states=False`` (when ``True``, the policies run on
            the next states not flagged ``done`` only, as in SACLoss), ``deactivate_vmap=False``,
            ``reduction="mean"``, ...

    The output holds ``loss_actor``, ``loss_qvalue``, ``loss_alpha`` (and ``loss_beta`` when
    :math:`\beta` adapts), whose sum is the full objective, and the detached metrics ``alpha``,
    ``entropy``, ``beta`` and ``kl`` (mean KL at the sampled states; absent for a policy without one).

    Outside ``torch.compile``, ``forward`` first checks the batch's layout (keys, shapes, dtypes;
    once per layout) and refuses, in one line naming the key, a missing key, an empty batch, an
    action whose shape is not the action spec's and a floating-point input whose dtype is not the
    networks'.

    Examples:
        >>> import torch
        >>> from torch import nn
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import NormalParamExtractor, TensorDictModule
        >>> from torchrl.data import Bounded
        >>> from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
        >>> from torchrl.objectives import SoftUpdate
        >>> from torchrl_csac import CSACLoss
        >>> n_obs, n_act = 3, 2
        >>> actor = ProbabilisticActor(
        ...     TensorDictModule(
        ...         nn.Sequential(MLP(n_obs, 2 * n_act, num_cells=[32]), NormalParamExtractor()),
        ...         in_keys=["observation"], out_keys=["loc", "scale"]),
        ...     in_keys=["loc", "scale"], spec=Bounded(-1, 1, (n_act,)),
        ...     distribution_class=TanhNormal, return_log_prob=True)
        >>> qvalue = ValueOperator(MLP(n_obs + n_act, 1, num_cells=[32]),
        ...     in_keys=["observation", "action"])
        >>> loss = CSACLoss(actor, qvalue, beta=0.05)
        >>> loss.make_value_estimator(gamma=0.99)
        >>> target_updater = SoftUpdate(loss, eps=0.995)
        >>> batch = TensorDict({
        ...     "observation": torch.randn(8, n_obs),
        ...     "action": torch.rand(8, n_act) * 2 - 1,
        ...     "next": {
        ...         "observation": torch.randn(8, n_obs),
        ...         "reward": torch.randn(8, 1),
        ...         "done": torch.zeros(8, 1, dtype=torch.bool),
        ...         "terminated": torch.zeros(8, 1, dtype=torch.bool),
        ...     }}, [8])
        >>> out = loss(batch)
        >>> sorted(out.keys())
        ['alpha', 'beta', 'entropy', 'kl', 'loss_actor', 'loss_alpha', 'loss_qvalue']
        >>> sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    """

    @dataclass
    class _AcceptedKeys(SACLoss._AcceptedKeys):
        """The tensordict keys CSAC reads and writes: the same as :class:`~torchrl.objectives.SACLoss`'s.

        Attributes:
            action (NestedKey): the action. Defaults to ``"action"``.
            state_action_value (NestedKey): the critics' output. Defaults to ``"state_action_value"``.
            log_prob (NestedKey): the actor's log-probability. Defaults to the actor's own key.
            priority (NestedKey): where the TD error is written for prioritized replay. Defaults to ``"td_error"``.
            priority_weight (NestedKey): a prioritized sampler's weights. Defaults to ``"priority_weight"``.
            reward, done, terminated (NestedKey): read under ``"next"`` by the value estimator.
                Default to ``"reward"``, ``"done"``, ``"terminated"``.
            value (NestedKey): the next-state value handed to the value estimator. Defaults to ``"state_value"``.
        """

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    prior_actor_network_params: TensorDictParams

    def __init__(
        self,
        actor_network: ProbabilisticTensorDictSequential,
        qvalue_network: TensorDictModule | list[TensorDictModule],
        value_network: None = None,
        *,
        beta: float = 0.01,
        target_kl: float | None = None,
        prior_update: PriorUpdate = "soft",
        prior_tau: float = 0.005,
        prior_period: int = 1000,
        kl_estimator: KLEstimator = "exact",
        kl_prior_grad: bool = True,
        compute_kl: bool | None = None,
        alpha_tuning: AlphaTuning = "target_entropy",
        meta_lr: float = 3e-4,
        num_members: int | None = None,
        **kwargs,
    ) -> None:
        _check_arguments(beta=beta, target_kl=target_kl, prior_update=prior_update, prior_tau=prior_tau,
                         prior_period=prior_period, kl_estimator=kl_estimator, value_network=value_network,
                         kl_prior_grad=kl_prior_grad, compute_kl=compute_kl, alpha_tuning=alpha_tuning,
                         meta_lr=meta_lr, fixed_alpha=kwargs.get("fixed_alpha", False),
                         reduction=kwargs.get("reduction"))
        weighs_kl = beta > 0 or target_kl is not None
        computes_kl = _check_policy(actor_network, kwargs.get("action_spec"), kl_estimator, weighs_kl=weighs_kl)
        _check_members(num_members, kwargs)
        super().__init__(actor_network, qvalue_network, **kwargs)
        _check_loss_function(self.loss_function)
        self._init_members(num_members)
        self._computes_kl = computes_kl and compute_kl is not False
        self._actor_pass = actor_pass(self.actor_network)
        self.kl_estimator, self.kl_prior_grad = kl_estimator, bool(kl_prior_grad)
        self.alpha_tuning, self.meta_lr = alpha_tuning, float(meta_lr)
        self._init_prior(beta, target_kl, prior_update, prior_tau, prior_period)

    def _make_vmap(self) -> None:
        super()._make_vmap()  # SACLoss calls this again when the vmap randomness changes
        self._critic_pass = critic_pass(self.qvalue_network, self._vmap_qnetworkN0, self.vmap_randomness,
                                        self.deactivate_vmap)

    @property
    def _beta(self) -> Tensor:
        return self.log_beta.detach().exp() if self.adaptive_beta else self.beta

    @property
    def out_keys(self):
        if self._out_keys is None:
            self._out_keys = ["loss_actor", "loss_qvalue", "loss_alpha", *(["loss_beta"] * self.adaptive_beta),
                              "alpha", "entropy", *(["kl"] * self._computes_kl), "beta"]
        return self._out_keys

    @out_keys.setter
    def out_keys(self, values):
        self._out_keys = values

    # ---------------------------------------------------------------- the prior policy π₀
    def _init_prior(self, beta, target_kl, prior_update, prior_tau, prior_period) -> None:
        """π₀ starts as a copy of the actor; its schedule's state and β are buffers (or ``log β``
        a parameter), so that they move with the loss and are saved in its state dict."""
        self.prior_update, self.prior_period = prior_update, prior_period
        self.prior_actor_network_params = TensorDictParams(self.actor_network_params.data.clone(), no_convert=True)
        device = self.log_alpha.device
        self.register_buffer("prior_tau", torch.tensor(prior_tau, device=device))
        self.register_buffer("prior_updates", torch.zeros((), dtype=torch.long, device=device))
        self.adaptive_beta = target_kl is not None
        shape = () if self.num_members is None else (self.num_members,)
        if self.adaptive_beta:
            self.log_beta = torch.nn.Parameter(torch.full(shape, math.log(beta), device=device))
            self.register_buffer("target_kl", torch.tensor(float(target_kl), device=device))
        else:
            self.register_buffer("beta", torch.full(shape, float(beta), device=device))

    @torch.no_grad()
    def update_prior(self, weight: float | Tensor = 1.0) -> None:
        """Move the prior towards the actor: ``prior <- (1 - weight) * prior + weight * actor``.

        ``weight=1`` (the default) copies the actor. This is the whole update for
        ``prior_update="manual"``; the other schedules call it from ``forward``.
        """
        prior, actor = self.prior_actor_network_params, self.actor_network_params
        if not isinstance(weight, Tensor):
            prior.lerp_(actor, weight)
            return
        # A tensor weight stays a tensor: TensorDict.lerp_ would read it back as a Python number, a
        # host-device sync at every update on an accelerator. Eager, only the foreach lerp's list
        # overload avoids that read; compiled, the 0-d tensor overload is the one that lowers to
        # fused kernels, the list one to an unfused lerp per tensor (benchmarks/bench_loss.txt).
        keys = list(prior.keys(include_nested=True, leaves_only=True))
        priors, actors = [prior.get(k) for k in keys], [actor.get(k) for k in keys]
        torch._foreach_lerp_(priors, actors, weight if torch.compiler.is_compiling() else [weight] * len(keys))

    def _advance_prior(self) -> None:
        if self.prior_update == "manual" or not torch.is_grad_enabled():
            return
        if self.prior_update == "soft":
            weight = self.prior_tau
        elif self.prior_update == "hard":
            # A tensor weight of 0 or 1 instead of a Python branch keeps this compile-friendly.
            weight = (self.prior_updates % self.prior_period == 0).to(self.prior_tau.dtype)
        else:  # "step"
            weight = 1.0
        self.update_prior(weight)
        self.prior_updates.add_(1)

    @torch.no_grad()
    def _prior(self, tensordict: TensorDictBase) -> D.Distribution:
        """π₀ at the states of ``tensordict``, from its own pass (the batch is not written to)."""
        states = tensordict.select(*self.actor_network.in_keys, strict=False)
        return self._actor_pass.dist(states, self.prior_actor_network_params)

    def _prior_pass(self, tensordict: TensorDictBase) -> tuple[D.Distribution | None, D.Distribution | None]:
        """π₀ at the states and at the next states, from one network pass over both."""
        if not self._computes_kl:
            return None, None
        if self.skip_done_states:  # the target runs π₀ on the next states it keeps
            return self._prior(tensordict), None
        return self._actor_pass.prior_pair(tensordict, self.prior_actor_network_params)

    # ---------------------------------------------------------------- the loss terms
    def _sample_with_kl(self, tensordict: TensorDictBase, prior: D.Distribution | None = None):
        """Draw ``a ~ π(·|s)`` as SACLoss does; return it, ``log π(a|s)`` and ``KL(π‖π₀)`` at s
        (π₀ is run here when not given)."""
        dist = self._actor_pass.dist(tensordict, self.actor_network_params)
        if not self._computes_kl:  # beta = 0 with a policy that has no KL: SACLoss's draw
            action, log_prob = compute_rsample_log_prob(dist)
            return action, log_prob, torch.zeros_like(log_prob)
        return rsample_with_kl(dist, self._prior(tensordict) if prior is None else prior, self.kl_estimator,
                               prior_grad=self.kl_prior_grad)

    def _q_values(self, tensordict: TensorDictBase, params: TensorDictParams, action=None) -> Tensor:
        """Every critic's value, stacked on a leading dim, at ``action`` (the batch's when ``None``)."""
        return self._critic_pass.q_values(tensordict, params, action, self.tensor_keys.action,
                                          self.tensor_keys.state_action_value)

    def actor_loss(self, tensordict: TensorDictBase, prior: D.Distribution | None = None):
        """``α log π(a|s) − min_i Q_i(s, a) + β KL(π‖π₀)`` at ``a ~ π(·|s)``, critics detached."""
        action, log_prob, kl = self._sample_with_kl(tensordict, prior)
        min_q = self._q_values(tensordict, self._cached_detached_qvalue_params, action).min(0)[0].squeeze(-1)
        loss = self._per_member(self._alpha, log_prob) * log_prob - min_q + self._per_member(self._beta, kl) * kl
        weights = self._maybe_get_priority_weight(tensordict)
        loss = self._reduce_loss(loss, tensordict=tensordict, weights=weights)
        metadata = {"log_prob": log_prob.detach(), "kl": kl.detach()}
        if self.alpha_tuning == "meta" and torch.is_grad_enabled():
            # The loss is linear in α: d loss / d α is log π under the same reduction and weights.
            d_loss_d_alpha = self._reduce_loss(log_prob, tensordict=tensordict, weights=weights)
            metadata["meta_alpha_grad"] = meta_alpha_gradient(self, tensordict, loss, d_loss_d_alpha)
        return loss, metadata

    def _compute_target_v2(self, tensordict: TensorDictBase, next_prior: D.Distribution | None = None) -> Tensor:
        """The soft, KL-regularised TD target ``y``, built by the loss's value estimator."""
        tensordict = tensordict.clone(False)
        with torch.no_grad():
            next_td = tensordict.get("next")
            kept = ~next_td.get(self.tensor_keys.done).squeeze(-1) if self.skip_done_states else None
            drawn = self._sample_with_kl(next_td if kept is None else next_td[kept], next_prior)
            # SACLoss's skipped states: a zero action, log-prob (and KL) in the target.
            next_action, next_log_prob, next_kl = drawn if kept is None else (fill_kept(v, kept) for v in drawn)
            next_q = self._q_values(next_td, self.target_qvalue_network_params, next_action)
            # log-prob and KL are per state; the critics' output keeps a trailing value dim.
            trailing = (1,) * (next_q.ndim - 1 - next_log_prob.ndim)
            next_log_prob = next_log_prob.reshape(next_log_prob.shape + trailing)
            next_kl = next_kl.reshape(next_kl.shape + trailing)
            soft_q = next_q - self._per_member(self._alpha, next_log_prob) * next_log_prob
            next_value = soft_q.min(0)[0] - self._per_member(self._beta, next_kl) * next_kl
            tensordict.set(("next", self.value_estimator.tensor_keys.value), next_value)
            return self.value_estimator.value_estimate(tensordict).squeeze(-1)

    def qvalue_v2_loss(self, tensordict: TensorDictBase, next_prior: D.Distribution | None = None):
        """Regression of every critic on the KL-regularised target; metadata holds ``td_error``."""
        target = self._compute_target_v2(tensordict, next_prior)
        value = self._q_values(tensordict, self.qvalue_network_params).squeeze(-1)
        loss = distance_loss(value, target.expand_as(value), loss_function=self.loss_function).sum(0)
        loss = self._reduce_loss(loss, tensordict=tensordict, weights=self._maybe_get_priority_weight(tensordict))
        return loss, {"td_error": (value - target).abs().detach().max(0)[0]}

    def beta_loss(self, kl: Tensor, tensordict: TensorDictBase | None = None) -> tuple[Tensor, dict[str, Tensor]]:
        """Dual ascent on ``log β``: ``−log β · (KL − target_kl)``, KL detached (needs ``target_kl``)."""
        if not self.adaptive_beta:
            raise RuntimeError("beta_loss needs an adaptive beta: build CSACLoss with target_kl=...")
        loss = -self._per_member(self.log_beta, kl) * (kl.detach() - self.target_kl)
        weights = None if tensordict is None else self._maybe_get_priority_weight(tensordict)
        return self._reduce_loss(loss, tensordict=tensordict, weights=weights), {}

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not torch.compiler.is_compiling():
            _check_inputs(self, tensordict, self._check_action)
        self._advance_prior()
        prior, next_prior = self._prior_pass(tensordict)
        loss_qvalue, value_metadata = self.qvalue_v2_loss(tensordict, next_prior)
        loss_actor, actor_metadata = self.actor_loss(tensordict, prior)
        return self._output(tensordict, loss_qvalue, value_metadata["td_error"], loss_actor, actor_metadata)

    def _check_action(self, tensordict: TensorDictBase, name: str) -> None:
        spec = self._action_spec if self._action_spec is not None else getattr(self.actor_network, "spec", None)
        _check_action_shape(tensordict, name, self.tensor_keys.action, spec)

    def _output(self, tensordict, loss_qvalue, td_error, loss_actor, actor_metadata) -> TensorDictBase:
        return loss_output(self, tensordict, loss_qvalue, td_error, loss_actor, actor_metadata)
