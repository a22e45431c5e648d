"""Scaling out: the Ray collector on a local Ray instance (loopback), Hydra launcher sweeps
(joblib, submitit's local executor, Ray), and runs that stop on a dead or hung Ray worker.

The runs go through the command line in a subprocess (the Ray workers are processes of the run,
killed or stopped by the tests), and are marked slow. The benchmark queue runner's test runs a
stand-in for the recipe (it only sleeps) and is fast."""
from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from recipe_helpers import ROOT, TINY, TRAIN, compose, csv_scalar, env, run_train

from csac_recipe.checkpoint import read_run_state, resolve_checkpoint_path


def _missing(module: str) -> bool:
    return importlib.util.find_spec(module) is None


needs_ray = pytest.mark.skipif(_missing("ray"), reason="Ray is not installed: pip install -e '.[scale]'")


def _needs_plugin(module: str):
    return pytest.mark.skipif(_missing(module), reason=f"{module} is not installed: pip install -e '.[scale]'")


def _descendants(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of every process below ``pid``, read from /proc."""
    parent, cmdline = {}, {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            parent[int(entry.name)] = int(stat[stat.rindex(")") + 2:].split()[1])
            cmdline[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError):
            continue
    found, frontier = [], [pid]
    while frontier:
        current = frontier.pop()
        for child, ppid in parent.items():
            if ppid == current:
                found.append((child, cmdline.get(child, "")))
                frontier.append(child)
    return found


def _ray_workers(pid: int) -> list[int]:
    return sorted(p for p, cmd in _descendants(pid) if cmd.startswith("ray::Collector"))


def _start_long_ray_run(run: Path, *overrides: str) -> subprocess.Popen:
    """A Ray-collector recipe run far longer than the test; returns once it is learning."""
    cmd = [sys.executable, str(TRAIN), *TINY, "collector=ray", "total_frames=10000000", "compile.enabled=false",
           "checkpoint.every_frames=0", "eval.every_frames=0", *overrides, f"hydra.run.dir={run}"]
    proc = subprocess.Popen(cmd, cwd=run.parent, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 180
    while not list(run.glob("csv/*/scalars/train/updates.csv")):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"the run never started learning:\n{proc.communicate()[1][-3000:]}")
        time.sleep(1)
    return proc


def _error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.startswith("error: ")]
    assert lines, stderr[-3000:]
    return lines[-1]


@needs_ray
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_ray_collector_recipe_trains_on_two_local_workers(tmp_path):
    run = tmp_path / "run"
    proc = run_train(run, *TINY, "collector=ray", "collector.num_workers=2", timeout=280)
    assert "finished: 400 frames" in proc.stdout, proc.stdout
    assert csv_scalar(run, "train/updates")[-1][1] > 0
    assert csv_scalar(run, "eval/return")


def _state_saved_at_the_failure(run: Path) -> dict:
    """The learner's state when the run stopped (``resume=`` continues from it); the long run was
    stopped by the failure, long before its end."""
    state = read_run_state(resolve_checkpoint_path(run / "checkpoints"))
    assert 100 <= state["frames"] < 10000000  # the first batch was logged before the failure
    return state


@needs_ray
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_killed_ray_worker_stops_the_run_with_one_line_and_a_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = _start_long_ray_run(run)
    try:
        workers = _ray_workers(proc.pid)
        assert len(workers) == 2, _descendants(proc.pid)
        os.kill(workers[0], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)  # a run that waits on the dead worker fails here
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
    assert proc.returncode == 1, stderr[-3000:]
    line = _error_line(stderr)
    assert "collector=ray: worker" in line and "of 2 died" in line, line
    state = _state_saved_at_the_failure(run)
    assert state["frames"] >= 200 and state["updates"] > 0  # learning had started


@needs_ray
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_hung_ray_worker_stops_the_run_naming_the_timeout_with_a_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = _start_long_ray_run(run, "collector.ray.timeout_s=10")
    stopped = []
    try:
        workers = _ray_workers(proc.pid)
        assert len(workers) == 2, _descendants(proc.pid)
        os.kill(workers[1], signal.SIGSTOP)  # alive but silent: a hang, not a crash
        stopped.append(workers[1])
        _, stderr = proc.communicate(timeout=120)  # a run that waits on the hung worker fails here
    finally:
        for pid in stopped:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
    assert proc.returncode == 1, stderr[-3000:]
    line = _error_line(stderr)
    assert "collector=ray:" in line and "collector.ray.timeout_s=10 s" in line, line
    _state_saved_at_the_failure(run)


def _sweep(tmp_path, *overrides: str, timeout: float = 380) -> tuple[subprocess.CompletedProcess, list[Path]]:
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(TRAIN), "-m", *TINY, *overrides, f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))
    return proc, jobs


@_needs_plugin("hydra_plugins.hydra_joblib_launcher")
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_joblib_sweep_runs_two_jobs_and_the_results_tool_reads_the_folder(tmp_path):
    proc, jobs = _sweep(tmp_path, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "logger=tensorboard",
                        "seed=0,1")
    assert len(jobs) == 2, jobs
    for job in jobs:  # each job folder holds its config, logs and checkpoints
        assert (job / ".hydra" / "config.yaml").exists() and list(job.glob("tb/*/events.*"))
        assert read_run_state(resolve_checkpoint_path(job / "checkpoints"))["frames"] == 400
    out = tmp_path / "results"
    subprocess.run([sys.executable, str(ROOT / "recipes" / "results.py"), str(tmp_path / "sweep"),
                    "--out", str(out), "--last-k", "1"], check=True, env=env(), capture_output=True, timeout=300)
    table = (out / "results.md").read_text()
    assert "| Pendulum-v1 | csac | 2 |" in table, table


@_needs_plugin("hydra_plugins.hydra_submitit_launcher")
def test_submitit_slurm_launcher_config_composes():
    cfg = compose("hydra/launcher=submitit_slurm", "hydra.launcher.partition=gpu", "hydra.launcher.timeout_min=600",
                  return_hydra=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.partition == "gpu" and launcher.timeout_min == 600


@_needs_plugin("hydra_plugins.hydra_submitit_launcher")
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_submitit_local_executor_runs_a_job(tmp_path):
    proc, jobs = _sweep(tmp_path, "hydra/launcher=submitit_local", "seed=3")
    (job,) = jobs
    assert job.name.endswith("seed3")
    assert read_run_state(resolve_checkpoint_path(job / "checkpoints"))["frames"] == 400


@needs_ray
@_needs_plugin("hydra_plugins.hydra_ray_launcher")
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_ray_launcher_sweep_runs_two_jobs(tmp_path):
    proc, jobs = _sweep(tmp_path, "hydra/launcher=ray", "seed=0,1")
    assert len(jobs) == 2, jobs
    for job in jobs:
        assert read_run_state(resolve_checkpoint_path(job / "checkpoints"))["frames"] == 400


@needs_ray
@pytest.mark.slow  # starts a local Ray instance: 30 s to minutes on a busy 2-core machine
@pytest.mark.timeout(300)
def test_ray_worker_that_cannot_build_its_env_fails_with_the_cause():
    """The env is built on the worker (a remote node may lack a package the trainer has): its
    exception comes back as the one-line cause."""
    from torch import nn

    from csac_recipe.distributed import CollectorWorkerError, make_ray_collector

    def broken_env():  # defined here, so that it is pickled by value to the worker
        raise RuntimeError("no MuJoCo on this node")

    cfg = compose("collector=ray", "collector.num_workers=1")
    collector_cfg = {**cfg.collector, "ray": dict(cfg.collector.ray)}
    expected = r"^collector=ray: a worker failed to start: RuntimeError: no MuJoCo on this node$"
    with pytest.raises(CollectorWorkerError, match=expected):
        make_ray_collector(collector_cfg, broken_env, nn.Linear(3, 1), total_frames=100, init_random_frames=0,
                           device="cpu")
