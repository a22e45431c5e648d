"""CSACLoss on a batch it cannot train on: one line naming the key and what was expected, before
anything runs; and the check's cost, one full check per batch layout."""

from __future__ import annotations

import re

import pytest
import torch
from loss_builders import (
    N_ACT,
    N_OBS,
    composite_spec,
    make_actor,
    make_batch,
    make_composite_actor,
    make_normal_actor,
    make_qvalue,
)
from tensordict import LazyStackedTensorDict
from torch import nn
from torchrl.data import Bounded, Composite
from torchrl.modules import MLP, ValueOperator

import torchrl_csac.objectives._checks as checks
from torchrl_csac import CSACLoss

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")


def make_loss(actor=None, qvalue=None, **kwargs) -> CSACLoss:
    loss = CSACLoss(actor or make_actor(), qvalue or make_qvalue(), beta=0.1, **kwargs)
    loss.make_value_estimator(gamma=0.9)
    return loss


def raises_one_line(error, match, loss, batch):
    with pytest.raises(error, match=match) as err:
        loss(batch)
    assert "\n" not in str(err.value)


def cast_floats(batch, dtype):
    return batch.apply(lambda t: t.to(dtype) if t.is_floating_point() else t)


def test_a_valid_batch_passes_and_leaves_the_prior_schedule_as_it_was_after_a_refused_one():
    loss = make_loss()
    bad = make_batch(4)
    bad["action"] = torch.rand(4, N_ACT + 1)
    with pytest.raises(ValueError):
        loss(bad)
    assert loss.prior_updates == 0  # refused before the prior moved
    loss(make_batch(4))
    assert loss.prior_updates == 1


@pytest.mark.parametrize("batch", [(0,), (3, 0)])
def test_an_empty_batch_fails_in_one_line_naming_its_batch_size(batch):
    raises_one_line(ValueError, re.escape(f"empty batch (batch size {list(batch)})"), make_loss(), make_batch(*batch))


def test_an_empty_input_of_an_unbatched_tensordict_fails_naming_the_key():
    batch = make_batch(0)
    batch.batch_size = []
    raises_one_line(ValueError, r"input 'observation' is empty \(shape \[0, 4\]\)", make_loss(), batch)


@pytest.mark.parametrize("shape", [(4, N_ACT - 1), (4, N_ACT + 2), (4,), (4, N_ACT, 1)])
def test_an_action_of_another_size_than_the_spec_fails_naming_the_key_and_the_spec_shape(shape):
    batch = make_batch(4)
    batch["action"] = torch.rand(shape)
    raises_one_line(ValueError, re.escape(f"input 'action' has shape {list(shape)}") + rf".*spec's shape \[{N_ACT}\]",
                    make_loss(), batch)


@pytest.mark.parametrize(
    "spec, shown",
    [
        (Composite(action=Bounded(-1, 1, (5, N_ACT)), shape=(5,)), [N_ACT]),  # its batch dims are not the action's
        (Bounded(-1, 1, (5, N_ACT)), [5, N_ACT]),  # an environment's batched spec: its trailing dims are compared
    ],
)
def test_the_loss_action_spec_is_the_one_checked_batched_or_not(spec, shown):
    loss = make_loss(action_spec=spec, target_entropy=-float(N_ACT))  # the spec wins over the actor's
    loss(make_batch(4))
    batch = make_batch(4)
    batch["action"] = torch.rand(4, 5)
    raises_one_line(ValueError, re.escape(f"'action' has shape [4, 5], expected the batch size [4] then the "
                                          f"action spec's shape {shown}"), loss, batch)


def test_a_scalar_action_with_a_trailing_dim_fails_naming_the_key():
    loss = make_loss(*make_normal_actor())
    batch = make_batch(4, n_act=1)
    batch["action"] = batch["action"].squeeze(-1)
    loss(batch)
    batch["action"] = torch.rand(4, 2)
    message = "input 'action' has shape [4, 2], expected the batch size [4] then the action spec's shape []"
    raises_one_line(ValueError, re.escape(message), loss, batch)


def test_a_composite_action_head_of_the_wrong_size_fails_naming_the_head():
    key = ("agent", "action")
    actor, qvalue = make_composite_actor(action_key=key)
    spec = composite_spec(action_key=key)
    loss = make_loss(actor, qvalue, action_spec=spec)
    batch = make_batch(4, action_key=key, action_spec=spec)
    loss(batch)
    batch[("agent", "action", "nested", "head2")] = torch.rand(4, 2)
    raises_one_line(ValueError, r"\('agent', 'action', 'nested', 'head2'\) has shape \[4, 2\].*shape \[3\]",
                    loss, batch)


@pytest.mark.parametrize(
    "key, network",
    [("observation", "actor"), (("next", "observation"), "actor"), ("action", "critic")],
)
def test_a_float64_input_to_float32_networks_fails_naming_the_key_and_both_dtypes(key, network):
    batch = make_batch(4)
    batch[key] = batch[key].double()
    message = f"input {key!r} is torch.float64 but the {network}'s parameters are torch.float32"
    raises_one_line(TypeError, re.escape(message), make_loss(), batch)


def test_a_float64_loss_takes_float64_batches_and_refuses_the_float32_layout_it_took_before():
    loss = make_loss()
    batch = make_batch(4)
    loss(batch)
    loss.double()  # the accepted layouts are forgotten with the cast
    raises_one_line(TypeError, r"'observation' is torch.float32 but the actor's parameters are torch.float64",
                    loss, batch)
    out = loss(cast_floats(batch, torch.float64))
    assert out["loss_actor"].dtype == torch.float64


class _FloatInputs(nn.Module):
    """An MLP on integer observations (and float actions), cast to float inside."""

    def __init__(self, n_in, n_out):
        super().__init__()
        self.mlp = MLP(n_in, n_out, num_cells=[16])

    def forward(self, *inputs):
        return self.mlp(torch.cat([x.float() for x in inputs], -1))


def test_integer_observations_are_left_to_the_networks():
    # only floating-point inputs are held to the networks' dtype: a network may take indices or pixels
    actor = make_actor()
    actor.module[0].module[0] = _FloatInputs(N_OBS, 2 * N_ACT)
    qvalue = ValueOperator(_FloatInputs(N_OBS + N_ACT, 1), in_keys=["observation", "action"])
    batch = make_batch(4)
    for key in ("observation", ("next", "observation")):
        batch[key] = torch.randint(0, 5, (4, N_OBS))
    out = make_loss(actor, qvalue)(batch)
    assert torch.isfinite(out["loss_qvalue"])


def test_a_missing_key_is_still_named_first():
    batch = make_batch(4)
    batch["observation"] = batch["observation"].double()
    del batch["next", "done"]
    raises_one_line(KeyError, r"missing \('next', 'done'\)", make_loss(), batch)


def test_each_batch_layout_is_checked_in_full_once(monkeypatch):
    calls = []
    full_check = checks._input_tensors
    monkeypatch.setattr(checks, "_input_tensors", lambda *args: calls.append(1) or full_check(*args))
    loss = make_loss()
    for _ in range(3):
        loss(make_batch(8))
    assert len(calls) == 1
    loss(make_batch(16))  # a new batch size is a new layout
    loss(make_batch(8))
    assert len(calls) == 2
    loss.set_keys(priority="td_error_2")  # new keys: every layout is checked again
    loss(make_batch(8))
    assert len(calls) == 3
    loss.to(torch.float32)  # a cast or a move too
    loss(make_batch(8))
    assert len(calls) == 4


def test_a_refused_layout_is_not_remembered():
    loss = make_loss()
    batch = make_batch(4)
    batch["observation"] = batch["observation"].double()
    for _ in range(2):
        raises_one_line(TypeError, "'observation'", loss, batch)


def test_a_lazily_stacked_batch_is_checked_key_by_key():
    loss = make_loss()
    batch = LazyStackedTensorDict.lazy_stack([make_batch(4), make_batch(4)])
    assert torch.isfinite(loss(batch)["loss_qvalue"])
    bad = LazyStackedTensorDict.lazy_stack([make_batch(4), cast_floats(make_batch(4), torch.float64)])
    raises_one_line(TypeError, "'observation' is torch.float64", loss, bad)
