"""The recipe's robot tasks and the friction-shift scenario: short runs with their metrics logged
(the robot runs in this process; the friction shift's multi-process collector through the command
line)."""
from __future__ import annotations

import pytest
from recipe_helpers import TINY, compose, csv_scalar, run_train, train_in_process

from csac_recipe.config import ConfigError, validate

# The same tiny budget as the Pendulum smoke runs, on another env.
SHORT = [o for o in TINY if not o.startswith("env=")]


@pytest.mark.parametrize(
    "env, module, metrics",
    [
        ("pandareach", "panda_gym", ["success_rate"]),
        ("pandareach_dense", "panda_gym", ["success_rate"]),
        ("quadx_waypoints", "PyFlyt", ["waypoints_reached", "completion_rate", "collision_rate",
                                       "out_of_bounds_rate"]),
    ],
)
def test_robot_task_trains_and_logs_its_episode_metrics(tmp_path, env, module, metrics):
    pytest.importorskip(module, reason=f"env={env} needs the robots extra (pip install -e '.[robots]')")
    run_dir = tmp_path / env
    summary = train_in_process(run_dir, f"env={env}", *SHORT, "eval.every_frames=400", "eval.episodes=2")
    assert summary["frames"] == 400 and summary["updates"] > 0
    for name in metrics:
        assert csv_scalar(run_dir, f"eval/{name}"), name
    assert csv_scalar(run_dir, "eval/return")


def test_robot_task_population_logs_each_members_task_metrics(tmp_path):
    pytest.importorskip("panda_gym", reason="env=pandareach_dense needs the robots extra")
    run_dir = tmp_path / "panda_pop"
    summary = train_in_process(run_dir, "env=pandareach_dense", *SHORT, "population=2", "eval.every_frames=400",
                               "eval.episodes=2")
    assert summary["frames"] == 400 and summary["updates"] > 0
    for member in ("seed0", "seed1"):
        assert [step for step, _ in csv_scalar(run_dir / "members" / member, "eval/success_rate")] == [400]
        assert csv_scalar(run_dir / "members" / member, "train/success_rate")


@pytest.mark.slow  # two collector worker processes
def test_friction_shift_reaches_every_worker_at_the_configured_frame(tmp_path):
    run_dir = tmp_path / "shift"
    run_train(
        run_dir, "env=halfcheetah", *SHORT, "env.max_episode_steps=50", "collector=multi_sync",
        "collector.num_workers=2", "env.shift.at_frames=300", "env.shift.friction_scale=2.5",
        "eval.every_frames=600", "total_frames=600", timeout=400,
    )
    # Each logged value is the friction read back from the workers' live MuJoCo models.
    scale = dict(csv_scalar(run_dir, "train/friction_scale"))
    assert [scale[f] for f in (100, 200, 300)] == [1.0, 1.0, 1.0]
    assert [scale[f] for f in (400, 500, 600)] == [2.5, 2.5, 2.5]
    assert csv_scalar(run_dir, "eval/friction_scale") == [(600, 2.5)]


def test_friction_shift_is_refused_for_a_non_mujoco_task():
    with pytest.raises(ConfigError, match=r"env.shift.at_frames=10 is not allowed: expected null for a non-MuJoCo"):
        validate(compose("env=pendulum", "env.shift.at_frames=10"))


def test_robot_task_without_its_package_fails_at_start_up_with_the_install_hint(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "panda_gym" else real(name, *a))
    with pytest.raises(ConfigError, match=r"env.builder='pandareach' is not allowed: expected an installed panda-gym"):
        validate(compose("env=pandareach"))
