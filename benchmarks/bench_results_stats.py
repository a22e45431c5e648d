"""The results tool's bootstrap CIs with rliable's own statistics against the fast ones it uses.

``recipes/results.py`` computes each group's IQM CI and each P(final > baseline) CI with rliable's
stratified bootstrap; the statistic inside it runs once per replication (50,000 by default). Both
columns below use the same bootstrap (``rliable.library.get_interval_estimates``, same seed, same
draws) and give the same CI to the bit; only the statistic differs: rliable's
``metrics.aggregate_iqm`` / ``metrics.probability_of_improvement`` (scipy inside) against
``interquartile_mean`` / ``improvement_probability``. Five seeds per arm, as in the result sets;
medians over repeats, the two interleaved in each round.

    python benchmarks/bench_results_stats.py [--reps 5000] [--repeats 3]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from rliable import library as rly
from rliable import metrics

from csac_recipe.results import improvement_probability, interquartile_mean


def time_interval(data: dict, statistic, reps: int) -> tuple[float, np.ndarray]:
    np.random.seed(0)
    start = time.perf_counter()
    _, interval = rly.get_interval_estimates(data, lambda *a: np.array([statistic(*a)]), reps=reps)
    return time.perf_counter() - start, interval["k"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=5000, help="bootstrap replications (default: %(default)s)")
    parser.add_argument("--repeats", type=int, default=3, help="timed rounds (default: %(default)s)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    x, y = rng.normal(4000, 500, size=(5, 1)), rng.normal(4000, 500, size=(5, 1))
    cases = [
        ("IQM CI", {"k": x}, metrics.aggregate_iqm, interquartile_mean),
        ("P(X > Y) CI", {"k": (x, y)}, metrics.probability_of_improvement, improvement_probability),
    ]
    print(f"{args.reps} bootstrap replications, 5 seeds per arm, median of {args.repeats} rounds")
    print("| estimate | rliable's statistic (s) | fast statistic (s) | speed-up | same CI |")
    print("|---|---:|---:|---:|---|")
    for name, data, theirs, ours in cases:
        slow, fast, same = [], [], True
        for _ in range(args.repeats):
            t_slow, ci_slow = time_interval(data, theirs, args.reps)
            t_fast, ci_fast = time_interval(data, ours, args.reps)
            slow.append(t_slow)
            fast.append(t_fast)
            same &= bool(np.array_equal(ci_slow, ci_fast))
        s, f = statistics.median(slow), statistics.median(fast)
        print(f"| {name} | {s:.2f} | {f:.2f} | {s / f:.1f}× | {'yes' if same else 'NO'} |")


if __name__ == "__main__":
    main()
