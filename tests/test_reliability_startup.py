"""Values that pass a bound but cannot run are refused at start-up: one line, exit 2, no run folder.

Non-finite numbers, seeds NumPy does not take, a population beyond the stated bound, and resume
overrides that change the shape of a tensor the checkpoint holds. And a resumed run writes only
into the folder that holds its checkpoints (a copy, not the original).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from recipe_helpers import CONF, TINY, TRAIN, compose, env
from test_reliability import _ckpt, _one_error, _save_checkpoints

from csac_recipe.checkpoint import refuse_shape_changes, resumed_run_config
from csac_recipe.config import MAX_POPULATION, MAX_SEED, ConfigError, validate


@pytest.mark.parametrize("override", [
    "collector.utd_ratio=inf", "optim.lr_actor=inf", "optim.lr_critic=nan", "loss.beta=inf", "loss.alpha_init=inf",
    "loss.target_entropy_per_action_dim=-inf", "loss.target_entropy=-inf", "env.shift.friction_scale=inf",
])
def test_a_non_finite_number_is_refused_for_every_float_key(override):
    key, value = override.split("=")
    with pytest.raises(ConfigError, match=rf"^{key}={value} is not allowed: expected "):
        validate(compose(*TINY, override))


def test_a_seed_numpy_does_not_take_is_refused_also_for_the_last_member_of_a_population():
    validate(compose(*TINY, f"seed={MAX_SEED}"))
    with pytest.raises(ConfigError, match=rf"^seed={MAX_SEED + 1} is not allowed: expected an integer in \[0, "):
        validate(compose(*TINY, f"seed={MAX_SEED + 1}"))
    with pytest.raises(ConfigError, match=rf"expected an integer in \[0, {MAX_SEED - 2}\] .*population=3"):
        validate(compose(*TINY, f"seed={MAX_SEED - 1}", "population=3"))


def test_a_population_beyond_the_stated_bound_is_refused_before_anything_is_built():
    with pytest.raises(ConfigError, match=rf"^population=100000 is not allowed: expected an integer in \[1, "
                                          rf"{MAX_POPULATION}\]"):
        validate(compose(*TINY, "population=100000"))
    validate(compose(*TINY, f"population={MAX_POPULATION}"))


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    return _save_checkpoints(tmp_path_factory.mktemp("saved") / "run").parent


@pytest.mark.parametrize("override, says", [
    ("network.hidden_sizes=[32,32]", "network.hidden_sizes=[32, 32] is not allowed: expected [16, 16], "),
    ("population=2", "population=2 is not allowed: expected 1, "),
    ("loss.num_qvalue_nets=3", "loss.num_qvalue_nets=3 is not allowed: expected 2, "),
])
def test_a_resume_override_that_changes_a_shape_in_the_checkpoint_is_refused(saved, override, says):
    ckpt = _ckpt(saved, 400)
    given = [f"resume={ckpt}", "total_frames=600", override]
    cfg, _ = resumed_run_config(compose(*given), ckpt, given, CONF)
    with pytest.raises(ConfigError) as info:
        refuse_shape_changes(validate(cfg, resumed_frames=400), ckpt)
    assert str(info.value).startswith(says) and "resumed checkpoint's" in str(info.value)
    same = [f"resume={ckpt}", "total_frames=600", "network.hidden_sizes=[16,16]"]
    cfg, _ = resumed_run_config(compose(*same), ckpt, same, CONF)
    refuse_shape_changes(validate(cfg, resumed_frames=400), ckpt)  # the checkpoint's own value


def _cli(tmp_path: Path, *overrides: str):
    return subprocess.run([sys.executable, str(TRAIN), *overrides, f"hydra.run.dir={tmp_path / 'outputs' / 'run'}"],
                          cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("override", ["collector.utd_ratio=inf", "seed=4294967296"])
def test_command_line_refuses_a_value_that_cannot_run_and_leaves_no_run_folder(tmp_path, override):
    proc = _cli(tmp_path, *TINY, override)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert _one_error(proc).startswith(f"error: {override} is not allowed: expected ")
    assert not (tmp_path / "outputs").exists()


def test_command_line_refuses_a_resume_that_changes_the_networks_and_leaves_no_run_folder(saved, tmp_path):
    shutil.copytree(saved, tmp_path / "src")
    proc = _cli(tmp_path, f"resume={_ckpt(tmp_path / 'src', 400)}", "total_frames=600", "network.hidden_sizes=[32,32]")
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert _one_error(proc).startswith("error: network.hidden_sizes=[32, 32] is not allowed: expected [16, 16]")
    assert not (tmp_path / "outputs").exists()


# ---------------------------------------------------------------------------------------------
# A run writes only into its own folder


def _digest(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_resuming_a_copied_run_writes_only_into_the_copy(tmp_path):
    from recipe_helpers import csv_scalar, run_train

    original, copy = tmp_path / "original", tmp_path / "copy"
    run_train(original, *TINY)
    shutil.copytree(original, copy, symlinks=True)  # as cp -a, or a folder received from elsewhere
    before = _digest(original)
    resumed = run_train(copy, f"resume={copy / 'checkpoints'}", "total_frames=600")
    assert _digest(original) == before  # every file of the original, byte for byte
    notes = [line for line in resumed.stderr.splitlines() if line.startswith("note: ")]
    assert f"note: checkpoint-000000000400 was written in run folder {original}; this run writes into {copy}, " \
           "the folder that holds it" in notes, resumed.stderr[-3000:]
    assert [s for s, _ in csv_scalar(copy, "train/updates")][-2:] == [500, 600]
