"""Learning curves, a final-return table (mean ± std, IQM [95 % CI]) and a raw-curve CSV from runs.

    python recipes/results.py outputs/ multirun/2026-01-01_00-00-00 --out my_results
    python recipes/results.py multirun/ablation --group-by loss.prior_update --out my_ablation
    python recipes/results.py --from-csv my_results/curves.csv --out my_results
    python recipes/results.py --from-csv my_results/curves.csv new_runs/ --out my_results  # add runs
    python recipes/results.py runs/ --max-frames 30000 --out my_ablation   # first 30k frames

Run folders (``.hydra/config.yaml``) are found recursively; see docs/results.md for the outputs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from csac_recipe.results import (
    EVAL_TAG,
    check_baselines,
    dedupe_runs,
    discover_runs,
    read_curves_csv,
    truncate_runs,
    write_results,
)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="*", help="run folders or sweep folders, searched recursively")
    p.add_argument("--out", default="results", help="output folder (default: %(default)s)")
    p.add_argument("--from-csv", action="append", default=[], metavar="CSV",
                   help="a curves.csv written earlier, read instead of or together with run folders (repeatable)")
    p.add_argument("--last-k", type=int, default=5, help="final return = mean of the last K evaluations (default: 5)")
    p.add_argument("--max-frames", type=int, metavar="N",
                   help="cut every curve at N env frames, e.g. to compare longer runs' first part with an ablation")
    p.add_argument("--metric", default=EVAL_TAG, help="scalar tag of the return (default: %(default)s)")
    p.add_argument("--group-by", action="append", default=[], metavar="FIELD",
                   help="config field added to the algorithm label, e.g. loss.prior_update (repeatable)")
    p.add_argument("--env-by", action="append", default=[], metavar="FIELD",
                   help="config field added to the env label, e.g. a dynamics-shift setting (repeatable)")
    change = p.add_mutually_exclusive_group()
    change.add_argument("--shift-at", type=int, default=None, metavar="FRAMES",
                        help="also write recovery.md: each group's return before a dynamics shift at FRAMES "
                             "(env.shift.at_frames), its dip after, and the frames each seed took to recover")
    change.add_argument("--fork-at", type=int, default=None, metavar="FRAMES",
                        help="the same for runs forked or resumed at a checkpoint of FRAMES frames (their "
                             "evaluation at FRAMES is the source run's, so it counts as before)")
    p.add_argument("--baseline", action="append", default=[], metavar="ALGORITHM",
                   help="add each algorithm's probability of a better final return than ALGORITHM's (rliable), "
                        "e.g. --baseline sac (repeatable: one column each)")
    p.add_argument("--reach", action="append", default=[], metavar="ENV=RETURN",
                   help="add the frames each group's seeds took to first reach RETURN on ENV, e.g. "
                        "--reach HalfCheetah-v4=3000 (repeatable)")
    p.add_argument("--reference", metavar="CSV",
                   help="a published curve drawn on the return plots (columns env, step, mean, std, seeds, label), "
                        "e.g. study/analysis/reference/sac_simbav2_mujoco.csv")
    p.add_argument("--keep-duplicates", action="store_true",
                   help="keep every run sharing env/algorithm/seed (default: keep the longest one)")
    p.add_argument("--reps", type=int, default=50_000, help="bootstrap replications (default: %(default)s)")
    p.add_argument("--bootstrap-seed", type=int, default=0, help="seed of the bootstrap (default: 0)")
    args = p.parse_args(argv)
    if not (args.paths or args.from_csv):
        p.error("give run/sweep folders, --from-csv, or both")
    if args.last_k < 1:
        p.error("--last-k must be >= 1")
    if args.max_frames is not None and args.max_frames < 1:
        p.error("--max-frames must be >= 1")
    reach = {}
    for item in args.reach:
        env, sep, value = item.rpartition("=")
        try:
            reach[env] = float(value)
        except ValueError:
            env = ""
        if not sep or not env:
            p.error(f"--reach {item!r}: expected ENV=RETURN, e.g. HalfCheetah-v4=3000")
    args.reach = reach
    if args.reference and not Path(args.reference).is_file():
        p.error(f"--reference {args.reference!r}: no such file")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    log = lambda msg: print(msg, file=sys.stderr)  # noqa: E731
    out = Path(args.out)
    change_at = args.shift_at if args.shift_at is not None else args.fork_at  # the flags exclude each other
    try:
        if not args.paths and (args.group_by or args.env_by):
            log("note: --group-by/--env-by apply to run folders only; a CSV keeps the labels it was written with")
        runs = [run for src in args.from_csv for run in read_curves_csv(src)]
        if args.paths:
            runs += discover_runs(
                args.paths, metric=args.metric, group_by=args.group_by, env_by=args.env_by,
                keep_duplicates=True, log=log,
            )
        if not args.keep_duplicates:
            runs = dedupe_runs(runs, metric=args.metric, log=log)
        if args.max_frames is not None:
            runs = truncate_runs(runs, args.max_frames)
        check_baselines(runs, args.baseline)  # before the minutes of bootstrap, not after
        # Regenerating from one CSV into its own folder leaves that CSV as it is.
        write_csv = not (len(args.from_csv) == 1 and not args.paths and args.max_frames is None
                         and (out / "curves.csv").resolve() == Path(args.from_csv[0]).resolve())
        result = write_results(
            runs, out, metric=args.metric, last_k=args.last_k, reps=args.reps, seed=args.bootstrap_seed,
            write_csv=write_csv, change_at=change_at, evaluated_after=args.fork_at is None,
            baseline=args.baseline, reach=args.reach, reference=args.reference,
        )
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(result["table"])
    log(f"{len(runs)} runs -> {out}/results.md, summary.csv, "
        + ("recovery.md, " if change_at is not None else "")
        + ("curves.csv, " if write_csv else "")
        + ", ".join(p.name for p in result["pngs"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
