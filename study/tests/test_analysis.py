"""The study's analysis scripts: reward parts replayed from a policy, and the survival split of a
return read from evaluation curves (``study/analysis/``)."""
from __future__ import annotations

import pytest
import torch
from recipe_helpers import load_script


def _fixed_action_policy(dims, value=0.5):
    """The same action for every member: the reward terms are then gymnasium's own."""
    from tensordict.nn import TensorDictModule

    return TensorDictModule(lambda obs: torch.full((*obs.shape[:-1], dims), value),
                            in_keys=["observation"], out_keys=["action"])


def test_reward_parts_add_up_to_the_return_and_repeat_on_the_same_seeds():
    play = load_script("study/analysis/reward_parts.py").play
    rows = play(_fixed_action_policy(6), "HalfCheetah-v4", 2, episodes=2, seed=0, max_steps=50)
    assert len(rows) == 2
    for row in rows:
        assert row["length"] == 50
        assert row["return"] == pytest.approx(sum(v for k, v in row.items() if k.startswith("reward_")), abs=1e-6)
        assert row["reward_ctrl"] == pytest.approx(-0.1 * 6 * 0.25 * 50, rel=1e-6)  # HalfCheetah: 0.1 |a|^2 per step
    assert rows[0]["distance"] == pytest.approx(rows[1]["distance"])  # same seeds, same actions


def test_survival_split_recovers_the_distance_of_a_hopper_rollout_from_its_return_and_length():
    script = load_script("study/analysis/survival_split.py")
    # A fixed push topples the hopper: the episode ends on a fall, and the last step is paid too.
    play = load_script("study/analysis/reward_parts.py").play
    (row,) = play(_fixed_action_policy(3), "Hopper-v4", 1, episodes=1, seed=0, max_steps=1000)
    assert row["length"] < 1000
    split = script.RewardTerms.of("Hopper-v4").split(row["return"], row["length"])
    assert split["survival"] == row["length"]  # healthy reward 1 per step
    assert split["distance_low"] <= row["distance"] <= split["distance_high"]
    # With |a|^2 = 3 * 0.25 every step, the control cost is known exactly: 1e-3 * 0.75 per step.
    forward = row["return"] - row["length"] + 1e-3 * 0.75 * row["length"]
    assert row["distance"] == pytest.approx(forward * 0.008, abs=1e-6)


@pytest.mark.parametrize("env_name, kwargs", [("HalfCheetah-v4", {}), ("Ant-v4", {}),
                                              ("Hopper-v4", {"terminate_when_unhealthy": False})])
def test_survival_split_refuses_a_task_without_a_bounded_survival_bonus(env_name, kwargs):
    with pytest.raises(ValueError, match=f"{env_name}: the survival split needs"):
        load_script("study/analysis/survival_split.py").RewardTerms.of(env_name, **kwargs)


def test_survival_split_uses_the_reward_weights_a_run_gave_gymnasium():
    terms = load_script("study/analysis/survival_split.py").RewardTerms.of("Walker2d-v4", healthy_reward=2.0)
    assert terms.split(3000.0, 1000.0)["survival"] == 2000.0


def test_survival_split_reads_return_and_length_from_run_folders(tmp_path, capsys):
    from test_results import make_run

    for seed, final in ((0, 1800.0), (1, 2200.0)):  # make_run logs a length of 1000 at every evaluation
        make_run(tmp_path / f"s{seed}", task="Hopper", loss="sac", seed=seed, returns=[500.0, final, final, final])
    load_script("study/analysis/survival_split.py").main([str(tmp_path), "--last-k", "3"])
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| Hopper-v4"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[1:7] == ["sac", "2", "2000 ± 283", "1000", "1000", "1000–1003"]
    assert cells[7] == "8.0–8.0"  # 1000 forward reward x 0.008 s per step
    assert cells[8] == "6.4, 9.6"
