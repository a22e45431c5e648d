"""The output of the CSAC losses (``CSACLoss`` and ``DiscreteCSACLoss``) and a helper of the
``skip_done_states`` target: what is shared by both losses and is not the algorithm itself."""
from __future__ import annotations

from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from torch import Tensor

__all__ = ["fill_kept", "loss_output"]


def loss_output(self, tensordict, loss_qvalue, td_error, loss_actor, actor_metadata) -> TensorDictBase:
    """The output of a CSAC loss ``self``: SACLoss's (α's loss from the actor's log-prob, or
    Meta-SAC's, the TD error written for prioritized replay), plus β's loss and the KL and β
    metrics."""
    log_prob, kl = actor_metadata["log_prob"], actor_metadata["kl"]
    weights = self._maybe_get_priority_weight(tensordict)
    if "meta_alpha_grad" in actor_metadata:  # Meta-SAC: d loss_alpha / d log α = α dL_meta/dα
        loss_alpha = (self.log_alpha.exp() * actor_metadata["meta_alpha_grad"]).sum()
    else:
        loss_alpha = self._reduce_loss(self._alpha_loss(log_prob), tensordict=tensordict, weights=weights)
    tensordict.set(self.tensor_keys.priority, td_error)
    out = {"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha}
    if self.adaptive_beta:
        out["loss_beta"], _ = self.beta_loss(kl, tensordict)
    metrics = {"alpha": self._alpha, "entropy": -self._member_mean(log_prob), "beta": self._beta}
    if self._computes_kl:
        metrics["kl"] = self._member_mean(kl)
    if self.reduction == "none":
        td_out = TensorDict(out, batch_size=tensordict.batch_size)
        if self.scalar_output_mode == "non_tensor":
            for name, value in metrics.items():
                td_out.set_non_tensor(name, value)
    else:
        td_out = TensorDict({**out, **metrics}, batch_size=[])
    self._clear_weakrefs(tensordict, td_out, "actor_network_params", "qvalue_network_params",
                         "target_actor_network_params", "target_qvalue_network_params",
                         "prior_actor_network_params")
    return td_out


def fill_kept(value, kept: Tensor):
    """A value drawn on the kept rows only, put back in a batch of zeros over all rows."""
    if is_tensor_collection(value):  # a composite action
        full = value.apply(lambda t: t.new_zeros(kept.shape + t.shape[1:]), batch_size=kept.shape)
    else:
        full = value.new_zeros(kept.shape + value.shape[1:])
    full[kept] = value
    return full
