"""Robot tasks as TorchRL envs: panda-gym's PandaReach and PyFlyt's QuadX-Waypoints.

Both factories return a ``TransformedEnv`` shaped like the MuJoCo envs of
:mod:`csac_recipe.envs`: one flat float32 ``"observation"`` entry for the MLP policy, a float32
action, and the same transforms (``InitTracker``, ``StepCounter`` as the time-limit truncation,
``DoubleToFloat``, ``RewardSum``). On top of that the task's ``info`` flags are read into
tensordict entries (shape ``[*batch, 1]``, like ``done``), through TorchRL's info-dict reader
machinery (:meth:`GymLikeEnv.set_info_dict_reader`):

=====================  ==========  =========================================================
entry                  dtype       meaning (the value on an episode's last step is per-episode)
=====================  ==========  =========================================================
``is_success``         bool        PandaReach: the gripper is within 5 cm of the goal (the
                                   episode terminates when it is)
``num_targets_reached`` int64      QuadX: waypoints reached so far in the episode (cumulative)
``env_complete``       bool        QuadX: all waypoints reached (PyFlyt ends the episode as a
                                   truncation)
``collision``          bool        QuadX: the drone touched the ground (terminates)
``out_of_bounds``      bool        QuadX: the drone left the flight dome (terminates)
=====================  ==========  =========================================================

:func:`episode_metrics` turns a collected batch or an evaluation rollout into per-episode means of
these (``success_rate``, ``waypoints_reached``, ``completion_rate``, ``collision_rate``,
``out_of_bounds_rate``), read at the steps where ``("next", "done")`` is set.

Why a custom reader (:class:`InfoFlagReader`): TorchRL's ``default_info_dict_reader`` calls
``value.dtype`` on each info value, and both panda-gym (``info["is_success"]``) and PyFlyt (all
four flags) return plain Python ``bool``/``int``; the reader also declares the specs up front, so
``check_env_specs`` passes without a probing rollout, and fills missing keys with zeros.

Both simulators are PyBullet-based and headless (``p.DIRECT``). PyFlyt re-creates its PyBullet
client at every reset (60-320 ms); PyBullet then prints ``argv[0]=`` lines from C and PyFlyt
prints a cursor-up escape sequence from Python. ``quiet=True`` (the default) silences stdout
(``sys.stdout`` and file descriptor 1) for the duration of the simulator's import, construction
and ``reset`` only.
"""
from __future__ import annotations

import contextlib
import functools
import io
import os
import sys
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import (
    CatTensors,
    EnvBase,
    SerialEnv,
    TransformedEnv,
)
from torchrl.envs.gym_like import BaseInfoDictReader
from torchrl.envs.libs.gym import GymWrapper, set_gym_backend

from torchrl_csac.envs import transformed

__all__ = [
    "InfoFlagReader",
    "QuietReset",
    "SeededResets",
    "make_pandareach_env",
    "make_quadx_waypoints_env",
    "episode_metrics",
    "merge_episode_metrics",
    "task_metrics",
    "PANDA_INFO",
    "QUADX_INFO",
    "METRICS",
    "PANDA_MAX_EPISODE_STEPS",
]

#: info keys read from panda-gym and their dtypes.
PANDA_INFO: dict[str, torch.dtype] = {"is_success": torch.bool}
#: info keys read from PyFlyt's QuadX-Waypoints and their dtypes.
QUADX_INFO: dict[str, torch.dtype] = {
    "num_targets_reached": torch.int64,
    "env_complete": torch.bool,
    "collision": torch.bool,
    "out_of_bounds": torch.bool,
}
#: logged metric name -> tensordict entry; each metric is the mean over finished episodes of the
#: entry's value on the episode's last step.
METRICS: dict[str, str] = {
    "success_rate": "is_success",
    "waypoints_reached": "num_targets_reached",
    "completion_rate": "env_complete",
    "collision_rate": "collision",
    "out_of_bounds_rate": "out_of_bounds",
}
#: panda-gym registers PandaReach(-Dense)-v3 with a 50-step time limit.
PANDA_MAX_EPISODE_STEPS = 50


class InfoFlagReader(BaseInfoDictReader):
    """Reads scalar ``info`` values (Python ``bool``/``int``/``float`` or numpy scalars/arrays) into
    tensordict entries of shape ``[*batch_size, 1]``.

    Args:
        fields: info key -> dtype of the entry (the entry has the info key's name).
        batch_size: batch size of the wrapped env (``()`` for a single gymnasium env,
            ``(num_envs,)`` for a gymnasium vector env).

    A key missing from an ``info`` dict (e.g. at reset) is written as zero / ``False``.
    """

    def __init__(self, fields: Mapping[str, torch.dtype], batch_size: torch.Size | tuple = ()):
        self.fields = dict(fields)
        self.batch_size = torch.Size(batch_size)
        shape = (*self.batch_size, 1)
        specs = {
            key: Categorical(2, shape=shape, dtype=torch.bool)
            if dtype is torch.bool
            else Unbounded(shape=shape, dtype=dtype)
            for key, dtype in self.fields.items()
        }
        self._info_spec = Composite(specs, shape=self.batch_size)

    def __call__(self, info_dict: dict[str, Any], tensordict: TensorDictBase) -> TensorDictBase:
        shape = (*tensordict.batch_size, 1)
        for key, dtype in self.fields.items():
            value = info_dict.get(key)
            if value is None:
                tensor = torch.zeros(shape, dtype=dtype, device=tensordict.device)
            else:
                tensor = torch.as_tensor(np.asarray(value), dtype=dtype, device=tensordict.device).reshape(shape)
            tensordict.set(key, tensor)
        return tensordict

    @property
    def info_spec(self) -> Composite:
        return self._info_spec


# --------------------------------------------------------------------------------------------
# PandaReach (panda-gym)
# --------------------------------------------------------------------------------------------


class SeededResets(gymnasium.Wrapper):
    """Make every reset after a seeded one reproducible.

    panda-gym samples each goal from a fresh, unseeded generator whenever ``reset`` gets no seed,
    so only the first episode after ``reset(seed=s)`` depended on ``s``. This wrapper keeps its own
    generator, seeded by the last seeded reset, and hands every unseeded reset a seed drawn from it.
    Until a first seeded reset, resets are left unseeded.
    """

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self._seeds: np.random.Generator | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
        elif self._seeds is not None:
            seed = int(self._seeds.integers(2**31 - 1))
        return self.env.reset(seed=seed, options=options)


def _panda_base(task_id: str, max_episode_steps: int, quiet: bool, device: str, gym_kwargs: dict) -> EnvBase:
    with _stdout_fd_silenced(quiet), set_gym_backend("gymnasium"):
        import panda_gym  # noqa: F401  (registers the Panda*-v3 ids)

        gym_env = gymnasium.make(task_id, max_episode_steps=int(max_episode_steps), **gym_kwargs)
        env = GymWrapper(SeededResets(gym_env), device=device)
    env.set_info_dict_reader(InfoFlagReader(PANDA_INFO, env.batch_size))
    return env


def make_pandareach_env(
    dense: bool = False,
    *,
    max_episode_steps: int = PANDA_MAX_EPISODE_STEPS,
    num_envs: int = 1,
    quiet: bool = True,
    seed: int | None = None,
    device: str = "cpu",
    **gym_kwargs,
) -> TransformedEnv:
    """panda-gym's ``PandaReach-v3`` (``dense=True``: ``PandaReachDense-v3``) as a TorchRL env.

    The dict observation is concatenated into one 12-dim ``"observation"`` entry (joint
    observation 6, achieved goal 3, desired goal 3, in that order); the success flag is the
    ``"is_success"`` entry. Sparse reward: -1 per step until success (0 on the success step),
    which ends the episode; dense reward: minus the distance to the goal.

    Args:
        dense: use the dense-reward variant.
        max_episode_steps: time limit (a truncation; panda-gym's default is 50).
        num_envs: serial copies stepped in one batch (``SerialEnv``).
        quiet: silence PyBullet's C-level stdout prints at import and construction.
        seed: optional seed set on the env before it is returned.
        device: device of the env outputs.
        **gym_kwargs: extra ``gymnasium.make`` arguments (e.g. ``control_type="joints"``).
    """
    task_id = "PandaReachDense-v3" if dense else "PandaReach-v3"
    make_base = functools.partial(_panda_base, task_id, int(max_episode_steps), bool(quiet), device, dict(gym_kwargs))
    base = make_base() if num_envs == 1 else SerialEnv(int(num_envs), make_base)
    flatten = CatTensors(
        in_keys=["observation", "achieved_goal", "desired_goal"], out_key="observation", del_keys=True, sort=False
    )
    return transformed(base, int(max_episode_steps), flatten, seed=seed)


# --------------------------------------------------------------------------------------------
# QuadX-Waypoints (PyFlyt)
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _stdout_fd_silenced(enabled: bool = True):
    """Silence stdout inside the block: Python's ``sys.stdout`` and file descriptor 1 (C prints)."""
    if not enabled:
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            sys.__stdout__.flush()
            saved = os.dup(1)
        except (AttributeError, OSError, ValueError):  # no usable fd 1: Python level only
            yield
            return
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            _c_fflush()
            os.dup2(devnull, 1)
            yield
        finally:
            _c_fflush()  # C stdio buffers (stdout is not a TTY): flush them into /dev/null first
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)


def _c_fflush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


class QuietReset(gymnasium.Wrapper):
    """Silences stdout during ``reset``: PyFlyt rebuilds its PyBullet client there, which prints
    from C (``argv[0]=``) and from Python (a cursor-up escape sequence)."""

    def reset(self, **kwargs):
        with _stdout_fd_silenced():
            return self.env.reset(**kwargs)


def _quadx_base(context_length: int, quiet: bool, device: str, gym_kwargs: dict) -> EnvBase:
    with _stdout_fd_silenced(quiet):
        import PyFlyt.gym_envs  # noqa: F401  (registers the PyFlyt/* ids)
        from PyFlyt.gym_envs import FlattenWaypointEnv

        # PyFlyt shares one info dict between steps (the passive checker warns): the reader copies
        # the values out at once, so the checker is off.
        raw = gymnasium.make("PyFlyt/QuadX-Waypoints-v4", disable_env_checker=True, **gym_kwargs)
    # The waypoint observation is a variable-length Sequence: keep the next `context_length`
    # target deltas (zero-padded) after the attitude vector.
    gym_env = FlattenWaypointEnv(raw, context_length=int(context_length))
    if quiet:
        gym_env = QuietReset(gym_env)
    with set_gym_backend("gymnasium"):
        env = GymWrapper(gym_env, device=device)
    env.set_info_dict_reader(InfoFlagReader(QUADX_INFO, env.batch_size))
    return env


def make_quadx_waypoints_env(
    *,
    num_targets: int = 4,
    context_length: int = 2,
    flight_mode: int = 0,
    sparse_reward: bool = False,
    agent_hz: int = 30,
    max_duration_seconds: float = 10.0,
    max_episode_steps: int | None = None,
    num_envs: int = 1,
    quiet: bool = True,
    seed: int | None = None,
    device: str = "cpu",
    **gym_kwargs,
) -> TransformedEnv:
    """PyFlyt's ``PyFlyt/QuadX-Waypoints-v4`` as a TorchRL env.

    The observation is PyFlyt's ``FlattenWaypointEnv`` vector: attitude (21 in the default
    quaternion/flight-mode-0 setting) followed by the body-frame deltas to the next
    ``context_length`` waypoints (3 each, zero-padded once fewer remain): 27 dims by default.
    Metric entries: ``num_targets_reached``, ``env_complete``, ``collision``, ``out_of_bounds``.

    Args:
        num_targets: waypoints per episode.
        context_length: waypoints visible in the observation.
        flight_mode: PyFlyt flight mode (0: angular rates + thrust).
        sparse_reward: PyFlyt's sparse reward (otherwise shaped progress reward).
        agent_hz: agent steps per simulated second.
        max_duration_seconds: PyFlyt's own episode length in seconds; PyFlyt truncates after
            ``agent_hz * max_duration_seconds + 1`` steps.
        max_episode_steps: the time limit (a truncation, from ``StepCounter``); defaults to
            ``agent_hz * max_duration_seconds`` (300), since the registered spec has none.
        num_envs: serial copies stepped in one batch (``SerialEnv``).
        quiet: silence PyBullet's C-level stdout prints at construction and reset.
        seed: optional seed set on the env before it is returned.
        device: device of the env outputs.
        **gym_kwargs: further ``QuadXWaypointsEnv`` arguments (``goal_reach_distance``,
            ``flight_dome_size``, ``use_yaw_targets``, ...).
    """
    kwargs = dict(
        num_targets=int(num_targets),
        flight_mode=int(flight_mode),
        sparse_reward=bool(sparse_reward),
        agent_hz=int(agent_hz),
        max_duration_seconds=float(max_duration_seconds),
        **gym_kwargs,
    )
    if max_episode_steps is None:
        max_episode_steps = int(agent_hz * max_duration_seconds)
    make_base = functools.partial(_quadx_base, int(context_length), bool(quiet), device, kwargs)
    base = make_base() if num_envs == 1 else SerialEnv(int(num_envs), make_base)
    return transformed(base, int(max_episode_steps), seed=seed)


# --------------------------------------------------------------------------------------------
# Per-episode metrics
# --------------------------------------------------------------------------------------------


def episode_metrics(data: TensorDictBase, metrics: Mapping[str, str] | None = None) -> dict[str, float]:
    """Means over the episodes that finished in ``data`` of each metric entry's final value.

    Args:
        data: a collected batch or a rollout (any batch shape), with ``("next", "done")``.
        metrics: logged name -> entry; defaults to :data:`METRICS`, restricted to the entries
            present in ``data`` (so it is safe to call on any env's data: MuJoCo batches give ``{}``).

    Returns ``{}`` when no episode finished; otherwise the metrics plus ``"episodes"`` (the count).
    """
    if metrics is None:
        metrics = METRICS
    nxt = data.get("next")
    present = {name: key for name, key in metrics.items() if key in nxt.keys()}
    if not present:
        return {}
    done = nxt.get("done").squeeze(-1)
    n = int(done.sum())
    if n == 0:
        return {}
    out = {name: nxt.get(key)[done].float().mean().item() for name, key in present.items()}
    out["episodes"] = float(n)
    return out


def merge_episode_metrics(parts: list[Mapping[str, float]]) -> dict[str, float]:
    """Combine :func:`episode_metrics` results of several batches (or of several evaluation
    episodes), weighting each by its ``"episodes"`` count; ``{}`` if none has an episode."""
    parts = [p for p in parts if p and p.get("episodes", 0) > 0]
    if not parts:
        return {}
    total = sum(p["episodes"] for p in parts)
    names = {k for p in parts for k in p if k != "episodes"}
    out = {}
    for name in sorted(names):
        having = [p for p in parts if name in p]
        weight = sum(p["episodes"] for p in having)
        out[name] = sum(p[name] * p["episodes"] for p in having) / weight
    out["episodes"] = float(total)
    return out


def task_metrics(parts: list[Mapping[str, float]]) -> dict[str, float]:
    """:func:`merge_episode_metrics` without the episode count: the metrics as they are logged."""
    return {name: value for name, value in merge_episode_metrics(parts).items() if name != "episodes"}
