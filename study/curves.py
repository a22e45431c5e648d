"""The compact curves file of a result set, and the results tool's long format restored from it.

A set folder keeps ``runs.csv`` exactly as the results tool writes it (one row per run: env,
algorithm, seed, run_dir and the run's protocol fields) and ``scalars.csv`` with one row per run,
tag and evaluation: ``run`` (the run's row in ``runs.csv``, counting from 0), ``tag``, ``step``,
``value``. ``expand`` writes the tool's ``curves.csv`` (env, algorithm, seed, run_dir, tag, step,
value on every row) and ``runs.csv`` byte for byte as the tool wrote them::

    python study/curves.py expand study/sets/main main_long   # then --from-csv main_long/curves.csv
    python study/curves.py compact <tool output folder> study/sets/<set>

Values are TensorBoard's float32 scalars, stored by their shortest float32 text, which reads back
to the same float64 the tool printed.
"""
from __future__ import annotations

import argparse
import csv
import shutil
import sys
from pathlib import Path

import numpy as np

LONG_COLUMNS = ["env", "algorithm", "seed", "run_dir", "tag", "step", "value"]
COMPACT_COLUMNS = ["run", "tag", "step", "value"]


def compact(tool_dir: str | Path, set_dir: str | Path) -> Path:
    """``tool_dir``'s ``curves.csv`` + ``runs.csv`` as ``set_dir``'s ``scalars.csv`` + ``runs.csv``."""
    tool_dir, set_dir = Path(tool_dir), Path(set_dir)
    set_dir.mkdir(parents=True, exist_ok=True)
    with open(tool_dir / "runs.csv", newline="") as fh:
        keys = [(r["env"], r["algorithm"], r["seed"], r["run_dir"]) for r in csv.DictReader(fh)]
    index = {key: i for i, key in enumerate(keys)}
    if len(index) != len(keys):
        raise ValueError(f"{tool_dir}/runs.csv: a run appears twice")
    if (tool_dir / "runs.csv").resolve() != (set_dir / "runs.csv").resolve():
        shutil.copyfile(tool_dir / "runs.csv", set_dir / "runs.csv")
    out = set_dir / "scalars.csv"
    with open(tool_dir / "curves.csv", newline="") as src, open(out, "w", newline="") as dst:
        reader, writer = csv.DictReader(src), csv.writer(dst)
        if reader.fieldnames != LONG_COLUMNS:
            raise ValueError(f"{tool_dir}/curves.csv: columns {reader.fieldnames}, expected {LONG_COLUMNS}")
        writer.writerow(COMPACT_COLUMNS)
        for row in reader:
            key = (row["env"], row["algorithm"], row["seed"], row["run_dir"])
            if key not in index:
                raise ValueError(f"{tool_dir}/curves.csv: run {key} is not in runs.csv")
            writer.writerow([index[key], row["tag"], row["step"], encode(row["value"])])
    return out


def encode(text: str) -> str:
    """The shortest text of a float32 value (TensorBoard stores scalars as float32)."""
    single = np.float32(text)
    if float(single) != float(text):
        raise ValueError(f"{text} is not a float32 value: this format holds float32 scalars only")
    return str(single)


def decode(text: str) -> str:
    """The results tool's text (the float64 repr) of a value :func:`encode` wrote."""
    return repr(float(np.float32(text)))


def expand(set_dir: str | Path, out_dir: str | Path, *, keep=None) -> Path:
    """Write the results tool's ``curves.csv`` and ``runs.csv`` of ``set_dir`` into ``out_dir``;
    with ``keep`` (a predicate on a runs.csv row), only the runs it accepts."""
    set_dir, out_dir = Path(set_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(set_dir / "runs.csv", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    kept = [keep is None or keep(dict(zip(header, row))) for row in rows]
    with open(out_dir / "runs.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(row for row, k in zip(rows, kept) if k)
    with open(set_dir / "scalars.csv", newline="") as src, open(out_dir / "curves.csv", "w", newline="") as dst:
        reader, writer = csv.DictReader(src), csv.writer(dst)
        writer.writerow(LONG_COLUMNS)
        for row in reader:
            run = int(row["run"])
            if kept[run]:
                writer.writerow(rows[run][:4] + [row["tag"], row["step"], decode(row["value"])])
    return out_dir / "curves.csv"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("action", choices=["expand", "compact"])
    p.add_argument("source")
    p.add_argument("dest")
    args = p.parse_args(argv)
    print((expand if args.action == "expand" else compact)(args.source, args.dest))
    return 0


if __name__ == "__main__":
    sys.exit(main())
