"""Helpers for the recipe tests: tiny training runs of ``recipes/train.py``, in this process
(``train_in_process``) or through the real command line in a subprocess (``run_train``)."""
from __future__ import annotations

import importlib.util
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
    """Run the recipe's command line; return the CompletedProcess (stdout and stderr as text)."""
    cmd = [sys.executable, str(TRAIN), *overrides, f"hydra.run.dir={run_dir}"]
    proc = subprocess.run(
        cmd, cwd=cwd or run_dir.parent, env=env(), capture_output=True, text=True, timeout=timeout
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    return proc


def collector_workers(pid: int) -> list[int]:
    """The PIDs of a run's collector worker processes (the spawned children of process ``pid``)."""
    out = subprocess.run(["pgrep", "-P", str(pid), "-f", "spawn_main"], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def load_script(path: str | Path):
    """A script of the repository (``recipes/evaluate.py``, ``study/analysis/<name>.py``) as a module."""
    name = Path(path).stem
    spec = importlib.util.spec_from_file_location(name, ROOT / path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # where a dataclass of the script looks its module up
    spec.loader.exec_module(module)
    return module


def train_module():
    """``recipes/train.py`` as a module, imported once from its file (``recipes`` is no package)."""
    if "train" not in sys.modules:
        spec = importlib.util.spec_from_file_location("train", TRAIN)
        module = importlib.util.module_from_spec(spec)
        sys.modules["train"] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules["train"]
            raise
    return sys.modules["train"]


def train_in_process(run_dir: Path, *overrides: str) -> dict:
    """Train as the command line ``recipes/train.py OVERRIDES hydra.run.dir=RUN_DIR`` does, in this
    process: the config composed with Hydra's compose API, validated, then the recipe's ``train``.
    Returns ``train``'s summary; ``train``'s exceptions propagate (the command line turns them into
    one line and exit status 1). What only the command line does (Hydra's run folder files, the
    start-up checks, ``resume=``) goes through ``run_train``."""
    import torch
    from omegaconf import OmegaConf

    from csac_recipe.config import validate

    cfg = compose(*overrides)
    assert not cfg.resume, "resume= is the command line's: use run_train"
    plain = validate(cfg)
    Path(run_dir).mkdir(parents=True, exist_ok=True)  # Hydra creates the run folder
    threads = torch.get_num_threads()  # train() applies the recipe's `threads`: keep this process's
    try:
        # saved with the checkpoints as the command line saves it: as composed, unresolved
        return train_module().train(plain, run_dir=str(run_dir), saved_cfg=OmegaConf.to_container(cfg, resolve=False))
    finally:
        torch.set_num_threads(threads)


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
    from hydra import compose as _compose
    from hydra import initialize_config_dir

    from csac_recipe.config import register

    register()
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return _compose("config", overrides=list(overrides), return_hydra_config=return_hydra)
