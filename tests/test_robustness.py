"""Evaluating checkpoints over a grid of dynamics (``recipes/robustness.py``,
``csac_recipe.robustness``, ``torchrl_csac.dynamics.ModelScaler``)."""
from __future__ import annotations

import csv
import importlib.util

import numpy as np
import pytest
from recipe_helpers import ROOT, TINY, train_in_process

pytest.importorskip("mujoco", reason="the dynamics grid needs MuJoCo (gymnasium[mujoco])")

from csac_recipe.envs import make_env  # noqa: E402
from csac_recipe.errors import StartupError  # noqa: E402
from csac_recipe.evaluation import evaluate_checkpoint  # noqa: E402
from csac_recipe.robustness import (  # noqa: E402
    CSV_COLUMNS,
    PRESETS,
    Grid,
    arm_summary,
    evaluate_grid,
    member_scores,
    parse_scales,
    read_grid_csv,
    write_grid_csv,
)
from torchrl_csac.dynamics import ModelScaler, mujoco_models  # noqa: E402

CHECKPOINT = "checkpoints/checkpoint-000000000200"
# HalfCheetah with 50-step episodes and 10 updates: a checkpoint in seconds. The policies need
# not be good; the tests compare evaluations of the same policy.
SHORT = [*TINY, "env=halfcheetah", "env.max_episode_steps=50", "eval=none", "total_frames=200",
         "collector.init_random_frames=100", "collector.utd_ratio=0.1", "checkpoint.every_frames=200", "seed=3"]
HALFCHEETAH = {"task": "HalfCheetah", "version": "v4", "max_episode_steps": 50}


@pytest.fixture(scope="module")
def population_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("pop") / "run"
    train_in_process(run, *SHORT, "loss=csac", "population=2")
    return run


@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("single") / "run"
    train_in_process(run, *SHORT, "loss=sac")
    return run


def _cli():
    """``recipes/robustness.py`` as a module (``recipes`` is no package)."""
    spec = importlib.util.spec_from_file_location("robustness_cli", ROOT / "recipes" / "robustness.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nominal_model():
    import gymnasium as gym

    env = gym.make("HalfCheetah-v4")
    try:
        model = env.unwrapped.model
        return np.array(model.geom_friction, copy=True), np.array(model.body_mass, copy=True)
    finally:
        env.close()


# ------------------------------------------------------------------------------------------- the model
def test_scales_are_written_into_each_members_live_model_and_one_restores_it():
    friction, mass = _nominal_model()
    env = make_env(HALFCHEETAH, num_envs=2)
    try:
        scaler = ModelScaler(mujoco_models(env), body="bthigh")
        scaler.set(friction_scale=2.5, mass_scale=0.5)
        # read from each sub-env's own gymnasium env, not through the scaler
        live = [sub._env.unwrapped.model for sub in env.base_env._envs]
        assert len(live) == 2
        for model in live:
            np.testing.assert_allclose(model.geom_friction, friction * 2.5, rtol=1e-12)
            assert model.body_mass[2] == pytest.approx(mass[2] * 0.5, rel=1e-12)  # bthigh is body 2
            np.testing.assert_array_equal(np.delete(model.body_mass, 2), np.delete(mass, 2))
        assert scaler.read_back() == [pytest.approx((2.5, 0.5))] * 2
        scaler.set(friction_scale=0.1, mass_scale=3.0)  # from nominal, not from the previous scales
        np.testing.assert_allclose(live[0].geom_friction, friction * 0.1, rtol=1e-12)
        scaler.set(1.0, 1.0)
        for model in live:
            np.testing.assert_array_equal(model.geom_friction, friction)
            np.testing.assert_array_equal(model.body_mass, mass)
    finally:
        env.close()


def test_torso_is_the_default_body():
    _, mass = _nominal_model()
    env = make_env(HALFCHEETAH)
    try:
        scaler = ModelScaler(mujoco_models(env))
        scaler.set(mass_scale=7.0)
        assert env.base_env._env.unwrapped.model.body_mass[1] == pytest.approx(mass[1] * 7.0)
        assert scaler.nominal_mass == [pytest.approx(mass[1])]
    finally:
        env.close()


@pytest.mark.parametrize("body, message", [
    ("tail", "body='tail': the model has no such body; its bodies are world, torso, bthigh, bshin, bfoot, "
             "fthigh, fshin, ffoot"),
    ("world", "body='world': its nominal mass is 0, so it has no mass to scale"),
])
def test_a_body_without_a_mass_to_scale_is_refused_in_one_line_naming_the_bodies(body, message):
    env = make_env(HALFCHEETAH)
    try:
        with pytest.raises(ValueError) as err:
            ModelScaler(mujoco_models(env), body=body)
    finally:
        env.close()
    assert str(err.value) == message


@pytest.mark.parametrize("friction, mass, message", [
    (0.0, 1.0, "friction_scale=0.0: must be a positive finite number"),
    (1.0, -2.0, "mass_scale=-2.0: must be a positive finite number"),
    (float("nan"), 1.0, "friction_scale=nan: must be a positive finite number"),
])
def test_a_non_positive_scale_is_refused_in_one_line_naming_it(friction, mass, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        Grid((friction,), (mass,))
    env = make_env(HALFCHEETAH)
    try:
        with pytest.raises(ValueError, match=f"^{message}$"):
            ModelScaler(mujoco_models(env)).set(friction, mass)
    finally:
        env.close()


# ------------------------------------------------------------------------------------------- the grid
def test_grid_points_are_friction_major_and_scale_lists_parse():
    grid = Grid((0.5, 1.0), (1.0, 2.0, 3.0))
    assert grid.points() == [(0.5, 1.0), (0.5, 2.0), (0.5, 3.0), (1.0, 1.0), (1.0, 2.0), (1.0, 3.0)]
    assert len(grid) == 6
    assert parse_scales("0.1:3.0:10") == (0.1, 0.422222, 0.744444, 1.06667, 1.38889, 1.71111, 2.03333, 2.35556,
                                          2.67778, 3.0)
    assert parse_scales("0.5, 1,2") == (0.5, 1.0, 2.0)
    with pytest.raises(ValueError, match=r"^--mass='1:2': give LOW:HIGH:N"):
        parse_scales("1:2", "--mass")


def test_presets_span_rrls_bounds_with_ten_points_per_dimension():
    expected = {"rrls-halfcheetah-1d": ("HalfCheetah", (0.1, 3.0), (1.0, 1.0), 1),
                "rrls-halfcheetah-2d": ("HalfCheetah", (0.1, 4.0), (0.1, 7.0), 10),
                "rrls-hopper-1d": ("Hopper", (0.1, 3.0), (1.0, 1.0), 1),
                "rrls-hopper-2d": ("Hopper", (0.1, 3.0), (0.1, 3.0), 10)}
    assert set(PRESETS) == set(expected)
    for name, (task, friction, mass, mass_points) in expected.items():
        preset = PRESETS[name]
        assert preset.task == task and preset.grid.body == "torso"
        assert len(preset.grid.friction_scales) == 10 and len(preset.grid.mass_scales) == mass_points
        assert (preset.grid.friction_scales[0], preset.grid.friction_scales[-1]) == friction
        assert (preset.grid.mass_scales[0], preset.grid.mass_scales[-1]) == mass
        assert np.allclose(np.diff(preset.grid.friction_scales), (friction[1] - friction[0]) / 9, atol=1e-5)


# ------------------------------------------------------------------------------------------- evaluation
@pytest.mark.parametrize("run", ["population_run", "single_run"])
def test_grid_point_at_nominal_scales_reproduces_the_ordinary_evaluation_of_its_seed(run, request):
    path = request.getfixturevalue(run) / CHECKPOINT
    # point 2 of the four, (1.0, 1.0), is seeded with seed + 2 and comes after points that changed the model
    rows = evaluate_grid(path, Grid((0.1, 1.0), (1.0, 3.0)), episodes=2, seed=10)
    ordinary = evaluate_checkpoint(path, actions=["mean"], episodes=2, seed=12)
    seeds = [r["seed"] for r in ordinary]

    def mean_return(seed, friction, mass):
        return np.mean([r["return"] for r in rows
                        if (r["seed"], r["friction_scale"], r["mass_scale"]) == (seed, friction, mass)])

    assert [mean_return(s, 1.0, 1.0) for s in seeds] == pytest.approx([r["return"] for r in ordinary], rel=1e-6)
    for s in seeds:  # the scaled model is the one played, in each dimension
        assert mean_return(s, 0.1, 1.0) != mean_return(s, 1.0, 1.0)
        assert mean_return(s, 1.0, 3.0) != mean_return(s, 1.0, 1.0)


def test_each_member_point_and_episode_gets_a_row_with_its_training_seed(population_run):
    rows = evaluate_grid(population_run / CHECKPOINT, Grid((0.5, 1.0), (1.0, 2.0)), episodes=2, seed=0)
    assert len(rows) == 2 * 4 * 2
    assert {tuple(sorted(r)) for r in rows} == {tuple(sorted(CSV_COLUMNS))}
    assert {(r["env"], r["algorithm"], r["checkpoint_frames"]) for r in rows} == {("HalfCheetah-v4", "csac", 200)}
    assert sorted({(r["seed"], r["friction_scale"], r["mass_scale"], r["episode"]) for r in rows}) == [
        (s, f, m, e) for s in (3, 4) for f in (0.5, 1.0) for m in (1.0, 2.0) for e in (0, 1)]


def test_the_same_seed_replays_the_same_grid(population_run):
    grid = Grid((0.5,), (2.0,))
    first = evaluate_grid(population_run / CHECKPOINT, grid, seed=4)
    again = evaluate_grid(population_run / CHECKPOINT, grid, seed=4)
    other = evaluate_grid(population_run / CHECKPOINT, grid, seed=5)
    assert [r["return"] for r in first] == [r["return"] for r in again]
    assert [r["return"] for r in first] != [r["return"] for r in other]


def test_a_preset_for_another_task_or_a_missing_body_is_refused_in_one_line(single_run):
    with pytest.raises(StartupError, match=r"^the grid is for Hopper; the run at .* is HalfCheetah-v4$"):
        evaluate_grid(single_run / CHECKPOINT, PRESETS["rrls-hopper-2d"].grid, task="Hopper")
    with pytest.raises(StartupError, match=r"^HalfCheetah-v4: body='thigh': the model has no such body; its bodies "
                                           r"are world, torso, bthigh"):
        evaluate_grid(single_run / CHECKPOINT, Grid(body="thigh"))


# ------------------------------------------------------------------------------------------- summary
def _rows(algorithm, seed, returns):
    """Long-CSV rows of one member: ``returns[(friction, mass)]`` lists the episodes' returns."""
    return [{"env": "E", "algorithm": algorithm, "seed": seed, "checkpoint_frames": 100, "friction_scale": f,
             "mass_scale": m, "episode": e, "return": v}
            for (f, m), values in returns.items() for e, v in enumerate(values)]


def test_member_average_and_worst_case_are_over_the_points_episode_means():
    rows = _rows("sac", 0, {(0.5, 1.0): [10.0, 30.0], (1.0, 1.0): [40.0, 60.0], (2.0, 1.0): [5.0, 25.0]})
    (member,) = member_scores(rows)
    assert member["points"] == 3
    assert member["average_return"] == pytest.approx((20 + 50 + 15) / 3)
    assert member["worst_return"] == 15.0  # the point means are 20, 50, 15
    assert (member["worst_friction_scale"], member["worst_mass_scale"]) == (2.0, 1.0)


def test_arm_summary_reports_the_iqm_of_members_and_p_over_the_baseline():
    rows = []
    # sac members: average = worst + 10 (points at 1.0 and 2.0 friction)
    for seed, worst in enumerate([100.0, 200.0, 300.0, 1000.0]):
        rows += _rows("sac", seed, {(1.0, 1.0): [worst + 20], (2.0, 1.0): [worst]})
    for seed, worst in enumerate([150.0, 250.0, 350.0, 0.0]):
        rows += _rows("csac", seed, {(1.0, 1.0): [worst], (2.0, 1.0): [worst + 40]})
    members = member_scores(rows)
    arms = {a["algorithm"]: a for a in arm_summary(members, reps=500)}
    # IQM of 4 scores: the mean of the middle two
    assert arms["sac"]["worst_iqm"] == pytest.approx((200 + 300) / 2)
    assert arms["sac"]["average_iqm"] == pytest.approx((210 + 310) / 2)
    assert arms["csac"]["worst_iqm"] == pytest.approx((150 + 250) / 2)
    assert arms["csac"]["average_iqm"] == pytest.approx((170 + 270) / 2)
    # P(csac > sac) over the 16 pairs of worst cases: 150 > 100; 250 > 100, 200; 350 > 100, 200, 300
    assert arms["csac"]["worst_p"] == pytest.approx(6 / 16)
    # averages: csac 170, 270, 370, 20 against sac 110, 210, 310, 1010
    assert arms["csac"]["average_p"] == pytest.approx(6 / 16)
    for stat in ("worst", "average"):
        assert arms["csac"][f"{stat}_p_low"] <= arms["csac"][f"{stat}_p"] <= arms["csac"][f"{stat}_p_high"]
        assert arms["csac"][f"{stat}_iqm_low"] <= arms["csac"][f"{stat}_iqm"] <= arms["csac"][f"{stat}_iqm_high"]
    assert np.isnan(arms["sac"]["worst_p"])  # the baseline is not compared with itself
    assert arms["csac"]["members"] == 4


def test_members_evaluated_on_different_grids_are_refused_in_one_line():
    rows = _rows("sac", 0, {(1.0, 1.0): [1.0]}) + _rows("csac", 0, {(2.0, 1.0): [1.0]})
    with pytest.raises(ValueError, match=r"^E at 100 frames: csac seed 0 was evaluated on 1 grid points, another "
                                         r"member on 1 other ones"):
        member_scores(rows)


def test_an_episode_given_twice_is_refused_in_one_line():
    rows = _rows("sac", 0, {(1.0, 1.0): [1.0]})
    with pytest.raises(ValueError, match=r"^E at 100 frames: sac seed 0 has episode 0 at friction x1, mass x1 twice; "
                                         r"give each checkpoint once$"):
        member_scores(rows + rows)


def test_a_run_without_a_mujoco_env_is_refused_in_one_line(tmp_path):
    run = tmp_path / "pendulum"
    train_in_process(run, *TINY, "eval=none", "total_frames=200", "collector.init_random_frames=100",
                     "collector.utd_ratio=0.1")
    with pytest.raises(StartupError, match=r"^Pendulum-v1: the grid scales a MuJoCo model's friction and masses; "
                                           r"the run at .* has no MuJoCo env$"):
        evaluate_grid(run / CHECKPOINT, Grid())


def test_long_csv_round_trips_every_value_exactly(tmp_path):
    rows = _rows("sac", 3, {(0.422222, 1.0): [-12.345678901234, 7.0]})
    path = write_grid_csv(rows, tmp_path / "r.csv")
    assert path.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    assert read_grid_csv(path) == rows


# ------------------------------------------------------------------------------------------- command line
def test_command_line_writes_the_long_csv_the_summary_and_a_heatmap_per_arm(population_run, single_run, tmp_path,
                                                                              capsys):
    robustness = _cli()
    out = tmp_path / "rob"
    status = robustness.main([str(population_run / "checkpoints"), str(single_run / "checkpoints"),
                              "--friction", "0.5,1", "--mass", "1:2:2", "--reps", "200", "--out", str(out)])
    assert status == 0
    with open(out / "robustness.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == (2 + 1) * 4  # members x points, one episode each
    assert {(r["algorithm"], r["seed"]) for r in rows} == {("csac", "3"), ("csac", "4"), ("sac", "3")}
    with open(out / "members.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 3
    summary = (out / "summary.md").read_text()
    assert "## HalfCheetah-v4, 200 frames (4 grid points)" in summary
    assert "| csac | 2 |" in summary and "| sac | 1 |" in summary
    assert summary in capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.png")) == ["heatmap_HalfCheetah-v4_csac_200.png",
                                                         "heatmap_HalfCheetah-v4_sac_200.png"]
    # the summary again from the CSV alone, with nothing evaluated
    again = tmp_path / "again"
    assert robustness.main(["--from-csv", str(out / "robustness.csv"), "--reps", "200", "--out", str(again)]) == 0
    assert (again / "members.csv").read_text() == (out / "members.csv").read_text()


@pytest.mark.parametrize("args, message", [
    (["--mass", "-1"], "error: mass_scale=-1.0: must be a positive finite number"),
    (["--body", "tail"], "error: HalfCheetah-v4: body='tail': the model has no such body; its bodies are world, "),
    (["--preset", "rrls-hopper-2d"], "error: the grid is for Hopper; the run at "),
])
def test_command_line_reports_bad_input_in_one_line_and_exits_2(single_run, tmp_path, capsys, args, message):
    robustness = _cli()
    assert robustness.main([str(single_run / CHECKPOINT), *args, "--out", str(tmp_path / "rob")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
