"""A full disk is an error, not a crash: checkpoints, the memory-mapped replay buffer and the
loggers fail in one line naming the folder, and the learner is checkpointed where there is room.

The full disks are small tmpfs mounts (root only; skipped where they cannot be mounted). Tensors are
written through mmap, so a write past the end of a full disk is a SIGBUS that kills the process:
the cases that could crash run in a subprocess.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch
from recipe_helpers import TINY, TRAIN, env
from test_reliability import _one_error

from csac_recipe.checkpoint import CheckpointNotWritten, check_checkpoint, make_checkpointer


@pytest.fixture
def small_disk(tmp_path):
    """Mount a tmpfs of the given size at a path; unmounted at the end."""
    mounted = []

    def mount(path: Path, size: str) -> Path:
        path.mkdir(parents=True, exist_ok=True)
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                              capture_output=True, text=True)
        if proc.returncode:
            pytest.skip(f"cannot mount a tmpfs here (needs root): {proc.stderr.strip()}")
        mounted.append(path)
        return path

    yield mount
    for path in reversed(mounted):
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _fill(folder: Path, leave: int = 16 * 1024) -> None:
    """Fill the file system of ``folder`` up to ``leave`` free bytes."""
    import shutil

    free = shutil.disk_usage(folder).free - leave
    with open(folder / "filler", "wb") as file:
        file.write(b"\0" * max(free, 0))


def test_a_checkpoint_that_does_not_fit_is_refused_before_writing_and_the_previous_one_is_kept(small_disk, tmp_path):
    folder = small_disk(tmp_path / "disk", "4m")
    net = torch.nn.Linear(64, 64)
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": False},
                                     directory=folder / "checkpoints", loss=net, optimizer=None,
                                     target_updater=None, run_state={"frames": 100}, config={})
    first = checkpointer.save(100, force=True)
    _fill(folder)
    with pytest.raises(CheckpointNotWritten) as info:
        checkpointer.save(200, force=True)
    message = str(info.value)
    assert message.startswith(f"could not write the checkpoint at 200 frames to {folder / 'checkpoints'}: "
                              "No space left on device (it needs about ")
    assert message.endswith(f"; kept: {first}") and "\n" not in message
    assert check_checkpoint(first) is None
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == [first.name]  # no staged leftover


def test_a_failed_checkpoint_write_names_the_folder_and_keeps_the_previous_one(tmp_path, monkeypatch):
    """An ENOSPC the space check did not foresee (another process filled the disk meanwhile)."""
    import errno

    import csac_recipe.checkpoint as ckpt_module

    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": False},
                                     directory=tmp_path / "checkpoints", loss=torch.nn.Linear(4, 4), optimizer=None,
                                     target_updater=None, run_state={"frames": 100}, config={})
    first = checkpointer.save(100, force=True)

    def full(root):
        raise OSError(errno.ENOSPC, "No space left on device", str(root / "inventory.json"))

    monkeypatch.setattr(ckpt_module, "write_inventory", full)
    with pytest.raises(CheckpointNotWritten) as info:
        checkpointer.save(200, force=True)
    assert "No space left on device: " in str(info.value) and str(info.value).endswith(f"; kept: {first}")
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == [first.name]
    assert check_checkpoint(first) is None


def test_a_memmap_replay_buffer_that_does_not_fit_fails_in_one_line_not_with_sigbus(small_disk, tmp_path):
    folder = small_disk(tmp_path / "disk", "1m")
    code = textwrap.dedent(f"""
        import torch
        from tensordict import TensorDict
        from csac_recipe.replay import make_replay_buffer, ReplayBufferNoSpace
        cfg = dict(storage="lazy_memmap", size=200000, prioritized=False, emphasize_recent=False, batch_size=32,
                   prefetch=0, alpha=0.6, beta=0.4, recent_eta=0.996, recent_min=5000)
        buffer = make_replay_buffer(cfg, run_dir={str(folder)!r})
        try:
            buffer.extend(TensorDict(observation=torch.randn(10, 3), action=torch.randn(10, 1), batch_size=[10]))
        except ReplayBufferNoSpace as err:
            print("refused:", err)
    """)
    proc = subprocess.run([sys.executable, "-c", code], env=env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-3000:]}"  # -7 is the SIGBUS
    (line,) = [x for x in proc.stdout.splitlines() if x.startswith("refused: ")]
    assert line.startswith(f"refused: replay buffer: No space left on device: {folder}/replay_buffer")
    assert "replay_buffer.size=200000" in line


@pytest.mark.parametrize("backend, subdir, size", [("csv", "csv", "4k"), ("tensorboard", "tb", "4k")])
def test_a_logger_on_a_full_disk_stops_the_run_in_one_line_after_checkpointing_the_learner(small_disk, tmp_path,
                                                                                          backend, subdir, size):
    run = tmp_path / "run"
    small_disk(run / subdir, size)  # a page: the first file fills it
    proc = subprocess.run([sys.executable, str(TRAIN), *TINY, f"logger={backend}", "logger.every_frames=100",
                           "total_frames=2000", f"hydra.run.dir={run}"], cwd=tmp_path, env=env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    line = _one_error(proc)
    assert line.startswith(f"error: logger={backend}: could not write to {run / subdir}/"), line
    assert "No space left on device" in line
    saved = sorted((run / "checkpoints").glob("checkpoint-*"))
    assert saved and check_checkpoint(saved[-1]) is None  # the learner, where there was room


def test_a_run_whose_checkpoint_disk_is_full_stops_in_one_line_and_leaves_no_stage(small_disk, tmp_path):
    run = tmp_path / "run"
    small_disk(run / "checkpoints", "64k")
    proc = subprocess.run([sys.executable, str(TRAIN), *TINY, f"hydra.run.dir={run}"], cwd=tmp_path, env=env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    assert _one_error(proc).startswith(f"error: could not write the checkpoint at 200 frames to {run / 'checkpoints'}: "
                                       "No space left on device (it needs about ")
    assert list((run / "checkpoints").iterdir()) == []
