"""Small actor / critic / batch builders shared by the loss tests."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

N_OBS, N_ACT = 4, 3


def make_actor(n_obs: int = N_OBS, n_act: int = N_ACT, obs_key="observation", action_key="action"):
    net = nn.Sequential(MLP(n_obs, 2 * n_act, num_cells=[16]), NormalParamExtractor())
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=[obs_key], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        out_keys=[action_key],
        spec=Bounded(-1, 1, (n_act,)),
        distribution_class=TanhNormal,
        return_log_prob=True,
    )


def make_qvalue(n_obs: int = N_OBS, n_act: int = N_ACT, obs_key="observation", action_key="action",
                out_key="state_action_value"):
    return ValueOperator(
        MLP(n_obs + n_act, 1, num_cells=[16]), in_keys=[obs_key, action_key], out_keys=[out_key]
    )


def make_batch(*batch, n_obs: int = N_OBS, n_act: int = N_ACT, done_every: int = 0,
               obs_key="observation", action_key="action", reward_key="reward"):
    """A replay-buffer-like batch; with ``done_every`` > 0, every such step ends an episode."""
    batch = torch.Size(batch)
    done = torch.zeros(*batch, 1, dtype=torch.bool)
    if done_every:
        done.view(-1, 1)[done_every - 1 :: done_every] = True
    return TensorDict(
        {
            obs_key: torch.randn(*batch, n_obs),
            action_key: torch.rand(*batch, n_act) * 2 - 1,
            "next": {
                obs_key: torch.randn(*batch, n_obs),
                reward_key: torch.randn(*batch, 1),
                "done": done.clone(),
                "terminated": done.clone(),
            },
        },
        batch,
    )
