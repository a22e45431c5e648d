"""Population training (``population=K``): K independent runs in one process.

Member k is the run ``seed + k``: its own env (one of the K envs of a ``SerialEnv``), its own
replay buffer, networks (K-member ensembles, one batched update for all), target networks,
optimiser state (Adam's state is per element) and temperature. Nothing flows between members.

What a single run keeps in its run folder, each member keeps in ``<run>/members/seed<seed+k>``:
a ``.hydra/config.yaml`` with its own seed (so ``recipes/results.py`` reads a population as K
runs) and its TensorBoard or CSV curves. The population's checkpoints (all members together,
resumed together) stay in ``<run>/checkpoints``.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn

from csac_recipe.loggers import TrainingMetrics, make_logger
from csac_recipe.replay import make_replay_buffer


class Members:
    """The runs one process trains: a single run (``count == 1``) or a population of ``count``
    members, seeds ``seed`` ... ``seed + count - 1``. It picks, once, each component of the loop
    for that count, so that the loop itself has one path: every batch has the member dim first
    (``[K, T]``, K = 1 for a single run), evaluations and logged scalars are lists of K dicts.

    A single run keeps its own components, not a population of one: TorchRL's ``SACLoss`` and
    plain MLPs for ``loss=sac``, one replay buffer, its curves in the run folder."""

    def __init__(self, count: int, seed: int) -> None:
        self.count, self.seed = int(count), int(seed)

    def split(self, batch: TensorDictBase) -> TensorDictBase:
        """A collected batch as ``[K, T]`` (member, time)."""
        return batch.reshape(self.count, -1)

    def collector_config(self, collector_cfg: Mapping[str, Any]) -> Mapping[str, Any]:
        """A population's collector steps its K envs together: K envs per worker, K times the frames."""
        if self.count == 1:
            return collector_cfg
        return dict(collector_cfg, envs_per_worker=self.count,
                    frames_per_batch=collector_cfg["frames_per_batch"] * self.count)

    def replay_buffer(self, rb_cfg: Mapping[str, Any], **buffer_kwargs) -> MemberReplayBuffers:
        return MemberReplayBuffers(rb_cfg, self.count, **buffer_kwargs)

    def checkpointed(self, buffers: MemberReplayBuffers):
        """What a checkpoint saves of the replay buffers: a single run's one buffer as it is."""
        return buffers.buffers[0] if self.count == 1 else buffers

    def metrics(self, *, per_member_outputs: bool) -> PopulationMetrics:
        return PopulationMetrics(self.count, per_member_outputs=per_member_outputs and self.count > 1)

    def evaluate(self, env, policy, *, episodes: int, max_steps: int) -> list[dict[str, float]]:
        return evaluate_members(env, policy, members=self.count, episodes=episodes, max_steps=max_steps)

    def logger(self, logger_cfg: Mapping[str, Any], run_dir: str | Path, cfg: Mapping[str, Any], *,
               resumed_at: int | None) -> PopulationLogger:
        """A single run logs into its run folder; each member of a population into its member
        folder, next to that member's own config."""
        if self.count == 1:
            return PopulationLogger(logger_cfg, [Path(run_dir)], seed=self.seed, resumed_at=resumed_at)
        dirs = member_dirs(run_dir, self.seed, self.count)
        write_member_configs(cfg, dirs, run_dir)
        return PopulationLogger(logger_cfg, dirs, seed=self.seed, resumed_at=resumed_at)

__all__ = [
    "MemberReplayBuffers",
    "Members",
    "PopulationLogger",
    "PopulationMetrics",
    "evaluate_members",
    "evaluate_population",
    "member_dirs",
    "nonfinite_members",
    "write_member_configs",
]


def member_dirs(run_dir: str | Path, seed: int, members: int) -> list[Path]:
    """The members' run folders: ``<run_dir>/members/seed<seed + k>``."""
    return [Path(run_dir) / "members" / f"seed{seed + k}" for k in range(members)]


class MemberReplayBuffers:
    """One replay buffer per member; ``sample()`` stacks one batch from each into ``[K, batch]``.

    Each member draws its own indices from its own data. (Stacking K samples measured faster on
    a CPU than TorchRL's ``ReplayBufferEnsemble`` or one gather from a ``[N, K]`` storage.)
    """

    def __init__(self, rb_cfg: Mapping[str, Any], members: int, **buffer_kwargs):
        """``buffer_kwargs``: :func:`~csac_recipe.replay.make_replay_buffer`'s, for each member's buffer."""
        self.buffers = [make_replay_buffer(rb_cfg, **buffer_kwargs) for _ in range(members)]

    def extend(self, batch: TensorDictBase) -> None:
        """Add a ``[K, T]`` batch: row k goes to member k's buffer."""
        for buffer, rows in zip(self.buffers, batch.unbind(0)):
            buffer.extend(rows)

    def sample(self) -> TensorDictBase:
        """``[K, batch]``; a single run's buffer samples ``[batch]``, as the single-run loss reads it."""
        if len(self.buffers) == 1:
            return self.buffers[0].sample()
        return torch.stack([buffer.sample() for buffer in self.buffers])

    def update_tensordict_priority(self, sample: TensorDictBase) -> None:
        """Prioritized replay (single runs only: the config refuses it for a population)."""
        (buffer,) = self.buffers
        buffer.update_tensordict_priority(sample)

    def __len__(self) -> int:
        return min(len(buffer) for buffer in self.buffers)

    def dump(self, path: str | Path) -> None:
        """Save each member's buffer (TorchRL's ``ReplayBuffer.dump``: storage, sampler and writer
        state) in ``path/member<k>``; a checkpoint with ``include_replay_buffer`` calls it."""
        for k, buffer in enumerate(self.buffers):
            folder = Path(path) / f"member{k}"
            folder.mkdir(parents=True, exist_ok=True)
            buffer.dump(folder)

    def load(self, path: str | Path) -> None:
        """Restore what :meth:`dump` saved; the saved population must have as many members."""
        saved = len(list(Path(path).glob("member*")))
        if saved != len(self.buffers):
            raise ValueError(f"{path} holds {saved} member replay buffers; this population has {len(self.buffers)}")
        for k, buffer in enumerate(self.buffers):
            buffer.load(Path(path) / f"member{k}")


@torch.no_grad()
def evaluate_population(env, policy, *, members: int, episodes: int, max_steps: int) -> list[dict[str, float]]:
    """Each member's deterministic evaluation on its own env of the batched ``env``: the mean and
    std return and the mean length of ``episodes`` complete episodes, and the robot tasks'
    episode metrics (:func:`~torchrl_csac.robots.episode_metrics`, e.g. ``success_rate``) of those
    episodes. The members step together; one that finished early is reset and keeps stepping (its
    later steps are not counted) until every member has finished its episode or ``max_steps`` is
    reached."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from torchrl_csac.robots import episode_metrics, task_metrics

    returns, lengths = [], []
    task: list[list[dict[str, float]]] = [[] for _ in range(members)]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            ret, length = torch.zeros(members), torch.zeros(members)
            finished = torch.zeros(members, dtype=torch.bool)
            td = env.reset()
            for _ in range(max_steps):
                td, next_td = env.step_and_maybe_reset(policy(td))
                counted = ~finished
                ret += td["next", "reward"].reshape(members).cpu() * counted
                length += counted
                done = td["next", "done"].reshape(members).cpu()
                for k in (done & counted).nonzero().flatten().tolist():  # a member's episode ends here
                    task[k].append(episode_metrics(td[k : k + 1]))
                finished |= done
                if finished.all():
                    break
                td = next_td
            returns.append(ret)
            lengths.append(length)
    ret, length = torch.stack(returns, 1), torch.stack(lengths, 1)  # [K, episodes]
    return [
        {
            "return": ret[k].mean().item(),
            "return_std": ret[k].std().item() if episodes > 1 else 0.0,
            "length": length[k].mean().item(),
            **task_metrics(task[k]),
        }
        for k in range(members)
    ]


def evaluate_members(env, policy, *, members: int, episodes: int, max_steps: int) -> list[dict[str, float]]:
    """Each member's evaluation scalars: :func:`evaluate_population` for a population, the single
    run's :func:`~csac_recipe.envs.evaluate` (one dict in a list) otherwise."""
    if members > 1:
        return evaluate_population(env, policy, members=members, episodes=episodes, max_steps=max_steps)
    from csac_recipe.envs import evaluate

    return [evaluate(env, policy, episodes=episodes, max_steps=max_steps)]


class PopulationMetrics:
    """The single run's :class:`TrainingMetrics`, one per member: each member's finished
    episodes, and the loss outputs. A loss that reduces per member (``CSACLoss`` with
    ``num_members``) gives each member its own ``alpha``, ``entropy``, ``kl`` and ``beta``
    (shape ``[K]``), and its ``loss_*`` terms (sums over the members) are logged as the
    population's mean; any other loss's outputs (``TD3Loss``: means over the whole batch) are
    logged to every member as they are."""

    def __init__(self, members: int, *, per_member_outputs: bool) -> None:
        self.members = [TrainingMetrics() for _ in range(members)]
        self.per_member_outputs = per_member_outputs

    def add_episodes(self, batch: TensorDictBase) -> None:
        for metrics, rows in zip(self.members, batch.unbind(0)):
            metrics.add_episodes(rows)

    def add_losses(self, mean_out: TensorDictBase) -> None:
        size = len(self.members)
        for k, metrics in enumerate(self.members):
            if self.per_member_outputs:
                metrics.add_losses(mean_out.apply(lambda v, k=k: v[k] if v.ndim else v / size, batch_size=[]))
            else:
                metrics.add_losses(mean_out)

    def pop(self) -> list[dict[str, float]]:
        return [metrics.pop() for metrics in self.members]


class PopulationLogger:
    """K loggers, one per member folder (one, in the run folder, for a single run). ``log`` takes
    the K members' own scalars and the ones shared by all (timings, frames per second)."""

    def __init__(self, logger_cfg: Mapping[str, Any], dirs: Sequence[Path], *, seed: int,
                 resumed_at: int | None = None):
        self.loggers = [
            make_logger(dict(logger_cfg, exp_name=_member_exp_name(logger_cfg["exp_name"], seed, seed + k)),
                        run_dir=d, resumed_at=resumed_at)
            for k, d in enumerate(dirs)
        ]

    @property
    def active(self) -> bool:
        """Whether anything is logged (``logger=none``: nothing)."""
        return any(logger is not None for logger in self.loggers)

    def log(self, own: Sequence[Mapping[str, float]], shared: Mapping[str, float], *, step: int) -> None:
        """Each member's own scalars, with the ones shared by all (timings, speed)."""
        for logger, mine in zip(self.loggers, own):
            values = {**shared, **mine}
            if logger is not None and values:
                logger.log_metrics(values, step=step)

    def close(self) -> None:
        for logger in self.loggers:
            if logger is not None:
                logger.close()


def _member_exp_name(exp_name: str, seed: int, member_seed: int) -> str:
    """The experiment name with the member's seed where the run's seed ends it (``..._seed3``)."""
    suffix = f"seed{seed}"
    return exp_name[: -len(suffix)] + f"seed{member_seed}" if exp_name.endswith(suffix) else exp_name


def write_member_configs(cfg: Mapping[str, Any], dirs: Sequence[Path], run_dir: str | Path) -> None:
    """Each member folder's ``.hydra/config.yaml``: the run's config with the member's seed."""
    from omegaconf import OmegaConf

    for k, member_dir in enumerate(dirs):
        member_cfg = dict(cfg, seed=int(cfg["seed"]) + k, population=1,
                          member_of={"run_dir": str(run_dir), "index": k, "population": int(cfg["population"])})
        path = Path(member_dir) / ".hydra" / "config.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(OmegaConf.create(member_cfg), path)


def nonfinite_members(loss: nn.Module, members: int) -> list[int]:
    """The members with a non-finite parameter: the actor's parameters have the member dim first,
    the critics' second (after the critics' own dim), ``log_alpha`` / ``log_beta`` are ``[K]``."""
    bad = torch.zeros(members, dtype=torch.bool)

    def mark(params, dim: int) -> None:
        nonlocal bad
        for p in params:
            bad |= ~p.detach().isfinite().movedim(dim, 0).reshape(members, -1).all(1).cpu()

    mark(loss.actor_network_params.values(True, True), 0)
    mark(loss.qvalue_network_params.values(True, True), 1)
    for name in ("log_alpha", "log_beta"):
        coef = getattr(loss, name, None)
        if isinstance(coef, torch.Tensor) and coef.shape == (members,):
            mark([coef], 0)
    return bad.nonzero().flatten().tolist()
