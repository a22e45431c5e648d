"""Evaluate saved checkpoints again, with the tanh of the mean and/or the mode as the action.

    python recipes/evaluate.py outputs/2026-01-01/00-00-00/checkpoints            # newest checkpoint
    python recipes/evaluate.py RUN/checkpoints/checkpoint-000000100000 --action mean mode \
        --episodes 10 --csv eval_action.csv

Every member of a population checkpoint is evaluated; each action plays the same seeded
episodes, so the actions are compared on the same policies and initial states. Prints a markdown
table (mean ± std over members, and the members' paired mode − mean difference).
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from csac_recipe.errors import RecipeError
from csac_recipe.evaluation import ACTIONS, evaluate_checkpoint, paired_summary, run_name


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+",
                   help="checkpoints, or checkpoints/ folders (their newest intact checkpoint)")
    p.add_argument("--action", nargs="+", choices=ACTIONS, default=list(ACTIONS),
                   help="deterministic action(s) to evaluate (default: mean mode)")
    p.add_argument("--episodes", type=int, default=10, help="episodes per member and action (default: 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the evaluation env (default: 0)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    p.add_argument("--csv", metavar="FILE", help="also write one row per checkpoint, member and action")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    return args


def main(argv=None) -> int:
    import torch

    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    rows = []
    try:
        for path in map(Path, args.checkpoints):
            for row in evaluate_checkpoint(path, actions=args.action, episodes=args.episodes, seed=args.seed):
                rows.append({"run": run_name(path), **row})
                print(f"{row['env']} {rows[-1]['run']} seed {row['seed']} {row['frames']} frames "
                      f"{row['action']}: {row['return']:.1f}", file=sys.stderr)
    except (RecipeError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    print(paired_summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
