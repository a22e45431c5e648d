"""Helpers for the recipe tests: run ``recipes/train.py`` in a subprocess with tiny budgets."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "recipes" / "train.py"
CONF = ROOT / "conf"

#: A Pendulum run of a few seconds: 200 random frames, then 200 updates.
TINY = [
    "env=pendulum",
    "total_frames=400",
    "collector.init_random_frames=200",
    "collector.frames_per_batch=100",
    "network.hidden_sizes=[16,16]",
    "replay_buffer.size=10000",
    "replay_buffer.batch_size=32",
    "eval.every_frames=200",
    "eval.episodes=1",
    "logger=csv",
    "logger.every_frames=100",
    "checkpoint.every_frames=200",
    "progress_bar=false",
]


def env() -> dict:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(ROOT), e.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return e


def run_train(run_dir: Path, *overrides: str, timeout: float = 240, check: bool = True, cwd=None):
    """Run the recipe; return the CompletedProcess (stdout and stderr as text)."""
    cmd = [sys.executable, str(TRAIN), *overrides, f"hydra.run.dir={run_dir}"]
    proc = subprocess.run(
        cmd, cwd=cwd or run_dir.parent, env=env(), capture_output=True, text=True, timeout=timeout
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    return proc


def csv_scalar(run_dir: Path, name: str) -> list[tuple[int, float]]:
    """Rows (step, value) of one CSV-logged scalar, e.g. ``eval/return``."""
    (path,) = run_dir.glob(f"csv/*/scalars/{name}.csv")
    rows = []
    for line in path.read_text().splitlines():
        step, value = line.split(",")
        rows.append((int(step), float(value)))
    return rows


def compose(*overrides: str, return_hydra: bool = False):
    """Compose the recipe config with Hydra's compose API (no run, no env built); with
    ``return_hydra``, the ``hydra`` node (launcher, sweeper) is kept."""
    from hydra import compose as _compose, initialize_config_dir

    with initialize_config_dir(str(CONF), version_base="1.3"):
        return _compose("config", overrides=list(overrides), return_hydra_config=return_hydra)
