"""study/curves.py and study/regenerate.py: the compact curves restore the results tool's own CSV
byte for byte, and a set re-derives its committed tables from its CSV and from the raw run folders
in the history."""
from __future__ import annotations

import csv
import filecmp
import importlib.util
import sys
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(STUDY))

from curves import compact, expand  # noqa: E402


def _regenerate():
    spec = importlib.util.spec_from_file_location("study_regenerate", STUDY / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compacting_and_expanding_a_set_gives_back_the_tools_files_byte_for_byte(tmp_path):
    long = expand(STUDY / "sets" / "shift", tmp_path / "long")
    compact(tmp_path / "long", tmp_path / "compact")
    expand(tmp_path / "compact", tmp_path / "again")
    for name in ("curves.csv", "runs.csv"):
        assert filecmp.cmp(tmp_path / "long" / name, tmp_path / "again" / name, shallow=False)
    assert filecmp.cmp(tmp_path / "compact" / "scalars.csv", STUDY / "sets" / "shift" / "scalars.csv", shallow=False)
    with open(long, newline="") as fh:
        assert next(csv.reader(fh)) == ["env", "algorithm", "seed", "run_dir", "tag", "step", "value"]


def test_a_value_that_is_not_float32_is_refused():
    from curves import encode

    assert encode("-474.2720642089844") == "-474.27206"
    with pytest.raises(ValueError, match="not a float32 value"):
        encode("0.1")


@pytest.mark.parametrize("from_commit", [False, True], ids=["from-csv", "from-commit"])
def test_a_set_re_derives_its_committed_tables(tmp_path, from_commit):
    regenerate = _regenerate()
    commit = regenerate.RAW_COMMIT if from_commit else None
    out = regenerate.run_tool("shift", tmp_path / "out", commit=commit)
    assert regenerate.differences("shift", out) == []


def test_the_run_index_lists_every_folder_a_set_reads():
    from sets import RAW_COMMIT, SETS

    with open(STUDY / "runs.csv", newline="") as fh:
        index = {row["run_dir"]: row for row in csv.DictReader(fh)}
    for name, spec in SETS.items():
        for folder in spec["folders"]:
            assert index[folder]["commit"] == RAW_COMMIT and name in index[folder]["used_by"].split()
