"""Nothing runs from data: a checkpoint (state dicts, replay buffer) that holds a pickle is refused
before anything of it is loaded, and the payload never runs.

Each crafted checkpoint is what an attacker who can edit a shared run folder makes: a non-tensor
entry whose pickle runs code when loaded, with ``inventory.json`` rewritten to match, so that the
SHA-256 check passes. The payload creates a marker file; the tests check that it never appears.
"""
from __future__ import annotations

import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tensordict
import torch
from recipe_helpers import TINY, TRAIN, compose, env
from tensordict import NonTensorData, TensorDict
from test_reliability import _ckpt, _one_error, _save_checkpoints

from csac_recipe.checkpoint import (
    INVENTORY,
    CheckpointRefused,
    DataOnlyStateDictAdapter,
    check_checkpoint,
    find_checkpoint,
    load_run,
    make_checkpointer,
    write_inventory,
)
from csac_recipe.config import validate
from csac_recipe.replay import make_replay_buffer


class Payload:
    """Unpickling it creates ``marker``: the code an attacker would run."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _plant_non_tensor_entry(folder: Path, marker: Path) -> None:
    """Add a pickled non-tensor entry to the saved tensordict in ``folder`` (as tensordict saves one)."""
    saved = tensordict.load(folder).clone()  # read before the files are rewritten
    saved["planted"] = NonTensorData(Payload(marker))
    staged = folder.with_name(folder.name + ".planted")
    tensordict.save(saved, staged)
    shutil.copytree(staged, folder, dirs_exist_ok=True)  # the folder's other files stay
    shutil.rmtree(staged)


def _rewrite_inventory(ckpt: Path) -> None:
    """What an attacker does after editing a checkpoint: record the edited files' SHA-256."""
    (ckpt / INVENTORY).unlink()
    write_inventory(ckpt)
    assert check_checkpoint(ckpt) is None or "is not data" in check_checkpoint(ckpt)


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    return _save_checkpoints(tmp_path_factory.mktemp("saved") / "run").parent


@pytest.fixture
def run(saved, tmp_path) -> Path:
    shutil.copytree(saved, tmp_path / "run")
    return tmp_path / "run"


@pytest.fixture
def marker(tmp_path) -> Path:
    return tmp_path / "payload-ran"


def _crafted_state(run: Path, marker: Path) -> Path:
    ckpt = _ckpt(run, 400)
    _plant_non_tensor_entry(ckpt / "components" / "0001-loss" / "state", marker)
    _rewrite_inventory(ckpt)
    assert not marker.exists()
    return ckpt


def test_a_state_dict_holding_a_pickle_is_refused_naming_the_file_and_the_payload_never_runs(run, marker):
    ckpt = _crafted_state(run, marker)
    with pytest.raises(CheckpointRefused) as info:
        find_checkpoint(ckpt)
    message = str(info.value)
    assert message.startswith(f"checkpoint {ckpt} holds components/0001-loss/state/planted/")
    assert "other.pickle" in message and "\n" not in message
    with pytest.raises(CheckpointRefused):  # a checkpoints/ folder whose newest one holds it: refused, not skipped
        find_checkpoint(run / "checkpoints")
    with pytest.raises(CheckpointRefused):
        load_run(ckpt)
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": False},
                                     directory=run / "checkpoints", loss=torch.nn.Linear(1, 1), optimizer=None,
                                     target_updater=None, run_state={}, config={}, resume_path=ckpt)
    with pytest.raises(CheckpointRefused):
        checkpointer.restore()
    assert "is not data" in check_checkpoint(ckpt)
    assert not marker.exists()


def test_the_state_dict_reader_itself_refuses_a_pickle(run, marker):
    """Past the file check (a second line of defence): tensordict reads with allow_pickle=False."""
    component = run / "checkpoints" / "checkpoint-000000000400" / "components" / "0001-loss"
    _plant_non_tensor_entry(component / "state", marker)
    with pytest.raises(RuntimeError, match="(?i)pickle"):
        DataOnlyStateDictAdapter().load(torch.nn.Linear(1, 1), component, map_location=None,
                                        tensor_load_kwargs={}, args=(), kwargs={})
    assert not marker.exists()


def _buffer_run(folder: Path, *, prefetch: int = 0) -> Path:
    """A checkpoint holding a replay buffer with a few transitions (and, with ``prefetch``, a
    queue of batches drawn ahead)."""
    plain = validate(compose(*TINY, f"replay_buffer.prefetch={prefetch}"))
    buffer = make_replay_buffer(plain["replay_buffer"], run_dir=folder)
    buffer.extend(TensorDict({"observation": torch.randn(64, 3), "action": torch.randn(64, 1)}, [64]))
    if prefetch:
        buffer.sample()
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": True},
                                     directory=folder / "checkpoints", loss=torch.nn.Linear(1, 1), optimizer=None,
                                     target_updater=None, run_state={"frames": 64}, config={},
                                     replay_buffer=buffer)
    return checkpointer.save(64, force=True)


def test_a_replay_buffer_is_saved_without_pickle_and_restored(tmp_path):
    ckpt = _buffer_run(tmp_path / "run", prefetch=2)
    files = [p.relative_to(ckpt).as_posix() for p in ckpt.rglob("*") if p.is_file()]
    assert any(f.startswith("components/0003-replay_buffer/prefetch/") for f in files), files
    assert all(f.endswith((".json", ".memmap")) for f in files), files
    plain = validate(compose(*TINY, "replay_buffer.prefetch=2"))
    restored = make_replay_buffer(plain["replay_buffer"], run_dir=tmp_path / "restored")
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": True},
                                     directory=tmp_path / "run" / "checkpoints", loss=torch.nn.Linear(1, 1),
                                     optimizer=None, target_updater=None, run_state={}, config={},
                                     replay_buffer=restored, resume_path=ckpt)
    assert checkpointer.restore()
    assert len(restored) == 64 and restored.sample().batch_size == torch.Size([32])


@pytest.mark.parametrize("craft", ["non_tensor_entry_in_storage", "torchrls_prefetch_pickle"])
def test_a_replay_buffer_holding_a_pickle_is_refused_and_the_payload_never_runs(tmp_path, marker, craft):
    ckpt = _buffer_run(tmp_path / "run")
    component = ckpt / "components" / "0003-replay_buffer"
    if craft == "non_tensor_entry_in_storage":
        _plant_non_tensor_entry(component / "storage", marker)
        planted = "components/0003-replay_buffer/storage/planted/"
    else:  # what TorchRL's own buffer writes, with a payload instead of the queue
        (component / "prefetch.pkl").write_bytes(pickle.dumps(Payload(marker)))
        planted = "components/0003-replay_buffer/prefetch.pkl"
    _rewrite_inventory(ckpt)
    with pytest.raises(CheckpointRefused, match=f"^checkpoint {ckpt} holds {planted}"):
        find_checkpoint(tmp_path / "run" / "checkpoints")
    plain = validate(compose(*TINY))
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": True},
                                     directory=tmp_path / "run" / "checkpoints", loss=torch.nn.Linear(1, 1),
                                     optimizer=None, target_updater=None, run_state={}, config={},
                                     replay_buffer=make_replay_buffer(plain["replay_buffer"], run_dir=tmp_path),
                                     resume_path=ckpt)
    with pytest.raises(CheckpointRefused):
        checkpointer.restore()
    assert not marker.exists()


def test_a_symbolic_link_in_a_checkpoint_is_refused(run, tmp_path):
    ckpt = _ckpt(run, 400)
    (tmp_path / "outside.json").write_text("{}")
    (next(ckpt.glob("components/*-run_state")) / "elsewhere.json").symlink_to(tmp_path / "outside.json")
    with pytest.raises(CheckpointRefused, match="elsewhere.json"):
        find_checkpoint(ckpt)


def test_command_line_refuses_to_resume_a_checkpoint_holding_a_pickle(run, marker, tmp_path):
    ckpt = _crafted_state(run, marker)
    proc = subprocess.run([sys.executable, str(TRAIN), f"resume={ckpt}", "total_frames=600",
                           f"hydra.run.dir={tmp_path / 'resumed'}"], cwd=tmp_path, env=env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert _one_error(proc).startswith(f"error: checkpoint {ckpt} holds components/0001-loss/state/planted/")
    assert not marker.exists() and not (tmp_path / "resumed").exists()
