"""FrictionShift: the live MuJoCo model's friction changes at the right frame, in-process and in
MultiSyncCollector workers, with a step change or a linear ramp."""
from __future__ import annotations

import copy
import functools
import pickle

import numpy as np
import pytest
import torch

pytest.importorskip("mujoco", reason="the friction shift needs MuJoCo (gymnasium[mujoco])")

from torchrl.envs import TransformedEnv  # noqa: E402
from torchrl.envs.libs.gym import GymEnv, set_gym_backend  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from torchrl_csac.dynamics import (  # noqa: E402
    FrictionShift,
    add_friction_shift,
    friction_scale_at,
    logged_scale,
    make_frame_counter,
    mujoco_models,
    shifted_env_factory,
)

TASK = "HalfCheetah-v5"


def _gym_env(task: str = TASK):
    with set_gym_backend("gymnasium"):
        return GymEnv(task)


def _env(**shift_kwargs) -> TransformedEnv:
    env = TransformedEnv(_gym_env(), FrictionShift(**shift_kwargs))
    env.set_seed(0)
    return env


def _model(env):
    (model,) = mujoco_models(env)
    return model


def _original_friction():
    env = _gym_env()
    try:
        return np.array(_model(env).geom_friction, copy=True)
    finally:
        env.close()


def test_friction_scale_steps_or_ramps_from_the_configured_frame():
    assert friction_scale_at(99, 100, 2.5) == 1.0
    assert friction_scale_at(100, 100, 2.5) == 2.5
    assert friction_scale_at(10**9, 100, 2.5) == 2.5
    assert friction_scale_at(10**9, None, 2.5) == 1.0
    assert friction_scale_at(100, 100, 2.5, ramp_frames=10) == 1.0
    assert friction_scale_at(105, 100, 2.5, ramp_frames=10) == pytest.approx(1.75)
    assert friction_scale_at(110, 100, 2.5, ramp_frames=10) == 2.5
    assert friction_scale_at(500, 100, 0.5, ramp_frames=10) == 0.5  # lowering works too


def test_specs_and_step_change_at_the_right_frame():
    base = _original_friction()
    env = _env(at_frames=7, friction_scale=2.5)
    try:
        check_env_specs(env)  # steps the env: restart the count for the exact check below
        shift = env.transform
        shift.local_frames = 0
        model = _model(env)

        td = env.reset()
        np.testing.assert_allclose(model.geom_friction, base)
        assert td["friction_scale"].item() == 1.0
        seen = []
        for frame in range(12):
            td = env.rand_step(td)
            # what the live model holds now is what this frame (0-based index `frame`) ran with
            seen.append(float(model.geom_friction[0, 0] / base[0, 0]))
            assert td["next", "friction_scale"].item() == pytest.approx(seen[-1])
            td = td["next"]
        assert seen == pytest.approx([1.0] * 7 + [2.5] * 5)
        np.testing.assert_allclose(model.geom_friction, base * 2.5, rtol=1e-12)
        # resets keep the count and the friction
        env.reset()
        np.testing.assert_allclose(model.geom_friction, base * 2.5, rtol=1e-12)
        assert shift.frames == 12
    finally:
        env.close()


def test_ramp_scales_only_the_chosen_friction_columns():
    base = _original_friction()
    env = _env(at_frames=5, friction_scale=3.0, ramp_frames=4, columns=(0,))
    try:
        rollout = env.rollout(12, break_when_any_done=False)
        got = rollout["next", "friction_scale"].squeeze(-1).tolist()
        assert got == pytest.approx([1, 1, 1, 1, 1, 1.0, 1.5, 2.0, 2.5, 3, 3, 3])
        model = _model(env)
        np.testing.assert_allclose(model.geom_friction[:, 0], base[:, 0] * 3.0, rtol=1e-12)
        np.testing.assert_allclose(model.geom_friction[:, 1:], base[:, 1:])  # other columns untouched
        assert logged_scale(rollout) == pytest.approx(3.0)
    finally:
        env.close()


def test_no_shift_frame_keeps_and_logs_the_original_friction():
    env = _env(at_frames=None)
    try:
        rollout = env.rollout(5)
        assert (rollout["next", "friction_scale"] == 1).all()
    finally:
        env.close()


@pytest.mark.parametrize("kind", ["shared", "tensor"])
def test_shared_counter_counts_training_frames_and_not_evaluation_frames(kind):
    counter = make_frame_counter() if kind == "shared" else torch.zeros((), dtype=torch.int64)
    train_a = _env(at_frames=6, friction_scale=2.0, frame_counter=counter)
    train_b = _env(at_frames=6, friction_scale=2.0, frame_counter=counter)
    evaluation = _env(at_frames=6, friction_scale=2.0, frame_counter=counter, count_frames=False)
    try:
        a = train_a.rollout(3, break_when_any_done=False)
        b = train_b.rollout(4, break_when_any_done=False)  # frames 3..6 of the shared count
        assert a["next", "friction_scale"].squeeze(-1).tolist() == [1, 1, 1]
        assert b["next", "friction_scale"].squeeze(-1).tolist() == [1, 1, 1, 2]
        ev = evaluation.rollout(3, break_when_any_done=False)
        assert (ev["next", "friction_scale"] == 2).all()
        value = int(counter.item()) if kind == "tensor" else counter.value
        assert value == 7  # the evaluation env did not count
    finally:
        for env in (train_a, train_b, evaluation):
            env.close()


def test_copies_share_the_counter_not_the_model():
    counter = make_frame_counter(5)
    shift = FrictionShift(10, 2.0, frame_counter=counter)
    for other in (copy.deepcopy(shift), shift.clone()):
        assert other.frame_counter is counter
        assert other._models is None
    assert shift.frames == 5
    # TorchRL sends env factories to collector workers with cloudpickle: the count stays shared
    cloudpickle = pytest.importorskip("cloudpickle")
    for dumps in (pickle.dumps, cloudpickle.dumps):
        remote = pickle.loads(dumps(shift))
        assert remote.frame_counter.add(3) == counter.value
        assert remote.frames == counter.value
    assert counter.value == 11
    counter.set(0)
    assert shift.frames == 0


def test_add_friction_shift_from_a_config_section_and_none_for_no_shift():
    env = add_friction_shift(_gym_env(), {"at_frames": 2, "friction_scale": 2.5, "ramp_frames": 0})
    try:
        rollout = env.rollout(4)
        assert rollout["next", "friction_scale"].squeeze(-1).tolist() == [1, 1, 2.5, 2.5]
    finally:
        env.close()
    plain = add_friction_shift(_gym_env(), None)
    assert not isinstance(plain, TransformedEnv)
    plain.close()


def _collect_scales(make_env, frames_per_batch: int, batches: int):
    from torchrl.collectors import MultiSyncCollector

    collector = MultiSyncCollector(
        [make_env, make_env],
        policy=None,
        frames_per_batch=frames_per_batch,
        total_frames=frames_per_batch * batches,
        cat_results="stack",
    )
    try:
        return [batch["next", "friction_scale"].clone() for batch in collector]
    finally:
        collector.shutdown()


@pytest.mark.timeout(180)
@pytest.mark.parametrize("mode", ["shared_counter", "per_worker"])
def test_shift_in_multisync_collector_workers(mode):
    """Each worker owns its env copy. With the shared counter every frame gets its global index;
    per worker, each of the 2 workers counts its own frames times 2 (``frame_multiplier``). Either
    way batches 0 and 1 (frames 0..39) run with the original friction and batches 2, 3 with 2.5x.
    The scale is read back from each worker's live model and comes back in the collected data."""
    counter = make_frame_counter() if mode == "shared_counter" else None
    kwargs = {"frame_counter": counter} if counter is not None else {"frame_multiplier": 2}
    make_env = shifted_env_factory(
        functools.partial(_gym_env, TASK), {"at_frames": 40, "friction_scale": 2.5}, **kwargs
    )
    scales = _collect_scales(make_env, frames_per_batch=20, batches=4)
    assert [tuple(s.shape) for s in scales] == [(2, 10, 1)] * 4  # 2 workers x 10 frames
    for k, s in enumerate(scales):
        expected = 1.0 if k < 2 else 2.5
        assert torch.allclose(s, torch.full_like(s, expected)), (k, s.squeeze(-1))
    if counter is not None:
        assert counter.value == 80
