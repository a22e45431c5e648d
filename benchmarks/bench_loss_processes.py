"""CSAC/SAC and its floor from several separate runs of ``bench_loss.py``, with the median per row.

Within one run, SAC and CSAC are interleaved, so machine drift hits both; between runs (fresh
processes: other memory layout, other cache behaviour) the ratio still moves by a few hundredths.
This runs ``bench_loss.py`` N times in fresh processes and prints every run's ``CSAC/SAC`` and
``floor`` per row, then their medians.

    python benchmarks/bench_loss_processes.py [--runs 4] [--repeats 15] [--no-compile]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent / "bench_loss.py"
MODES = ("eager", "compiled", "compiled+g")


def run_once(repeats: int, no_compile: bool) -> dict[tuple[str, str, str], tuple[float, float]]:
    """One fresh bench_loss.py process: {(mode, critics, threads): (CSAC/SAC, floor)}."""
    command = [sys.executable, str(BENCH), "--repeats", str(repeats)] + (["--no-compile"] if no_compile else [])
    output = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    rows = {}
    for line in output.splitlines():
        fields = line.split()
        # columns: mode critics threads SAC CSAC CSAC/SAC +pass floor ...
        if len(fields) > 7 and fields[0] in MODES and fields[2].isdigit():
            rows[tuple(fields[:3])] = (float(fields[5]), float(fields[7]))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    runs = [run_once(args.repeats, args.no_compile) for _ in range(args.runs)]
    print(f"{args.runs} runs of bench_loss.py --repeats {args.repeats}{' --no-compile' if args.no_compile else ''}, "
          "each a fresh process; per row: CSAC/SAC [floor] of every run, then the medians")
    for row in runs[0]:
        ratios, floors = zip(*(run[row] for run in runs))
        each = "  ".join(f"{r:.3f} [{f:.3f}]" for r, f in zip(ratios, floors))
        print(f"{' '.join(row):22s} {each}   median {statistics.median(ratios):.3f} [{statistics.median(floors):.3f}]",
              flush=True)


if __name__ == "__main__":
    main()
