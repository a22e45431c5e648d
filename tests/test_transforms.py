"""``torchrl_csac.transforms.NStepTransform``: n-step transitions, and the losses' n-step targets."""
import pytest
import torch
from loss_builders import make_actor, make_batch, make_qvalue
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_csac import CSACLoss
from torchrl_csac.transforms import NStepTransform

GAMMA = 0.9
# A stream of 10 steps: the episode terminates at step 2, a new one is truncated (time limit) at
# step 6, and a third runs on. Step t has reward t + 1 and next observation 100 + t.
TERMINATED, TRUNCATED = {2}, {6}


def _stream(start: int, stop: int) -> TensorDict:
    t = torch.arange(start, stop)
    terminated = torch.tensor([[i in TERMINATED] for i in range(start, stop)])
    truncated = torch.tensor([[i in TRUNCATED] for i in range(start, stop)])
    return TensorDict({
        "observation": t.float().unsqueeze(-1),
        "next": {"observation": (100 + t).float().unsqueeze(-1), "reward": (t + 1).float().unsqueeze(-1),
                 "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
    }, [stop - start])


def _hand_nstep(t: int, n: int, length: int = 10):
    """(summed reward, next observation, steps, terminated, truncated) of the n-step transition from t."""
    total, k = 0.0, 0
    while True:
        step = t + k
        total += GAMMA ** k * (step + 1)
        k += 1
        if step in TERMINATED or step in TRUNCATED or k == n or step == length - 1:
            return total, 100 + step, k, step in TERMINATED, step in TRUNCATED


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_nstep_transitions_in_a_replay_buffer_match_the_hand_computed_ones(n):
    """Over two extends (the windows cross the boundary), rewards, next observations, steps and
    end flags are those of the step each window ends on: a termination inside the window stops
    the bootstrap, a truncation ends the window and keeps the bootstrap."""
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=4)
    rb.append_transform(NStepTransform(n, GAMMA))
    rb.extend(_stream(0, 6))
    rb.extend(_stream(6, 10))
    stored = rb[:]
    assert len(stored) == 10 - n  # the last n wait for the next extend
    for row in range(len(stored)):
        t = int(stored["observation"][row])
        reward, next_obs, steps, terminated, truncated = _hand_nstep(t, n)
        assert stored["next", "reward"][row].item() == pytest.approx(reward), t
        assert stored["next", "observation"][row].item() == next_obs, t
        assert stored["steps_to_next_obs"][row].item() == steps, t
        assert stored["next", "terminated"][row].item() is terminated, t
        assert stored["next", "truncated"][row].item() is truncated, t
        assert stored["next", "done"][row].item() is (terminated or truncated), t
    assert "gamma" not in stored.keys() and ("next", "original_reward") not in stored.keys(True)


def test_target_with_k_steps_to_the_next_state_discounts_the_whole_bootstrap_by_gamma_to_the_k():
    """A transition with ``steps_to_next_obs = k`` gets r + gamma^k * (soft value - beta KL) at the
    next state: the same target as a one-step loss with discount gamma^k."""
    torch.manual_seed(0)
    loss = CSACLoss(make_actor(), make_qvalue(), beta=0.3, alpha_init=0.5)
    with torch.no_grad():  # a prior away from the actor: a non-zero KL in the target
        loss.prior_actor_network_params.apply_(lambda p: p.add_(0.2 * torch.randn_like(p)))
    batch = make_batch(32, done_every=5)
    k = torch.randint(1, 4, (32,))
    loss.make_value_estimator(gamma=0.97)
    torch.manual_seed(1)
    nstep = loss._compute_target_v2(batch.clone().set("steps_to_next_obs", k))
    one_step = torch.empty(32)
    for kk in (1, 2, 3):
        loss.make_value_estimator(gamma=0.97 ** kk)
        torch.manual_seed(1)
        one_step[k == kk] = loss._compute_target_v2(batch.clone())[k == kk]
    torch.testing.assert_close(nstep, one_step)
