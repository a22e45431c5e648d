"""Discrete Conservative Soft Actor-Critic loss: discrete SAC with an exact KL penalty towards a lagging prior."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModule, dispatch
from torch import Tensor
from torchrl.objectives.sac import DiscreteSACLoss
from torchrl.objectives.utils import distance_loss

from torchrl_csac.objectives._checks import (
    PriorUpdate,
    _action_event_shapes,
    _check_arguments,
    _check_discrete_action,
    _check_inputs,
    _check_loss_function,
)
from torchrl_csac.objectives._fast_paths import TensorDictActorPass, critic_pass
from torchrl_csac.objectives._members import MemberReductions
from torchrl_csac.objectives._outputs import fill_kept
from torchrl_csac.objectives.csac import CSACLoss
from torchrl_csac.objectives.kl import categorical_kl

__all__ = ["DiscreteCSACLoss"]


class DiscreteCSACLoss(DiscreteSACLoss):
    r"""Conservative Soft Actor-Critic (CSAC) loss for a categorical policy.

    :class:`~torchrl_csac.CSACLoss`'s method on :class:`~torchrl.objectives.DiscreteSACLoss`: the
    soft values are taken in expectation over the actions, and the penalty is the exact
    :math:`\mathrm{KL}(\pi \,\|\, \pi_0) = \sum_a \pi(a|s) (\log\pi(a|s) - \log\pi_0(a|s))`
    towards the same lagging prior policy :math:`\pi_0`, with the same schedules:

    .. math::

        y = r + \gamma (1 - d) \big[\textstyle\sum_{a'} \pi(a'|s') \big(\min_j \bar Q_j(s', a')
            - \alpha \log \pi(a'|s')\big) - \beta\,\mathrm{KL}_{s'}(\pi \,\|\, \pi_0)\big],

    and the actor loss :math:`\sum_a \pi(a|s) (\alpha \log\pi(a|s) - \min_i Q_i(s, a))
    + \beta\,\mathrm{KL}_s(\pi \,\|\, \pi_0)`. With ``beta=0`` every output and gradient equals
    DiscreteSACLoss's.

    Args:
        actor_network (ProbabilisticTensorDictSequential): the categorical actor (its distribution
            has ``probs`` and ``logits``, e.g. ``OneHotCategorical``).
        qvalue_network (TensorDictModule): the Q(s, ·) network, one value per action; copied
            ``num_qvalue_nets`` times with fresh weights.

    Keyword Args:
        beta (float, optional): weight of the KL penalty, >= 0; the initial value when
            ``target_kl`` is set. Defaults to ``0.01``.
        target_kl (float, optional): if given (> 0, with ``beta`` > 0), :math:`\log\beta` is
            trained by dual ascent towards this KL (nats per state), through the extra
            ``loss_beta`` output. Defaults to ``None``.
        prior_update (str, optional): ``"soft"``, ``"hard"``, ``"step"`` or ``"manual"``, as for
            :class:`~torchrl_csac.CSACLoss`. Defaults to ``"soft"``.
        prior_tau (float, optional): Polyak weight of the actor in the ``"soft"`` schedule, in
            (0, 1]. Defaults to ``0.005``.
        prior_period (int, optional): updates between copies in the ``"hard"`` schedule, >= 1.
            Defaults to ``1000``.
        **kwargs: every :class:`~torchrl.objectives.DiscreteSACLoss` keyword argument, with its
            defaults (``action_space``, ``num_actions``, ``num_qvalue_nets=2``,
            ``loss_function="smooth_l1"``, ``target_entropy_weight=0.98``, ``skip_done_states=False``, ...).

    The output holds ``loss_actor``, ``loss_qvalue``, ``loss_alpha`` (and ``loss_beta``) and the
    metrics ``alpha``, ``entropy``, ``kl`` and ``beta``.

    A batch is checked as by :class:`~torchrl_csac.CSACLoss`; its action must be one-hot over
    ``num_actions`` (``action_space="one-hot"``) or an int64 index per sample (``"categorical"``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.data import OneHot
        >>> from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor, ValueOperator
        >>> from torchrl_csac.objectives import DiscreteCSACLoss
        >>> n_obs, n_act = 3, 4
        >>> actor = ProbabilisticActor(
        ...     TensorDictModule(MLP(n_obs, n_act, num_cells=[32]), in_keys=["observation"], out_keys=["logits"]),
        ...     in_keys=["logits"], spec=OneHot(n_act), distribution_class=OneHotCategorical)
        >>> qvalue = ValueOperator(MLP(n_obs, n_act, num_cells=[32]), in_keys=["observation"],
        ...     out_keys=["action_value"])
        >>> loss = DiscreteCSACLoss(actor, qvalue, action_space="one-hot", num_actions=n_act, beta=0.05)
        >>> loss.make_value_estimator(gamma=0.99)
        >>> batch = TensorDict({
        ...     "observation": torch.randn(8, n_obs),
        ...     "action": OneHot(n_act).rand((8,)),
        ...     "next": {
        ...         "observation": torch.randn(8, n_obs),
        ...         "reward": torch.randn(8, 1),
        ...         "done": torch.zeros(8, 1, dtype=torch.bool),
        ...         "terminated": torch.zeros(8, 1, dtype=torch.bool),
        ...     }}, [8])
        >>> out = loss(batch)
        >>> sorted(out.keys())
        ['alpha', 'beta', 'entropy', 'kl', 'loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    _computes_kl = True  # a categorical policy always has its KL in closed form

    # CSACLoss's prior, its schedules, β and the output, shared as they are.
    num_members = None  # no populations for the discrete loss
    _per_member = MemberReductions._per_member
    _member_mean = MemberReductions._member_mean
    _init_prior = CSACLoss._init_prior
    update_prior = CSACLoss.update_prior
    _advance_prior = CSACLoss._advance_prior
    _prior = CSACLoss._prior
    _prior_pass = CSACLoss._prior_pass
    _beta = CSACLoss._beta
    beta_loss = CSACLoss.beta_loss
    out_keys = CSACLoss.out_keys
    _output = CSACLoss._output

    def __init__(
        self,
        actor_network: ProbabilisticTensorDictSequential,
        qvalue_network: TensorDictModule,
        *,
        beta: float = 0.01,
        target_kl: float | None = None,
        prior_update: PriorUpdate = "soft",
        prior_tau: float = 0.005,
        prior_period: int = 1000,
        **kwargs,
    ) -> None:
        _check_arguments(beta=beta, target_kl=target_kl, prior_update=prior_update, prior_tau=prior_tau,
                         prior_period=prior_period, kl_estimator="exact", value_network=None)
        self._out_keys = None
        super().__init__(actor_network, qvalue_network, **kwargs)
        _check_loss_function(self.loss_function)
        self._actor_pass = TensorDictActorPass(self.actor_network)
        self._num_actions = kwargs.get("num_actions")
        self._init_prior(beta, target_kl, prior_update, prior_tau, prior_period)

    def _make_vmap(self) -> None:
        super()._make_vmap()
        self._critic_pass = critic_pass(self.qvalue_network, self._vmap_qnetworkN0, self.vmap_randomness,
                                        self.deactivate_vmap)

    def _q_values(self, tensordict: TensorDictBase, params) -> Tensor:
        """Every critic's values of every action, stacked on a leading dim."""
        return self._critic_pass.q_values(tensordict, params, None, self.tensor_keys.action,
                                          self.tensor_keys.action_value)

    def _policy_with_kl(self, tensordict: TensorDictBase, prior=None) -> tuple[Tensor, Tensor, Tensor]:
        """π's probabilities and log-probabilities at the states of ``tensordict``, and KL(π‖π₀)."""
        states = tensordict.select(*self.actor_network.in_keys, strict=False)  # the batch is not written to
        dist = self._actor_pass.dist(states, self.actor_network_params)
        prior = self._prior(states) if prior is None else prior
        return dist.probs, dist.logits, categorical_kl(dist.probs, dist.logits, prior.logits)

    def actor_loss(self, tensordict: TensorDictBase, prior=None) -> tuple[Tensor, dict[str, Tensor]]:
        """``Σ_a π(a|s) (α log π(a|s) − min_i Q_i(s, a)) + β KL(π‖π₀)``, critics detached."""
        probs, log_probs, kl = self._policy_with_kl(tensordict, prior)
        min_q = self._q_values(tensordict, self._cached_detached_qvalue_params).min(0)[0]
        loss = (probs * (self._alpha * log_probs - min_q)).sum(-1) + self._beta * kl
        loss = self._reduce_loss(loss, tensordict=tensordict, weights=self._maybe_get_priority_weight(tensordict))
        return loss, {"log_prob": (log_probs * probs).sum(-1).detach(), "kl": kl.detach()}

    def _compute_target(self, tensordict: TensorDictBase, next_prior=None) -> Tensor:
        """The soft, KL-regularised TD target ``y``, built by the loss's value estimator."""
        tensordict = tensordict.clone(False)
        with torch.no_grad():
            next_td = tensordict.get("next")
            kept = ~next_td.get(self.tensor_keys.done).squeeze(-1) if self.skip_done_states else None
            states = next_td if kept is None else next_td[kept]
            probs, logits, kl = self._policy_with_kl(states, next_prior)
            # DiscreteSACLoss's two spellings of π and log π: from the logits on the kept states,
            # else from the probabilities, p >= 1e-8 in the log.
            if kept is None:
                log_probs = torch.log(torch.where(probs == 0, 1e-8, probs))
            else:
                probs, log_probs = logits.exp(), logits
            min_q = self._q_values(states, self.target_qvalue_network_params).min(0)[0]
            next_value = (probs * (min_q - self._alpha * log_probs)).sum(-1).unsqueeze(-1)
            next_value = next_value - self._beta * kl.unsqueeze(-1)
            if kept is not None:  # DiscreteSACLoss's zero value at the skipped states
                next_value = fill_kept(next_value, kept)
            tensordict.set(("next", self.value_estimator.tensor_keys.value), next_value)
            return self.value_estimator.value_estimate(tensordict).squeeze(-1)

    def qvalue_loss(self, tensordict: TensorDictBase, next_prior=None) -> tuple[Tensor, dict[str, Tensor]]:
        """Regression of every critic's value of the taken action on the target."""
        target = self._compute_target(tensordict, next_prior)
        action_value = self._q_values(tensordict, self.qvalue_network_params)
        action = tensordict.get(self.tensor_keys.action)
        value = _taken(self.action_space, action.expand(action_value.shape[0], *action.shape), action_value)
        loss = distance_loss(value, target.expand_as(value), loss_function=self.loss_function).sum(0)
        loss = self._reduce_loss(loss, tensordict=tensordict, weights=self._maybe_get_priority_weight(tensordict))
        return loss, {"td_error": (value - target).abs().detach().max(0)[0]}

    def _check_action(self, tensordict: TensorDictBase, name: str) -> None:
        num_actions = self._num_actions
        if num_actions is None and self.action_space == "one_hot":  # the actor's one-hot spec tells it
            shape = _action_event_shapes(getattr(self.actor_network, "spec", None), self.tensor_keys.action)
            num_actions = next((s[-1] for s in shape.values() if len(s)), None)
        _check_discrete_action(tensordict, name, self.tensor_keys.action, self.action_space, num_actions)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not torch.compiler.is_compiling():
            _check_inputs(self, tensordict, self._check_action)
        self._advance_prior()
        prior, next_prior = self._prior_pass(tensordict)
        loss_qvalue, value_metadata = self.qvalue_loss(tensordict, next_prior)
        loss_actor, actor_metadata = self.actor_loss(tensordict, prior)
        return self._output(tensordict, loss_qvalue, value_metadata["td_error"], loss_actor, actor_metadata)


def _taken(action_space: str, action: Tensor, action_value: Tensor) -> Tensor:
    """The value of the taken action: an index for ``"categorical"``, else a one-hot (or binary) mask."""
    if action_space == "categorical":
        index = action if action.ndim == action_value.ndim else action.unsqueeze(-1)
        return action_value.gather(-1, index).squeeze(-1)
    return (action_value * action.to(torch.float)).sum(-1)
