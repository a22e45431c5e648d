"""Faults injected into short Pendulum runs: nothing is lost, nothing fails silently.

Each test injects one fault and checks what the user sees (one line, an exit status) and what is
kept on disk. docs/reliability.md lists them. The faults:

- a damaged checkpoint (a truncated or bit-flipped tensor file, a missing ``state.json``, a
  truncated config file, ``manifest.json`` or ``inventory.json``): skipped and kept, or refused;
- two runs into one run folder, and the lock file of a killed run;
- a collector worker killed with SIGKILL;
- group choices given with ``resume=``;
- a frame budget within the random warm-up;
- a run folder that cannot be created; leftovers of a save interrupted by a kill; a resume from an
  older checkpoint (duplicate logged steps); a NaN loss.

The fast tests build checkpoints from the recipe's own components without training; the command
line runs that train are marked slow.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from recipe_helpers import (
    CONF,
    TINY,
    TRAIN,
    collector_workers,
    compose,
    csv_scalar,
    env,
    run_train,
    train_in_process,
    train_module,
)
from torchrl.checkpoint import Checkpoint

from csac_recipe.checkpoint import (
    INVENTORY,
    CheckpointDamaged,
    check_checkpoint,
    find_checkpoint,
    load_run,
    make_checkpointer,
    read_run_state,
    remove_leftovers,
    resumed_run_config,
    set_run_folder,
)
from csac_recipe.collectors import CollectorWorkerError, _WatchedSharedMemScheme, _WatchedWorkers
from csac_recipe.config import ConfigError, validate
from csac_recipe.errors import StartupError
from csac_recipe.runs import LOCK_NAME, RunFolderInUse, RunFolderLock, refuse_earlier_checkpoints

CHOICES = {"env": "pendulum", "loss": "csac", "collector": "single", "replay_buffer": "tensor", "optim": "adam",
           "network": "mlp", "logger": "csv", "eval": "default", "checkpoint": "default"}
#: A new run's folder check, run as a Hydra callback (so that Hydra writes no .hydra/ into a refused folder).
CALLBACK = "+hydra.callbacks.run_folder._target_=csac_recipe.runs.RunFolderCallback"


# ---------------------------------------------------------------------------------------------
# Helpers


def _save_checkpoints(folder: Path, steps=(200, 400), *, choices=CHOICES, overrides=()) -> Path:
    """Checkpoints of the recipe's own components (TINY's networks, CSAC), one per step, as a
    run writes them: ``<folder>/checkpoints/checkpoint-<step>``."""
    from csac_recipe.envs import make_env
    from csac_recipe.losses import make_loss, make_optimizer
    from csac_recipe.models import make_actor_critic

    cfg = compose(*TINY, *overrides)
    plain = validate(cfg)
    env_ = make_env(plain["env"])
    actor, qvalue, _ = make_actor_critic(plain["network"], env_, stochastic=True)
    loss, target_updater = make_loss(plain["loss"], actor, qvalue, env_.action_spec_unbatched)
    env_.close()
    run_state = {"frames": 0, "updates": 0, "run_dir": str(folder), "eval_frame": 0, "last_eval_return": None}
    checkpointer = make_checkpointer(
        {"every_frames": 1, "keep_last": 10, "include_replay_buffer": False}, directory=folder / "checkpoints",
        loss=loss, optimizer=make_optimizer(plain["optim"], loss), target_updater=target_updater,
        run_state=run_state, config=OmegaConf.to_container(cfg, resolve=False), choices=choices,
    )
    for step in steps:
        with torch.no_grad():
            for p in loss.parameters():
                p.add_(0.01)
        run_state["frames"], run_state["updates"] = step, step // 2
        checkpointer.save(step)
    return folder / "checkpoints"


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    """A run folder with checkpoints at 200 and 400 frames (copied by each test that damages it)."""
    return _save_checkpoints(tmp_path_factory.mktemp("saved") / "run").parent


@pytest.fixture
def run(saved, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(saved, copy)
    return copy


def _ckpt(run: Path, step: int) -> Path:
    return run / "checkpoints" / f"checkpoint-{step:012d}"


def _largest_loss_tensor(ckpt: Path) -> Path:
    return max(ckpt.glob("components/*-loss/state/tensor_*.memmap"), key=lambda p: p.stat().st_size)


def _truncate(path: Path, size: int) -> None:
    with open(path, "r+b") as file:
        file.truncate(size)


def _halve(path: Path) -> None:
    _truncate(path, path.stat().st_size // 2)


def _flip_a_byte(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


#: name -> (damage done to a checkpoint, what the skip line must say)
DAMAGES = {
    "tensor_half": (lambda c: _halve(_largest_loss_tensor(c)),
                    r"components/0001-loss/state/tensor_\d+\.memmap has \d+ bytes, expected \d+"),
    "tensor_zero": (lambda c: _truncate(_largest_loss_tensor(c), 0),
                    r"components/0001-loss/state/tensor_\d+\.memmap has 0 bytes, expected \d+"),
    "tensor_bit_flip": (lambda c: _flip_a_byte(_largest_loss_tensor(c)),
                        r"tensor_\d+\.memmap does not match its recorded SHA-256"),
    "state_json_missing": (lambda c: next(c.glob("components/*-loss/state.json")).unlink(),
                           r"components/0001-loss/state\.json is missing"),
    "config_truncated": (lambda c: _halve(next(c.glob("components/*-config/value.json"))),
                         r"components/0000-config/value\.json has \d+ bytes, expected \d+"),
    "manifest_truncated": (lambda c: _halve(c / "manifest.json"),
                           r"manifest\.json is unreadable"),
    "manifest_missing": (lambda c: (c / "manifest.json").unlink(), r"manifest\.json is missing"),
    "inventory_missing": (lambda c: (c / INVENTORY).unlink(), r"inventory\.json is missing"),
}


def _tree_digest(folder: Path) -> dict[str, tuple[int, str]]:
    return {p.relative_to(folder).as_posix(): (p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _cli(run_dir: Path, *overrides: str, cwd=None, timeout: float = 300, extra_env=None):
    """The recipe's command line; returns the CompletedProcess (exit status not checked)."""
    cmd = [sys.executable, str(TRAIN), *overrides, f"hydra.run.dir={run_dir}"]
    return subprocess.run(cmd, cwd=cwd or run_dir.parent, env={**env(), **(extra_env or {})}, capture_output=True,
                          text=True, timeout=timeout)


def _lines(stream: str, prefix: str) -> list[str]:
    return [line for line in stream.splitlines() if line.startswith(prefix)]


def _one_error(proc) -> str:
    """The run's only ``error:`` line, which is its last line on stderr; no traceback."""
    errors = _lines(proc.stderr, "error: ")
    assert len(errors) == 1, proc.stderr[-3000:]
    assert [line for line in proc.stderr.splitlines() if line.strip()][-1] == errors[0]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    return errors[0]


def _start(run_dir: Path, *overrides: str) -> subprocess.Popen:
    """A long command-line run; returns once its first checkpoint is written."""
    cmd = [sys.executable, str(TRAIN), *TINY, "total_frames=10000000", "compile.enabled=false",
           "eval.every_frames=0", *overrides, f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen(cmd, cwd=run_dir.parent, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 240
    while not list((run_dir / "checkpoints").glob("checkpoint-*")):
        if proc.poll() is not None or time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
            raise AssertionError(f"the run never checkpointed:\n{proc.communicate()[1][-3000:]}")
        time.sleep(0.5)
    return proc


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()


# ---------------------------------------------------------------------------------------------
# 1, 4. Damaged checkpoints


def test_every_checkpoint_records_the_size_and_sha256_of_each_of_its_files(run):
    ckpt = _ckpt(run, 400)
    manifest = Checkpoint.manifest(ckpt)
    assert manifest["metadata"]["inventory"] == INVENTORY and manifest["metadata"]["choices"] == CHOICES
    files = OmegaConf.to_container(OmegaConf.load(ckpt / INVENTORY))["files"]
    on_disk = {k: v for k, v in _tree_digest(ckpt).items() if k != INVENTORY}
    assert {k: (v["size"], v["sha256"]) for k, v in files.items()} == on_disk
    assert "manifest.json" in files and any(k.startswith("components/0001-loss/state/tensor_") for k in files)
    assert check_checkpoint(ckpt) is None
    assert not [p for p in (run / "checkpoints").iterdir() if p.name.startswith(".")]  # no staged leftovers


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_resume_skips_the_damaged_newest_checkpoint_naming_what_is_wrong(run, damage):
    do, says = DAMAGES[damage]
    do(_ckpt(run, 400))
    before = _tree_digest(_ckpt(run, 400))
    point = find_checkpoint(run / "checkpoints")
    assert point.path == _ckpt(run, 200)
    ((path, problem),) = point.damaged
    assert path == _ckpt(run, 400) and re.search(says, problem), problem
    assert _tree_digest(_ckpt(run, 400)) == before  # verified without loading: nothing re-extended
    # ... and the same damage, given by path, is refused in one line naming the intact one.
    with pytest.raises(CheckpointDamaged) as info:
        find_checkpoint(_ckpt(run, 400))
    message = str(info.value)
    assert "\n" not in message and re.search(says, message), message
    assert message.startswith(f"checkpoint {_ckpt(run, 400)} is damaged: ")
    assert message.endswith(f"the newest intact checkpoint next to it is {_ckpt(run, 200)}")
    assert _tree_digest(_ckpt(run, 400)) == before


def test_restoring_a_damaged_checkpoint_is_refused_before_anything_is_loaded(run):
    """The checkpointer verifies too: loading a truncated tensor file would extend it with zeros."""
    ckpt = _ckpt(run, 400)
    tensor = _largest_loss_tensor(ckpt)
    _halve(tensor)
    size = tensor.stat().st_size
    state = {"frames": 0}
    checkpointer = make_checkpointer({"every_frames": 1, "keep_last": 2, "include_replay_buffer": False},
                                     directory=run / "checkpoints", loss=torch.nn.Linear(1, 1), optimizer=None,
                                     target_updater=None, run_state=state, config={}, resume_path=ckpt)
    with pytest.raises(CheckpointDamaged, match="tensor_.*has .* bytes, expected"):
        checkpointer.restore()
    assert tensor.stat().st_size == size and state == {"frames": 0}
    with pytest.raises(CheckpointDamaged):
        load_run(ckpt)


def test_a_folder_without_an_intact_checkpoint_is_refused_in_one_line(run):
    for step in (200, 400):
        _truncate(_largest_loss_tensor(_ckpt(run, step)), 0)
    with pytest.raises(CheckpointDamaged) as info:
        find_checkpoint(run / "checkpoints")
    message = str(info.value)
    assert message.startswith(f"no intact checkpoint in {run / 'checkpoints'}: checkpoint-000000000400: ")
    assert "; checkpoint-000000000200: " in message and "\n" not in message


def test_skipped_checkpoints_are_kept_out_of_the_rotation_and_never_written_over(run):
    """keep_last=1, the newest checkpoint damaged: the resumed run's saves must neither delete the
    intact checkpoint for the damaged one nor write over the damaged one."""
    _truncate(_largest_loss_tensor(_ckpt(run, 400)), 0)
    damaged = _tree_digest(_ckpt(run, 400))
    point = find_checkpoint(run / "checkpoints")
    (line,) = point.set_aside()
    assert line.startswith(f"warning: skipped damaged checkpoint {_ckpt(run, 400)}: components/0001-loss/state/")
    assert " has 0 bytes, expected " in line, line
    assert line.endswith("; kept as checkpoint-000000000400.damaged, resuming from checkpoint-000000000200")
    kept = run / "checkpoints" / "checkpoint-000000000400.damaged"
    assert _tree_digest(kept) == damaged
    checkpointer = make_checkpointer({"every_frames": 100, "keep_last": 1, "include_replay_buffer": False},
                                     directory=run / "checkpoints", loss=torch.nn.Linear(1, 1), optimizer=None,
                                     target_updater=None, run_state={}, config={}, resume_path=point.path)
    checkpointer.save(300, force=True)
    assert find_checkpoint(run / "checkpoints").path == _ckpt(run, 300)  # the newest is intact
    checkpointer.save(400)
    assert check_checkpoint(_ckpt(run, 400)) is None and _tree_digest(kept) == damaged
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "checkpoint-000000000400", "checkpoint-000000000400.damaged"]


def test_resuming_an_older_checkpoint_sets_the_newer_ones_aside(run):
    point = find_checkpoint(_ckpt(run, 200))
    assert point.superseded == [_ckpt(run, 400)] and not point.damaged
    (line,) = point.set_aside()
    assert line == ("warning: checkpoint-000000000400 is newer than the resumed checkpoint-000000000200: "
                    "kept as checkpoint-000000000400.superseded, out of the rotation")
    assert check_checkpoint(run / "checkpoints" / "checkpoint-000000000400.superseded") is None


def test_leftovers_of_an_interrupted_save_are_removed_with_one_line(run):
    folder = run / "checkpoints"
    staged = folder / f".checkpoint-000000000600.stage-{'a' * 32}"
    shutil.copytree(_ckpt(run, 400), staged)
    deleting = folder / f".checkpoint-000000000200.delete-{'b' * 32}"
    (deleting / "components").mkdir(parents=True)
    (lines,) = [remove_leftovers(folder)]
    (line,) = lines
    assert line.startswith(f"note: removed 2 leftover(s) of an interrupted save from {folder} (")
    assert staged.name in line and deleting.name in line
    assert not staged.exists() and not deleting.exists()
    assert check_checkpoint(_ckpt(run, 400)) is None and remove_leftovers(folder) == []


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("damage", ["tensor_half", "manifest_truncated"])
def test_command_line_resumes_from_the_newest_intact_checkpoint_and_refuses_a_damaged_one(tmp_path, damage):
    run = tmp_path / "run"
    assert run_train(run, *TINY).returncode == 0
    do, says = DAMAGES[damage]
    do(_ckpt(run, 400))
    damaged = _tree_digest(_ckpt(run, 400))

    refused = _cli(tmp_path / "refused", f"resume={_ckpt(run, 400)}", "total_frames=600")
    assert refused.returncode == 2
    line = _one_error(refused)
    assert line.startswith(f"error: checkpoint {_ckpt(run, 400)} is damaged: ") and re.search(says, line), line
    assert not (tmp_path / "refused").exists() and _tree_digest(_ckpt(run, 400)) == damaged

    resumed = _cli(tmp_path / "resumed", f"resume={run / 'checkpoints'}", "total_frames=600")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    (warning,) = _lines(resumed.stderr, "warning: ")
    assert warning.startswith(f"warning: skipped damaged checkpoint {_ckpt(run, 400)}: ") and re.search(says, warning)
    assert f"Resumed from {_ckpt(run, 200)} at step 200" in resumed.stdout
    assert "finished: 600 frames, 500 updates" in resumed.stdout
    assert _tree_digest(run / "checkpoints" / "checkpoint-000000000400.damaged") == damaged
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [  # keep_last=2: 400 and 600 written
        "checkpoint-000000000400", "checkpoint-000000000400.damaged", "checkpoint-000000000600"]
    assert check_checkpoint(_ckpt(run, 400)) is None
    assert read_run_state(run / "checkpoints")["frames"] == 600
    assert [s for s, _ in csv_scalar(run, "train/updates")] == [100, 200, 300, 400, 500, 600]


def test_a_fork_points_its_checkpoint_at_its_own_run_folder_and_the_checkpoint_stays_intact(run, tmp_path):
    fork = tmp_path / "fork"
    single = tmp_path / "shared" / _ckpt(run, 400).name  # one checkpoint, outside a checkpoints/ folder
    shutil.copytree(_ckpt(run, 400), single)
    set_run_folder(single, fork)
    assert check_checkpoint(single) is None
    assert read_run_state(single)["run_dir"] == str(fork)
    # In a checkpoints/ folder, the run folder is the one that holds it, whatever it records.
    set_run_folder(_ckpt(run, 400), fork)
    assert check_checkpoint(_ckpt(run, 400)) is None and read_run_state(_ckpt(run, 400))["run_dir"] == str(run)


# ---------------------------------------------------------------------------------------------
# 2. One live run per run folder


def _hold_lock(folder: Path) -> subprocess.Popen:
    code = ("import sys, time; from csac_recipe.runs import RunFolderLock; "
            f"RunFolderLock({str(folder)!r}).acquire(); print('held', flush=True); time.sleep(600)")
    proc = subprocess.Popen([sys.executable, "-c", code], env=env(), stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_run_folder_lock_refuses_a_second_run_and_a_dead_runs_lock_file_does_not(tmp_path):
    other = _hold_lock(tmp_path)
    try:
        with pytest.raises(RunFolderInUse) as info:
            RunFolderLock(tmp_path).acquire()
        message = str(info.value)
        assert message.startswith(f"run folder {tmp_path} is in use by another run (PID {other.pid}, since ")
        assert "\n" not in message
    finally:
        other.kill()
        other.wait()
    assert str(other.pid) in (tmp_path / LOCK_NAME).read_text()  # the killed run's lock file is still there
    lock = RunFolderLock(tmp_path).acquire()
    assert f'"pid": {os.getpid()}' in (tmp_path / LOCK_NAME).read_text()
    lock.release()
    assert not (tmp_path / LOCK_NAME).exists()


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_second_run_into_a_live_run_folder_is_refused_and_a_killed_run_resumes(tmp_path):
    run = tmp_path / "run"
    first = _start(run)
    try:
        overrides = (run / ".hydra" / "overrides.yaml").read_text()
        second = _cli(run, *TINY, "seed=1", CALLBACK)
        assert second.returncode == 2
        assert _one_error(second) == (f"error: run folder {run} is in use by another run (PID {first.pid}, since "
                                      + re.search(r"since ([^)]*)\)", second.stderr).group(1)
                                      + "): wait for it to end, or choose another hydra.run.dir")
        assert (run / ".hydra" / "overrides.yaml").read_text() == overrides  # the first run's Hydra files
        resumed = _cli(tmp_path / "resume", f"resume={run / 'checkpoints'}", "total_frames=10000000")
        assert resumed.returncode == 2 and f"(PID {first.pid}" in _one_error(resumed)
        assert first.poll() is None  # still running, untouched
    finally:
        first.send_signal(signal.SIGKILL)  # a dead run: its lock file stays behind
        first.communicate()
    assert str(first.pid) in (run / LOCK_NAME).read_text()
    frames = read_run_state(run / "checkpoints")["frames"]
    # what a kill in the middle of a save leaves behind
    staged = run / "checkpoints" / f".checkpoint-{frames + 100:012d}.stage-{'c' * 32}"
    shutil.copytree(_ckpt(run, frames), staged)
    resumed = _cli(run, f"resume={run / 'checkpoints'}", f"total_frames={frames + 200}")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"finished: {frames + 200} frames" in resumed.stdout
    (note,) = _lines(resumed.stderr, "note: ")  # (the kill may have left one of its own)
    assert re.match(r"note: removed \d leftover\(s\) of an interrupted save", note) and staged.name in note
    assert not staged.exists() and not (run / LOCK_NAME).exists()


# ---------------------------------------------------------------------------------------------
# 3. A dead collector worker


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("collector", ["multi_sync", "multi_async"])
def test_a_killed_collector_worker_stops_the_run_naming_it_after_a_checkpoint(tmp_path, collector):
    run = tmp_path / "run"
    proc = _start(run, f"collector={collector}", "checkpoint.every_frames=200")
    try:
        workers = collector_workers(proc.pid)
        assert len(workers) == 2, workers
        os.kill(workers[-1], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        _kill(proc)
    assert proc.returncode == 1, stderr[-3000:]
    # Named by the recipe's own check, not after TorchRL's wait for the dead worker's acknowledgment
    # ran out (which logs this warning first).
    assert "did not acknowledge" not in stdout + stderr, stdout[-3000:]
    line = _one_error(subprocess.CompletedProcess(proc.args, proc.returncode, "", stderr))
    assert re.fullmatch(rf"error: collector={collector}: worker [01] of 2 died \(killed by SIGKILL\)", line), line
    state = read_run_state(run / "checkpoints")  # the learner's state when the worker died
    assert state["frames"] >= 200 and state["updates"] > 0
    resumed = _cli(run, f"resume={run / 'checkpoints'}", f"total_frames={state['frames'] + 200}")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"finished: {state['frames'] + 200} frames" in resumed.stdout


def _workers(*signals):
    """Real worker processes: worker i gets ``signals[i]`` (None: left running), and is reaped."""
    import multiprocessing

    procs = [multiprocessing.get_context("fork").Process(target=time.sleep, args=(60,)) for _ in signals]
    for proc in procs:
        proc.start()
    for proc, sig in zip(procs, signals):
        if sig is not None:
            os.kill(proc.pid, sig)
            proc.join(10)
    return procs


class _FailingBatchLoop:
    """Stands for a TorchRL multi-process collector during whose batch loop the last worker is
    SIGKILLed, and which then raises ``error``."""

    def __init__(self, procs, error):
        self.procs, self.error = procs, error

    def iterator(self):
        os.kill(self.procs[-1].pid, signal.SIGKILL)
        self.procs[-1].join(10)
        raise self.error
        yield


class _Collector(_WatchedWorkers, _FailingBatchLoop):
    kind = "multi_sync"


WORKER_1_KILLED = r"^collector=multi_sync: worker 1 of 2 died \(killed by SIGKILL\)$"


def test_the_dead_worker_is_named_by_its_own_signal_not_by_the_sigterm_torchrl_sends_the_others():
    procs = _workers(signal.SIGTERM, signal.SIGKILL)  # TorchRL terminates the survivor of a SIGKILL
    with pytest.raises(CollectorWorkerError, match=WORKER_1_KILLED):
        _Collector(procs, None).check_workers()


@pytest.mark.parametrize("error", [
    RuntimeError("At least one process failed: worker 1 (exit code -9). Check for more infos in the log."),
    # TorchRL closes a worker it has terminated after 0.1 s; on a loaded machine it is still exiting
    ValueError("Cannot close a process while it is still running. You should first call join() or terminate()."),
], ids=["dead_worker_found", "survivor_still_exiting"])
def test_torchrls_error_after_a_worker_died_becomes_the_line_naming_that_worker(error):
    procs = _workers(None, None)
    try:
        with pytest.raises(CollectorWorkerError, match=WORKER_1_KILLED):
            next(iter(_Collector(procs, error).iterator()))
    finally:
        procs[0].kill()
        procs[0].join(10)


def _waiting_scheme(check_workers):
    """A weight-sync scheme with one update that worker 0 has not acknowledged yet."""
    import multiprocessing

    scheme = _WatchedSharedMemScheme(atomic=True)
    scheme._pending_acks, scheme._ack_queues = {0: 1}, {0: multiprocessing.get_context("spawn").Queue()}
    scheme.check_workers = check_workers
    return scheme


def test_a_worker_that_dies_while_the_learner_waits_for_its_acknowledgment_is_named_without_waiting_it_out():
    calls = []

    def check_workers():
        calls.append(None)
        if len(calls) == 2:  # alive at the first check, dead at the next
            raise CollectorWorkerError("collector=multi_async: worker 0 of 2 died (killed by SIGKILL)")

    scheme = _waiting_scheme(check_workers)
    # (TorchRL's own wait would give up on the silent worker after 60 s, with a warning, and return.)
    with pytest.raises(CollectorWorkerError, match="worker 0 of 2 died"):
        scheme._wait_for_unacknowledged_workers()
    assert scheme._pending_acks == {0: 1}


def test_the_wait_for_an_acknowledgment_returns_once_the_live_worker_answers():
    scheme = _waiting_scheme(lambda: None)
    scheme._ack_queues[0].put("updated")
    scheme._wait_for_unacknowledged_workers()
    assert scheme._pending_acks == {}
    assert scheme.__getstate__()["check_workers"] is None  # what the workers get checks nothing


# ---------------------------------------------------------------------------------------------
# 5. Group choices with resume=


def test_group_choices_with_resume_apply_when_they_are_the_checkpoints_and_switch_or_are_refused(run):
    ckpt = _ckpt(run, 400)
    given = [*TINY, f"resume={ckpt}", "total_frames=600"]
    cfg, choices = resumed_run_config(compose(*given), ckpt, given, CONF)  # the original command line
    assert validate(cfg)["env"]["task"] == "Pendulum" and choices == CHOICES
    switched = [f"resume={ckpt}", "eval=none", "logger=tensorboard", "total_frames=600"]
    cfg, choices = resumed_run_config(compose(*switched), ckpt, switched, CONF)
    plain = validate(cfg)
    assert plain["eval"]["every_frames"] == 0 and plain["logger"]["backend"] == "tensorboard"
    assert plain["env"]["task"] == "Pendulum" and plain["network"]["hidden_sizes"] == [16, 16]
    assert choices == {**CHOICES, "eval": "none", "logger": "tensorboard"}
    refused = [f"resume={ckpt}", "env=hopper", "loss=sac"]
    with pytest.raises(ConfigError) as info:
        resumed_run_config(compose(*refused), ckpt, refused, CONF)
    assert str(info.value) == (
        "env=hopper (the checkpoint's is pendulum), loss=sac (the checkpoint's is csac): a resumed run takes "
        "env, loss, network, optim, replay_buffer from its checkpoint; drop the choice or start a new run "
        "(it may switch collector, eval, logger, checkpoint; key=value overrides apply to any group)")


def test_group_choices_of_a_checkpoint_that_does_not_record_them_are_inferred(tmp_path):
    _save_checkpoints(tmp_path / "old", steps=(400,), choices=None)  # as an older recipe wrote them
    ckpt = _ckpt(tmp_path / "old", 400)
    assert "choices" not in Checkpoint.manifest(ckpt)["metadata"]
    given = [f"resume={ckpt}", "env=pendulum", "loss=csac", "eval=none"]
    cfg, _ = resumed_run_config(compose(*given), ckpt, given, CONF)
    assert validate(cfg)["eval"]["every_frames"] == 0
    with pytest.raises(ConfigError, match=r"^env=halfcheetah \(the checkpoint's is pendulum\)"):
        resumed_run_config(compose(f"resume={ckpt}", "env=halfcheetah"), ckpt, ["env=halfcheetah"], CONF)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_command_line_resumes_with_its_original_command_line_and_switched_groups(tmp_path):
    run = tmp_path / "run"
    assert run_train(run, *TINY).returncode == 0
    # the original command line, its evaluation switched off and its logger switched
    original = [o for o in TINY if not o.startswith("eval.")]
    resumed = _cli(run, *original, f"resume={run / 'checkpoints'}", "total_frames=600", "eval=none",
                   "logger=tensorboard")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "finished: 600 frames, 500 updates" in resumed.stdout
    assert list(run.glob("tb/*/events.out.tfevents.*"))
    manifest = Checkpoint.manifest(_ckpt(run, 600))
    assert manifest["metadata"]["choices"] == {**CHOICES, "eval": "none", "logger": "tensorboard"}
    assert Checkpoint.read_component(_ckpt(run, 600), "config")["eval"]["every_frames"] == 0
    refused = _cli(tmp_path / "other", "env=hopper", f"resume={run / 'checkpoints'}", "total_frames=800")
    assert refused.returncode == 2
    line = _one_error(refused)
    assert line.startswith("error: env=hopper (the checkpoint's is pendulum): a resumed run takes env, loss, "), line
    assert not (tmp_path / "other").exists()


# ---------------------------------------------------------------------------------------------
# 6. A frame budget within the random warm-up


@pytest.mark.parametrize("total", [100, 200])
def test_a_budget_within_the_random_warm_up_is_refused(total):
    with pytest.raises(ConfigError) as info:
        validate(compose(*TINY, f"total_frames={total}"))
    assert str(info.value) == (f"total_frames={total} is not allowed: expected more than "
                               "collector.init_random_frames=200 (the run would end within its random warm-up, "
                               "before a trained policy acts)")
    validate(compose(*TINY, "total_frames=201"))


def test_a_resumed_budget_at_or_below_the_checkpoints_frames_is_refused():
    with pytest.raises(ConfigError) as info:
        validate(compose(*TINY, "total_frames=400"), resumed_frames=400)
    assert str(info.value) == ("total_frames=400 is not allowed: expected more than the 400 frames the resumed "
                               "checkpoint has collected (collector.init_random_frames=200): raise total_frames to "
                               "continue the run")
    with pytest.raises(ConfigError, match=r"collector.init_random_frames=200, the resumed checkpoint has 100 \("):
        validate(compose(*TINY, "total_frames=150"), resumed_frames=100)
    validate(compose(*TINY, "total_frames=401"), resumed_frames=400)


def test_command_line_refuses_a_budget_within_the_warm_up_and_leaves_no_run_folder(tmp_path):
    run = tmp_path / "outputs" / "run"
    proc = _cli(run, *TINY, "total_frames=200", cwd=tmp_path)
    assert proc.returncode == 2
    assert _one_error(proc).startswith("error: total_frames=200 is not allowed: expected more than "
                                       "collector.init_random_frames=200")
    assert "updates" not in proc.stdout and not (tmp_path / "outputs").exists()


# ---------------------------------------------------------------------------------------------
# 7. One line per error


def test_a_run_folder_that_cannot_be_created_is_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    proc = _cli(tmp_path / "file" / "run", *TINY, cwd=tmp_path)
    assert proc.returncode == 1
    assert _one_error(proc) == f"error: Not a directory: {tmp_path / 'file' / 'run'}"


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_checkpoint_that_cannot_be_written_stops_the_run_in_one_line(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoints").write_text("")  # in the way of the checkpoints folder
    proc = _cli(run, *TINY)
    assert proc.returncode == 1
    assert _one_error(proc) == (f"error: could not write the checkpoint at 200 frames to {run / 'checkpoints'}: "
                                f"File exists: {run / 'checkpoints'}; no earlier checkpoint")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_second_signal_interrupts_at_once_in_one_line(tmp_path):
    proc = _start(tmp_path / "run", "collector.frames_per_batch=2000")  # rounds of 2000 updates
    try:
        proc.send_signal(signal.SIGINT)  # stop after this round...
        time.sleep(1)
        proc.send_signal(signal.SIGINT)  # ... no, now
        _, stderr = proc.communicate(timeout=120)
    finally:
        _kill(proc)
    assert proc.returncode == 130
    line = _one_error(subprocess.CompletedProcess(proc.args, proc.returncode, "", stderr))
    assert line == "error: interrupted by a second signal: nothing was saved since the last checkpoint"


def test_the_debug_switch_prints_the_traceback_above_the_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    debug = _cli(tmp_path / "file" / "run", *TINY, cwd=tmp_path, extra_env={"TORCHRL_CSAC_DEBUG": "1"})
    assert debug.returncode == 1 and "Traceback (most recent call last)" in debug.stderr
    assert debug.stderr.strip().splitlines()[-1] == f"error: Not a directory: {tmp_path / 'file' / 'run'}"


def test_a_new_run_into_a_finished_runs_folder_is_refused_before_hydra_writes_into_it(run):
    overrides = run / ".hydra" / "overrides.yaml"
    overrides.parent.mkdir()
    overrides.write_text("- the first run's overrides\n")
    proc = _cli(run, *TINY, CALLBACK)
    assert proc.returncode == 2
    assert _one_error(proc) == (
        f"error: run folder {run} already holds the checkpoints of an earlier run (newest: checkpoint-000000000400): "
        f"continue it with resume={run / 'checkpoints'}, or choose another hydra.run.dir")
    assert overrides.read_text() == "- the first run's overrides\n"
    with pytest.raises(StartupError, match=r"already holds the checkpoints of an earlier run"):
        refuse_earlier_checkpoints(run)  # what the run itself checks, without the callback


# ---------------------------------------------------------------------------------------------
# 8. Resumed logs, NaN losses


def test_a_resumed_run_purges_the_logged_steps_after_its_checkpoint(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from csac_recipe.loggers import make_logger

    for backend in ("tensorboard", "csv"):
        cfg = {"backend": backend, "subdir": backend, "exp_name": "x", "every_frames": 100}
        logger = make_logger(cfg, run_dir=tmp_path)
        for step in range(100, 700, 100):  # the first run, checkpointed at 400, logged up to 600
            logger.log_scalar("train/updates", float(step), step=step)
        if backend == "tensorboard":
            logger.experiment.close()
            time.sleep(1.1)  # the resumed run's events file gets another name
        logger = make_logger(cfg, run_dir=tmp_path, resumed_at=400)
        for step in (500, 600):
            logger.log_scalar("train/updates", -float(step), step=step)
        if backend == "tensorboard":
            logger.experiment.close()
    acc = EventAccumulator(str(tmp_path / "tensorboard" / "x"))
    acc.Reload()
    assert [(e.step, e.value) for e in acc.Scalars("train/updates")] == [
        (100, 100.0), (200, 200.0), (300, 300.0), (400, 400.0), (500, -500.0), (600, -600.0)]
    scalars = tmp_path / "csv" / "x" / "scalars" / "train"
    assert (scalars / "updates.csv").read_text().splitlines() == [
        "100,100.0", "200,200.0", "300,300.0", "400,400.0", "500,-500.0", "600,-600.0"]
    assert (scalars / "updates.csv.superseded").read_text().splitlines() == ["500,500.0", "600,600.0"]


def test_the_nan_message_names_the_first_poisoned_update():
    from tensordict import TensorDict

    outs = [TensorDict({"loss_qvalue": torch.tensor(v)}, []) for v in (1.0, float("nan"), float("inf"))]
    assert train_module().first_non_finite(outs, 500, first_update=301) == "loss_qvalue=nan at frame 500 (update 302)"


@pytest.mark.timeout(300)
def test_a_nan_run_names_the_first_poisoned_update(tmp_path):
    with pytest.raises(train_module().NonFiniteLoss) as info:
        train_in_process(tmp_path / "run", *TINY, "total_frames=600", "debug.nan_at_frame=500")
    # 300 updates up to frame 400; the round at frame 500 is poisoned from its first update on
    assert "at frame 500 (update 301)" in str(info.value), str(info.value)
