"""Behaviour of CSACLoss: every term against an independent computation, and SACLoss parity."""

from __future__ import annotations

import copy
import dataclasses
import doctest
import math
import re
from pathlib import Path

import pytest
import torch
import torch.distributions as D
from loss_builders import N_ACT, N_OBS, make_actor, make_batch, make_qvalue
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torch.utils._python_dispatch import TorchDispatchMode
from torchrl.data import Bounded, Categorical, OneHot
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, TruncatedNormal, ValueOperator
from torchrl.objectives import HardUpdate, SACLoss, SoftUpdate, ValueEstimators
from torchrl.objectives.sac import compute_rsample_log_prob

import torchrl_csac.objectives.csac
from torchrl_csac import CSACLoss
from torchrl_csac.modules import OpaqueReLU
from torchrl_csac.objectives._fast_paths import (
    DirectActorPass,
    DirectCriticPass,
    TensorDictActorPass,
    TensorDictCriticPass,
    _mlp_reshapes_output,
)
from torchrl_csac.objectives.kl import _base_normal, _exact_kl, _NormalKL, _pre_squash

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")

LOSS_KEYS = ("loss_actor", "loss_qvalue", "loss_alpha")


def make_loss(**kwargs) -> CSACLoss:
    kwargs.setdefault("beta", 0.1)
    loss = CSACLoss(make_actor(), make_qvalue(), **kwargs)
    loss.make_value_estimator(gamma=0.9)
    return loss


def perturb_prior(loss: CSACLoss, scale: float = 0.3) -> None:
    """Make the prior differ from the actor, as a lagging prior does during training."""
    with torch.no_grad():
        for p in loss.prior_actor_network_params.values(True, True):
            p.add_(torch.randn_like(p) * scale)


def run_with_seed(loss, batch, seed=1):
    torch.manual_seed(seed)
    return loss(batch.clone())


def grads_of(loss_value, params):
    grads = torch.autograd.grad(loss_value, params, allow_unused=True, retain_graph=True)
    return [g if g is not None else torch.zeros_like(p) for g, p in zip(grads, params)]


def actor_gaussian(params, loss, obs):
    """loc and scale of the pre-tanh Gaussian of the actor under ``params``."""
    with params.to_module(loss.actor_network):
        td = loss.actor_network.get_dist_params(TensorDict({"observation": obs}, obs.shape[:-1]))
    return td["loc"], td["scale"]


def gaussian_kl(mu, sigma, mu0, sigma0):
    """Closed-form KL(N(mu, sigma^2) || N(mu0, sigma0^2)) summed over action dims."""
    return (torch.log(sigma0 / sigma) + (sigma**2 + (mu - mu0) ** 2) / (2 * sigma0**2) - 0.5).sum(-1)


# ----------------------------------------------------------------------------- outputs
@pytest.mark.parametrize("adaptive", [False, True])
def test_outputs_have_sac_keys_plus_kl_and_beta_as_scalars(adaptive):
    loss = make_loss(target_kl=0.05 if adaptive else None)
    out = loss(make_batch(8))
    expected = {*LOSS_KEYS, "alpha", "entropy", "kl", "beta"} | ({"loss_beta"} if adaptive else set())
    assert set(out.keys()) == expected == set(loss.out_keys)
    for key in expected:
        assert out[key].shape == torch.Size([]) and torch.isfinite(out[key])
    assert out["kl"] >= 0


def test_sum_of_loss_terms_backpropagates_into_every_trained_parameter():
    loss = make_loss(target_kl=0.05)
    perturb_prior(loss)
    out = loss(make_batch(8))
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    for name, p in loss.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


# ----------------------------------------------------------------------------- SAC parity
@pytest.mark.parametrize("kl_estimator", ["exact", "sample"])
@pytest.mark.parametrize("num_qvalue_nets", [1, 2])
@pytest.mark.parametrize("deactivate_vmap", [False, True], ids=["vmap", "loop"])
def test_beta_zero_reproduces_sacloss_outputs_and_gradients_exactly(kl_estimator, num_qvalue_nets, deactivate_vmap):
    actor, qvalue = make_actor(), make_qvalue()
    common = {"num_qvalue_nets": num_qvalue_nets, "loss_function": "l2", "deactivate_vmap": deactivate_vmap}
    sac = SACLoss(actor, qvalue, **common)
    csac = CSACLoss(actor, qvalue, beta=0.0, kl_estimator=kl_estimator, **common)
    # Both share the actor's parameters; the critic ensembles are drawn afresh per loss: align them.
    csac.qvalue_network_params.data.copy_(sac.qvalue_network_params.data)
    csac.target_qvalue_network_params.data.copy_(sac.target_qvalue_network_params.data)
    perturb_prior(csac)
    for module in (sac, csac):
        module.make_value_estimator(gamma=0.95)
    batch = make_batch(16, done_every=5)
    out_sac, out_csac = run_with_seed(sac, batch), run_with_seed(csac, batch)
    for key in out_sac.keys():
        torch.testing.assert_close(out_csac[key], out_sac[key], rtol=0, atol=0)
    assert out_csac["kl"] > 0  # the KL is computed, only weighted by zero
    for key in LOSS_KEYS:
        g_sac = grads_of(out_sac[key], list(sac.parameters()))
        g_csac = grads_of(out_csac[key], list(csac.parameters()))
        for a, b in zip(g_sac, g_csac):
            torch.testing.assert_close(b, a, rtol=0, atol=0)


def test_beta_zero_without_the_kl_is_sacloss_exactly():
    """What the recipe trains as ``loss=sac`` in a population (or with Meta-SAC): ``CSACLoss(beta=0,
    compute_kl=False)``, which returns every SACLoss output and gradient bit for bit."""
    actor, qvalue = make_actor(), make_qvalue()
    sac = SACLoss(actor, qvalue, loss_function="l2")
    csac = CSACLoss(actor, qvalue, beta=0.0, compute_kl=False, loss_function="l2")
    csac.qvalue_network_params.data.copy_(sac.qvalue_network_params.data)
    csac.target_qvalue_network_params.data.copy_(sac.target_qvalue_network_params.data)
    for module in (sac, csac):
        module.make_value_estimator(gamma=0.95)
    batch = make_batch(16, done_every=5)
    out_sac, out_csac = run_with_seed(sac, batch), run_with_seed(csac, batch)
    assert set(out_sac.keys()) <= set(out_csac.keys())
    for key in out_sac.keys():
        torch.testing.assert_close(out_csac[key], out_sac[key], rtol=0, atol=0)
    for key in LOSS_KEYS:
        g_sac, g_csac = grads_of(out_sac[key], list(sac.parameters())), grads_of(out_csac[key], list(csac.parameters()))
        for a, b in zip(g_sac, g_csac):
            torch.testing.assert_close(b, a, rtol=0, atol=0)


# ----------------------------------------------------------------------------- each term by hand
@pytest.mark.parametrize("kl_estimator", ["exact", "sample"])
def test_every_term_matches_an_independent_computation(kl_estimator):
    gamma, beta, alpha = 0.9, 0.2, 0.3
    loss = make_loss(beta=beta, alpha_init=alpha, kl_estimator=kl_estimator, target_kl=0.05, loss_function="l2")
    perturb_prior(loss)
    with torch.no_grad():  # distinct target critics, as after some SoftUpdate steps
        loss.target_qvalue_network_params.apply_(lambda t: t.add_(0.1 * torch.randn_like(t)))
    batch = make_batch(16, done_every=4)
    out = run_with_seed(loss, batch)

    torch.manual_seed(1)  # replay the loss's two draws: a' ~ π(·|s') for the target, then a ~ π(·|s)
    obs, next_obs = batch["observation"], batch["next", "observation"]
    mu_n, sig_n = actor_gaussian(loss.actor_network_params, loss, next_obs)
    u_next = torch.distributions.Normal(mu_n, sig_n).rsample()
    mu, sig = actor_gaussian(loss.actor_network_params, loss, obs)
    u = torch.distributions.Normal(mu, sig).rsample()

    def squashed_log_prob(u, mu, sig):
        # change of variables for a = tanh(u): log N(u) - sum log(1 - tanh(u)^2)
        log_det = 2 * (math.log(2) - u - torch.nn.functional.softplus(-2 * u))
        return (torch.distributions.Normal(mu, sig).log_prob(u) - log_det).sum(-1)

    def kl_at(mu, sig, o, u):
        mu0, sig0 = actor_gaussian(loss.prior_actor_network_params, loss, o)
        if kl_estimator == "exact":
            return gaussian_kl(mu, sig, mu0, sig0)
        normal, prior = torch.distributions.Normal(mu, sig), torch.distributions.Normal(mu0, sig0)
        return (normal.log_prob(u) - prior.log_prob(u)).sum(-1)

    def ensemble(params, o, a):
        values = []
        for i in range(params.shape[0]):
            with params[i].to_module(loss.qvalue_network):
                td = TensorDict({"observation": o, "action": a}, o.shape[:-1])
                values.append(loss.qvalue_network(td)["state_action_value"].squeeze(-1))
        return torch.stack(values)

    with torch.no_grad():
        kl_next = kl_at(mu_n, sig_n, next_obs, u_next)
        soft_v = (ensemble(loss.target_qvalue_network_params, next_obs, torch.tanh(u_next)).min(0)[0]
                  - alpha * squashed_log_prob(u_next, mu_n, sig_n) - beta * kl_next)
        not_term = (~batch["next", "terminated"]).float().squeeze(-1)
        y = batch["next", "reward"].squeeze(-1) + gamma * not_term * soft_v
    q_pred = ensemble(loss.qvalue_network_params, obs, batch["action"])
    expected_qvalue = ((q_pred - y) ** 2).sum(0).mean()
    log_prob = squashed_log_prob(u, mu, sig)
    kl = kl_at(mu, sig, obs, u)
    min_q = ensemble(loss.qvalue_network_params.detach(), obs, torch.tanh(u)).min(0)[0]
    expected_actor = (alpha * log_prob - min_q + beta * kl).mean()
    expected_alpha = (-math.log(alpha) * (log_prob + N_ACT * -1.0)).mean()
    expected_beta = (-math.log(beta) * (kl - 0.05)).mean()

    tol = dict(rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out["loss_qvalue"], expected_qvalue, **tol)
    torch.testing.assert_close(out["loss_actor"], expected_actor, **tol)
    torch.testing.assert_close(out["loss_alpha"], expected_alpha.detach(), **tol)
    torch.testing.assert_close(out["loss_beta"], expected_beta.detach(), **tol)
    torch.testing.assert_close(out["kl"], kl.mean().detach(), **tol)
    torch.testing.assert_close(out["entropy"], -log_prob.mean().detach(), **tol)
    torch.testing.assert_close(out["alpha"], torch.tensor(alpha), **tol)
    torch.testing.assert_close(out["beta"], torch.tensor(beta), **tol)


def test_exact_kl_matches_closed_form_gaussian_kl_for_known_parameters():
    loss = make_loss(prior_update="manual")
    perturb_prior(loss, scale=0.5)
    batch = make_batch(32)
    out = loss(batch)
    mu, sig = actor_gaussian(loss.actor_network_params, loss, batch["observation"])
    mu0, sig0 = actor_gaussian(loss.prior_actor_network_params, loss, batch["observation"])
    # the textbook form: sum_i log(s0/s) + (s^2 + (m - m0)^2) / (2 s0^2) - 1/2
    torch.testing.assert_close(out["kl"], gaussian_kl(mu, sig, mu0, sig0).mean().detach())
    known = gaussian_kl(torch.zeros(1), torch.ones(1), torch.ones(1), torch.full((1,), 2.0))
    torch.testing.assert_close(known, torch.tensor(math.log(2) + 2 / 8 - 0.5))


def test_kl_is_zero_right_after_the_prior_is_refreshed():
    loss = make_loss(prior_update="manual")
    perturb_prior(loss)
    batch = make_batch(8)
    assert loss(batch)["kl"] > 0
    loss.update_prior()
    # A term on its own runs pi_0 on the same rows as pi: exactly 0. forward() runs pi_0 once over
    # states and next states stacked, whose matmuls may round differently in the last bits.
    assert loss.actor_loss(batch)[1]["kl"].abs().max() == 0
    assert loss(batch)["kl"].abs() < 1e-6
    step = make_loss(prior_update="step")
    perturb_prior(step)
    assert step(batch)["kl"].abs() < 1e-6  # "step" copies the actor before each update: a near no-op


def test_forward_single_prior_pass_matches_the_terms_run_alone():
    """forward() evaluates pi_0 once on [s; s'] and hands it to both terms; each term run alone
    evaluates pi_0 itself. The exact KL does not depend on the sampled action, so they agree."""
    loss = make_loss(prior_update="manual")
    perturb_prior(loss)
    batch = make_batch(16)
    alone = loss.actor_loss(batch.clone())[1]["kl"].mean()
    keys_before = set(batch.keys(True, True))
    torch.testing.assert_close(loss(batch)["kl"], alone, rtol=1e-6, atol=1e-7)
    # The batch gains only the priority key, as SACLoss writes it; no private key of CSAC's.
    assert set(batch.keys(True, True)) == keys_before | {loss.tensor_keys.priority}


def test_direct_policy_passes_give_the_same_distributions_as_get_dist():
    """The common actor layout runs its network on tensors, for pi at s and s' and for pi_0 at
    [s; s']: it must give the very loc/scale, samples and log-probs of the actor's own get_dist,
    including for a recipe-style actor (biased softplus, box bounds)."""
    recipe_like = ProbabilisticActor(
        TensorDictModule(
            nn.Sequential(MLP(N_OBS, 2 * N_ACT, num_cells=[16], activation_class=nn.ReLU),
                          NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4)),
            in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Bounded(-2, 3, (N_ACT,)), distribution_class=TanhNormal,
        distribution_kwargs={"low": torch.full((N_ACT,), -2.0), "high": torch.full((N_ACT,), 3.0), "tanh_loc": False},
    )
    for actor in (make_actor(), recipe_like):
        loss = CSACLoss(actor, make_qvalue(), prior_update="manual")
        direct = loss._actor_pass
        assert isinstance(direct, DirectActorPass)
        perturb_prior(loss)
        batch = make_batch(2, 5)
        results = []
        for loss._actor_pass in (direct, TensorDictActorPass(loss.actor_network)):
            dist = loss._actor_pass.dist(batch.clone(), loss.actor_network_params)
            torch.manual_seed(0)
            action, log_prob = compute_rsample_log_prob(dist)
            priors = [_base_normal(_pre_squash(prior)) for prior in loss._prior_pass(batch)]
            results.append((*[t for p in priors for t in (p.loc, p.scale)], type(dist), action, log_prob))
        for got, expected in zip(*results):
            assert got == expected if isinstance(got, type) else torch.equal(got, expected)


@pytest.mark.parametrize("deactivate_vmap", [False, True], ids=["vmap", "loop"])
def test_direct_critic_passes_give_the_same_values_and_gradients_as_the_tensordict_path(deactivate_vmap):
    """A plain critic module runs on tensors in all three critic passes; the outputs and every
    parameter's gradient must be those of TorchRL's TensorDict vmap path, on a [B, T] batch."""
    loss = make_loss(deactivate_vmap=deactivate_vmap, prior_update="manual")
    direct = loss._critic_pass
    assert isinstance(direct, DirectCriticPass) and direct.loop is deactivate_vmap
    perturb_prior(loss)
    batch = make_batch(2, 5)
    results = []
    for loss._critic_pass in (direct, TensorDictCriticPass(loss._vmap_qnetworkN0, tuple(loss.qvalue_network.in_keys))):
        out = run_with_seed(loss, batch)
        results.append((out, {key: grads_of(out[key], list(loss.parameters())) for key in LOSS_KEYS}))
    (out, grads), (out_td, grads_td) = results
    for key in out.keys():
        torch.testing.assert_close(out[key], out_td[key], rtol=0, atol=0)
    for key in LOSS_KEYS:
        for g, g_td in zip(grads[key], grads_td[key]):
            torch.testing.assert_close(g, g_td, rtol=0, atol=0)


@pytest.mark.parametrize("activation", [nn.ReLU, nn.Tanh, OpaqueReLU])
@pytest.mark.parametrize("num_critics, batch, n_obs, n_act, cells", [
    (2, (256,), 17, 6, [256, 256]),  # the recipe's HalfCheetah sizes
    (5, (4, 5), N_OBS, N_ACT, [16]),
    (1, (7,), N_OBS, N_ACT, [16, 8]),
])
def test_stacked_mlp_critic_pass_is_bit_identical_to_torch_vmap(activation, num_critics, batch, n_obs, n_act, cells):
    """The batched-matmul pass over a plain MLP critic must give torch.vmap's values and
    gradients (parameters and action) exactly."""
    qvalue = ValueOperator(MLP(n_obs + n_act, 1, num_cells=cells, activation_class=activation),
                           in_keys=["observation", "action"])
    loss = CSACLoss(make_actor(n_obs, n_act), qvalue, num_qvalue_nets=num_critics)
    stacked = loss._critic_pass
    assert isinstance(stacked, DirectCriticPass) and stacked.layers is not None and not stacked.loop
    params = loss.qvalue_network_params
    inputs = [torch.randn(*batch, n_obs), torch.randn(*batch, n_act, requires_grad=True)]
    results = []
    for direct in (stacked, dataclasses.replace(stacked, layers=None)):
        value = direct.values(params, inputs, "state_action_value")
        weights = torch.randn(value.shape, generator=torch.Generator().manual_seed(0))
        grads = torch.autograd.grad((value * weights).sum(), [inputs[1], *params.values(True, True)])
        results.append((value, grads))
    (value, grads), (value_vmap, grads_vmap) = results
    assert value.shape == (num_critics, *batch, 1)
    torch.testing.assert_close(value, value_vmap, rtol=0, atol=0)
    for g, g_vmap in zip(grads, grads_vmap):
        torch.testing.assert_close(g, g_vmap, rtol=0, atol=0)


@pytest.mark.parametrize("extra", [
    {"dropout": 0.1},
    {"norm_class": nn.LayerNorm, "norm_kwargs": {"normalized_shape": 16}},
    "hook",
])
def test_stacked_mlp_pass_is_skipped_for_an_mlp_with_other_layers_or_hooks(extra):
    mlp = MLP(N_OBS + N_ACT, 1, num_cells=[16], **(extra if isinstance(extra, dict) else {}))
    if extra == "hook":
        mlp[0].register_forward_hook(lambda module, args, output: output)
    qvalue = ValueOperator(mlp, in_keys=["observation", "action"])
    loss = CSACLoss(make_actor(), qvalue)
    assert isinstance(loss._critic_pass, DirectCriticPass) and loss._critic_pass.layers is None
    loss.make_value_estimator(gamma=0.9)
    assert torch.isfinite(loss(make_batch(8))["loss_qvalue"])


def test_mlp_output_shape_check_reads_out_features_when_the_private_flag_is_missing():
    """Whether an MLP reshapes its output is read from the private MLP._reshape_out, else from
    the public out_features: both must tell a flat output from a shaped one."""
    flat, shaped = MLP(N_OBS, 1, num_cells=[4]), MLP(N_OBS, (1, 1), num_cells=[4])
    assert [_mlp_reshapes_output(m) for m in (flat, shaped)] == [False, True]
    for mlp in (flat, shaped):
        del mlp._reshape_out
    assert [_mlp_reshapes_output(m) for m in (flat, shaped)] == [False, True]
    critic = ValueOperator(MLP(N_OBS + N_ACT, (1, 1), num_cells=[16]), in_keys=["observation", "action"])
    del critic.module._reshape_out
    assert CSACLoss(make_actor(), critic)._critic_pass.layers is None


def test_loss_package_imports_no_private_torchrl_module():
    sources = Path(torchrl_csac.objectives.csac.__file__).parent.glob("*.py")
    offenders = [p.name for p in sources if re.search(r"torchrl\._|from torchrl import _", p.read_text())]
    assert not offenders


def test_direct_critic_passes_are_skipped_for_a_critic_that_is_not_one_plain_module():
    qvalue = make_qvalue()
    sequential = TensorDictSequential(qvalue)
    loss = CSACLoss(make_actor(), sequential)
    assert isinstance(loss._critic_pass, TensorDictCriticPass)
    loss.make_value_estimator(gamma=0.9)
    assert torch.isfinite(loss(make_batch(8))["loss_qvalue"])


def test_a_state_action_value_key_the_critic_does_not_write_raises_keyerror_naming_both():
    loss = make_loss()
    loss.set_keys(state_action_value="q_other")
    with pytest.raises(KeyError, match="state_action_value.*q_other"):
        loss(make_batch(8))


def test_direct_policy_passes_are_skipped_when_the_distribution_transforms_its_loc():
    actor = make_actor()
    actor.module[-1].distribution_kwargs["tanh_loc"] = True
    assert isinstance(CSACLoss(actor, make_qvalue())._actor_pass, TensorDictActorPass)


@pytest.mark.parametrize("prior_shape", [(6, 3), (1, 3)], ids=["same-shape", "broadcast-prior"])
def test_closed_form_kl_and_its_hand_written_gradient_match_torch_distributions(prior_shape):
    gen = torch.Generator().manual_seed(0)
    loc = torch.randn(6, 3, generator=gen, dtype=torch.double, requires_grad=True)
    scale = (torch.rand(6, 3, generator=gen, dtype=torch.double) + 0.2).requires_grad_()
    prior_loc = torch.randn(*prior_shape, generator=gen, dtype=torch.double, requires_grad=True)
    prior_scale = (torch.rand(*prior_shape, generator=gen, dtype=torch.double) + 0.2).requires_grad_()
    args = (loc, scale, prior_loc, prior_scale)
    assert torch.autograd.gradcheck(lambda *a: _NormalKL.apply(*a, 1), args)
    independent = [D.Independent(D.Normal(m, s), 1) for m, s in ((loc, scale), (prior_loc, prior_scale))]
    expected = D.kl_divergence(*independent)
    got = _exact_kl(*independent, batch_dims=1)
    torch.testing.assert_close(got, expected)
    for g, e in zip(torch.autograd.grad(got.sum(), args), torch.autograd.grad(expected.sum(), args)):
        torch.testing.assert_close(g, e)
    # a plain (not Independent) Normal policy: per-dim KLs summed to one per state
    torch.testing.assert_close(_exact_kl(D.Normal(loc, scale), D.Normal(prior_loc, prior_scale), 1), expected)


def test_sampled_kl_agrees_with_exact_kl_in_expectation():
    exact, sample = make_loss(prior_update="manual"), make_loss(prior_update="manual", kl_estimator="sample")
    sample.load_state_dict(exact.state_dict())
    perturb_prior(exact, scale=0.2)
    sample.prior_actor_network_params.data.copy_(exact.prior_actor_network_params.data)
    batch = make_batch(1).expand(20000).clone()  # one state, many draws
    kl_exact = exact.actor_loss(batch)[1]["kl"]
    kl_sampled = sample.actor_loss(batch)[1]["kl"]
    assert torch.allclose(kl_exact, kl_exact[0])
    stderr = kl_sampled.std() / math.sqrt(kl_sampled.numel())
    assert abs(kl_sampled.mean() - kl_exact[0]) < 4 * stderr
    assert kl_sampled.std() > 0


# ----------------------------------------------------------------------------- gradients
def test_each_term_sends_gradients_only_to_its_own_parameters():
    loss = make_loss(target_kl=0.05)
    perturb_prior(loss)
    out = loss(make_batch(8))
    groups = {
        "actor": list(loss.actor_network_params.values(True, True)),
        "qvalue": list(loss.qvalue_network_params.values(True, True)),
        "alpha": [loss.log_alpha],
        "beta": [loss.log_beta],
    }
    owner = {"loss_actor": "actor", "loss_qvalue": "qvalue", "loss_alpha": "alpha", "loss_beta": "beta"}
    for key, own in owner.items():
        for group, params in groups.items():
            grads = torch.autograd.grad(out[key], params, allow_unused=True, retain_graph=True)
            touched = any(g is not None and g.abs().sum() > 0 for g in grads)
            assert touched == (group == own), (key, group)
    frozen = [*loss.prior_actor_network_params.values(True, True),
              *loss.target_qvalue_network_params.values(True, True)]
    assert not any(t.requires_grad for t in frozen)


def test_kl_term_pulls_the_actor_towards_the_prior():
    loss = make_loss(beta=1.0, prior_update="manual")
    perturb_prior(loss, scale=0.5)
    batch = make_batch(64)
    params = list(loss.actor_network_params.values(True, True))
    kl = loss.actor_loss(batch)[1]["kl"].mean()
    kl_with_grad = loss._sample_with_kl(batch)[2].mean()
    grads = torch.autograd.grad(kl_with_grad, params)
    with torch.no_grad():
        for p, g in zip(params, grads):
            p.sub_(0.01 * g)
    assert loss.actor_loss(batch)[1]["kl"].mean() < kl


# ----------------------------------------------------------------------------- prior schedules
def max_abs_diff(a, b) -> float:
    return max((x - y).abs().max().item() for x, y in zip(a.values(True, True), b.values(True, True)))


def prior_and_actor(loss):
    return loss.prior_actor_network_params.data.clone(), loss.actor_network_params.data.clone()


def test_soft_schedule_moves_the_prior_by_tau_towards_the_actor_each_update():
    loss = make_loss(prior_update="soft", prior_tau=0.1)
    perturb_prior(loss)
    prior, actor = prior_and_actor(loss)
    loss(make_batch(4))
    expected = prior.apply(lambda p, a: p + 0.1 * (a - p), actor)
    assert max_abs_diff(loss.prior_actor_network_params.data, expected) < 1e-6
    with torch.no_grad():  # evaluating without gradients does not count as an update
        loss(make_batch(4))
    assert max_abs_diff(loss.prior_actor_network_params.data, expected) < 1e-6
    assert loss.prior_updates == 1


def test_hard_schedule_copies_the_actor_only_every_period_updates():
    loss = make_loss(prior_update="hard", prior_period=3)
    optim = torch.optim.SGD(loss.actor_network_params.values(True, True), lr=0.1)
    copied = []
    for _ in range(7):
        before = loss.prior_actor_network_params.data.clone()
        out = loss(make_batch(4))
        copied.append(not (loss.prior_actor_network_params.data == before).all())
        optim.zero_grad()
        out["loss_actor"].backward()
        optim.step()
    # update 0 copies an identical actor (no change); updates 3 and 6 copy the trained actor.
    assert copied == [False, False, False, True, False, False, True]
    assert loss.prior_updates == 7


class _HostReads(TorchDispatchMode):
    """Counts the reads of a tensor value back to the host (``.item()`` and the like): each is
    a device sync on an accelerator."""

    def __init__(self):
        super().__init__()
        self.count = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.count += func is torch.ops.aten._local_scalar_dense.default
        return func(*args, **(kwargs or {}))


@pytest.mark.parametrize("prior_update", ["soft", "hard", "step"])
def test_forward_reads_no_more_values_back_to_the_host_than_sacloss(prior_update):
    """The prior's update and the KL add no host read to SACLoss's (TanhNormal's own remain)."""
    counts = {}
    for name, loss in (("sac", SACLoss(make_actor(), make_qvalue())), ("csac", make_loss(prior_update=prior_update))):
        loss.make_value_estimator(gamma=0.9)
        batch = make_batch(4)
        loss(batch.clone())  # lazy buffers (SACLoss's target entropy) are created at the first call
        with _HostReads() as reads:
            loss(batch.clone())
        counts[name] = reads.count
    assert counts["csac"] <= counts["sac"], counts


def test_manual_schedule_moves_the_prior_only_when_update_prior_is_called():
    loss = make_loss(prior_update="manual")
    perturb_prior(loss)
    prior, actor = prior_and_actor(loss)
    for _ in range(3):
        loss(make_batch(4))
    assert (loss.prior_actor_network_params.data == prior).all()
    loss.update_prior(0.25)
    expected = prior.apply(lambda p, a: p + 0.25 * (a - p), actor)
    assert max_abs_diff(loss.prior_actor_network_params.data, expected) < 1e-6
    loss.update_prior()
    assert (loss.prior_actor_network_params.data == actor).all()


@pytest.mark.parametrize("updater", [SoftUpdate, HardUpdate])
def test_target_updaters_leave_the_prior_untouched(updater):
    loss = make_loss(prior_update="manual")
    perturb_prior(loss)
    prior = loss.prior_actor_network_params.data.clone()
    target = loss.target_qvalue_network_params.data.clone()
    with torch.no_grad():
        loss.qvalue_network_params.apply_(lambda t: t.add_(1.0))
    kwargs = {"eps": 0.5} if updater is SoftUpdate else {"value_network_update_interval": 1}
    up = updater(loss, **kwargs)
    up.step()
    assert (loss.prior_actor_network_params.data == prior).all()
    assert not (loss.target_qvalue_network_params.data == target).all()


# ----------------------------------------------------------------------------- adaptive beta
@pytest.mark.parametrize("target_kl, direction", [(1e-4, 1), (10.0, -1)])
def test_adaptive_beta_rises_when_kl_exceeds_target_and_falls_below(target_kl, direction):
    loss = make_loss(beta=0.1, target_kl=target_kl, prior_update="manual")
    perturb_prior(loss, scale=0.3)  # KL is then well above 1e-4 and well below 10 nats
    optim = torch.optim.Adam([loss.log_beta], lr=0.05)
    for _ in range(5):
        out = loss(make_batch(16))
        optim.zero_grad()
        out["loss_beta"].backward()
        optim.step()
    assert 1e-4 < out["kl"] < 10.0
    assert math.copysign(1, loss._beta.item() - 0.1) == direction


# ----------------------------------------------------------------------------- TorchRL contracts
def test_vmap_and_loop_over_critics_give_the_same_outputs():
    actor, qvalue = make_actor(), make_qvalue()
    a = CSACLoss(actor, qvalue)
    b = CSACLoss(actor, qvalue, deactivate_vmap=True)
    b.load_state_dict(a.state_dict())
    for module in (a, b):
        module.make_value_estimator(gamma=0.9)
    perturb_prior(a)
    b.prior_actor_network_params.data.copy_(a.prior_actor_network_params.data)
    batch = make_batch(8)
    out_a, out_b = run_with_seed(a, batch), run_with_seed(b, batch)
    for key in out_a.keys():
        torch.testing.assert_close(out_a[key], out_b[key])


def test_state_dict_round_trip_restores_prior_alpha_beta_and_schedule_counter():
    loss = make_loss(target_kl=0.05, prior_update="hard", prior_period=2)
    perturb_prior(loss)
    with torch.no_grad():
        loss.log_alpha.fill_(-1.5)
        loss.log_beta.fill_(-2.5)
    for _ in range(3):
        loss(make_batch(4))
    state = copy.deepcopy(loss.state_dict())
    assert {"log_beta", "target_kl", "prior_updates"} <= set(state)
    assert any(k.startswith("prior_actor_network_params.") for k in state)
    fresh = make_loss(target_kl=0.05, prior_update="hard", prior_period=2)
    fresh.load_state_dict(state)
    assert fresh.prior_updates == 3 and fresh.log_alpha == -1.5 and fresh.log_beta == -2.5
    assert (fresh.prior_actor_network_params.data == loss.prior_actor_network_params.data).all()
    batch = make_batch(8)
    out, out_fresh = run_with_seed(loss, batch), run_with_seed(fresh, batch)
    for key in out.keys():
        torch.testing.assert_close(out[key], out_fresh[key])


def test_set_keys_accepts_nested_keys():
    obs, act, rew = ("agent", "obs"), ("agent", "act"), ("agent", "rew")
    actor = make_actor(obs_key=obs, action_key=act)
    qvalue = make_qvalue(obs_key=obs, action_key=act, out_key=("agent", "q"))
    loss = CSACLoss(actor, qvalue, action_spec=actor.spec[act])
    loss.set_keys(action=act, state_action_value=("agent", "q"), reward=rew, priority=("agent", "td"))
    loss.make_value_estimator(gamma=0.9)
    batch = make_batch(8, obs_key=obs, action_key=act, reward_key=rew)
    out = loss(batch)
    assert torch.isfinite(out["loss_qvalue"]) and out["kl"] >= 0
    assert batch["agent", "td"].shape == (8,)


def test_keyword_call_returns_the_out_keys_in_order():
    loss = make_loss()
    batch = make_batch(8)
    kwargs = {"_".join(k) if isinstance(k, tuple) else k: batch[k] for k in loss.in_keys}
    outputs = loss(**kwargs)
    assert len(outputs) == len(loss.out_keys)
    by_td = run_with_seed(loss, batch)
    torch.manual_seed(1)
    outputs = loss(**kwargs)
    for name, value in zip(loss.out_keys, outputs):
        torch.testing.assert_close(value, by_td[name])


@pytest.mark.parametrize("reduction", ["mean", "sum", "none"])
def test_reductions_shape_every_loss_term(reduction):
    loss = make_loss(reduction=reduction, target_kl=0.05, scalar_output_mode="non_tensor"
                     if reduction == "none" else None)
    out = loss(make_batch(6))
    shape = (6,) if reduction == "none" else ()
    for key in (*LOSS_KEYS, "loss_beta"):
        assert out[key].shape == shape, key
    if reduction == "none":
        assert float(out["kl"]) >= 0
    mean = make_loss(target_kl=0.05)
    mean.load_state_dict(loss.state_dict())
    batch = make_batch(6)
    out_red, out_mean = run_with_seed(loss, batch), run_with_seed(mean, batch)
    for key in (*LOSS_KEYS, "loss_beta"):
        reduced = {"mean": out_red[key], "sum": out_red[key] / 6, "none": out_red[key].mean()}[reduction]
        torch.testing.assert_close(reduced, out_mean[key])


def test_batches_of_shape_b_t_with_a_mask_ignore_masked_steps():
    loss = make_loss(target_kl=0.05)
    batch = make_batch(4, 5, done_every=5)
    mask = torch.ones(4, 5, 1, dtype=torch.bool)
    mask[:, 3:] = False
    batch["collector", "mask"] = mask
    out = run_with_seed(loss, batch)
    # garbage in masked steps must not leak into any term
    poisoned = batch.clone()
    poisoned["observation"][:, 3:] = 1e3
    poisoned["action"][:, 3:] = 0.99
    out_poisoned = run_with_seed(loss, poisoned)
    for key in (*LOSS_KEYS, "loss_beta"):
        assert out[key].shape == ()
        torch.testing.assert_close(out[key], out_poisoned[key])


@pytest.mark.parametrize("num_qvalue_nets", [1, 2, 5])
def test_any_number_of_critics_each_regressed_on_the_shared_target(num_qvalue_nets):
    loss = make_loss(num_qvalue_nets=num_qvalue_nets)
    assert loss.qvalue_network_params.shape[0] == num_qvalue_nets
    batch = make_batch(8)
    out = loss(batch)
    out["loss_qvalue"].backward()
    grads = [p.grad for p in loss.qvalue_network_params.values(True, True)]
    assert all(g.shape[0] == num_qvalue_nets and (g.flatten(1).abs().sum(1) > 0).all() for g in grads)


@pytest.mark.parametrize("estimator", [ValueEstimators.TD0, ValueEstimators.TD1, ValueEstimators.TDLambda])
def test_every_supported_value_estimator_builds_the_kl_regularised_target(estimator):
    gamma, lmbda = 0.9, 0.8
    loss = make_loss(beta=0.5, prior_update="manual")
    perturb_prior(loss)
    kwargs = {"gamma": gamma} | ({"lmbda": lmbda} if estimator is ValueEstimators.TDLambda else {})
    loss.make_value_estimator(estimator, **kwargs)
    batch = make_batch(3, 6, done_every=4)  # episodes end inside the time dimension
    torch.manual_seed(1)
    target = loss._compute_target_v2(batch.clone())
    # independent recursion over time, from the same next-state values
    torch.manual_seed(1)
    next_td = batch["next"].copy()
    action, log_prob, kl = loss._sample_with_kl(next_td)
    next_td["action"] = action
    q = loss._vmap_qnetworkN0(next_td, loss.target_qvalue_network_params)["state_action_value"]
    v = ((q - loss._alpha * log_prob.unsqueeze(-1)).min(0)[0] - loss._beta * kl.unsqueeze(-1)).squeeze(-1)
    r = batch["next", "reward"].squeeze(-1)
    nt = (~batch["next", "terminated"]).float().squeeze(-1)
    nd = (~batch["next", "done"]).float().squeeze(-1)
    lam = {ValueEstimators.TD0: 0.0, ValueEstimators.TD1: 1.0, ValueEstimators.TDLambda: lmbda}[estimator]
    expected = torch.zeros_like(r)
    g_next = v[:, -1]
    for t in reversed(range(r.shape[1])):
        # G_t = r_t + γ (1-term) [(1-λ) v_{t+1} + λ G_{t+1}], with G_{t+1} = v_{t+1} at episode ends
        bootstrap = torch.where(nd[:, t].bool(), (1 - lam) * v[:, t] + lam * g_next, v[:, t])
        expected[:, t] = r[:, t] + gamma * nt[:, t] * bootstrap
        g_next = expected[:, t]
    torch.testing.assert_close(target, expected, rtol=1e-5, atol=1e-5)
    assert torch.isfinite(loss(batch)["loss_qvalue"])


def test_prioritized_weights_scale_the_terms_and_td_error_is_written():
    loss = make_loss(target_kl=0.05)
    batch = make_batch(8)
    out = run_with_seed(loss, batch)
    assert batch.get("td_error", None) is None
    weighted = batch.clone()
    weighted["priority_weight"] = torch.arange(8.0)
    torch.manual_seed(1)
    out_w = loss(weighted)
    assert weighted["td_error"].shape == (8,) and (weighted["td_error"] >= 0).all()
    unweighted = make_loss(target_kl=0.05, reduction="none", scalar_output_mode="exclude")
    unweighted.load_state_dict(loss.state_dict())
    per_sample = run_with_seed(unweighted, batch)
    for key in (*LOSS_KEYS, "loss_beta"):
        # TorchRL's weighted mean: sum(w * loss) / sum(w)
        weights = torch.arange(8.0)
        torch.testing.assert_close(out_w[key], (per_sample[key] * weights).sum() / weights.sum())
    assert not torch.allclose(out_w["loss_actor"], out["loss_actor"])


def test_loss_moves_with_to_including_the_prior():
    loss = make_loss().to(torch.float64)
    assert all(t.dtype == torch.float64 for t in loss.prior_actor_network_params.values(True, True))


@pytest.mark.slow  # compiles the loss: tens of seconds
def test_compiled_forward_matches_eager():
    loss = make_loss(target_kl=0.05, prior_update="hard", prior_period=2)
    perturb_prior(loss)
    twin = make_loss(target_kl=0.05, prior_update="hard", prior_period=2)
    twin.load_state_dict(loss.state_dict())
    compiled = torch.compile(twin, fullgraph=False)
    batch = make_batch(8)
    for _ in range(3):
        eager_out, compiled_out = run_with_seed(loss, batch), run_with_seed(compiled, batch)
        for key in eager_out.keys():
            torch.testing.assert_close(compiled_out[key], eager_out[key], rtol=1e-5, atol=1e-5)
    assert twin.prior_updates == loss.prior_updates == 3
    assert max_abs_diff(twin.prior_actor_network_params.data, loss.prior_actor_network_params.data) < 1e-6


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"beta": -0.1}, "beta must be >= 0"),
        ({"beta": 0.0, "target_kl": 0.1}, "beta must be > 0 when target_kl is set"),
        ({"target_kl": -1.0}, "target_kl must be > 0"),
        ({"prior_update": "polyak"}, "prior_update must be one of ('soft', 'hard', 'step', 'manual')"),
        ({"prior_tau": 0.0}, "prior_tau must be in (0, 1]"),
        ({"prior_period": 0}, "prior_period must be an integer >= 1"),
        ({"kl_estimator": "mc"}, "kl_estimator must be one of ('exact', 'sample')"),
        ({"loss_function": "huber"}, "loss_function must be one of ('l1', 'l2', 'smooth_l1')"),
    ],
)
def test_bad_arguments_fail_with_one_line_naming_them(kwargs, message):
    with pytest.raises(ValueError) as err:
        make_loss(**kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("spec", [Categorical(4), OneHot(4)])
def test_discrete_action_spec_is_rejected(spec):
    with pytest.raises(ValueError, match="needs a continuous action spec"):
        CSACLoss(make_actor(), make_qvalue(), action_spec=spec)


def test_exact_kl_rejects_a_policy_without_closed_form_kl_but_sampling_accepts_it():
    actor = make_actor()
    truncated = ProbabilisticActor(actor.module[0], in_keys=["loc", "scale"], spec=Bounded(-1, 1, (N_ACT,)),
                                   distribution_class=TruncatedNormal, return_log_prob=True)
    with pytest.raises(ValueError, match="kl_estimator='exact' needs a closed-form KL"):
        CSACLoss(truncated, make_qvalue())
    CSACLoss(truncated, make_qvalue(), kl_estimator="sample")


def test_missing_tensordict_key_raises_keyerror_naming_it():
    loss = make_loss()
    batch = make_batch(4)
    del batch["next", "reward"]
    with pytest.raises(KeyError, match=r"missing \('next', 'reward'\)"):
        loss(batch)


def test_docstring_example_runs():
    result = doctest.testmod(torchrl_csac.objectives.csac, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def _paper_and_sac(alpha: float):
    """``loss=csac_paper``'s CSACLoss and a SACLoss with a fixed temperature ``alpha``, on the same
    weights (the recipe's networks at test sizes)."""
    torch.manual_seed(0)
    actor, qvalue = make_actor(), make_qvalue()
    paper = CSACLoss(actor, qvalue, beta=0.5, fixed_alpha=True, alpha_init=0.2, prior_update="step",
                     kl_estimator="sample", kl_prior_grad=False, loss_function="l2")
    sac = SACLoss(actor, qvalue, fixed_alpha=True, alpha_init=alpha, loss_function="l2")
    sac.load_state_dict({k: v for k, v in paper.state_dict().items() if k in sac.state_dict() and "alpha" not in k},
                        strict=False)
    for loss in (paper, sac):
        loss.make_value_estimator(gamma=0.99)
    return paper, sac


def test_paper_variant_actor_gradient_is_sac_with_fixed_alpha_0_7():
    """With a per-step prior copy and log pi_0 taken without gradient, the actor loss
    (0.2 + 0.5) log pi - 0.5 log pi_0 - min Q has SAC's actor gradient at alpha = 0.7."""
    paper, sac = _paper_and_sac(0.7)
    batch = make_batch(64)
    grads = []
    for loss in (paper, sac):
        torch.manual_seed(3)
        if loss is paper:
            loss._advance_prior()  # the step copy forward would make before the loss terms
            loss_actor, _ = loss.actor_loss(batch.clone())
        else:
            loss_actor, _ = loss.actor_loss(batch.clone())
        grads.append(torch.autograd.grad(loss_actor, list(loss.actor_network_params.values(True, True))))
    for g_paper, g_sac in zip(*grads):
        torch.testing.assert_close(g_paper, g_sac, rtol=1e-5, atol=1e-6)


def test_paper_variant_critic_target_is_sac_with_fixed_alpha_0_2():
    """The copied prior makes log pi - log pi_0 exactly 0 at s': the target is SAC's at alpha = 0.2."""
    paper, sac = _paper_and_sac(0.2)
    batch = make_batch(64, done_every=9)
    paper._advance_prior()
    targets = []
    for loss in (paper, sac):
        torch.manual_seed(4)
        targets.append(loss._compute_target_v2(batch.clone()))
    torch.testing.assert_close(targets[0], targets[1], rtol=0, atol=0)


def test_kl_prior_grad_false_needs_the_sampled_kl():
    with pytest.raises(ValueError, match="kl_prior_grad=False needs kl_estimator='sample'"):
        CSACLoss(make_actor(), make_qvalue(), kl_prior_grad=False)


def _critic_value_after_an_actor_step(loss_module, actor_loss, batch, lr: float) -> float:
    """L_meta(theta') computed independently of the loss under test: theta' = theta - lr * grad of
    ``actor_loss``, loaded into a copy of the actor run deterministically; the critics run one by
    one; the result is -E min_i Q_i(s, a)."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    params = loss_module.actor_network_params
    keys = list(params.keys(True, True))
    grads = torch.autograd.grad(actor_loss, [params.get(k) for k in keys])
    updated = params.detach().clone()
    for k, g in zip(keys, grads):
        updated.set(k, params.get(k).detach() - lr * g)
    stepped = copy.deepcopy(loss_module.actor_network)
    updated.to_module(stepped)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        action = stepped(batch.clone())["action"]
        values = []
        for i in range(loss_module.num_qvalue_nets):
            critic = copy.deepcopy(loss_module.qvalue_network)
            loss_module.qvalue_network_params[i].detach().to_module(critic)
            values.append(critic(batch.clone().set("action", action))["state_action_value"])
    return -torch.stack(values).min(0)[0].mean().item()


def test_meta_alpha_gradient_is_the_finite_difference_of_the_updated_actors_critic_value():
    """Meta-SAC: ``loss_alpha``'s gradient is d L_meta(theta'(alpha)) / d log alpha, where theta' is
    one SGD step of the actor loss with that alpha and L_meta = -E min_i Q_i(s, tanh-mean action of
    theta'). Checked against central differences of an independent computation (a copy of the actor
    loaded with theta', run deterministically; the critics run one by one)."""
    torch.manual_seed(0)
    actor, qvalue = make_actor().double(), make_qvalue().double()
    loss = CSACLoss(actor, qvalue, beta=0.2, alpha_init=0.3, prior_update="manual", alpha_tuning="meta",
                    meta_lr=0.05)
    with torch.no_grad():
        loss.prior_actor_network_params.apply_(lambda p: p.add_(0.1 * torch.randn_like(p)))
    batch = make_batch(64).apply(lambda t: t.double() if t.is_floating_point() else t)
    torch.manual_seed(3)
    _, metadata = loss.actor_loss(batch)
    log_alpha = loss.log_alpha.detach().clone()

    def meta_objective(shift: float) -> float:
        loss.alpha_tuning = "target_entropy"
        with torch.no_grad():
            loss.log_alpha.copy_(log_alpha + shift)
        torch.manual_seed(3)
        actor_loss, _ = loss.actor_loss(batch)
        value = _critic_value_after_an_actor_step(loss, actor_loss, batch, lr=0.05)
        loss.alpha_tuning = "meta"
        return value

    eps = 1e-3
    finite_difference = (meta_objective(eps) - meta_objective(-eps)) / (2 * eps)  # d L_meta / d log alpha
    alpha = log_alpha.exp().item()
    assert alpha * metadata["meta_alpha_grad"].item() == pytest.approx(finite_difference, rel=1e-4, abs=1e-9)
    assert finite_difference != 0.0


@pytest.mark.parametrize("reduction, weighted", [("sum", False), ("mean", True), ("sum", True)])
def test_meta_alpha_gradient_looks_through_the_step_of_the_actor_loss_as_reduced_and_weighted(reduction, weighted):
    """With ``reduction="sum"`` or priority weights, the look-ahead step theta' is the step the
    reduced, weighted actor loss takes. The reference is independent of CSACLoss: theta' is a step
    of TorchRL's own SACLoss actor loss (beta=0), and L_meta is evaluated on a copy of the actor."""
    torch.manual_seed(0)
    actor, qvalue = make_actor().double(), make_qvalue().double()
    loss = CSACLoss(actor, qvalue, beta=0.0, compute_kl=False, alpha_init=0.3, reduction=reduction,
                    alpha_tuning="meta", meta_lr=0.01)
    reference = SACLoss(actor, qvalue, alpha_init=0.3, reduction=reduction)
    reference.actor_network_params.data.copy_(loss.actor_network_params.data)
    reference.qvalue_network_params.data.copy_(loss.qvalue_network_params.data)
    batch = make_batch(64).apply(lambda t: t.double() if t.is_floating_point() else t)
    if weighted:
        batch["priority_weight"] = torch.rand(64, dtype=torch.double) + 0.5
    torch.manual_seed(3)
    _, metadata = loss.actor_loss(batch)
    log_alpha = reference.log_alpha.detach().clone()

    def meta_objective(shift: float) -> float:
        with torch.no_grad():
            reference.log_alpha.copy_(log_alpha + shift)
        torch.manual_seed(3)
        actor_loss, _ = reference.actor_loss(batch.clone())
        return _critic_value_after_an_actor_step(reference, actor_loss, batch, lr=0.01)

    eps = 1e-3
    finite_difference = (meta_objective(eps) - meta_objective(-eps)) / (2 * eps)
    assert finite_difference != 0.0
    assert 0.3 * metadata["meta_alpha_grad"].item() == pytest.approx(finite_difference, rel=1e-4, abs=1e-9)


def test_meta_alpha_tuning_refuses_an_unreduced_actor_loss():
    with pytest.raises(ValueError, match="reduction='mean' or 'sum'"):
        CSACLoss(make_actor(), make_qvalue(), alpha_tuning="meta", reduction="none")


def test_meta_alpha_loss_moves_log_alpha_by_the_meta_gradient_and_refuses_a_fixed_alpha():
    torch.manual_seed(0)
    loss = CSACLoss(make_actor(), make_qvalue(), beta=0.1, alpha_tuning="meta")
    out = loss(make_batch(32))
    (grad,) = torch.autograd.grad(out["loss_alpha"], loss.log_alpha)
    assert grad.shape == () and torch.isfinite(grad) and grad != 0
    assert set(out.keys()) >= {"loss_actor", "loss_qvalue", "loss_alpha", "alpha", "kl"}
    with pytest.raises(ValueError, match="fixed_alpha=False"):
        CSACLoss(make_actor(), make_qvalue(), alpha_tuning="meta", fixed_alpha=True)
    with pytest.raises(ValueError, match="alpha_tuning must be one of"):
        CSACLoss(make_actor(), make_qvalue(), alpha_tuning="entropy")
