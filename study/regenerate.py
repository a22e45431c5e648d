"""Re-derive a result set's table, summary and figures, and check them against the committed ones.

    python study/regenerate.py main                   # from study/sets/main/{scalars,runs}.csv
    python study/regenerate.py main --from-commit     # from the raw run folders in the history
    python study/regenerate.py --all                  # every set, from its CSV
    python study/regenerate.py tune --write           # also write the outputs into study/sets/tune/

``--from-commit [COMMIT]`` (default: ``sets.RAW_COMMIT``) extracts the set's run folders from that
commit, ``git archive COMMIT <folders> | tar -x -C <tmp>``, and runs the results tool on them from
``<tmp>``, so each run keeps the ``run_dir`` it was committed with; runs that kept no folder come
from the set's CSV. Either way the tool is ``python recipes/results.py`` with the set's flags
(``study/sets.py``), writing into a temporary folder; the check compares its ``summary.csv``,
``results.md`` and ``recovery.md`` with the set's. ``--write`` copies them, and the figures the set
keeps (those the docs link), into the set folder; from a commit, also the compacted curves.
"""
from __future__ import annotations

import argparse
import filecmp
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

STUDY = Path(__file__).resolve().parent
ROOT = STUDY.parent
sys.path.insert(0, str(STUDY))

from curves import compact, expand  # noqa: E402
from sets import RAW_COMMIT, REFERENCE, SETS  # noqa: E402

TABLES = ("summary.csv", "results.md", "recovery.md")


def set_dir(name: str) -> Path:
    return STUDY / "sets" / name


def _tool_args(args: list[str]) -> list[str]:
    """The set's flags with the reference curve's path made absolute (the tool may run elsewhere)."""
    return [str(ROOT / a) if a == REFERENCE else a for a in args]


def run_tool(name: str, out: Path, *, commit: str | None = None, reps: int | None = None) -> Path:
    """Run the results tool for set ``name`` into ``out`` (from its CSV, or from ``commit``'s folders)."""
    spec = SETS[name]
    work = out.parent
    inputs, cwd = [], ROOT
    if commit is None:
        inputs = ["--from-csv", str(expand(set_dir(name), work / "csv"))]
    else:
        tree = work / "tree"
        tree.mkdir()
        if spec["folders"]:
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "--", *spec["folders"]],
                                     check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        without_folder = lambda run: not (tree / run["run_dir"] / ".hydra" / "config.yaml").is_file()  # noqa: E731
        csv_only = expand(set_dir(name), work / "csv", keep=without_folder)
        if len(csv_only.read_text().splitlines()) > 1:
            inputs += ["--from-csv", str(csv_only)]
        inputs += spec["folders"] + spec.get("labels", [])
        cwd = tree
    cmd = [sys.executable, str(ROOT / "recipes" / "results.py"), *inputs, *_tool_args(spec["args"]), "--out", str(out)]
    if reps is not None:
        cmd += ["--reps", str(reps)]
    subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True)
    return out


def differences(name: str, out: Path) -> list[str]:
    """The committed tables of set ``name`` that ``out`` does not reproduce byte for byte."""
    here = set_dir(name)
    def same(table: str) -> bool:
        if not (here / table).exists():
            return not (out / table).exists()
        return (out / table).exists() and filecmp.cmp(here / table, out / table, shallow=False)

    return [f"{name}/{t}" for t in TABLES if not same(t)]


def write(name: str, out: Path, *, curves: bool) -> None:
    here = set_dir(name)
    for t in TABLES:
        if (out / t).exists():
            shutil.copyfile(out / t, here / t)
    for figure in here.glob("*.png"):
        shutil.copyfile(out / figure.name, figure)
    if curves:
        compact(out, here)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sets", nargs="*", help=f"set names: {', '.join(SETS)}")
    p.add_argument("--all", action="store_true", help="every set")
    p.add_argument("--from-commit", nargs="?", const=RAW_COMMIT, default=None, metavar="COMMIT",
                   help=f"read the raw run folders of COMMIT (default {RAW_COMMIT[:10]}) instead of the CSV")
    p.add_argument("--write", action="store_true", help="write the outputs into the set folders")
    args = p.parse_args(argv)
    names = list(SETS) if args.all else args.sets
    unknown = [n for n in names if n not in SETS]
    if not names or unknown:
        p.error(f"name sets ({', '.join(SETS)}) or --all" + (f"; unknown: {unknown}" if unknown else ""))
    failed = []
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            out = run_tool(name, Path(tmp) / "out", commit=args.from_commit)
            diff = differences(name, out)
            if args.write:
                write(name, out, curves=args.from_commit is not None)
            print(f"{name}: " + ("same tables" if not diff else "differs: " + ", ".join(diff))
                  + (" (written)" if args.write else ""))
            failed += diff
    return 1 if failed and not args.write else 0


if __name__ == "__main__":
    sys.exit(main())
