"""Evaluate saved checkpoints over a grid of dynamics (friction scale x a body's mass scale).

    python recipes/robustness.py RUN_SAC/checkpoints RUN_CSAC/checkpoints --preset rrls-halfcheetah-2d --out rob/
    python recipes/robustness.py RUN/checkpoints --friction 0.5:2.0:4 --mass 1 --body torso --episodes 3 --out rob/
    python recipes/robustness.py --from-csv rob_a/robustness.csv --from-csv rob_b/robustness.csv --out rob/

Every member of a population checkpoint is evaluated, the members stepped together. Grid point
p is seeded with --seed + p for every checkpoint, so the arms are compared on the same initial
states. Writes OUT/robustness.csv (one row per member, point and episode), OUT/members.csv,
OUT/summary.csv, OUT/summary.md and a heatmap per arm; docs/robustness.md describes them.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from csac_recipe.errors import RecipeError
from csac_recipe.evaluation import ACTIONS
from csac_recipe.robustness import (
    PRESETS,
    Grid,
    evaluate_grid,
    parse_scales,
    read_grid_csv,
    write_grid_csv,
    write_robustness,
)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="*",
                   help="checkpoints, or checkpoints/ folders (their newest intact checkpoint)")
    p.add_argument("--preset", choices=sorted(PRESETS),
                   help="a named grid: " + "; ".join(f"{k}: {v.description}" for k, v in sorted(PRESETS.items())))
    p.add_argument("--friction", metavar="SCALES",
                   help="friction scales, LOW:HIGH:N or a list such as 0.5,1,2 (default: the preset's, else 1)")
    p.add_argument("--mass", metavar="SCALES",
                   help="mass scales of --body, as --friction (default: the preset's, else 1)")
    p.add_argument("--body", help="the MuJoCo body whose mass is scaled (default: the preset's, else torso)")
    p.add_argument("--episodes", type=int, default=1, help="episodes per member and grid point (default: 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of grid point 0; point p gets SEED + p (default: 0)")
    p.add_argument("--action", choices=ACTIONS, default="mean", help="the deterministic action (default: mean)")
    p.add_argument("--from-csv", action="append", default=[], metavar="CSV",
                   help="a robustness.csv written earlier, summarised with the checkpoints' rows (repeatable)")
    p.add_argument("--baseline", default="sac", help="the algorithm of P(arm > baseline) (default: sac)")
    p.add_argument("--reps", type=int, default=50_000, help="bootstrap replications (default: 50000)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    p.add_argument("--out", required=True, help="output folder")
    args = p.parse_args(argv)
    if not args.checkpoints and not args.from_csv:
        p.error("give checkpoints to evaluate, or --from-csv")
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}: must be at least 1")
    if args.reps < 1:
        p.error(f"--reps {args.reps}: must be at least 1")
    return args


def grid_of(args: argparse.Namespace) -> Grid:
    """The grid the options give: the preset's, with any of --friction, --mass, --body replacing its part."""
    base = PRESETS[args.preset].grid if args.preset else Grid()
    return Grid(
        parse_scales(args.friction, "--friction") if args.friction else base.friction_scales,
        parse_scales(args.mass, "--mass") if args.mass else base.mass_scales,
        args.body or base.body,
    )


def main(argv=None) -> int:
    import torch

    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    try:
        grid = grid_of(args)
        task = PRESETS[args.preset].task if args.preset else None
        rows = read_grid_csv(args.from_csv) if args.from_csv else []
        evaluated = []
        for path in map(Path, args.checkpoints):
            evaluated += evaluate_grid(path, grid, episodes=args.episodes, seed=args.seed, action=args.action,
                                       task=task, log=lambda line: print(line, file=sys.stderr, flush=True))
            write_grid_csv(rows + evaluated, out / "robustness.csv")  # a stopped run keeps what it evaluated
        rows += evaluated
        if not rows:
            raise ValueError("no rows to summarise: the CSVs are empty")
        if evaluated:
            write_grid_csv(rows, out / "robustness.csv")
        body = grid.body if args.checkpoints else args.body
        written = write_robustness(rows, out, baseline=args.baseline, reps=args.reps, body=body)
    except (RecipeError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(written["paths"]["summary"].read_text())
    print(f"wrote {out}: robustness.csv, members.csv, summary.csv, summary.md, "
          f"{len(written['paths']['heatmaps'])} heatmaps", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
