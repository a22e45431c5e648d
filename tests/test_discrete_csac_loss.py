"""DiscreteCSACLoss: DiscreteSACLoss with an exact KL to a lagging prior; every term by hand, and
DiscreteSACLoss's outputs and gradients exactly with ``beta=0``."""

from __future__ import annotations

import copy
import doctest
import math
import re

import pytest
import torch
import torch.distributions as D
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.data import Categorical, OneHot
from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor, ValueOperator
from torchrl.objectives import DiscreteSACLoss

import torchrl_csac.objectives.discrete_csac
from torchrl_csac import DiscreteCSACLoss
from torchrl_csac.objectives.kl import categorical_kl

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")

N_OBS, N_ACT = 4, 5
SPACES = {"one-hot": (OneHot, OneHotCategorical), "categorical": (Categorical, D.Categorical)}


def make_nets(space="one-hot"):
    spec_class, dist_class = SPACES[space]
    actor = ProbabilisticActor(
        TensorDictModule(MLP(N_OBS, N_ACT, num_cells=[16]), in_keys=["observation"], out_keys=["logits"]),
        in_keys=["logits"], spec=spec_class(N_ACT), distribution_class=dist_class,
    )
    qvalue = ValueOperator(MLP(N_OBS, N_ACT, num_cells=[16]), in_keys=["observation"], out_keys=["action_value"])
    return actor, qvalue


def make_loss(space="one-hot", **kwargs):
    kwargs.setdefault("beta", 0.1)
    loss = DiscreteCSACLoss(*make_nets(space), action_space=space, num_actions=N_ACT, **kwargs)
    loss.make_value_estimator(gamma=0.9)
    return loss


def make_batch(n, space="one-hot"):
    """Terminal states, and one truncated state (done, not terminated)."""
    done = torch.zeros(n, 1, dtype=torch.bool)
    done[3::4] = True
    terminated = done.clone()
    done[1] = True
    return TensorDict({
        "observation": torch.randn(n, N_OBS),
        "action": SPACES[space][0](N_ACT).rand((n,)),
        "next": {"observation": torch.randn(n, N_OBS), "reward": torch.randn(n, 1), "done": done,
                 "terminated": terminated},
    }, [n])


def perturb_prior(loss, scale=0.3):
    with torch.no_grad():
        for p in loss.prior_actor_network_params.values(True, True):
            p.add_(torch.randn_like(p) * scale)


def logits_of(loss, params, obs):
    with params.to_module(loss.actor_network):
        return loss.actor_network.module[0](TensorDict({"observation": obs}, obs.shape[:-1]))["logits"]


def by_hand_kl(logits, prior_logits):
    p = logits.softmax(-1)
    return (p * (logits.log_softmax(-1) - prior_logits.log_softmax(-1))).sum(-1)


@pytest.mark.parametrize("skip_done_states", [False, True])
@pytest.mark.parametrize("space", list(SPACES))
def test_beta_zero_gives_discrete_sacloss_outputs_and_gradients(space, skip_done_states):
    actor, qvalue = make_nets(space)
    common = {"action_space": space, "num_actions": N_ACT, "skip_done_states": skip_done_states}
    sac, csac = DiscreteSACLoss(actor, qvalue, **common), DiscreteCSACLoss(actor, qvalue, beta=0.0, **common)
    csac.qvalue_network_params.data.copy_(sac.qvalue_network_params.data)
    csac.target_qvalue_network_params.data.copy_(sac.target_qvalue_network_params.data)
    perturb_prior(csac)
    for loss in (sac, csac):
        loss.make_value_estimator(gamma=0.9)
    batch = make_batch(16, space)
    out_sac, out_csac = sac(batch.clone()), csac(batch.clone())
    for key in out_sac.keys():
        torch.testing.assert_close(out_csac[key], out_sac[key], rtol=0, atol=0)
    assert out_csac["kl"] > 0
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        grads = torch.autograd.grad(out_csac[key], list(csac.parameters()), allow_unused=True, retain_graph=True)
        grads_sac = torch.autograd.grad(out_sac[key], list(sac.parameters()), allow_unused=True, retain_graph=True)
        for g, g_sac, p in zip(grads, grads_sac, sac.parameters()):
            zero = torch.zeros_like(p)
            torch.testing.assert_close(zero if g is None else g, zero if g_sac is None else g_sac, rtol=0, atol=0)


def test_kl_is_the_categorical_closed_form_and_forward_reuses_one_prior_pass():
    loss = make_loss(prior_update="manual")
    perturb_prior(loss)
    batch = make_batch(32)
    kl = loss.actor_loss(batch.clone())[1]["kl"]
    obs = batch["observation"]
    expected = by_hand_kl(logits_of(loss, loss.actor_network_params, obs),
                          logits_of(loss, loss.prior_actor_network_params, obs))
    torch.testing.assert_close(kl, expected.detach(), rtol=1e-5, atol=1e-6)
    assert (kl > 0).all()
    # forward runs π₀ once over [s; s'] and hands it to both terms
    torch.testing.assert_close(loss(batch.clone())["kl"], kl.mean(), rtol=1e-6, atol=1e-7)


def test_every_term_matches_an_independent_computation():
    gamma, beta, alpha = 0.9, 0.2, 0.3
    loss = make_loss(beta=beta, alpha_init=alpha, target_kl=0.05, loss_function="l2", prior_update="manual")
    perturb_prior(loss)
    with torch.no_grad():
        loss.target_qvalue_network_params.apply_(lambda t: t.add_(0.1 * torch.randn_like(t)))
    batch = make_batch(16)
    out = loss(batch.clone())

    def critics(params, obs):
        values = []
        for i in range(params.shape[0]):
            with params[i].to_module(loss.qvalue_network):
                values.append(loss.qvalue_network(TensorDict({"observation": obs}, obs.shape[:-1]))["action_value"])
        return torch.stack(values)

    obs, next_obs = batch["observation"], batch["next", "observation"]
    with torch.no_grad():
        logits_n = logits_of(loss, loss.actor_network_params, next_obs)
        p_n = logits_n.softmax(-1)
        kl_n = by_hand_kl(logits_n, logits_of(loss, loss.prior_actor_network_params, next_obs))
        v_n = (p_n * (critics(loss.target_qvalue_network_params, next_obs).min(0)[0] - alpha * p_n.log())).sum(-1)
        not_term = (~batch["next", "terminated"]).float().squeeze(-1)
        y = batch["next", "reward"].squeeze(-1) + gamma * not_term * (v_n - beta * kl_n)
    q_taken = (critics(loss.qvalue_network_params, obs) * batch["action"].float()).sum(-1)
    logits = logits_of(loss, loss.actor_network_params, obs)
    p, kl = logits.softmax(-1), by_hand_kl(logits, logits_of(loss, loss.prior_actor_network_params, obs))
    min_q = critics(loss.qvalue_network_params.detach(), obs).min(0)[0]
    expected = {
        "loss_qvalue": ((q_taken - y) ** 2).sum(0).mean(),
        "loss_actor": ((p * (alpha * logits.log_softmax(-1) - min_q)).sum(-1) + beta * kl).mean(),
        # DiscreteSACLoss's automatic target entropy: 0.98 of the uniform policy's
        "loss_alpha": (-math.log(alpha) * ((p * logits.log_softmax(-1)).sum(-1) + 0.98 * math.log(N_ACT))).mean(),
        "loss_beta": (-math.log(beta) * (kl - 0.05)).mean(),
        "kl": kl.mean(),
    }
    for key, value in expected.items():
        torch.testing.assert_close(out[key], value.detach(), rtol=1e-5, atol=1e-5)


def test_categorical_kl_ignores_an_action_the_policy_never_takes_in_value_and_gradient():
    logits = torch.tensor([[0.0, -float("inf"), 1.0]], requires_grad=True)
    prior_log_probs = torch.tensor([[0.5, 0.2, -1.0]]).log_softmax(-1)
    log_probs = logits.log_softmax(-1)
    kl = categorical_kl(log_probs.exp(), log_probs, prior_log_probs)
    p = log_probs.exp()
    expected = sum(p[0, a] * (log_probs[0, a] - prior_log_probs[0, a]) for a in (0, 2))
    torch.testing.assert_close(kl[0], expected)
    (grad,) = torch.autograd.grad(kl.sum(), logits)
    assert torch.isfinite(grad).all()


def test_soft_schedule_moves_the_prior_by_tau_each_update_and_is_saved():
    loss = make_loss(prior_tau=0.1)
    perturb_prior(loss)
    prior, actor = loss.prior_actor_network_params.data.clone(), loss.actor_network_params.data.clone()
    loss(make_batch(4))
    expected = prior.apply(lambda p, a: p + 0.1 * (a - p), actor)
    for got, want in zip(loss.prior_actor_network_params.values(True, True), expected.values(True, True)):
        torch.testing.assert_close(got, want)
    state = copy.deepcopy(loss.state_dict())
    assert state["prior_updates"] == 1 and any(k.startswith("prior_actor_network_params.") for k in state)


def test_bad_arguments_fail_with_one_line_naming_them():
    with pytest.raises(ValueError) as err:
        make_loss(beta=-1.0)
    assert "beta must be >= 0" in str(err.value) and "\n" not in str(err.value)


def bad_batch(space, **changes):
    batch = make_batch(8, space)
    for key, value in changes.items():
        batch[key] = value(batch[key]) if callable(value) else value
    return batch


@pytest.mark.parametrize(
    "space, batch, error, message",
    [
        ("one-hot", lambda: make_batch(8)[:0], ValueError, "DiscreteCSACLoss got an empty batch (batch size [0])"),
        ("one-hot", lambda: bad_batch("one-hot", action=lambda a: a[:, :3]), ValueError,
         f"input 'action' has shape [8, 3]: a one-hot action's last dim should be num_actions={N_ACT}"),
        ("one-hot", lambda: bad_batch("one-hot", action=torch.zeros(8, dtype=torch.long)), ValueError,
         "input 'action' has shape [8]: a one-hot action"),
        ("categorical", lambda: bad_batch("categorical", action=OneHot(N_ACT).rand((8,))), ValueError,
         "input 'action' has shape [8, 5]: a categorical action is one index per sample, of shape [8] or [8, 1]"),
        ("categorical", lambda: bad_batch("categorical", action=lambda a: a.float()), TypeError,
         "input 'action' is torch.float32: a categorical action is a torch.int64 index"),
        ("categorical", lambda: bad_batch("categorical", observation=lambda o: o.double()), TypeError,
         "input 'observation' is torch.float64 but the actor's parameters are torch.float32"),
        ("one-hot", lambda: bad_batch("one-hot", next=lambda n: n.set("observation", n["observation"].double())),
         TypeError, "input ('next', 'observation') is torch.float64 but the actor's parameters are torch.float32"),
    ],
)
def test_a_bad_batch_fails_in_one_line_naming_the_key_and_what_was_expected(space, batch, error, message):
    loss = make_loss(space)
    with pytest.raises(error, match=re.escape(message)) as err:
        loss(batch())
    assert "\n" not in str(err.value) and loss.prior_updates == 0


@pytest.mark.parametrize("space", list(SPACES))
def test_a_good_batch_passes_the_input_check_in_every_accepted_shape(space):
    loss = make_loss(space)
    loss(make_batch(8, space))
    if space == "categorical":  # an index per sample with a trailing dim
        loss(bad_batch(space, action=lambda a: a.unsqueeze(-1)))
    actor, qvalue = make_nets(space)  # num_actions read from the actor's spec when not given
    unsized = DiscreteCSACLoss(actor, qvalue, action_space=space, target_entropy=0.5)
    unsized.make_value_estimator(gamma=0.9)
    unsized(make_batch(8, space))
    if space == "one-hot":
        with pytest.raises(ValueError, match=f"num_actions={N_ACT}"):
            unsized(bad_batch(space, action=lambda a: a[:, :2]))


def test_a_missing_key_is_named_with_the_loss_class():
    batch = make_batch(8)
    del batch["next", "reward"]
    with pytest.raises(KeyError, match=r"DiscreteCSACLoss input is missing \('next', 'reward'\)"):
        make_loss()(batch)


def test_docstring_example_runs():
    result = doctest.testmod(torchrl_csac.objectives.discrete_csac, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
