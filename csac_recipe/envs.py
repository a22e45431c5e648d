"""Environment builders for the recipes.

Every environment is a TorchRL ``GymEnv`` (gymnasium backend) followed by the same transforms:
``InitTracker`` (marks the first step of each episode), ``StepCounter`` (episode length, and a
*truncation* at ``max_episode_steps``), ``DoubleToFloat`` (MuJoCo observations are float64) and
``RewardSum`` (the episode return, read when an episode ends).

Time limits are truncations: gymnasium's ``TimeLimit`` and ``StepCounter`` both set
``truncated`` and leave ``terminated`` false, and the losses bootstrap on ``terminated`` only.

The builders take plain ``dict`` configs (``OmegaConf.to_container(cfg.env)``) so that they can be
pickled into collector worker processes.
"""
from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

from torchrl.envs import EnvBase, SerialEnv
from torchrl.envs.libs.gym import GymEnv, set_gym_backend

from torchrl_csac.envs import transformed

__all__ = ["env_id", "make_env", "env_factory", "evaluate", "MUJOCO_TASKS"]

#: The recipe's MuJoCo tasks (``env=halfcheetah|hopper|walker2d|ant``); any gymnasium id works.
MUJOCO_TASKS = ("HalfCheetah", "Hopper", "Walker2d", "Ant")


def env_id(env_cfg: Mapping[str, Any]) -> str:
    """The gymnasium id of an ``env`` config: ``task-version`` (e.g. ``HalfCheetah-v4``)."""
    return f"{env_cfg['task']}-{env_cfg['version']}"


def _base_env(env_cfg: Mapping[str, Any], device: str) -> EnvBase:
    with set_gym_backend("gymnasium"):
        return GymEnv(env_id(env_cfg), device=device, **dict(env_cfg.get("kwargs") or {}))


def make_env(
    env_cfg: Mapping[str, Any],
    *,
    num_envs: int = 1,
    device: str = "cpu",
    seed: int | None = None,
    frame_counter=None,
    count_frames: bool = True,
) -> EnvBase:
    """Build one (``num_envs == 1``) or several serial copies of the configured env, transformed.

    Args:
        env_cfg: the ``env`` config group as a mapping (``task``, ``version``,
            ``max_episode_steps``, optional ``kwargs`` for ``gymnasium.make``; ``builder``
            ``pandareach`` / ``quadx_waypoints`` selects a robot task of :mod:`torchrl_csac.robots`;
            an optional ``shift`` block appends a :class:`~torchrl_csac.dynamics.FrictionShift`).
        num_envs: number of copies stepped in one batch (``SerialEnv``; on a few CPU cores
            worker processes cost more than they gain; see docs/scaling.md).
        device: device of the env outputs.
        seed: optional seed applied to the env before it is returned.
        frame_counter: the run's shared frame counter, read by the friction shift.
        count_frames: whether this env's steps advance ``frame_counter`` (not for evaluation).
    """
    builder = env_cfg.get("builder", "gym")
    if builder != "gym":
        env = _robot_env(env_cfg, num_envs=num_envs, device=device, seed=seed)
    else:
        env = _gym_env(env_cfg, num_envs=num_envs, device=device, seed=seed)
    shift = env_cfg.get("shift")
    if shift and shift.get("at_frames") is not None:
        from torchrl_csac.dynamics import add_friction_shift

        env = add_friction_shift(env, shift, frame_counter=frame_counter, count_frames=count_frames)
    return env


def _robot_env(env_cfg: Mapping[str, Any], *, num_envs: int, device: str, seed: int | None) -> EnvBase:
    from torchrl_csac import robots

    common = dict(max_episode_steps=int(env_cfg["max_episode_steps"]), num_envs=num_envs, seed=seed,
                  device=device, **dict(env_cfg.get("kwargs") or {}))
    if env_cfg["builder"] == "pandareach":
        return robots.make_pandareach_env(dense=bool(env_cfg["dense"]), **common)
    return robots.make_quadx_waypoints_env(
        num_targets=int(env_cfg["num_targets"]), context_length=int(env_cfg["context_length"]), **common
    )


def _gym_env(env_cfg: Mapping[str, Any], *, num_envs: int, device: str, seed: int | None) -> EnvBase:
    if num_envs == 1:
        base = _base_env(env_cfg, device)
    else:
        base = SerialEnv(num_envs, functools.partial(_base_env, dict(env_cfg), device))
    return transformed(base, int(env_cfg["max_episode_steps"]), seed=seed)


def env_factory(
    env_cfg: Mapping[str, Any], *, num_envs: int = 1, device: str = "cpu", frame_counter=None
) -> Callable[[], EnvBase]:
    """A picklable zero-argument env constructor, for collector worker processes (the shared
    ``frame_counter`` pickles as its path, so every worker reads and advances the same count)."""
    return functools.partial(make_env, dict(env_cfg), num_envs=num_envs, device=device,
                             frame_counter=frame_counter)


def evaluate(env: EnvBase, policy, *, episodes: int, max_steps: int) -> dict[str, float]:
    """Run ``episodes`` complete episodes with deterministic actions; return mean/std return, length.

    Episodes are played one after the other, each to its own end (termination, or the time-limit
    truncation), so none is cut short by another episode finishing.
    """
    import torch
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from torchrl_csac.dynamics import logged_scale
    from torchrl_csac.robots import episode_metrics, task_metrics

    returns, lengths, task = [], [], []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            rollout = env.rollout(max_steps, policy, break_when_any_done=True, auto_cast_to_device=True)
            returns.append(rollout["next", "reward"].sum().item())
            lengths.append(rollout.numel())
            task.append(episode_metrics(rollout))
    ret = torch.tensor(returns)
    result = {
        "return": ret.mean().item(),
        "return_std": ret.std().item() if episodes > 1 else 0.0,
        "length": sum(lengths) / len(lengths),
    }
    result.update(task_metrics(task))
    scale = logged_scale(rollout)
    if scale is not None:
        result["friction_scale"] = scale
    return result
