"""The results tool skips a broken run folder in one line and reports the others."""
from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("rliable")
pytest.importorskip("matplotlib")

from test_results import CLI, flat, make_run  # noqa: E402

from csac_recipe import results as R  # noqa: E402


@pytest.mark.parametrize("damage", ["malformed_yaml", "unreadable_csv"])
def test_a_broken_run_folder_is_skipped_in_one_line_and_the_others_are_reported(tmp_path, damage):
    for seed in range(3):
        make_run(tmp_path / f"ok{seed}", seed=seed, returns=flat(5 + seed), backend="csv")
    broken = make_run(tmp_path / "broken", seed=9, returns=flat(1), backend="csv")
    if damage == "malformed_yaml":
        (broken / ".hydra" / "config.yaml").write_text("env:\n  task: [HalfCheetah\nseed: : 0\n")
    else:  # a scalar file that is not step,value lines
        next(broken.rglob("eval/return.csv")).write_bytes(b"\xff\xfe not a number\n")
    lines = []
    runs = R.discover_runs([tmp_path], log=lines.append)
    assert sorted(r.seed for r in runs) == [0, 1, 2]
    (line,) = [x for x in lines if "broken" in x]
    assert line.startswith("skipped ") and "broken: " in line and "\n" not in line


def test_command_line_reports_the_runs_it_can_read_next_to_a_malformed_config(tmp_path):
    for seed in range(2):
        make_run(tmp_path / "runs" / f"ok{seed}", seed=seed, returns=flat(5 + seed), backend="csv")
    broken = make_run(tmp_path / "runs" / "broken", seed=9, returns=flat(1), backend="csv")
    (broken / ".hydra" / "config.yaml").write_text("env: [\n")
    proc = subprocess.run([sys.executable, str(CLI), str(tmp_path / "runs"), "--out", str(tmp_path / "out"),
                           "--reps", "200"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    (line,) = [x for x in proc.stderr.splitlines() if "broken" in x]
    assert line.startswith("skipped runs/broken: ")
    assert "2 runs -> " in proc.stderr and (tmp_path / "out" / "results.md").is_file()
