"""``torchrl_csac.samplers.EmphasizeRecentSampler`` (ERE) in TorchRL replay buffers."""
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_csac.samplers import EmphasizeRecentSampler


def _buffer(capacity=10_000, **kwargs):
    return TensorDictReplayBuffer(storage=LazyTensorStorage(capacity), batch_size=512,
                                  sampler=EmphasizeRecentSampler(**kwargs))


def _steps(start, stop):
    return TensorDict({"step": torch.arange(start, stop)}, [stop - start])


def test_kth_update_of_a_phase_draws_from_the_newest_c_k_transitions_only():
    """c_k = max(N * eta^(1000k/K), c_min), a window that shrinks over the K updates of a phase and
    starts again at the next extend."""
    rb = _buffer(updates_per_phase=4, eta=0.999, min_recent=300)
    rb.extend(_steps(0, 6000))
    windows = [max(int(6000 * 0.999 ** (k * 1000 / 4)), 300) for k in (1, 2, 3, 4)]
    assert windows == [4672, 3638, 2833, 2206]
    for window in windows:
        steps = rb.sample()["step"]
        assert steps.max() <= 5999 and steps.min() >= 6000 - window
    rb.extend(_steps(6000, 7000))  # a new phase: the first window again, over 7000 transitions
    steps = rb.sample()["step"]
    assert steps.min() >= 7000 - int(7000 * 0.999 ** 250) and steps.max() <= 6999


def test_window_never_falls_below_min_recent_nor_exceeds_the_buffer():
    sampler = EmphasizeRecentSampler(updates_per_phase=10, eta=0.5, min_recent=100)
    assert sampler.recent_count(10_000, 10) == 100
    assert sampler.recent_count(50, 1) == 50
    assert EmphasizeRecentSampler(10, eta=1.0, min_recent=1).recent_count(777, 10) == 777  # eta=1: uniform


def test_window_wraps_around_a_full_circular_storage():
    rb = _buffer(capacity=1000, updates_per_phase=1, eta=0.9995, min_recent=10)
    rb.extend(_steps(0, 2500))  # slots hold steps 1500..2499, the newest (2499) in slot 499
    window = max(int(1000 * 0.9995 ** 1000), 10)
    steps = rb.sample()["step"]
    assert steps.min() >= 2500 - window and steps.max() <= 2499
    assert (steps > 2000).any() and (steps < 2000).any()  # both sides of the wrap


def test_draws_cover_the_window_uniformly():
    rb = _buffer(updates_per_phase=1, eta=1.0, min_recent=1)
    rb.extend(_steps(0, 4))
    counts = torch.bincount(torch.cat([rb.sample()["step"] for _ in range(20)]), minlength=4)
    assert counts.min() > 0.2 * counts.sum()  # about 1/4 each


def test_state_round_trips_through_the_buffers_state_dict():
    rb = _buffer(updates_per_phase=3, eta=0.99, min_recent=5)
    rb.extend(_steps(0, 100))
    rb.sample()
    restored = _buffer(updates_per_phase=3, eta=0.99, min_recent=5)
    restored.load_state_dict(rb.state_dict())
    assert restored._sampler.state_dict() == rb._sampler.state_dict() == {"newest": 99, "updates": 1}


@pytest.mark.parametrize("kwargs,message", [
    ({"updates_per_phase": 0}, "updates_per_phase"),
    ({"updates_per_phase": 1, "eta": 0.0}, "eta"),
    ({"updates_per_phase": 1, "min_recent": 0}, "min_recent"),
])
def test_bad_arguments_are_refused_naming_them(kwargs, message):
    with pytest.raises(ValueError, match=message):
        EmphasizeRecentSampler(**kwargs)
