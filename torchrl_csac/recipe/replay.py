"""Replay buffer builder: ``TensorDictReplayBuffer`` over a lazy tensor or memmap storage."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import PrioritizedSampler, RandomSampler

from torchrl_csac.samplers import EmphasizeRecentSampler
from torchrl_csac.transforms import NStepTransform

__all__ = ["STORAGES", "prioritized_available", "make_replay_buffer"]

STORAGES = ("lazy_tensor", "lazy_memmap")


def prioritized_available() -> bool:
    """Whether TorchRL's C++ extension (segment trees for prioritized sampling) loads."""
    try:
        from torchrl._torchrl import SumSegmentTreeFp32  # noqa: F401
    except Exception:  # ImportError, or an undefined-symbol OSError/RuntimeError
        return False
    return True


def make_replay_buffer(
    rb_cfg: Mapping[str, Any], *, run_dir: str | Path, device: str = "cpu", updates_per_phase: int = 1,
    n_steps: int = 1, gamma: float = 0.99,
) -> TensorDictReplayBuffer:
    """Build the configured buffer.

    ``storage=lazy_memmap`` keeps the data in memory-mapped files under
    ``<run_dir>/replay_buffer``; ``prioritized=true`` uses proportional prioritized sampling
    (``alpha``, ``beta``) and the losses' TD errors as priorities; ``emphasize_recent=true`` uses
    :class:`~torchrl_csac.samplers.EmphasizeRecentSampler` (``recent_eta``, ``recent_min``) over
    the ``updates_per_phase`` updates that follow each collected batch. ``n_steps > 1`` stores
    n-step transitions (:class:`~torchrl_csac.transforms.NStepTransform`, discount ``gamma``).
    """
    size = int(rb_cfg["size"])
    if rb_cfg["storage"] == "lazy_memmap":
        storage = LazyMemmapStorage(size, scratch_dir=str(Path(run_dir) / "replay_buffer"), device="cpu")
    else:
        storage = LazyTensorStorage(size, device=device)
    if rb_cfg["prioritized"]:
        sampler = PrioritizedSampler(size, alpha=float(rb_cfg["alpha"]), beta=float(rb_cfg["beta"]))
    elif rb_cfg.get("emphasize_recent"):
        sampler = EmphasizeRecentSampler(updates_per_phase, eta=float(rb_cfg["recent_eta"]),
                                         min_recent=int(rb_cfg["recent_min"]))
    else:
        sampler = RandomSampler()
    buffer = TensorDictReplayBuffer(
        storage=storage,
        sampler=sampler,
        batch_size=int(rb_cfg["batch_size"]),
        prefetch=int(rb_cfg["prefetch"]) or None,
        priority_key="td_error",
    )
    if n_steps > 1:
        buffer.append_transform(NStepTransform(n_steps, gamma))
    return buffer
