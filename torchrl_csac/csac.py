"""Conservative Soft Actor-Critic loss: SAC with a reverse-KL penalty towards a lagging prior policy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.distributions as D
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import dispatch, ProbabilisticTensorDictSequential, TensorDictModule
from tensordict.utils import NestedKey, unravel_key
from torch import nn, Tensor
from torchrl._utils import is_compiling
from torchrl.data.tensor_specs import Composite, TensorSpec
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, ValueOperator
from torchrl.modules.distributions import IndependentNormal, TanhNormal
from torchrl.objectives.sac import compute_rsample_log_prob, SACLoss
from torchrl.objectives.utils import distance_loss

from torchrl_csac.modules import OpaqueReLU

PRIOR_UPDATES = ("soft", "hard", "step", "manual")
KL_ESTIMATORS = ("exact", "sample")
LOSS_FUNCTIONS = ("l1", "l2", "smooth_l1")
# Policies whose pre-squash distributions have a closed-form KL in torch.distributions.
_CLOSED_FORM_KL = (TanhNormal, IndependentNormal, D.Normal)
# Where forward() hands π₀'s pre-squash loc/scale to the loss terms (in a shallow copy of the batch).
_PRIOR_LOC, _PRIOR_SCALE = "_prior_loc", "_prior_scale"


class CSACLoss(SACLoss):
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
    With ``beta=0`` every output equals :class:`~torchrl.objectives.SACLoss`'s.

    The prior is refreshed by the loss itself at the start of every ``forward`` run with gradients
    enabled (one per optimisation step in a standard loop), so a SAC training loop needs no other
    change. It must lag the actor: a prior equal to the actor has zero KL and zero KL gradient, and
    CSAC then is SAC. The prior is not a ``target_*`` parameter set, so
    :class:`~torchrl.objectives.SoftUpdate` and :class:`~torchrl.objectives.HardUpdate` leave it alone.

    Args:
        actor_network (ProbabilisticTensorDictSequential): the stochastic actor, typically a
            :class:`~torchrl.modules.ProbabilisticActor` with a
            :class:`~torchrl.modules.TanhNormal` distribution.
        qvalue_network (TensorDictModule or list of TensorDictModule): the Q(s, a) network. One
            module is copied ``num_qvalue_nets`` times with fresh weights and run through ``vmap``
            (batched matmuls in eager mode for a plain MLP critic), or a loop with
            ``deactivate_vmap=True``.

    Keyword Args:
        beta (float, optional): weight of the KL penalty (the paper's :math:`\tau`); the initial
            value when ``target_kl`` is set. Defaults to ``0.01``.
        target_kl (float, optional): if given, :math:`\log\beta` becomes a parameter trained by dual
            ascent towards this KL (nats per state), through the extra ``loss_beta`` output.
            Defaults to ``None`` (fixed :math:`\beta`).
        prior_update (str, optional): how the prior follows the actor. ``"soft"``:
            :math:`\pi_0 \leftarrow (1-\tau)\pi_0 + \tau\pi_\theta` at every update; ``"hard"``:
            :math:`\pi_0 \leftarrow \pi_\theta` every ``prior_period`` updates; ``"step"``: copied
            before every update (the KL is then zero: an ablation, not a method); ``"manual"``: only
            when :meth:`update_prior` is called. Defaults to ``"soft"``.
        prior_tau (float, optional): Polyak weight of the actor in the ``"soft"`` schedule.
            Defaults to ``0.005``.
        prior_period (int, optional): updates between copies in the ``"hard"`` schedule.
            Defaults to ``1000``.
        kl_estimator (str, optional): ``"exact"`` computes the KL in closed form on the pre-tanh
            Normals (the tanh squashing, shared by both policies, leaves the KL unchanged);
            ``"sample"`` uses :math:`\log\pi(a|s) - \log\pi_0(a|s)` at the reparameterised action,
            scored on its pre-tanh sample. Defaults to ``"exact"``.
        num_qvalue_nets (int, optional): number of critics. Defaults to ``2``.
        loss_function (str, optional): critic regression loss, one of ``"l1"``, ``"l2"``,
            ``"smooth_l1"``. Defaults to ``"l2"``.
        alpha_init (float, optional): initial entropy temperature. Defaults to ``1.0``.
        fixed_alpha (bool, optional): keep :math:`\alpha` at ``alpha_init``. Defaults to ``False``.
        target_entropy (float or str, optional): target entropy of the :math:`\alpha` loss;
            ``"auto"`` is :math:`-\dim(\mathcal{A})`. Defaults to ``"auto"``.
        action_spec (TensorSpec, optional): the action spec; read from the actor when omitted.
            Defaults to ``None``.
        **kwargs: any other :class:`~torchrl.objectives.SACLoss` keyword argument (``reduction``,
            ``min_alpha``, ``max_alpha``, ``delay_qvalue``, ``deactivate_vmap``,
            ``use_prioritized_weights``, ``scalar_output_mode``, ...), except ``skip_done_states``.

    The output holds ``loss_actor``, ``loss_qvalue``, ``loss_alpha`` (and ``loss_beta`` when
    :math:`\beta` adapts), whose sum is the full objective, and the detached metrics ``alpha``,
    ``entropy``, ``kl`` (mean KL at the sampled states) and ``beta``.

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
            priority (NestedKey): where the TD error is written for prioritized replay.
                Defaults to ``"td_error"``.
            priority_weight (NestedKey): importance weights from a prioritized sampler.
                Defaults to ``"priority_weight"``.
            reward, done, terminated (NestedKey): read under ``"next"`` by the value estimator.
                Default to ``"reward"``, ``"done"``, ``"terminated"``.
            value (NestedKey): the next-state value handed to the value estimator.
                Defaults to ``"state_value"``.
        """

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    prior_actor_network_params: TensorDictParams

    def __init__(
        self,
        actor_network: ProbabilisticTensorDictSequential,
        qvalue_network: TensorDictModule | list[TensorDictModule],
        *,
        beta: float = 0.01,
        target_kl: float | None = None,
        prior_update: str = "soft",
        prior_tau: float = 0.005,
        prior_period: int = 1000,
        kl_estimator: str = "exact",
        num_qvalue_nets: int = 2,
        loss_function: str = "l2",
        alpha_init: float = 1.0,
        fixed_alpha: bool = False,
        target_entropy: str | float = "auto",
        action_spec: TensorSpec | None = None,
        **kwargs,
    ) -> None:
        _check_arguments(
            beta=beta,
            target_kl=target_kl,
            prior_update=prior_update,
            prior_tau=prior_tau,
            prior_period=prior_period,
            kl_estimator=kl_estimator,
            loss_function=loss_function,
            skip_done_states=kwargs.get("skip_done_states", False),
        )
        dist_class = _check_policy(actor_network, action_spec, kl_estimator)
        # forward() stacks pi_0's pass over s and s' when pi_0 is a (squashed) Normal; for another
        # family that pass would be thrown away, so each term runs pi_0 itself from the start.
        self._stack_prior = dist_class is None or issubclass(dist_class, _CLOSED_FORM_KL)
        super().__init__(
            actor_network,
            qvalue_network,
            num_qvalue_nets=num_qvalue_nets,
            loss_function=loss_function,
            alpha_init=alpha_init,
            fixed_alpha=fixed_alpha,
            target_entropy=target_entropy,
            action_spec=action_spec,
            **kwargs,
        )
        device = self.log_alpha.device
        self._direct_actor = _DirectActor.find(self.actor_network) if self._stack_prior else None
        self.prior_update = prior_update
        self.kl_estimator = kl_estimator
        self.prior_period = prior_period
        self.prior_actor_network_params = TensorDictParams(
            self.actor_network_params.data.clone(), no_convert=True
        )
        self.register_buffer("prior_tau", torch.tensor(prior_tau, device=device))
        self.register_buffer("prior_updates", torch.zeros((), dtype=torch.long, device=device))
        self.adaptive_beta = target_kl is not None
        if self.adaptive_beta:
            self.log_beta = torch.nn.Parameter(torch.tensor(math.log(beta), device=device))
            self.register_buffer("target_kl", torch.tensor(float(target_kl), device=device))
        else:
            self.register_buffer("beta", torch.tensor(float(beta), device=device))

    @property
    def _beta(self) -> Tensor:
        if self.adaptive_beta:
            return self.log_beta.detach().exp()
        return self.beta

    @property
    def out_keys(self):
        if self._out_keys is None:
            keys = ["loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy", "kl", "beta"]
            if self.adaptive_beta:
                keys.insert(3, "loss_beta")
            self._out_keys = keys
        return self._out_keys

    @out_keys.setter
    def out_keys(self, values):
        self._out_keys = values

    # ---------------------------------------------------------------- the prior policy π₀
    @torch.no_grad()
    def update_prior(self, weight: float | Tensor = 1.0) -> None:
        """Move the prior towards the actor: ``prior <- (1 - weight) * prior + weight * actor``.

        ``weight=1`` (the default) copies the actor. This is the whole update for
        ``prior_update="manual"``; the other schedules call it from ``forward``.
        """
        prior, actor = self.prior_actor_network_params, self.actor_network_params  # read under no_grad
        if not isinstance(weight, Tensor):
            prior.lerp_(actor, weight)
            return
        # A tensor weight goes in as a list of tensors: TensorDict.lerp_ would read it back as a
        # Python number, a host-device sync at every update on an accelerator.
        keys = list(prior.keys(include_nested=True, leaves_only=True))
        torch._foreach_lerp_([prior.get(k) for k in keys], [actor.get(k) for k in keys], [weight] * len(keys))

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

    def _policy_dist(self, tensordict: TensorDictBase, params: TensorDictParams) -> D.Distribution:
        direct = self._direct_actor
        if direct is not None:
            return direct.dist(*direct.loc_scale(params, [tensordict.get(k) for k in direct.in_keys]))
        with set_exploration_type(ExplorationType.RANDOM), params.to_module(
            self.actor_network, preserve_module_state=False
        ):
            return self.actor_network.get_dist(tensordict)

    def _prior_loc_scale(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor] | None:
        """π₀'s pre-squash Normal (loc, scale) over the states and next states stacked [s; s'],
        or ``None`` when π₀ is not a (squashed) Normal."""
        next_td = tensordict.get("next")
        direct = self._direct_actor
        with torch.no_grad():
            if direct is not None:  # no distribution needed: the network's loc/scale are π₀'s Normal
                inputs = [torch.cat([tensordict.get(k), next_td.get(k)]) for k in direct.in_keys]
                return direct.loc_scale(self.prior_actor_network_params, inputs)
            keys = self.actor_network.in_keys
            states = torch.cat([tensordict.select(*keys, strict=False), next_td.select(*keys, strict=False)])
            prior = _pre_squash(self._policy_dist(states, self.prior_actor_network_params))
        normal = _base_normal(prior)
        return (normal.loc, normal.scale) if type(normal) is D.Normal else None

    def _attach_prior(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Run π₀ once over the states and next states together (one pass instead of two) and
        hand its pre-squash loc/scale to the terms in a shallow copy of the batch."""
        prior = self._prior_loc_scale(tensordict)
        if prior is None:  # another family: each term runs π₀ itself
            return tensordict
        (loc, next_loc), (scale, next_scale) = prior[0].chunk(2), prior[1].chunk(2)
        tensordict = tensordict.copy()
        next_td = tensordict.get("next").copy()
        tensordict.set("next", next_td)
        for td, loc_, scale_ in ((tensordict, loc, scale), (next_td, next_loc, next_scale)):
            td.set(_PRIOR_LOC, loc_)
            td.set(_PRIOR_SCALE, scale_)
        return tensordict

    def _sample_with_kl(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor, Tensor]:
        """Draw a reparameterised action from π(·|s); return it, its log-prob and KL(π‖π₀) at s."""
        dist = self._policy_dist(tensordict, self.actor_network_params)
        prior_loc = tensordict.get(_PRIOR_LOC, None)
        if self.kl_estimator == "exact":
            action, log_prob = compute_rsample_log_prob(dist)
            if prior_loc is not None:  # π₀'s Normal, handed over by forward()
                normal = _base_normal(_pre_squash(dist))
                kl = _normal_kl(normal.loc, normal.scale, prior_loc, tensordict.get(_PRIOR_SCALE), log_prob.ndim)
            else:
                kl = _exact_kl(_pre_squash(dist), self._prior_dist(tensordict), batch_dims=log_prob.ndim)
            return action, log_prob, kl
        if prior_loc is None:
            prior = self._prior_dist(tensordict)
        else:
            prior = _normal_like(_pre_squash(dist), prior_loc, tensordict.get(_PRIOR_SCALE))
        if isinstance(dist, D.TransformedDistribution):
            # Score both policies on the pre-tanh sample: the Jacobians cancel and no atanh is needed.
            preimage = dist.base_dist.rsample()
            action = dist.transforms[0](preimage)
            base_log_prob = dist.base_dist.log_prob(preimage)
            log_prob = base_log_prob - _sum_rightmost(
                dist.transforms[0].log_abs_det_jacobian(preimage, action), len(dist.event_shape)
            )
            kl = base_log_prob - prior.log_prob(preimage)
        else:
            action, log_prob = compute_rsample_log_prob(dist)
            kl = log_prob - prior.log_prob(action)
        return action, log_prob, kl

    @torch.no_grad()
    def _prior_dist(self, tensordict: TensorDictBase) -> D.Distribution:
        """π₀'s pre-squash distribution at the states of ``tensordict``, from its own pass."""
        states = tensordict.select(*self.actor_network.in_keys, strict=False)
        return _pre_squash(self._policy_dist(states, self.prior_actor_network_params))

    # ---------------------------------------------------------------- the critics
    def _make_vmap(self) -> None:
        super()._make_vmap()
        self._direct_critic = _DirectCritic.find(self.qvalue_network, self.vmap_randomness, self.deactivate_vmap)

    def _q_values(self, tensordict: TensorDictBase, params: TensorDictParams, action: Tensor | None = None) -> Tensor:
        """Every critic's value, stacked on a leading dim, at the states of ``tensordict`` and
        ``action`` (the batch's own when ``None``)."""
        action_key = unravel_key(self.tensor_keys.action)
        direct = self._direct_critic
        if direct is not None:
            inputs = [
                action if action is not None and key == action_key else tensordict.get(key) for key in direct.in_keys
            ]
            return direct.values(params, inputs, unravel_key(self.tensor_keys.state_action_value))
        td_q = tensordict.select(*self.qvalue_network.in_keys, strict=False)
        if action is not None:
            td_q.set(action_key, action)
        return self._vmap_qnetworkN0(td_q, params).get(self.tensor_keys.state_action_value)

    # ---------------------------------------------------------------- the loss terms
    def actor_loss(self, tensordict: TensorDictBase) -> tuple[Tensor, dict[str, Tensor]]:
        """``α log π(a|s) − min_i Q_i(s, a) + β KL(π‖π₀)`` at ``a ~ π(·|s)``, critics detached."""
        action, log_prob, kl = self._sample_with_kl(tensordict)
        min_q = self._q_values(tensordict, self._cached_detached_qvalue_params, action).min(0)[0].squeeze(-1)
        loss = self._alpha * log_prob - min_q + self._beta * kl
        loss = self._reduce_loss(
            loss, tensordict=tensordict, weights=self._maybe_get_priority_weight(tensordict)
        )
        return loss, {"log_prob": log_prob.detach(), "kl": kl.detach()}

    def _compute_target_v2(self, tensordict: TensorDictBase) -> Tensor:
        """The soft, KL-regularised TD target ``y``, built by the loss's value estimator."""
        tensordict = tensordict.clone(False)
        with torch.no_grad():
            next_td = tensordict.get("next")
            next_action, next_log_prob, next_kl = self._sample_with_kl(next_td)
            next_q = self._q_values(next_td, self.target_qvalue_network_params, next_action)
            # log-prob and KL are per state; the critics' output keeps a trailing value dim.
            trailing = (1,) * (next_q.ndim - 1 - next_log_prob.ndim)
            soft_q = next_q - self._alpha * next_log_prob.reshape(next_log_prob.shape + trailing)
            next_value = soft_q.min(0)[0] - self._beta * next_kl.reshape(next_kl.shape + trailing)
            tensordict.set(("next", self.value_estimator.tensor_keys.value), next_value)
            return self.value_estimator.value_estimate(tensordict).squeeze(-1)

    def qvalue_loss(self, tensordict: TensorDictBase) -> tuple[Tensor, dict[str, Tensor]]:
        """Regression of every critic on the KL-regularised target; metadata holds ``td_error``."""
        target = self._compute_target_v2(tensordict)
        value = self._q_values(tensordict, self.qvalue_network_params).squeeze(-1)
        loss = distance_loss(value, target.expand_as(value), loss_function=self.loss_function).sum(0)
        loss = self._reduce_loss(loss, tensordict=tensordict, weights=self._maybe_get_priority_weight(tensordict))
        return loss, {"td_error": (value - target).abs().detach().max(0)[0]}

    def beta_loss(
        self, kl: Tensor, tensordict: TensorDictBase | None = None
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """Dual ascent on ``log β``: ``−log β · (KL − target_kl)``, KL detached (needs ``target_kl``)."""
        if not self.adaptive_beta:
            raise RuntimeError("beta_loss needs an adaptive beta: build CSACLoss with target_kl=...")
        loss = -self.log_beta * (kl.detach() - self.target_kl)
        weights = None if tensordict is None else self._maybe_get_priority_weight(tensordict)
        return self._reduce_loss(loss, tensordict=tensordict, weights=weights), {}

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not is_compiling():
            _check_keys(tensordict, self.in_keys)
        self._advance_prior()
        batch = self._attach_prior(tensordict) if self._stack_prior else tensordict
        loss_qvalue, value_metadata = self.qvalue_loss(batch)
        loss_actor, actor_metadata = self.actor_loss(batch)
        log_prob, kl = actor_metadata["log_prob"], actor_metadata["kl"]
        loss_alpha = self._reduce_loss(
            self._alpha_loss(log_prob),
            tensordict=tensordict,
            weights=self._maybe_get_priority_weight(tensordict),
        )
        tensordict.set(self.tensor_keys.priority, value_metadata["td_error"])
        out = {"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha}
        if self.adaptive_beta:
            out["loss_beta"], _ = self.beta_loss(kl, tensordict)
        metrics = {"alpha": self._alpha, "entropy": -log_prob.mean(), "kl": kl.mean(), "beta": self._beta}
        if self.reduction == "none":
            td_out = TensorDict(out, batch_size=tensordict.batch_size)
            if self.scalar_output_mode == "non_tensor":
                for name, value in metrics.items():
                    td_out.set_non_tensor(name, value)
        else:
            td_out = TensorDict({**out, **metrics}, batch_size=[])
        self._clear_weakrefs(
            tensordict,
            td_out,
            "actor_network_params",
            "qvalue_network_params",
            "target_actor_network_params",
            "target_qvalue_network_params",
            "prior_actor_network_params",
        )
        return td_out


@dataclass(frozen=True)
class _DirectActor:
    """The common actor layout, ``ProbabilisticTensorDictSequential(TensorDictModule(net), <Normal
    family with untransformed loc/scale>)``, run on tensors: the network is called on the
    observations and the distribution built from its loc/scale, as ``get_dist`` would build it.
    That skips the TensorDict plumbing, which in eager mode costs as much as a small network's
    matmuls, in each of CSAC's three policy passes (π at s and s', π₀ at [s; s'])."""

    net: nn.Module  # the parameter network, whose loc/scale the distribution takes as is
    in_keys: list[NestedKey]  # its inputs, positional
    out_keys: list[NestedKey]
    params_key: tuple[str, ...]  # its parameters inside the actor's parameter TensorDict
    loc_key: NestedKey
    scale_key: NestedKey
    dist_module: nn.Module  # the distribution's module: its class and (live) keyword arguments

    @classmethod
    def find(cls, actor_network) -> _DirectActor | None:
        modules = list(getattr(actor_network, "module", ()))
        if not isinstance(actor_network, ProbabilisticTensorDictSequential) or len(modules) != 2:
            return None
        net, dist = modules
        kwargs = getattr(dist, "distribution_kwargs", None)
        if (
            not _calls_its_module_on_positional_inputs(net)
            or not isinstance(kwargs, dict)
            or getattr(dist, "distribution_class", None) not in _CLOSED_FORM_KL  # exact classes, no subclasses
            or kwargs.get("tanh_loc", False)
        ):
            return None
        inputs = dict(zip(dist.dist_keys, dist.in_keys))
        if set(inputs) != {"loc", "scale"} or not all(key in net.out_keys for key in inputs.values()):
            return None
        name = next(name for name, module in actor_network.named_modules() if module is net)
        return cls(net.module, list(net.in_keys), list(net.out_keys), (*name.split("."), "module"),
                   inputs["loc"], inputs["scale"], dist)

    def loc_scale(self, params: TensorDictParams, inputs: list[Tensor]) -> tuple[Tensor, Tensor]:
        with params.get(self.params_key).to_module(self.net, preserve_module_state=False):
            outputs = dict(zip(self.out_keys, self.net(*inputs)))
        return outputs[self.loc_key], outputs[self.scale_key]

    def dist(self, loc: Tensor, scale: Tensor) -> D.Distribution:
        return self.dist_module.distribution_class(loc=loc, scale=scale, **self.dist_module.distribution_kwargs)


@dataclass(frozen=True)
class _DirectCritic:
    """A critic that is one plain ``TensorDictModule`` (a ``ValueOperator``, typically), run on its
    input tensors with the stacked critic parameters: through ``torch.vmap``, or a loop over the
    critics with ``deactivate_vmap``. That skips the TensorDict select, stack and read of each of
    CSAC's three critic passes (the critic loss, the actor loss and the target).

    When the critic's network is a plain MLP (``nn.Linear`` layers and elementwise activations),
    the vmapped pass is written out as batched matmuls over the stacked weights instead: the same
    kernels ``torch.vmap`` dispatches to, bit for bit, without its per-operation batching layer,
    a large part of each pass's time in eager mode on a CPU. Under ``torch.compile`` the vmapped
    pass is kept: Dynamo removes that layer itself, and its lowering runs faster."""

    net: nn.Module
    in_keys: tuple[NestedKey, ...]  # unravelled, positional
    out_key: NestedKey
    randomness: str
    loop: bool
    layers: tuple[tuple[str | None, nn.Module], ...] | None  # (parameter key or None, module) of a plain MLP

    @classmethod
    def find(cls, qvalue_network, randomness: str, loop: bool) -> _DirectCritic | None:
        if not _calls_its_module_on_positional_inputs(qvalue_network) or len(qvalue_network.out_keys) != 1:
            return None
        net = qvalue_network.module
        return cls(net, tuple(map(unravel_key, qvalue_network.in_keys)), unravel_key(qvalue_network.out_keys[0]),
                   randomness, loop, _plain_mlp_layers(net, len(qvalue_network.in_keys)))

    def values(self, params: TensorDictParams, inputs: list[Tensor], out_key: NestedKey) -> Tensor:
        if out_key != self.out_key:
            raise KeyError(f"The critic writes {self.out_key}, not the loss's state_action_value key {out_key}.")
        params = params.get("module")
        if self.loop:
            return torch.stack([self._value(p, *inputs) for p in params.unbind(0)])
        # Compiled, Dynamo's own lowering of the vmap is faster (benchmarks/bench_stacked_critics.txt).
        if self.layers is not None and not is_compiling():
            return self._stacked_mlp(params, inputs)
        in_dims = (0, *(None,) * len(inputs))
        return torch.vmap(self._value, in_dims, randomness=self.randomness)(params, *inputs)

    def _value(self, params: TensorDictBase, *inputs: Tensor) -> Tensor:
        with params.to_module(self.net, preserve_module_state=False):
            value = self.net(*inputs)
        return value[0] if isinstance(value, tuple) else value

    def _stacked_mlp(self, params: TensorDictBase, inputs: list[Tensor]) -> Tensor:
        x = inputs[0] if len(inputs) == 1 else torch.cat(inputs, -1)  # as torchrl's MLP joins its inputs
        batch_shape = x.shape[:-1]
        h = x.reshape(-1, x.shape[-1])  # [batch, features], shared by every critic until the first layer
        for key, module in self.layers:
            if key is None:  # an elementwise activation
                h = module(h)
                continue
            weight, bias = params.get((key, "weight")).mT, params.get((key, "bias"), None)
            if h.ndim == 2:  # [critics, batch, out] from the shared input
                h = torch.matmul(h, weight)
                if bias is not None:
                    h = h + bias.unsqueeze(-2)
            else:
                h = torch.bmm(h, weight) if bias is None else torch.baddbmm(bias.unsqueeze(-2), h, weight)
        return h.reshape(h.shape[0], *batch_shape, h.shape[-1])


# Parameter-free activations that act on each element alone, so that a stack of critics' hidden
# states can go through them at once.
_ELEMENTWISE = (nn.ReLU, nn.Tanh, nn.ELU, nn.LeakyReLU, nn.GELU, nn.SiLU, nn.Sigmoid, nn.Softplus, nn.Mish,
                nn.Identity, OpaqueReLU)


def _plain_mlp_layers(net: nn.Module, num_inputs: int) -> tuple[tuple[str | None, nn.Module], ...] | None:
    """The layers of ``net`` if it is an ``nn.Sequential`` (or torchrl ``MLP`` with its plain
    output shape) of ``nn.Linear`` layers and elementwise activations, without hooks (the
    batched pass does not call the layers), else ``None``."""
    if any(m._forward_hooks or m._forward_pre_hooks for m in net.modules()):
        return None
    if type(net) is MLP:
        if net._reshape_out:
            return None
    elif type(net) is not nn.Sequential or num_inputs != 1:  # a Sequential takes one input
        return None
    layers = []
    for name, module in net.named_children():
        if type(module) is nn.Linear:
            layers.append((name, module))
        elif type(module) in _ELEMENTWISE:
            layers.append((None, module))
        else:
            return None
    return tuple(layers) if any(key is not None for key, _ in layers) else None


def _calls_its_module_on_positional_inputs(module: nn.Module) -> bool:
    """Whether ``module`` is a plain TensorDictModule whose forward calls its ``module`` on its
    in_keys' tensors, positionally, and writes the outputs to its out_keys."""
    return (
        type(module) in (TensorDictModule, ValueOperator)  # no subclass with its own forward
        and getattr(module, "_kwargs", None) is None  # in_keys given as a dict: keyword inputs
        and module.method is None
        and not module.method_kwargs
    )


def _pre_squash(dist: D.Distribution) -> D.Distribution:
    # tanh and the affine map to the action bounds are one bijection shared by π and π₀.
    return dist.base_dist if isinstance(dist, D.TransformedDistribution) else dist


def _normal_like(template: D.Distribution, loc: Tensor, scale: Tensor) -> D.Distribution:
    # π₀'s pre-squash Normal, with the event dims of π's (both come from the same network).
    normal = D.Normal(loc, scale, validate_args=False)
    if isinstance(template, D.Independent):
        return D.Independent(normal, template.reinterpreted_batch_ndims, validate_args=False)
    return normal


def _base_normal(dist: D.Distribution) -> D.Distribution:
    return dist.base_dist if isinstance(dist, D.Independent) else dist


def _exact_kl(dist: D.Distribution, prior: D.Distribution, batch_dims: int) -> Tensor:
    """KL(π‖π₀) per state: summed over the action dims, whether π is Normal or Independent(Normal)."""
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


def _check_arguments(
    *, beta, target_kl, prior_update, prior_tau, prior_period, kl_estimator, loss_function,
    skip_done_states,
) -> None:
    if not beta >= 0:
        raise ValueError(f"beta must be >= 0, got {beta}.")
    if target_kl is not None and not (target_kl > 0 and beta > 0):
        raise ValueError(
            f"target_kl must be > 0 and beta > 0 when beta adapts, got target_kl={target_kl}, beta={beta}."
        )
    if prior_update not in PRIOR_UPDATES:
        raise ValueError(f"prior_update must be one of {PRIOR_UPDATES}, got {prior_update!r}.")
    if not 0 < prior_tau <= 1:
        raise ValueError(f"prior_tau must be in (0, 1], got {prior_tau}.")
    if not (isinstance(prior_period, int) and prior_period >= 1):
        raise ValueError(f"prior_period must be an integer >= 1, got {prior_period!r}.")
    if kl_estimator not in KL_ESTIMATORS:
        raise ValueError(f"kl_estimator must be one of {KL_ESTIMATORS}, got {kl_estimator!r}.")
    if loss_function not in LOSS_FUNCTIONS:
        raise ValueError(f"loss_function must be one of {LOSS_FUNCTIONS}, got {loss_function!r}.")
    if skip_done_states:
        raise ValueError("skip_done_states=True is not supported by CSACLoss; allowed: False.")


def _check_policy(actor_network, action_spec, kl_estimator) -> type | None:
    """Raise on a policy CSACLoss cannot use; return its distribution class (``None``: unknown)."""
    spec = action_spec if action_spec is not None else getattr(actor_network, "spec", None)
    if isinstance(spec, Composite):
        keys = getattr(actor_network, "dist_sample_keys", None) or ["action"]
        spec = spec.get(keys[0], None) if len(keys) == 1 else None
    if spec is not None and spec.domain != "continuous":
        raise ValueError(
            f"CSACLoss needs a continuous action spec, got {type(spec).__name__} "
            f"(domain {spec.domain!r}); allowed: Bounded or Unbounded."
        )
    dist_classes = [m.distribution_class for m in actor_network.modules() if hasattr(m, "distribution_class")]
    if kl_estimator == "exact" and dist_classes and not issubclass(dist_classes[-1], _CLOSED_FORM_KL):
        raise ValueError(
            f"kl_estimator='exact' needs a closed-form KL, which {dist_classes[-1].__name__} has not; "
            f"allowed policies: {[c.__name__ for c in _CLOSED_FORM_KL]}, or kl_estimator='sample'."
        )
    return dist_classes[-1] if dist_classes else None


def _check_keys(tensordict: TensorDictBase, in_keys: list[NestedKey]) -> None:
    present = set(tensordict.keys(include_nested=True, leaves_only=True))
    missing = [unravel_key(key) for key in in_keys if unravel_key(key) not in present]
    if missing:
        raise KeyError(
            f"CSACLoss input is missing {missing[0]}; it needs {', '.join(sorted(map(str, in_keys)))}."
        )
