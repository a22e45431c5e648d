"""Robot task envs: PandaReach (panda-gym) and QuadX-Waypoints (PyFlyt) build, pass TorchRL's
``check_env_specs``, and carry their task metrics (success, waypoints, collisions, out of
bounds) in the data. The env tests skip where the optional packages are not installed
(``pip install -e ".[robots]"``)."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from torchrl_csac.robots import (
    METRICS,
    PANDA_INFO,
    QUADX_INFO,
    InfoFlagReader,
    episode_metrics,
    make_pandareach_env,
    make_quadx_waypoints_env,
    merge_episode_metrics,
)


def _needs(module: str):
    return pytest.importorskip(module, reason=f"{module} is not installed (the `robots` extra)")


# ---------------------------------------------------------------------------------------------
# No simulator needed
# ---------------------------------------------------------------------------------------------


def test_info_reader_reads_python_scalars_and_fills_missing():
    reader = InfoFlagReader({"is_success": torch.bool, "num_targets_reached": torch.int64})
    td = reader({"is_success": True, "num_targets_reached": 3}, TensorDict({}, []))
    assert td["is_success"].dtype == torch.bool and td["is_success"].tolist() == [True]
    assert td["num_targets_reached"].dtype == torch.int64 and td["num_targets_reached"].tolist() == [3]
    td = reader({"is_success": np.array(False)}, TensorDict({}, []))  # numpy 0-d, missing key
    assert td["is_success"].tolist() == [False] and td["num_targets_reached"].tolist() == [0]
    assert reader.info_spec.is_in(td.select(*reader.fields))
    batched = InfoFlagReader({"collision": torch.bool}, batch_size=(2,))
    td = batched({"collision": np.array([True, False])}, TensorDict({}, [2]))
    assert td["collision"].shape == (2, 1) and batched.info_spec["collision"].shape == (2, 1)


def test_episode_metrics_reads_last_steps():
    done = torch.tensor([False, True, False, False, True]).unsqueeze(-1)
    data = TensorDict(
        {
            "next": {
                "done": done,
                "collision": torch.tensor([False, True, False, False, False]).unsqueeze(-1),
                "num_targets_reached": torch.tensor([0, 1, 1, 2, 3]).unsqueeze(-1),
            }
        },
        [5],
    )
    got = episode_metrics(data)
    assert got == {"collision_rate": 0.5, "waypoints_reached": 2.0, "episodes": 2.0}
    assert episode_metrics(data[:1]) == {}  # no episode finished
    assert episode_metrics(TensorDict({"next": {"done": done}}, [5])) == {}  # e.g. MuJoCo data
    assert set(METRICS.values()) == set(PANDA_INFO) | set(QUADX_INFO)


def test_merge_episode_metrics_weights_by_episodes():
    parts = [{"success_rate": 1.0, "episodes": 1.0}, {}, {"success_rate": 0.25, "episodes": 3.0}]
    assert merge_episode_metrics(parts) == {"success_rate": 0.4375, "episodes": 4.0}
    assert merge_episode_metrics([{}, {}]) == {}


# ---------------------------------------------------------------------------------------------
# PandaReach
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dense", [False, True])
def test_pandareach_specs_and_success_flag(dense):
    _needs("panda_gym")
    env = make_pandareach_env(dense=dense, seed=0)
    try:
        check_env_specs(env)
        assert env.observation_spec["observation"].shape == (12,)
        assert env.observation_spec["observation"].dtype == torch.float32
        assert env.action_spec.shape == (3,) and env.action_spec.dtype == torch.float32
        for key in ("achieved_goal", "desired_goal"):
            assert key not in env.observation_spec.keys()
        rollout = env.rollout(120, break_when_any_done=False)
        nxt = rollout["next"]
        assert nxt["is_success"].dtype == torch.bool and nxt["is_success"].shape == (120, 1)
        # panda-gym ends an episode exactly when it succeeds; the rest end at the 50-step limit
        assert torch.equal(nxt["terminated"], nxt["is_success"])
        assert (nxt["step_count"][nxt["truncated"]] == 50).all()
        metrics = episode_metrics(rollout)
        assert set(metrics) == {"success_rate", "episodes"} and metrics["episodes"] >= 2
        if not dense:
            assert torch.equal(nxt["reward"] == 0, nxt["is_success"])  # sparse: 0 on success, else -1
    finally:
        env.close()


def test_pandareach_observation_is_joint_state_then_achieved_then_desired_goal():
    _needs("panda_gym")
    env = make_pandareach_env(seed=2)
    try:
        obs = env.reset()["observation"].numpy()
        raw = env.base_env._env.unwrapped._get_obs()  # the current state's dict observation
        expected = np.concatenate([raw["observation"], raw["achieved_goal"], raw["desired_goal"]])
        np.testing.assert_allclose(obs, expected, rtol=1e-6)
    finally:
        env.close()


def _goals(seed: int, episodes: int) -> list[np.ndarray]:
    env = make_pandareach_env(seed=seed)
    try:
        return [env.reset()["observation"][9:12].numpy().copy() for _ in range(episodes)]
    finally:
        env.close()


def test_pandareach_every_episode_is_reproducible_from_the_seed():
    """panda-gym alone draws the goals of unseeded resets from a fresh generator; with the env's
    ``SeededResets`` every episode's goal follows from the seed."""
    _needs("panda_gym")
    first, again, other = _goals(5, 3), _goals(5, 3), _goals(6, 3)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(first[1], first[2])  # a new goal each episode
    assert not any(np.allclose(a, b) for a, b in zip(first, other))


def test_pandareach_in_a_collector_and_serial_batch():
    _needs("panda_gym")
    from torchrl.collectors import Collector

    env = make_pandareach_env(num_envs=2, seed=1, max_episode_steps=20)
    try:
        check_env_specs(env)
        assert env.batch_size == (2,) and env.observation_spec["is_success"].shape == (2, 1)
        collector = Collector(env, policy=None, frames_per_batch=60, total_frames=60)
        batch = next(iter(collector))
        collector.shutdown()
        assert {"is_success", "episode_reward", "step_count"} <= set(batch["next"].keys())
        assert episode_metrics(batch)["episodes"] >= 2
    finally:
        if not env.is_closed:
            env.close()


# ---------------------------------------------------------------------------------------------
# QuadX-Waypoints
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quadx():
    _needs("PyFlyt")
    env = make_quadx_waypoints_env(seed=0)  # each PyFlyt build/reset costs up to seconds
    yield env
    env.close()


def test_quadx_specs_and_metrics(quadx):
    check_env_specs(quadx)
    assert quadx.observation_spec["observation"].shape == (27,)
    assert quadx.observation_spec["observation"].dtype == torch.float32
    assert quadx.action_spec.shape == (4,) and quadx.action_spec.dtype == torch.float32
    rollout = quadx.rollout(150, break_when_any_done=False)
    nxt = rollout["next"]
    for key, dtype in QUADX_INFO.items():
        assert nxt[key].dtype == dtype and nxt[key].shape == (150, 1)
    # collisions and leaving the dome are the terminations
    assert torch.equal(nxt["terminated"], nxt["collision"] | nxt["out_of_bounds"])
    metrics = episode_metrics(rollout)
    assert set(metrics) == {"waypoints_reached", "completion_rate", "collision_rate", "out_of_bounds_rate", "episodes"}
    assert metrics["episodes"] >= 1  # random actions crash or fly off within ~20-60 steps
    assert metrics["collision_rate"] + metrics["out_of_bounds_rate"] > 0


def test_quadx_time_limit_is_a_truncation(quadx):
    _needs("PyFlyt")
    env = make_quadx_waypoints_env(seed=0, max_episode_steps=4)
    try:
        hover = torch.tensor([0.0, 0.0, 0.0, 0.5])  # rates 0, mid thrust: stays up for 4 steps
        rollout = env.rollout(4, lambda td: td.set("action", hover), break_when_any_done=False)
        assert rollout["next", "truncated"].squeeze(-1).tolist() == [False, False, False, True]
        assert not rollout["next", "terminated"].any()
    finally:
        env.close()
    assert make_quadx_waypoints_env.__kwdefaults__["max_episode_steps"] is None  # default: 30 Hz x 10 s
    assert quadx.transform[1].max_steps == 300


def test_quadx_reset_prints_nothing_when_quiet(quadx, capfd):
    """PyBullet prints ``argv[0]=`` and PyFlyt a cursor-up escape at every reset unless silenced."""
    capfd.readouterr()
    quadx.reset()
    out = capfd.readouterr().out
    assert "argv[0]" not in out and "\x1b[" not in out
