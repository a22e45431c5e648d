"""Replay buffer builder: ``TensorDictReplayBuffer`` over a lazy tensor or memmap storage."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import PrioritizedSampler, RandomSampler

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
    rb_cfg: Mapping[str, Any], *, run_dir: str | Path, device: str = "cpu"
) -> TensorDictReplayBuffer:
    """Build the configured buffer.

    ``storage=lazy_memmap`` keeps the data in memory-mapped files under
    ``<run_dir>/replay_buffer``; ``prioritized=true`` uses proportional prioritized sampling
    (``alpha``, ``beta``) and the losses' TD errors as priorities.
    """
    size = int(rb_cfg["size"])
    if rb_cfg["storage"] == "lazy_memmap":
        storage = LazyMemmapStorage(size, scratch_dir=str(Path(run_dir) / "replay_buffer"), device="cpu")
    else:
        storage = LazyTensorStorage(size, device=device)
    if rb_cfg["prioritized"]:
        sampler = PrioritizedSampler(size, alpha=float(rb_cfg["alpha"]), beta=float(rb_cfg["beta"]))
    else:
        sampler = RandomSampler()
    return TensorDictReplayBuffer(
        storage=storage,
        sampler=sampler,
        batch_size=int(rb_cfg["batch_size"]),
        prefetch=int(rb_cfg["prefetch"]) or None,
        priority_key="td_error",
    )
