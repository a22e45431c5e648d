"""Small actor / critic / batch builders shared by the loss tests."""

from __future__ import annotations

import functools

import torch
import torch.distributions as D
from tensordict import TensorDict
from tensordict.nn import CompositeDistribution, NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, TanhNormal, ValueOperator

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
               obs_key="observation", action_key="action", reward_key="reward", action_spec=None):
    """A replay-buffer-like batch; with ``done_every`` > 0, every such step ends an episode.
    The actions are drawn from ``action_spec`` when given (a Composite holding ``action_key``)."""
    batch = torch.Size(batch)
    done = torch.zeros(*batch, 1, dtype=torch.bool)
    if done_every:
        done.view(-1, 1)[done_every - 1 :: done_every] = True
    action = torch.rand(*batch, n_act) * 2 - 1 if action_spec is None else action_spec.rand(batch)[action_key]
    return TensorDict(
        {
            obs_key: torch.randn(*batch, n_obs),
            action_key: action,
            "next": {
                obs_key: torch.randn(*batch, n_obs),
                reward_key: torch.randn(*batch, 1),
                "done": done.clone(),
                "terminated": done.clone(),
            },
        },
        batch,
    )


# ----------------------------------------------------------------------------- other policy families
class _ScalarNormalParams(nn.Module):
    """loc and scale of a one-dimensional action without its trailing dim, for a plain Normal
    policy, whose log-probability SACLoss reads per state only for a scalar action."""

    def __init__(self, n_obs: int):
        super().__init__()
        self.net = MLP(n_obs, 2, num_cells=[16])
        self.params = NormalParamExtractor()

    def forward(self, obs):
        loc, scale = self.params(self.net(obs))
        return loc.squeeze(-1), scale.squeeze(-1)


class _ScalarActionQ(nn.Module):
    def __init__(self, n_obs: int):
        super().__init__()
        self.net = MLP(n_obs + 1, 1, num_cells=[16])

    def forward(self, obs, action):
        return self.net(torch.cat([obs, action.unsqueeze(-1)], -1))


def make_normal_actor(n_obs: int = N_OBS):
    """A torch.distributions.Normal policy over a scalar action, and its critic."""
    actor = ProbabilisticActor(
        TensorDictModule(_ScalarNormalParams(n_obs), in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Unbounded(()), distribution_class=D.Normal, return_log_prob=True,
    )
    return actor, ValueOperator(_ScalarActionQ(n_obs), in_keys=["observation", "action"])


def make_independent_normal_actor(n_obs: int = N_OBS, n_act: int = N_ACT):
    net = nn.Sequential(MLP(n_obs, 2 * n_act, num_cells=[16]), NormalParamExtractor())
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Unbounded((n_act,)), distribution_class=IndependentNormal,
        return_log_prob=True,
    )


# A composite policy: its heads' names, classes, action specs and sizes (scalar heads: size 0).
COMPOSITE_HEADS = {
    "head1": (TanhNormal, Bounded(-1, 1, (2,)), 2),
    ("nested", "head2"): (IndependentNormal, Unbounded((3,)), 3),
    "head3": (D.Normal, Unbounded(()), 0),
}


class _HeadParams(nn.Module):
    """One network for every head: its output split into each head's loc and scale."""

    def __init__(self, n_obs: int, sizes: list[int]):
        super().__init__()
        self.sizes = sizes
        self.net = MLP(n_obs, 2 * sum(max(size, 1) for size in sizes), num_cells=[16])
        self.params = NormalParamExtractor()

    def forward(self, obs):
        widths = [max(size, 1) for size in self.sizes]
        locs, scales = (x.split(widths, -1) for x in self.params(self.net(obs)))
        outputs = []
        for size, loc, scale in zip(self.sizes, locs, scales):
            outputs += [loc, scale] if size else [loc.squeeze(-1), scale.squeeze(-1)]
        return tuple(outputs)


class _CompositeQ(nn.Module):
    def __init__(self, n_obs: int, heads: dict):
        super().__init__()
        self.heads = heads
        self.net = MLP(n_obs + sum(max(size, 1) for _, _, size in heads.values()), 1, num_cells=[16])

    def forward(self, obs, action):
        parts = [action.get(name) for name in self.heads]
        return self.net(torch.cat([obs, *(p if p.ndim == obs.ndim else p.unsqueeze(-1) for p in parts)], -1))


def composite_spec(heads: dict = COMPOSITE_HEADS, action_key="action") -> Composite:
    action = Composite({name: spec for name, (_, spec, _) in heads.items()})
    key = action_key if isinstance(action_key, tuple) else (action_key,)
    for part in reversed(key):
        action = Composite({part: action})
    return action


def make_composite_actor(heads: dict = COMPOSITE_HEADS, n_obs: int = N_OBS, action_key="action"):
    """A multi-head policy as TorchRL builds one: a functools.partial of CompositeDistribution,
    its parameters under ``"params"``, its sample a TensorDict at ``action_key``; and its critic."""
    names = [name if isinstance(name, tuple) else (name,) for name in heads]
    out_keys = [("params", *name, param) for name in names for param in ("loc", "scale")]
    distribution_class = functools.partial(
        CompositeDistribution, distribution_map={name: cls for name, (cls, _, _) in heads.items()}
    )
    actor = ProbabilisticActor(
        TensorDictModule(_HeadParams(n_obs, [size for _, _, size in heads.values()]), in_keys=["observation"],
                         out_keys=out_keys),
        in_keys=["params"], out_keys=[action_key], spec=composite_spec(heads, action_key),
        distribution_class=distribution_class, return_log_prob=True,
    )
    qvalue = ValueOperator(_CompositeQ(n_obs, heads), in_keys=["observation", action_key],
                           out_keys=["state_action_value"])
    return actor, qvalue
