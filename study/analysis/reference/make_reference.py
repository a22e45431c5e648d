"""Published SAC learning curves as a reference for ``recipes/results.py --reference``.

The source is the SimbaV2 repository's SAC baseline (https://github.com/dojeon-ai/SimbaV2,
``results/baseline/sac.csv``, Apache-2.0): MuJoCo v4, 10 seeds, deterministic evaluation, one
evaluation every 16,666 env steps. This script reduces it to the mean and the std across seeds per
(task, env step) for the MuJoCo tasks:

    python study/analysis/reference/make_reference.py path/to/SimbaV2/results/baseline/sac.csv \
        > study/analysis/reference/sac_simbav2_mujoco.csv
"""
from __future__ import annotations

import csv
import sys
from collections import defaultdict

import numpy as np

TASKS = ("HalfCheetah-v4", "Hopper-v4", "Walker2d-v4", "Ant-v4", "Humanoid-v4")


def main(path: str) -> None:
    values: dict[tuple[str, int], list[float]] = defaultdict(list)
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            if row["env_name"] in TASKS and row["metric"] == "avg_return":
                values[(row["env_name"], int(float(row["env_step"])))].append(float(row["value"]))
    out = csv.writer(sys.stdout)
    out.writerow(["env", "step", "mean", "std", "seeds", "label"])
    for (env, step), vals in sorted(values.items()):
        out.writerow([env, step, f"{np.mean(vals):.2f}", f"{np.std(vals, ddof=1) if len(vals) > 1 else 0.0:.2f}",
                      len(vals), "published SAC (SimbaV2 baseline)"])


if __name__ == "__main__":
    main(sys.argv[1])
