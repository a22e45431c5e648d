"""study/run.py: the runs of a set train side by side, each once, and an unfinished one resumes;
every committed run composes from its set's preset to the config its folder recorded."""
from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[1]

# Stands in for recipes/train.py: records its arguments and when it ran.
FAKE_TRAIN = '''
import sys, time
from pathlib import Path
arg = lambda key: next(a.split("=", 1)[1] for a in sys.argv if a.startswith(key + "="))
run_dir = Path(arg("hydra.run.dir"))
run_dir.mkdir(parents=True, exist_ok=True)
(run_dir / "argv").write_text(" ".join(sys.argv[1:]))
(run_dir / "start").write_text(repr(time.time()))
time.sleep(2)
(run_dir / "end").write_text(repr(time.time()))
'''


@pytest.fixture
def runner(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("study_run", STUDY / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    (tmp_path / "conf" / "runs").mkdir(parents=True)
    (tmp_path / "conf" / "runs" / "demo.yaml").write_text(
        "first: [env=pendulum, seed=0]\nsecond: [env=pendulum, seed=1]\n")
    (tmp_path / "train.py").write_text(FAKE_TRAIN)
    monkeypatch.setattr(module, "CONF", tmp_path / "conf")
    monkeypatch.setattr(module, "TRAIN", tmp_path / "train.py")
    return module


def test_the_runs_of_a_set_train_two_at_a_time_with_the_preset_and_their_overrides(runner, tmp_path):
    runs = tmp_path / "runs"
    assert runner.main(["demo", "--runs-dir", str(runs), "--jobs", "2"]) == 0
    assert (runs / "first" / "DONE").exists() and (runs / "second" / "DONE").exists()
    assert (runs / "second" / "argv").read_text().split()[1:4] == ["+experiment=demo", "env=pendulum", "seed=1"]
    start = {n: float((runs / n / "start").read_text()) for n in ("first", "second")}
    end = {n: float((runs / n / "end").read_text()) for n in ("first", "second")}
    assert max(start.values()) < min(end.values()), "the two runs ran one after the other"


def test_a_finished_run_is_skipped_and_an_unfinished_one_resumes_from_its_checkpoints(runner, tmp_path):
    runs = tmp_path / "runs"
    (runs / "first").mkdir(parents=True)
    (runs / "first" / "DONE").touch()
    (runs / "second" / "checkpoints" / "checkpoint-000000001000").mkdir(parents=True)
    before = time.time()
    assert runner.main(["demo", "--runs-dir", str(runs)]) == 0
    assert not (runs / "first" / "argv").exists()
    resumed = (runs / "second.resumed" / "argv").read_text().split()
    assert resumed[0] == f"resume={runs / 'second' / 'checkpoints'}"
    assert (runs / "second" / "DONE").exists() and (runs / "second" / "checkpoints").is_dir()
    assert float((runs / "second.resumed" / "start").read_text()) >= before


@pytest.mark.parametrize("set_name", ["main", "old_defaults", "tune_50k", "robots"])
def test_every_committed_run_of_a_set_composes_to_its_recorded_config(set_name):
    spec = importlib.util.spec_from_file_location("study_run_check", STUDY / "run.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["study_run_check"] = module
    spec.loader.exec_module(module)
    assert module.check(set_name) == []
