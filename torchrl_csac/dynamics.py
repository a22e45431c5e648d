"""Dynamics shift for MuJoCo envs: scale the live model's friction once training reaches a frame.

:class:`FrictionShift` is a TorchRL transform appended to any ``TransformedEnv`` whose base is a
gymnasium MuJoCo env reached through TorchRL's ``GymEnv`` (or a ``SerialEnv`` of them)::

    env = make_env({"task": "HalfCheetah", "version": "v4", "max_episode_steps": 1000})
    env.append_transform(FrictionShift(at_frames=300_000, friction_scale=2.5))

It writes ``model.geom_friction`` of the env's own ``mujoco.MjModel`` in place (``base * scale``,
from the friction saved the first time it sees the model, so ramps never compound), and writes
the ratio it reads back from the live model, ``sum(geom_friction) / sum(original)`` over the
scaled columns, as the float32 observation entry ``"friction_scale"`` (shape ``[*batch, 1]``).
The entry is read from the model, not from the schedule, so logging it also checks the change.

Schedule, with ``F`` the frame count defined below::

    scale(F) = 1                                                   F < at_frames
    scale(F) = 1 + (friction_scale - 1) * min(1, (F - at_frames) / ramp_frames)   otherwise
    (ramp_frames == 0: the full friction_scale from F = at_frames on)

Timing: just before each env step the transform takes that step's frame indices from the
count (the step's batch size: 1 for one env, ``n`` for a ``SerialEnv`` of ``n``) and sets the
friction for the step to ``scale(F)``, ``F`` being the 0-based index of the step's first frame.
So the transition with frame index ``t`` is simulated with ``scale(t)``: ``at_frames`` frames
run with the original friction, and frame ``at_frames`` is the first one with the new friction
(``ramp_frames > 0``: the multiplier is still 1 there and grows from the next frame on). After
the step the value read back from the model is written to ``("next", "friction_scale")``, so in
collected data ``data["next", "friction_scale"][t]`` is the scale transition ``t`` ran with
(``data["friction_scale"][t]`` is the one of the step before, or of the reset). On reset the
scale for the current count is applied and reported; resets do not restart the count.

Which frame count ``F`` (every collector worker owns its own env copy):

* **Per-env count (default)**: ``F = frame_offset + frame_multiplier * (frames this transform
  has stepped)``. Exact for a single-process ``Collector``. With a ``MultiSyncCollector`` of
  ``N`` workers each worker steps ``frames_per_batch / N`` frames per batch, so
  ``frame_multiplier=N`` maps a worker's count to the global one (exact at batch boundaries, off
  by less than one batch inside a batch). With ``MultiAsyncCollector`` workers run at different
  speeds and the mapping is approximate: use a shared counter.
* **Shared counter**: ``frame_counter`` is a :class:`SharedFrameCounter`
  (:func:`make_frame_counter`) passed into every env factory; every transform with
  ``count_frames=True`` adds its frames to it under a file lock and reads the schedule from it, so
  ``F`` is the number of frames all workers together have stepped (so far, including frames
  stepped but not yet delivered by the collector): each step takes the next free frame indices,
  like a ticket. With ``MultiSyncCollector`` the frames of batch ``k`` get exactly the indices
  ``[k * frames_per_batch, (k + 1) * frames_per_batch)``, whatever the order the workers step in.
  The counter is an 8-byte memory-mapped file (in ``/dev/shm`` where there is one): it pickles as
  its path, so it reaches the workers through any pickler. This matters: TorchRL's collectors
  send env factories to their workers with ``cloudpickle``, which *copies* a shared-memory
  ``torch.Tensor`` (a tensor counter therefore only works inside one process).
* **Evaluation env**: pass the same counter with ``count_frames=False``: it follows training
  frames without adding its own evaluation steps.
* **Resuming**: start the counter at the resumed frame count (``make_frame_counter(frames)``), or
  ``frame_offset=frames`` in per-env mode.

The recipe's training loop knows the exact count too: it may ``counter.set(frames)`` after every
batch (e.g. to resynchronise after a resume); the workers' own increments keep it exact between.

Fixed dynamics, for evaluating a trained policy under a model it never saw: :class:`ModelScaler`
sets the global friction and one named body's mass of the same live models to multiples of their
nominal values (``scaler.set(friction_scale=0.5, mass_scale=2.0)``), and reads them back.
"""
from __future__ import annotations

import copy
import functools
import math
import os
import tempfile
import weakref
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import EnvBase, ParallelEnv, SerialEnv, TransformedEnv
from torchrl.envs.transforms import Transform

__all__ = [
    "FrictionShift",
    "ModelScaler",
    "SharedFrameCounter",
    "body_names",
    "check_scale",
    "add_friction_shift",
    "shifted_env_factory",
    "friction_scale_at",
    "make_frame_counter",
    "mujoco_models",
    "logged_scale",
]


def friction_scale_at(frames: int, at_frames: int | None, friction_scale: float, ramp_frames: int = 0) -> float:
    """The schedule: the friction multiplier at global frame count ``frames``."""
    if at_frames is None or frames < at_frames:
        return 1.0
    if ramp_frames <= 0:
        return float(friction_scale)
    frac = min(1.0, (frames - at_frames) / ramp_frames)
    return 1.0 + (float(friction_scale) - 1.0) * frac


class SharedFrameCounter:
    """A frame count shared by processes: an int64 in a memory-mapped file, updated under
    ``fcntl.flock``. Pickles (also with ``cloudpickle``/``deepcopy``) as its path; the copy that
    created the file deletes it when garbage-collected or at interpreter exit, so keep that one
    alive while workers run (the training script's lifetime).
    """

    def __init__(self, initial: int = 0, *, directory: str | None = None):
        if directory is None and os.path.isdir("/dev/shm"):
            directory = "/dev/shm"
        fd, path = tempfile.mkstemp(prefix="torchrl_csac_frames_", dir=directory)
        os.write(fd, int(initial).to_bytes(8, "little", signed=True))
        os.close(fd)
        self._attach(path)
        self._finalizer = weakref.finalize(self, _unlink, path)

    def _attach(self, path: str) -> None:
        self.path = path
        self._fd = os.open(path, os.O_RDWR)
        self._tensor = torch.from_file(path, shared=True, size=1, dtype=torch.int64)
        self._finalizer = None
        weakref.finalize(self, os.close, self._fd)

    def _locked(self):
        return _FileLock(self._fd)

    @property
    def value(self) -> int:
        return int(self._tensor[0])

    def add(self, n: int) -> int:
        """Add ``n`` and return the new value (atomically across processes)."""
        with self._locked():
            self._tensor[0] += int(n)
            return int(self._tensor[0])

    def set(self, value: int) -> None:
        with self._locked():
            self._tensor[0] = int(value)

    def __getstate__(self):
        return {"path": self.path}

    def __setstate__(self, state):
        self._attach(state["path"])

    def __deepcopy__(self, memo):
        return self  # a handle: copies refer to the same count

    def __repr__(self) -> str:
        return f"SharedFrameCounter(value={self.value}, path={self.path!r})"


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


class _FileLock:
    def __init__(self, fd: int):
        self.fd = fd

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # no fcntl (Windows): unlocked increments
            self._fcntl = None
            return self
        self._fcntl = fcntl
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        if self._fcntl is not None:
            self._fcntl.flock(self.fd, self._fcntl.LOCK_UN)


def make_frame_counter(initial: int = 0) -> SharedFrameCounter:
    """A frame count shared by the training process and all collector workers."""
    return SharedFrameCounter(initial)


def mujoco_models(env: EnvBase) -> list:
    """The live ``mujoco.MjModel`` objects behind a TorchRL env, in batch order.

    Supports ``GymEnv``/``GymWrapper`` around a gymnasium MuJoCo env (``env._env.unwrapped.model``)
    or around a gymnasium ``SyncVectorEnv``, ``SerialEnv`` of those, and any ``TransformedEnv``
    above them. ``ParallelEnv`` and gymnasium's ``AsyncVectorEnv`` (what ``GymEnv(num_envs=n)``
    builds) keep their envs in other processes: use ``SerialEnv``, or put the transform inside
    each worker's env.
    """
    while isinstance(env, TransformedEnv):
        env = env.base_env
    if isinstance(env, ParallelEnv):
        raise TypeError("FrictionShift cannot reach the MuJoCo models of a ParallelEnv; add it to each sub-env")
    if isinstance(env, SerialEnv):
        if env.is_closed:
            env.start()
        return [m for sub in env._envs for m in mujoco_models(sub)]
    gym_env = getattr(env, "_env", None)
    if gym_env is None:
        raise TypeError(f"{type(env).__name__} does not wrap a gymnasium env")
    unwrapped = gym_env.unwrapped
    subs = getattr(unwrapped, "envs", None)  # gymnasium SyncVectorEnv
    candidates = [e.unwrapped for e in subs] if subs is not None else [unwrapped]
    models = [getattr(e, "model", None) for e in candidates]
    if any(m is None or not hasattr(m, "geom_friction") for m in models):
        raise TypeError(
            f"{gym_env} has no MuJoCo model in this process (not a gymnasium MuJoCo env, or an "
            "AsyncVectorEnv whose envs live in subprocesses)"
        )
    return models


class FrictionShift(Transform):
    """Scale the wrapped MuJoCo env's geom friction from a given frame count on (see module doc).

    Args:
        at_frames: global frame count at which the shift starts; ``None``: never (the entry stays
            1.0, so baseline runs log the same keys).
        friction_scale: the multiplier reached (e.g. 2.5).
        ramp_frames: 0 for a step change; otherwise the multiplier grows linearly from 1 at
            ``at_frames`` to ``friction_scale`` at ``at_frames + ramp_frames``.

    Keyword Args:
        frame_counter: optional shared count: a :class:`SharedFrameCounter` (from
            :func:`make_frame_counter`; crosses process boundaries), or a one-element integer
            ``torch.Tensor`` (one process only); default: a per-env count.
        count_frames: add this env's stepped frames to the count (``False`` for an evaluation env
            that follows a shared counter).
        frame_multiplier: per-env mode only: global frames per frame this env steps (the number
            of ``MultiSyncCollector`` workers).
        frame_offset: added to the count (e.g. the frame count of a resumed run).
        columns: ``geom_friction`` columns to scale: 0 sliding, 1 torsional, 2 rolling.
        out_key: the observation entry with the scale read back from the model.
        model_getter: override how the MuJoCo models are found (``env -> list[MjModel]``).
    """

    def __init__(
        self,
        at_frames: int | None,
        friction_scale: float = 2.5,
        ramp_frames: int = 0,
        *,
        frame_counter: SharedFrameCounter | torch.Tensor | None = None,
        count_frames: bool = True,
        frame_multiplier: int = 1,
        frame_offset: int = 0,
        columns: Sequence[int] = (0, 1, 2),
        out_key: str = "friction_scale",
        model_getter: Callable[[EnvBase], list] | None = None,
    ):
        super().__init__(in_keys=[], out_keys=[out_key])
        check_scale("friction_scale", friction_scale)
        if ramp_frames < 0 or frame_multiplier < 1:
            raise ValueError("ramp_frames must be >= 0 and frame_multiplier >= 1")
        is_tensor = isinstance(frame_counter, torch.Tensor)
        if is_tensor and (frame_counter.numel() != 1 or frame_counter.is_floating_point()):
            raise ValueError("frame_counter must be a one-element integer tensor")
        self.at_frames = None if at_frames is None else int(at_frames)
        self.friction_scale = float(friction_scale)
        self.ramp_frames = int(ramp_frames)
        self.frame_counter = frame_counter
        self.count_frames = bool(count_frames)
        self.frame_multiplier = int(frame_multiplier)
        self.frame_offset = int(frame_offset)
        self.columns = list(columns)
        self.out_key = out_key
        self.model_getter = model_getter
        self.local_frames = 0  # frames this transform has stepped
        self._models: list | None = None  # live MjModels, resolved lazily from the parent env
        self._base: list[np.ndarray] | None = None
        self._applied: float | None = None

    # ---- frame count and schedule ------------------------------------------------------
    @property
    def frames(self) -> int:
        """The global frame count ``F`` the schedule is evaluated at."""
        counter = self.frame_counter
        if counter is None:
            return self.frame_offset + self.frame_multiplier * self.local_frames
        if isinstance(counter, torch.Tensor):
            return self.frame_offset + int(counter.item())
        return self.frame_offset + counter.value

    def _take_frames(self, n: int) -> int:
        """Count ``n`` stepped frames; return the global index ``F`` of the first of them."""
        counter = self.frame_counter
        if counter is None:
            first = self.frames
            self.local_frames += n
            return first
        self.local_frames += n
        if not self.count_frames:
            return self.frames
        if isinstance(counter, torch.Tensor):
            return self.frame_offset + int(counter.add_(n).item()) - n
        return self.frame_offset + counter.add(n) - n

    def current_scale(self) -> float:
        """The scale the schedule gives at the current count (what the next step would get)."""
        return self.scale_at(self.frames)

    def scale_at(self, frames: int) -> float:
        return friction_scale_at(frames, self.at_frames, self.friction_scale, self.ramp_frames)

    # ---- the MuJoCo models ---------------------------------------------------------------
    def _resolve(self) -> None:
        if self._models is not None:
            return
        parent = self.parent
        if parent is None:
            raise RuntimeError("FrictionShift must be part of a TransformedEnv")
        self._models = list((self.model_getter or mujoco_models)(parent))
        self._base = [np.array(m.geom_friction, copy=True) for m in self._models]
        self._applied = None

    def _set_friction(self, scale: float) -> None:
        self._resolve()
        if scale != self._applied:
            for model, base in zip(self._models, self._base):
                model.geom_friction[:, self.columns] = base[:, self.columns] * scale
            self._applied = scale

    def measured_scales(self) -> list[float]:
        """Per model: ``sum(geom_friction) / sum(original)`` over the scaled columns, read now."""
        self._resolve()
        out = []
        for model, base in zip(self._models, self._base):
            denom = float(base[:, self.columns].sum())
            now = float(np.asarray(model.geom_friction)[:, self.columns].sum())
            out.append(now / denom if denom else float("nan"))
        return out

    def _write(self, td: TensorDictBase) -> TensorDictBase:
        measured = torch.tensor(self.measured_scales(), dtype=torch.float32, device=td.device)
        td.set(self.out_key, measured.reshape(*td.batch_size, 1))
        return td

    # ---- Transform hooks -------------------------------------------------------------------
    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        # Runs on the action tensordict just before the base env steps: set this step's friction.
        first = self._take_frames(max(1, tensordict.batch_size.numel()))
        self._set_friction(self.scale_at(first))
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self._set_friction(self.current_scale())
        return self._write(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        observation_spec[self.out_key] = Unbounded(
            shape=(*observation_spec.shape, 1), dtype=torch.float32, device=observation_spec.device
        )
        return observation_spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict  # nothing to do outside an env (e.g. as a replay-buffer transform)

    # ---- copying: the shared counter stays shared; the models belong to the original env ----
    @staticmethod
    def _drop_models(state: dict) -> dict:
        state = dict(state)
        state["_models"] = state["_base"] = state["_applied"] = None
        return state

    def clone(self) -> "FrictionShift":
        new = super().clone()  # shallow: the counter (a shared handle) is shared by design
        new.__dict__.update(self._drop_models({}))
        return new

    def __getstate__(self):
        return self._drop_models(super().__getstate__())

    def __deepcopy__(self, memo):
        if self.frame_counter is not None:
            memo[id(self.frame_counter)] = self.frame_counter
        state = self.__getstate__()
        state["_container"] = state["_parent"] = None
        new = self.__class__.__new__(self.__class__)
        memo[id(self)] = new
        new.__dict__.update(copy.deepcopy(state, memo))
        return new

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(at_frames={self.at_frames}, friction_scale={self.friction_scale}, "
            f"ramp_frames={self.ramp_frames}, frames={self.frames}, "
            f"counter={'shared' if self.frame_counter is not None else 'per-env'})"
        )


def check_scale(name: str, value: float) -> float:
    """``value`` as a float if it is a finite positive multiplier, else a one-line ``ValueError``
    naming ``name``."""
    try:
        scale = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r}: must be a positive number") from None
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"{name}={value!r}: must be a positive finite number")
    return scale


def body_names(model) -> list[str]:
    """The named bodies of a ``mujoco.MjModel``, in body-id order (the world body included)."""
    return [model.body(i).name for i in range(model.nbody) if model.body(i).name]


class ModelScaler:
    """Set the global friction and one body's mass of live MuJoCo models to multiples of their
    nominal values.

    The nominal values are those the models hold when the scaler is built; every
    :meth:`set` writes ``nominal * scale``, so scales never compound and ``set(1.0, 1.0)``
    restores the nominal model exactly. Only ``body_mass`` changes with the mass: the body's
    inertia and the subtree masses MuJoCo derives at compile time stay nominal.

    Args:
        models: the live ``mujoco.MjModel`` objects (:func:`mujoco_models` of an env).

    Keyword Args:
        body (str): the body whose mass :meth:`set` scales. Defaults to ``"torso"``.
        columns (sequence of int): the ``geom_friction`` columns scaled, over every geom: 0 sliding,
            1 torsional, 2 rolling. Defaults to all three.
    """

    def __init__(self, models: Sequence, *, body: str = "torso", columns: Sequence[int] = (0, 1, 2)):
        self.models = list(models)
        if not self.models:
            raise ValueError("models: no MuJoCo model to scale")
        self.body = str(body)
        self.columns = list(columns)
        self.body_ids = []
        for model in self.models:
            body_id = _body_id(model, self.body)
            if body_id < 0:
                raise ValueError(f"body={self.body!r}: the model has no such body; its bodies are "
                                 + ", ".join(body_names(model)))
            if not model.body_mass[body_id] > 0:
                raise ValueError(f"body={self.body!r}: its nominal mass is 0, so it has no mass to scale")
            self.body_ids.append(body_id)
        self._friction = [np.array(m.geom_friction, copy=True) for m in self.models]
        self._mass = [float(m.body_mass[b]) for m, b in zip(self.models, self.body_ids)]

    @property
    def nominal_mass(self) -> list[float]:
        """The body's nominal mass in each model."""
        return list(self._mass)

    def set(self, friction_scale: float = 1.0, mass_scale: float = 1.0) -> None:
        """Write ``nominal * scale`` into every model's ``geom_friction`` (the chosen columns) and
        the body's ``body_mass``."""
        friction_scale = check_scale("friction_scale", friction_scale)
        mass_scale = check_scale("mass_scale", mass_scale)
        for model, body_id, friction, mass in zip(self.models, self.body_ids, self._friction, self._mass):
            model.geom_friction[:, self.columns] = friction[:, self.columns] * friction_scale
            model.body_mass[body_id] = mass * mass_scale

    def read_back(self) -> list[tuple[float, float]]:
        """Per model, the scales its live arrays hold now: ``sum(geom_friction) / sum(nominal)``
        over the scaled columns, and ``body_mass / nominal`` of the body."""
        out = []
        for model, body_id, friction, mass in zip(self.models, self.body_ids, self._friction, self._mass):
            nominal = float(friction[:, self.columns].sum())
            now = float(np.asarray(model.geom_friction)[:, self.columns].sum())
            out.append((now / nominal if nominal else math.nan, float(model.body_mass[body_id]) / mass))
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}(models={len(self.models)}, body={self.body!r}, columns={self.columns})"


def _body_id(model, name: str) -> int:
    import mujoco

    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))


def logged_scale(data: TensorDictBase, key: str = "friction_scale") -> float | None:
    """The friction scale of the last frame in ``data`` (averaged over leading batch dims, e.g.
    collector workers), or ``None`` when ``data`` has no such entry."""
    if key not in data.keys():
        return None
    value = data.get(key).float()
    if data.batch_dims:
        value = value[..., -1, :]
    return value.mean().item()


def add_friction_shift(env: EnvBase, shift_cfg: Mapping[str, Any] | None, **kwargs) -> EnvBase:
    """Append a :class:`FrictionShift` built from a config block to ``env``.

    ``shift_cfg`` holds ``at_frames`` (``None``: no shift), ``friction_scale`` and optionally
    ``ramp_frames``; ``kwargs`` are the keyword arguments of :class:`FrictionShift`
    (``frame_counter``, ``count_frames``, ``frame_multiplier``, ``frame_offset``, ...). A
    ``None``/empty ``shift_cfg`` returns ``env`` unchanged. A non-``TransformedEnv`` is wrapped.
    """
    if not shift_cfg:
        return env
    if not isinstance(env, TransformedEnv):
        env = TransformedEnv(env)
    env.append_transform(
        FrictionShift(
            shift_cfg.get("at_frames"),
            float(shift_cfg.get("friction_scale", 2.5)),
            int(shift_cfg.get("ramp_frames", 0) or 0),
            **kwargs,
        )
    )
    return env


def _make_shifted(env_fn: Callable[[], EnvBase], shift_cfg: Mapping[str, Any] | None, kwargs: dict) -> EnvBase:
    return add_friction_shift(env_fn(), shift_cfg, **kwargs)


def shifted_env_factory(env_fn: Callable[[], EnvBase], shift_cfg: Mapping[str, Any] | None, **kwargs):
    """A picklable zero-argument constructor: ``env_fn()`` with :func:`add_friction_shift` applied.

    For collector workers: ``env_fn`` must itself be picklable (e.g. a ``functools.partial`` of a
    module-level function), and a ``frame_counter`` in ``kwargs`` reaches every worker as the same
    shared memory.
    """
    return functools.partial(_make_shifted, env_fn, dict(shift_cfg) if shift_cfg else None, dict(kwargs))
