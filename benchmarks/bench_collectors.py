"""Frames collected per second: local collectors vs TorchRL's Ray collector with 1, 2 and 4 workers.

Every row is one fresh subprocess, run one after the other in one invocation, on HalfCheetah-v4
with the recipe's exploration policy (2x256 MLP, untrained, 1 torch thread per process) and no
learning, so the rows measure collection alone. Each row times ``--batches`` batches of
``--frames-per-batch`` frames, ``--repeats`` times in the same process, after a warm-up batch and
a warm-up round (worker start-up, env construction and the batches async workers queue meanwhile
are not counted); the table shows the median and the spread.

Two modes per row:

* ``collect``: the batches alone, as fast as the workers produce them;
* ``collect+push``: the recipe's pattern, a weight push to every worker after each batch (with Ray,
  the push waits for each worker to finish its batch in flight).

    python benchmarks/bench_collectors.py            # the committed benchmarks/bench_collectors.txt
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT)]

ROWS = [
    ("single", 1),
    ("multi_sync", 2),
    ("multi_async", 2),
    ("ray", 1),
    ("ray", 2),
    ("ray", 4),
]


def _measure(kind: str, workers: int, frames_per_batch: int, batches: int, repeats: int, push: bool) -> dict:
    import torch
    from hydra import compose, initialize_config_dir

    from csac_recipe.collectors import make_collector, sync_weights
    from csac_recipe.config import register, validate

    register()
    from csac_recipe.envs import make_env
    from csac_recipe.models import make_actor_critic

    torch.set_num_threads(1)
    overrides = [f"collector={kind}", f"collector.frames_per_batch={frames_per_batch}"]
    if kind != "single":
        overrides.append(f"collector.num_workers={workers}")
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = validate(compose("config", overrides=overrides))
    env = make_env(cfg["env"])
    _, _, policy = make_actor_critic(cfg["network"], env)
    env.close()
    total = frames_per_batch * (1 + batches * (repeats + 1))
    collector = make_collector(cfg["collector"], cfg["env"], policy, total_frames=total, init_random_frames=0, seed=0)
    rates = []
    try:
        stream = iter(collector)
        next(stream)  # warm-up: worker start-up, env construction, first reset
        for repeat in range(repeats + 1):
            start, frames = time.perf_counter(), 0
            for _ in range(batches):
                frames += next(stream).numel()
                if push:
                    sync_weights(collector)
            if repeat:  # the first round drains the batches async workers queued during start-up
                rates.append(frames / (time.perf_counter() - start))
    finally:
        collector.shutdown()
    return {"rates": rates}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames-per-batch", type=int, default=1000)
    parser.add_argument("--batches", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--row", help=argparse.SUPPRESS)  # internal: run one row, print JSON
    args = parser.parse_args()
    if args.row:
        kind, workers, push = args.row.split(":")
        out = _measure(kind, int(workers), args.frames_per_batch, args.batches, args.repeats, push == "1")
        print("RESULT " + json.dumps(out), flush=True)
        # A stopped multi-process collector's weight-sync scheme can deadlock in its __del__ at
        # interpreter exit (torchrl 0.15); the row is measured, so leave without finalizers.
        os._exit(0)

    import ray
    import torch
    import torchrl

    print(f"# bench_collectors: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"python {platform.python_version()}, torch {torch.__version__}, torchrl {torchrl.__version__}, "
          f"ray {ray.__version__}")
    print(f"# HalfCheetah-v4, untrained 2x256 policy, {args.frames_per_batch} frames/batch, "
          f"{args.batches} batches x {args.repeats} repeats after a warm-up round; frames/s median [min, max]")
    print()
    print("| collector | workers | collect (frames/s) | collect+push (frames/s) |")
    print("|---|---:|---:|---:|")
    for kind, workers in ROWS:
        cells = []
        for push in (0, 1):
            cmd = [sys.executable, __file__, f"--row={kind}:{workers}:{push}",
                   f"--frames-per-batch={args.frames_per_batch}", f"--batches={args.batches}",
                   f"--repeats={args.repeats}"]
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
            lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
            if proc.returncode or not lines:
                err = proc.stderr.strip()
                cells.append(f"failed ({err.splitlines()[-1] if err else proc.returncode})")
                continue
            rates = json.loads(lines[-1][len("RESULT "):])["rates"]
            cells.append(f"{statistics.median(rates):.0f} [{min(rates):.0f}, {max(rates):.0f}]")
        print(f"| {kind} | {workers} | {cells[0]} | {cells[1]} |", flush=True)


if __name__ == "__main__":
    main()
