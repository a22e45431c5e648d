"""Replay-buffer transforms.

* :class:`NStepTransform`: n-step transitions for the SAC-family losses, TorchRL's
  ``MultiStepTransform`` with the end flags of the step each n-step transition ends on.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import MultiStepTransform

__all__ = ["NStepTransform"]

#: What MultiStepTransform writes that no loss reads: the stored transitions stay as small as before.
_UNUSED = ("gamma", "nonterminal", ("next", "original_reward"))


class NStepTransform(MultiStepTransform):
    r"""n-step transitions in a replay buffer (``rb.append_transform(NStepTransform(n, gamma))``).

    Each stored transition from :math:`s_t` carries the discounted reward
    :math:`\sum_{i<k} \gamma^i r_{t+i}`, the state :math:`s_{t+k}` as its next state, and
    ``steps_to_next_obs`` :math:`= k`, where :math:`k \le n` stops at the end of the episode. The
    value estimators of TorchRL's losses discount the bootstrap by :math:`\gamma^k` when
    ``steps_to_next_obs`` is present, so a SAC-family target becomes
    :math:`\sum_{i<k} \gamma^i r_{t+i} + \gamma^k (1 - d_{t+k}) [\min_j \bar Q_j(s_{t+k}, a') - \alpha \log\pi(a')
    - \beta\,\mathrm{KL}]`: the entropy (and CSAC's KL) enter at the bootstrap state only, as in SACn.

    TorchRL's ``MultiStepTransform`` leaves the ``("next", done)`` flags of the first step in
    place, so a transition whose window ends on a termination would still bootstrap from the
    terminal state. This transform gives every end flag (``done``, ``terminated``,
    ``truncated``) the value of the step the window ends on: a termination within the window
    stops the bootstrap, a time-limit truncation does not.

    The input is one trajectory stream per buffer, time on the last batch dim, in the order it was
    collected. The last ``n`` transitions of each ``extend`` are written with the next one (their
    windows need its first steps).

    Args:
        n_steps (int): the largest window n.
        gamma (float): the discount of the summed rewards (the loss's).
    """

    def __init__(self, n_steps: int, gamma: float, **kwargs) -> None:
        super().__init__(n_steps, gamma, **kwargs)
        self._flag_tail = None  # the end flags of the rows held back for the next call

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase | None:
        # Every end flag of the stream so far that a window may still end on: the held-back rows'
        # and this call's, in order (the parent holds back the same last n rows).
        new_flags = tensordict.get("next").select(*self.done_keys, strict=False)
        flags = new_flags if self._flag_tail is None else torch.cat([self._flag_tail, new_flags], -1)
        self._flag_tail = flags[..., -self.n_steps:].clone()
        out = super()._inv_call(tensordict)
        if out is None:
            return None
        steps = out.get("steps_to_next_obs")
        end = torch.arange(out.shape[-1], device=steps.device).expand(out.shape) + steps.reshape(out.shape) - 1
        for key, flag in flags.items():
            index = end.reshape(*end.shape, *(1,) * (flag.ndim - end.ndim)).expand(*end.shape, *flag.shape[end.ndim:])
            out.set(("next", key), flag.gather(out.ndim - 1, index))
        return out.exclude(*_UNUSED)
