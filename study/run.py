"""Train the runs of result sets: each run is its set's experiment preset plus the run's overrides.

    python study/run.py main                      # every run of set main, 2 at a time, into runs/study/
    python study/run.py tune --stop-at 17:45      # stop every run at 17:45 (after a checkpoint)
    python study/run.py tune                      # started again: resumes the unfinished runs
    python study/run.py main --dry-run            # print the commands only
    python study/run.py --all --check             # compose every run, compare with its recorded config

A set is ``study/conf/experiment/<set>.yaml`` (``# @package _global_``: every protocol value the
set's runs share) and ``study/conf/runs/<set>.yaml`` (each run's name and overrides: its group
choices, its seed and every other value it ran with). A run trains as

    python recipes/train.py hydra.searchpath=[file://study/conf] +experiment=<set> <overrides> \
        hydra.run.dir=<runs>/<name>

and gets a ``DONE`` marker when it finishes; a finished run is skipped, one with checkpoints but no
marker resumes from its newest (``resume=``), so the runner can be stopped and started again. Give
such runs ``checkpoint.include_replay_buffer=true`` so that a resumed run samples from the data it had.
Two more kinds of entry: ``{plain: [args]}`` runs ``benchmarks/plain_sac.py``, and ``{fork: <run>,
at_frames: N, overrides: [...]}`` copies a finished run's folder with its checkpoint at N frames and
trains on from there (a fresh replay buffer: checkpoints hold none). ``--check`` composes each run
without training and compares it with the config its folder recorded (``sets.RAW_COMMIT``).
"""
from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

import yaml

STUDY = Path(__file__).resolve().parent
ROOT = STUDY.parent
CONF = STUDY / "conf"
TRAIN = ROOT / "recipes" / "train.py"
PLAIN = ROOT / "benchmarks" / "plain_sac.py"
sys.path.insert(0, str(STUDY))

from sets import RAW_COMMIT  # noqa: E402


def set_names() -> list[str]:
    return sorted(p.stem for p in (CONF / "runs").glob("*.yaml"))


def runs_of(name: str) -> dict[str, object]:
    return yaml.safe_load((CONF / "runs" / f"{name}.yaml").read_text())


def train_command(set_name: str, overrides: list[str], run_dir: Path) -> list[str]:
    return [sys.executable, str(TRAIN), f"hydra.searchpath=[file://{CONF}]", f"+experiment={set_name}",
            *overrides, f"hydra.run.dir={run_dir}"]


def _call(cmd: list[str], log: Path, stop_at: float | None) -> bool:
    """Run ``cmd`` (output appended to ``log``); at ``stop_at`` send it SIGTERM, so that it stops
    after a checkpoint. True when it finished with status 0 before that."""
    with open(log, "a") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
        try:
            proc.wait(timeout=None if stop_at is None else max(stop_at - time.time(), 1))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=300)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            return False
    return proc.returncode == 0


def _fork(entry: dict, run_dir: Path, runs_dir: Path, log: Path, stop_at) -> bool:
    """A copy of a finished run's folder, trained on from its checkpoint at ``at_frames``."""
    from csac_recipe.checkpoint import set_run_folder

    source = runs_dir / entry["fork"]
    checkpoint = Path("checkpoints") / f"checkpoint-{entry['at_frames']:012d}"
    if not (source / "DONE").exists() or not (source / checkpoint).is_dir():
        log.write_text(f"{run_dir.name}: needs the finished run {source} with {checkpoint}\n")
        return False
    shutil.rmtree(run_dir, ignore_errors=True)
    (run_dir / "checkpoints").mkdir(parents=True)
    for part in (".hydra", "tb"):  # the source's config and curves: the fork's start at 0
        shutil.copytree(source / part, run_dir / part)
    shutil.copytree(source / checkpoint, run_dir / checkpoint)
    set_run_folder(str(run_dir / checkpoint), str(run_dir))  # the checkpoint's run folder is the fork's
    cmd = [sys.executable, str(TRAIN), f"resume={run_dir / checkpoint}", *entry["overrides"],
           "progress_bar=false", f"hydra.run.dir={run_dir}", "hydra.output_subdir=.hydra_resume"]
    if not _call(cmd, log, stop_at):
        return False
    # The results tool labels a run by .hydra/config.yaml: the config the fork trained with.
    from omegaconf import OmegaConf
    from torchrl.checkpoint import Checkpoint

    from csac_recipe.checkpoint import resolve_checkpoint_path

    config = Checkpoint.read_component(resolve_checkpoint_path(run_dir / "checkpoints"), "config")
    OmegaConf.save(OmegaConf.create(config), run_dir / ".hydra" / "config.yaml")
    return True


def run_one(set_name: str, name: str, entry, runs_dir: Path, stop_at: float | None, dry_run: bool) -> str:
    run_dir = runs_dir / name
    if (run_dir / "DONE").exists():
        return f"{name}: finished"
    log = runs_dir / f"{name}.log"
    if isinstance(entry, dict) and "plain" in entry:
        cmd = [sys.executable, str(PLAIN), *entry["plain"], "--out", str(run_dir)]
    elif isinstance(entry, dict) and "fork" in entry:
        if dry_run:
            return f"{name}: fork of {entry['fork']} at {entry['at_frames']} frames, {' '.join(entry['overrides'])}"
        ok = _fork(entry, run_dir, runs_dir, log, stop_at)
        if ok:
            (run_dir / "DONE").touch()
        return f"{name}: {'finished' if ok else 'stopped or failed, see ' + str(log)}"
    elif any((run_dir / "checkpoints").glob("checkpoint-*")):  # an unfinished run: continue it
        cmd = [sys.executable, str(TRAIN), f"resume={run_dir / 'checkpoints'}", "progress_bar=false",
               f"hydra.run.dir={run_dir}.resumed"]
    else:
        overrides = entry["overrides"] if isinstance(entry, dict) else entry
        cmd = train_command(set_name, overrides, run_dir)
    if dry_run:
        return " ".join(cmd)
    if "resume=" not in " ".join(cmd):
        shutil.rmtree(run_dir, ignore_errors=True)
    ok = _call(cmd, log, stop_at)
    if ok:
        (run_dir / "DONE").touch()
    return f"{name}: {'finished' if ok else 'stopped or failed, see ' + str(log)}"


def _dotted(node: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in node.items():
        if isinstance(value, dict):
            out.update(_dotted(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def recorded_config(run_dir: str) -> dict | None:
    """The config a committed run folder recorded, from the history (None: the run kept no folder)."""
    shown = subprocess.run(["git", "-C", str(ROOT), "show", f"{RAW_COMMIT}:{run_dir}/.hydra/config.yaml"],
                           capture_output=True, text=True)
    return yaml.safe_load(shown.stdout) if shown.returncode == 0 else None


def check(set_name: str) -> list[str]:
    """Each run of the set composed as the runner trains it, against the config its folder recorded:
    the differing keys (values that are interpolations, or keys the recorded config lacks, are left out)."""
    import csv

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from csac_recipe.config import register

    folders = {}
    with open(STUDY / "runs.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            folders[Path(row["run_dir"]).name] = row["run_dir"]
    register()
    problems = []
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        for name, entry in runs_of(set_name).items():
            if isinstance(entry, dict) and ("plain" in entry or "fork" in entry or entry.get("recorded") is False):
                continue  # not a recipe run, or one without a recorded config
            saved = recorded_config(folders[name]) if name in folders else None
            if saved is None:
                continue
            cfg = compose("config", overrides=[f"hydra.searchpath=[file://{CONF}]", f"+experiment={set_name}", *entry])
            now = _dotted(OmegaConf.to_container(cfg, resolve=False))
            differ = {k: (v, now.get(k)) for k, v in _dotted(saved).items()
                      if not (isinstance(v, str) and "${" in v) and k != "resume" and now.get(k) != v}
            if differ:
                problems.append(f"{set_name}/{name}: recorded vs composed {json.dumps(differ, default=str)}")
    return problems


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sets", nargs="*", help="set names (study/conf/runs/<set>.yaml)")
    p.add_argument("--all", action="store_true", help="every set")
    p.add_argument("--runs-dir", type=Path, default=ROOT / "runs" / "study", help="where run folders go")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (default: %(default)s)")
    p.add_argument("--stop-at", metavar="HH:MM", help="stop every run at this time today, after a checkpoint")
    p.add_argument("--dry-run", action="store_true", help="print what would run")
    p.add_argument("--check", action="store_true", help="compare each run's composed config with its recorded one")
    args = p.parse_args(argv)
    names = set_names() if args.all else args.sets
    unknown = [n for n in names if n not in set_names()]
    if not names or unknown:
        p.error(f"name sets ({', '.join(set_names())}) or --all" + (f"; unknown: {unknown}" if unknown else ""))
    if args.check:
        problems = [line for name in names for line in check(name)]
        print("\n".join(problems) or f"{len(names)} sets: every run composes to its recorded config")
        return 1 if problems else 0
    stop_at = None
    if args.stop_at:
        hour, minute = map(int, args.stop_at.split(":"))
        stop_at = datetime.now().replace(hour=hour, minute=minute, second=0).timestamp()
    args.runs_dir.mkdir(parents=True, exist_ok=True)
    todo = {}  # a run shared by several sets trains once
    for name in names:
        for run, entry in runs_of(name).items():
            todo.setdefault(run, (name, entry))
    forks = {r: v for r, v in todo.items() if isinstance(v[1], dict) and "fork" in v[1]}
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for batch in ({r: v for r, v in todo.items() if r not in forks}, forks):  # forks need their sources
            for line in pool.map(lambda item: run_one(item[1][0], item[0], item[1][1], args.runs_dir, stop_at,
                                                      args.dry_run), batch.items()):
                print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
