"""Signals mean what they say: a signal to the whole process group stops a multi-process run
(130/143, after a checkpoint), and a signal during set-up is an interruption, not a second signal."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from recipe_helpers import TINY, TRAIN, env
from test_reliability import _kill, _one_error, _start

from csac_recipe.checkpoint import read_run_state


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_set_up_is_an_interruption_and_leaves_no_run_folder(tmp_path, sig):
    run = tmp_path / "outputs" / "run"
    cmd = [sys.executable, str(TRAIN), *TINY, "total_frames=100000", f"hydra.run.dir={run}"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (run / ".hydra" / "config.yaml").exists():  # Hydra has started the run: it is setting up
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()[1][-3000:]
            time.sleep(0.01)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
    finally:
        _kill(proc)
    assert proc.returncode == 128 + sig, stderr[-3000:]
    line = _one_error(subprocess.CompletedProcess(cmd, proc.returncode, "", stderr))
    assert line.startswith(f"error: interrupted by {sig.name}: nothing was saved"), line
    assert not list((run / "checkpoints").glob("checkpoint-*")) if run.exists() else True
    assert not (tmp_path / "outputs").exists(), sorted(p.name for p in run.rglob("*"))


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_the_process_group_stops_a_multi_process_run_after_a_checkpoint(tmp_path, sig):
    run = tmp_path / "run"
    proc = _start(run, "collector=multi_sync", "checkpoint.every_frames=200")
    try:
        os.killpg(proc.pid, sig)  # what Ctrl-C in a terminal and a scheduler's scancel do
        _, stderr = proc.communicate(timeout=180)
    finally:
        _kill(proc)
    assert proc.returncode == 128 + sig, stderr[-3000:]
    assert "died" not in stderr, stderr[-3000:]
    state = read_run_state(run / "checkpoints")
    assert state["frames"] >= 200
    resumed = subprocess.run([sys.executable, str(TRAIN), f"resume={run / 'checkpoints'}",
                              f"total_frames={state['frames'] + 200}", f"hydra.run.dir={run}"],
                             cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert Path(run).is_dir()
