"""Replay buffer builder: ``TensorDictReplayBuffer`` over a lazy tensor or memmap storage."""
from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tensordict import TensorDict
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import PrioritizedSampler, RandomSampler

from csac_recipe.errors import RecipeError
from torchrl_csac.samplers import EmphasizeRecentSampler
from torchrl_csac.transforms import NStepTransform

__all__ = ["STORAGES", "DataOnlyReplayBuffer", "ReplayBufferNoSpace", "ReservedMemmapStorage", "prioritized_available",
           "make_replay_buffer"]

STORAGES = ("lazy_tensor", "lazy_memmap")


def prioritized_available() -> bool:
    """Whether TorchRL's C++ extension (segment trees for prioritized sampling) loads."""
    try:
        from torchrl._torchrl import SumSegmentTreeFp32  # noqa: F401
    except Exception:  # ImportError, or an undefined-symbol OSError/RuntimeError
        return False
    return True


class ReplayBufferNoSpace(RecipeError):
    """The memory-mapped replay buffer's files do not fit on their disk."""


class ReservedMemmapStorage(LazyMemmapStorage):
    """TorchRL's ``LazyMemmapStorage`` that reserves the disk space of its files
    (``os.posix_fallocate``) as it creates them. TorchRL creates them sparse and writes through
    ``mmap``, so a disk that fills up during training kills the process with SIGBUS; reserved,
    a buffer that does not fit fails at once, in one line naming its folder."""

    def _init_standard(self, data) -> None:
        super()._init_standard(data)
        files = sorted({str(t.filename) for t in self._storage.values(include_nested=True, leaves_only=True)
                        if getattr(t, "filename", None)})
        needed = sum(os.path.getsize(f) for f in files)
        for name in files:
            fd = os.open(name, os.O_RDWR)
            try:
                os.posix_fallocate(fd, 0, os.path.getsize(name))
            except OSError as err:
                raise ReplayBufferNoSpace(
                    f"replay buffer: {err.strerror or err}: {self.scratch_dir} needs {needed / 2**20:.1f} MiB for "
                    f"replay_buffer.size={self.max_size} ({_free_mib(self.scratch_dir)} MiB free): lower "
                    "replay_buffer.size, free space there, or use replay_buffer=tensor (in memory)"
                ) from None
            finally:
                os.close(fd)


def _free_mib(folder) -> str:
    import shutil

    try:
        return f"{shutil.disk_usage(folder).free / 2**20:.1f}"
    except OSError:
        return "?"


class DataOnlyReplayBuffer(TensorDictReplayBuffer):
    """TorchRL's ``TensorDictReplayBuffer`` whose saves hold no pickle.

    TorchRL pickles the prefetch queue (``prefetch.pkl``) into every dump, even an empty one, and
    loading a pickle runs whatever code it names: a checkpoint holding one is refused
    (:func:`csac_recipe.checkpoint.refuse_code`). Here the queue is saved as JSON
    (``prefetch.json``) and its batches as memory-mapped tensordicts (``prefetch/<i>``), read back
    with pickle disabled."""

    def _dump_prefetch_state(self, path: Path, prefetch_state: dict[str, Any] | None) -> None:
        state = dict(prefetch_state or {})
        queue = list(state.pop("queue", None) or ())
        entries = []
        for i, item in enumerate(queue):
            data, info = item if isinstance(item, tuple) and len(item) == 2 else (item, None)
            saved = {"data": data}
            if info is not None:
                saved["info"] = TensorDict(dict(info), batch_size=[])
            TensorDict(saved, batch_size=[]).memmap(Path(path) / "prefetch" / f"{i:04d}")
            entries.append({"info": info is not None})
        with open(Path(path) / "prefetch.json", "w", encoding="utf-8") as file:
            json.dump({**state, "entries": entries}, file)

    def _load_prefetch_state(self, path: Path) -> dict[str, Any] | None:
        saved = Path(path) / "prefetch.json"
        if not saved.exists():
            return None
        with open(saved, encoding="utf-8") as file:
            state = json.load(file)
        if "version" not in state:  # saved without a prefetch state
            return None
        queue = []
        for i, entry in enumerate(state.pop("entries", [])):
            loaded = TensorDict.load_memmap(Path(path) / "prefetch" / f"{i:04d}", allow_pickle=False)
            data = loaded["data"].clone()  # out of the checkpoint's files, which the rotation deletes
            queue.append((data, dict(loaded["info"].clone().items())) if entry.get("info") else data)
        return {**state, "queue": tuple(queue)}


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
        storage = ReservedMemmapStorage(size, scratch_dir=str(Path(run_dir) / "replay_buffer"), device="cpu")
    else:
        storage = LazyTensorStorage(size, device=device)
    if rb_cfg["prioritized"]:
        sampler = PrioritizedSampler(size, alpha=float(rb_cfg["alpha"]), beta=float(rb_cfg["beta"]))
    elif rb_cfg.get("emphasize_recent"):
        sampler = EmphasizeRecentSampler(updates_per_phase, eta=float(rb_cfg["recent_eta"]),
                                         min_recent=int(rb_cfg["recent_min"]))
    else:
        sampler = RandomSampler()
    buffer = DataOnlyReplayBuffer(
        storage=storage,
        sampler=sampler,
        batch_size=int(rb_cfg["batch_size"]),
        prefetch=int(rb_cfg["prefetch"]) or None,
        priority_key="td_error",
    )
    if n_steps > 1:
        buffer.append_transform(NStepTransform(n_steps, gamma))
    return buffer
