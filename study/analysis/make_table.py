"""The sample-efficiency ablation table: evaluation return at 50k and 100k frames per variant.

Reads every finished run (a ``DONE`` marker) under ``benchmarks/sample_efficiency/runs/`` of a tree
that holds the raw run folders (recipe runs: TensorBoard ``eval/return``; ``benchmarks/plain_sac.py``
runs: their ``curves.csv``), groups them by the run name without its ``_seedN`` suffix, and prints a
markdown table with the published SAC reference beside them. The recipe's old defaults come from
the set ``old_defaults`` (algorithm ``sac``), run with the same protocol. The raw folders are in
the history (``study/runs.csv``)::

    mkdir raw && git archive <commit> benchmarks/sample_efficiency/runs | tar -x -C raw
    # the sets tune, ere and n_steps have their own tables: their runs are left out here
    SKIP="--skip csac_tune csac_beta0.1_tune sac_ere csac_ere sac_nstep3 csac_nstep3"
    python study/analysis/make_table.py --root raw $SKIP > study/sets/sample_efficiency/results.md
    # the same seeds in every row, at more points (a comparison of seed-matched arms), on the
    # variants run by then:
    SKIP="$SKIP csac_paper csac_qlr1e-3 sac_alpha0.2 sac_alpha0.7 td3_g099_qlr3e-4_50k td3_qlr1e-3_50k"
    python study/analysis/make_table.py --root raw $SKIP --seeds 0 1 2 --frames 20000 40000 50000 \
        > study/sets/sample_efficiency/results_seeds0-2.md
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

STUDY = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(STUDY))

from curves import expand  # noqa: E402

from csac_recipe.results import EVAL_TAG, read_curves_csv, read_scalars  # noqa: E402

RUNS = Path("benchmarks") / "sample_efficiency" / "runs"  # inside --root
OLD_DEFAULTS = STUDY / "sets" / "old_defaults"
FRAMES = (20_000, 50_000, 100_000)  # the published reference has these points
# Published SAC (SimbaV2 repository, results/baseline/sac.csv: MuJoCo v4, 10 seeds, deterministic
# evaluation), mean ± std over seeds at the evaluation nearest to each frame count.
# Their evaluations are every 16,666 frames: the 20k column shows the one at 16,666 frames.
PUBLISHED = {
    "HalfCheetah-v4": {20_000: (547, 373), 50_000: (4212, 525), 100_000: (6156, 738)},
    "Hopper-v4": {20_000: (249, 95), 50_000: (530, 300), 100_000: (1103, 388)},
}
TASKS = {"hc": "HalfCheetah-v4", "hopper": "Hopper-v4"}
# What each variant changes from the old defaults (run names: <task>_<variant>_seed<N> for single
# runs, <task>_<variant>_pop<K> for a population of K seeds in one process).
LABELS = {
    "plain": "plain loop (benchmarks/plain_sac.py), old defaults",
    "tanhlogstd": "network.scale_mapping=tanh_log_std",
    "interleaved": "collector.frames_per_batch=1 (interleaved)",
    "alpha0.01": "loss.alpha_init=0.01",
    "a001te05": "loss.alpha_init=0.01, target entropy -dim(A)/2",
    "sac_a001te05": "new defaults: alpha_init=0.01, target entropy -dim(A)/2 (population of 5)",
    "csac_a001te05": "CSAC at the new defaults (population of 5)",
    "sac_g0995": "new defaults with loss.gamma=0.995 (population of 5)",
    "csac": "CSAC with gamma 0.995, critics at 3e-4 (population of 5)",
    "sac_qlr1e-3_50k": "gamma 0.995 with optim.lr_critic=1e-3, 50k frames (population of 3)",
    "sac_qlr1e-3": "current defaults: gamma 0.995 with optim.lr_critic=1e-3 (population of 5)",
    "csac_qlr1e-3_50k": "CSAC at the current defaults, 50k frames (population of 5)",
    "csac_qlr1e-3": "CSAC at the current defaults (population of 5)",
    "td3_qlr1e-3_50k": "TD3 at the current defaults, 50k frames (population of 5)",
    "td3_g099_qlr3e-4_50k": "TD3 with gamma 0.99 and critics at 3e-4, 50k frames (population of 5)",
    "sac_alpha0.2": "SAC with a fixed alpha = 0.2 (population of 5)",
    "sac_alpha0.7": "SAC with a fixed alpha = 0.7 (population of 5)",
    "csac_paper": "loss=csac_paper, the first author's variant (population of 5)",
    "csac_tune": "CSAC at the current defaults, tuning seeds (population of 5)",
    "csac_beta0.1_tune": "CSAC with beta = 0.1, tuning seeds (population of 5)",
}


def value_at(steps: np.ndarray, values: np.ndarray, frames: int) -> float | None:
    """The evaluation at ``frames`` (or the last one within 1000 frames before it)."""
    ok = (steps <= frames) & (steps > frames - 1000)
    return float(values[ok][-1]) if ok.any() else None


def curves(root: Path) -> dict[tuple[str, str], dict[int, tuple[np.ndarray, np.ndarray]]]:
    """(task, variant) -> seed -> (steps, values)."""
    out: dict = defaultdict(dict)
    with tempfile.TemporaryDirectory() as tmp:
        old_defaults = read_curves_csv(expand(OLD_DEFAULTS, tmp))
    for run in old_defaults:
        if run.algorithm == "sac" and EVAL_TAG in run.curves:
            out[(run.env, "recipe, old defaults (set old_defaults)")][run.seed] = run.curves[EVAL_TAG]
    for folder in sorted((root / RUNS).glob("*")):
        population = re.fullmatch(r"([a-z]+)_(.+)_pop(\d+)", folder.name)
        if population and population[1] not in TASKS:  # the table covers HalfCheetah and Hopper
            continue
        if population and (folder / "DONE").exists():  # population=K: one run folder per member
            task, variant = TASKS[population[1]], population[2]
            for member in sorted((folder / "members").glob("seed*")):
                out[(task, variant)][int(member.name[4:])] = read_scalars(member, [EVAL_TAG])[EVAL_TAG]
            continue
        match = re.fullmatch(r"([a-z]+)_(.+)_seed(\d+)", folder.name)
        if not match or not (folder / "DONE").exists():
            continue
        task, variant, seed = TASKS[match[1]], match[2], int(match[3])
        if (folder / "curves.csv").exists():
            (run,) = read_curves_csv(folder / "curves.csv")
            curve = run.curves[EVAL_TAG]
        else:
            curve = read_scalars(folder, [EVAL_TAG])[EVAL_TAG]
        out[(task, variant)][seed] = curve
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, required=True,
                        help="a folder holding benchmarks/sample_efficiency/runs/ of the commit in study/runs.csv")
    parser.add_argument("--skip", nargs="+", default=[], metavar="VARIANT", help="leave out these variants")
    parser.add_argument("--seeds", type=int, nargs="+", help="only these seeds, in every row")
    parser.add_argument("--frames", type=int, nargs="+", default=list(FRAMES), help="the columns")
    args = parser.parse_args()
    rows = {key: seeds for key, seeds in curves(args.root).items() if key[1] not in args.skip}
    if args.seeds is not None:
        rows = {key: {s: c for s, c in seeds.items() if s in args.seeds} for key, seeds in rows.items()}
        rows = {key: seeds for key, seeds in rows.items() if seeds}
    print("| task | variant | seeds | " + " | ".join(f"return at {f // 1000}k" for f in args.frames) + " |")
    print("|---|---|---|" + "---:|" * len(args.frames))
    for task in TASKS.values():
        published = []
        for frames in args.frames:
            mean, std = PUBLISHED[task].get(frames, (None, None))
            at = " (16.7k)" if frames == 20_000 else ""  # their evaluation nearest to 20k
            published.append("–" if mean is None else f"{mean} ± {std}{at}")
        print(f"| {task} | published SAC (10 seeds) | 0-9 | {' | '.join(published)} |")
        for (t, variant), seeds in sorted(rows.items()):
            if t != task:
                continue
            cells = []
            for frames in args.frames:
                vals = [v for v in (value_at(*seeds[s], frames) for s in sorted(seeds)) if v is not None]
                spread = f" ± {np.std(vals, ddof=1):.0f}" if len(vals) > 1 else ""
                cells.append(f"{np.mean(vals):.0f}{spread} (n={len(vals)})" if vals else "–")
            label = LABELS.get(variant, variant)
            print(f"| {task} | {label} | {','.join(map(str, sorted(seeds)))} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
