"""The installed application: a wheel built from this tree, installed into a fresh virtual
environment, gives the ``csac-train`` command, which trains and resumes a run from an empty folder
with the recipe's ``conf/`` read from the installed package."""
from __future__ import annotations

import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHORT_RUN = [
    "env=pendulum", "collector.init_random_frames=200", "collector.frames_per_batch=100",
    "network.hidden_sizes=[16,16]", "replay_buffer.batch_size=32", "eval.every_frames=200", "eval.episodes=1",
    "logger=csv", "progress_bar=false",
]


def _run(cmd, cwd, timeout=300) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return proc


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_wheel_installs_a_csac_train_command_that_trains_and_resumes_from_an_empty_folder(tmp_path):
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", wheels, ROOT], tmp_path)
    (wheel,) = wheels.glob("torchrl_csac-*.whl")
    # The dependencies come from this environment (system site packages); the package itself only
    # from the wheel, which the new environment's own site-packages puts first on the path.
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    python, script = env_dir / "bin" / "python", env_dir / "bin" / "csac-train"
    _run([python, "-m", "pip", "install", "--no-deps", "--force-reinstall", wheel], tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    located = _run([python, "-c", "import csac_recipe.training as t; print(t.__file__); print(t.CONF_DIR)"],
                   empty).stdout.split()
    assert all(str(env_dir) in path for path in located), located  # the wheel's module and its own conf/
    assert (Path(located[1]) / "config.yaml").is_file() and (Path(located[1]) / "env" / "pendulum.yaml").is_file()

    out = _run([script, *SHORT_RUN, "total_frames=400", "hydra.run.dir=run"], empty)
    assert "finished: 400 frames" in out.stdout
    resumed = _run([script, *SHORT_RUN, "total_frames=600", "resume=run/checkpoints", "hydra.run.dir=run2"], empty)
    assert "finished: 600 frames" in resumed.stdout
    sweep = _run([script, "-m", *SHORT_RUN, "total_frames=300", "seed=0,1", "hydra.sweep.dir=sweep"], empty)
    assert sweep.stdout.count("finished: 300 frames") == 2
    assert len([p for p in (empty / "sweep").iterdir() if (p / "checkpoints").is_dir()]) == 2


def test_every_module_and_config_file_is_listed_for_the_wheel():
    """pyproject.toml lists the packages by name (conf/ is mapped into the recipe package): a new
    subpackage or config folder must be added there."""
    import tomllib

    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(setup["packages"])
    for init in (ROOT / "torchrl_csac").rglob("__init__.py"):
        assert ".".join(init.parent.relative_to(ROOT).parts) in packages, init
    patterns = setup["package-data"]["csac_recipe.conf"]
    conf = ROOT / "conf"
    shipped = {p for pattern in patterns for p in conf.glob(pattern)}
    assert shipped == set(conf.rglob("*.yaml"))
