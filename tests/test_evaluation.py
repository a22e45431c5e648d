"""Evaluating saved checkpoints again (``recipes/evaluate.py``, ``csac_recipe.evaluation``)."""
from __future__ import annotations

import csv

import pytest
import torch
from recipe_helpers import TINY, load_script, train_in_process
from torchrl.envs.utils import ExplorationType, set_exploration_type

from csac_recipe.checkpoint import load_run
from csac_recipe.envs import make_env
from csac_recipe.errors import StartupError
from csac_recipe.evaluation import evaluate_checkpoint, paired_summary

CHECKPOINT = "checkpoints/checkpoint-000000000400"


@pytest.fixture(scope="module")
def population_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("pop") / "run"
    train_in_process(run, *TINY, "loss=csac", "population=2", "seed=3")
    return run


def test_each_member_and_action_gets_a_row_with_its_training_seed_and_frames(population_run):
    rows = evaluate_checkpoint(population_run / CHECKPOINT, episodes=1, seed=0)
    assert [(r["seed"], r["action"]) for r in rows] == [(3, "mean"), (4, "mean"), (3, "mode"), (4, "mode")]
    assert {(r["env"], r["loss"], r["frames"], r["length"]) for r in rows} == {("Pendulum-v1", "csac", 400, 200)}


def test_the_same_evaluation_seed_replays_the_same_episodes(population_run):
    first = evaluate_checkpoint(population_run / CHECKPOINT, episodes=2, seed=5)
    again = evaluate_checkpoint(population_run / CHECKPOINT, episodes=2, seed=5)
    other = evaluate_checkpoint(population_run / CHECKPOINT, episodes=2, seed=6)
    assert [r["return"] for r in first] == [r["return"] for r in again]
    assert [r["return"] for r in first] != [r["return"] for r in other]


def test_mean_action_return_is_that_of_a_hand_stepped_deterministic_episode(tmp_path):
    run = tmp_path / "run"
    train_in_process(run, *TINY, "loss=sac")
    (row,) = evaluate_checkpoint(run / CHECKPOINT, actions=["mean"], episodes=1, seed=11)

    loss, cfg = load_run(run / CHECKPOINT)
    env = make_env(cfg["env"], seed=11)
    total, td = 0.0, env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(cfg["env"]["max_episode_steps"]):
            td = env.step(loss.actor_network(td))
            total += td["next", "reward"].item()
            if td["next", "done"].item():
                break
            td = td["next"]
    assert row["return"] == pytest.approx(total, rel=1e-6)


def test_mode_of_a_deterministic_policy_is_refused_in_one_line(tmp_path):
    run = tmp_path / "run"
    train_in_process(run, *TINY, "loss=td3")
    with pytest.raises(StartupError, match="action=mode.*loss=td3"):
        evaluate_checkpoint(run / CHECKPOINT, actions=["mean", "mode"])
    with pytest.raises(StartupError, match="action='median': allowed are mean, mode"):
        evaluate_checkpoint(run / CHECKPOINT, actions=["median"])


def test_paired_summary_reports_the_members_mode_minus_mean_difference():
    rows = [{"run": "r", "env": "E", "frames": 10, "seed": s, "action": a, "return": v}
            for s, a, v in [(0, "mean", 100.0), (1, "mean", 200.0), (0, "mode", 130.0), (1, "mode", 190.0)]]
    table = paired_summary(rows)
    assert "| r | E | 10 | 2 | 150 ± 71 | 160 ± 42 | +10 (1/2) |" in table


def test_command_line_writes_a_row_per_member_and_action_and_prints_the_table(population_run, tmp_path, capsys):
    out = tmp_path / "eval.csv"
    evaluate = load_script("recipes/evaluate.py")
    status = evaluate.main([str(population_run / "checkpoints"), "--episodes", "1", "--csv", str(out)])
    assert status == 0
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert [(r["run"], r["seed"], r["action"]) for r in rows] == [
        ("run", "3", "mean"), ("run", "4", "mean"), ("run", "3", "mode"), ("run", "4", "mode")]
    assert "| run | Pendulum-v1 | 400 | 2 |" in capsys.readouterr().out


def test_command_line_names_a_missing_checkpoint_and_exits_2(tmp_path, capsys):
    assert load_script("recipes/evaluate.py").main([str(tmp_path / "nowhere")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
