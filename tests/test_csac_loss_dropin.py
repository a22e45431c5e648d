"""CSACLoss where SACLoss goes: SACLoss's defaults, its options and its policy families, with
``beta=0`` giving SACLoss's outputs and gradients exactly, and each KL against a closed form or an
independent computation."""

from __future__ import annotations

import functools

import pytest
import torch
import torch.distributions as D
from loss_builders import (
    COMPOSITE_HEADS,
    N_ACT,
    N_OBS,
    composite_spec,
    make_actor,
    make_batch,
    make_composite_actor,
    make_independent_normal_actor,
    make_normal_actor,
    make_qvalue,
)
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhDelta, TanhNormal, TruncatedNormal, ValueOperator
from torchrl.objectives import SACLoss

from torchrl_csac import CSACLoss

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")

NESTED_ACTION = ("agent", "action")


def policy(kind: str):
    """(actor, qvalue, action key, action spec) of one policy family."""
    if kind == "normal":
        return (*make_normal_actor(), "action", None)
    if kind == "independent_normal":
        return make_independent_normal_actor(), make_qvalue(), "action", None
    if kind == "tanh_normal":
        return make_actor(), make_qvalue(), "action", None
    if kind == "composite":  # a nested action key, nested head names, heads with and without event dims
        actor, qvalue = make_composite_actor(action_key=NESTED_ACTION)
        return actor, qvalue, NESTED_ACTION, composite_spec(action_key=NESTED_ACTION)
    raise ValueError(kind)


def batch_for(action_key, action_spec, *batch):
    """A batch with terminal states, and a truncated one (done, not terminated)."""
    td = make_batch(*batch, done_every=4, action_key=action_key, action_spec=action_spec)
    td["next", "done"].view(-1)[1] = True
    return td


def perturb_prior(loss, scale=0.3):
    with torch.no_grad():
        for p in loss.prior_actor_network_params.values(True, True):
            p.add_(torch.randn_like(p) * scale)


def align_critics(loss, reference):
    # Each loss draws its own critic ensemble: give both the same weights.
    loss.qvalue_network_params.data.copy_(reference.qvalue_network_params.data)
    loss.target_qvalue_network_params.data.copy_(reference.target_qvalue_network_params.data)


def run(loss, batch, seed=1):
    torch.manual_seed(seed)
    return loss(batch.clone())


def assert_same_outputs_and_gradients(out, reference_out, loss, reference):
    for key in reference_out.keys():
        torch.testing.assert_close(out[key], reference_out[key], rtol=0, atol=0, equal_nan=True)
    for key in (k for k in reference_out.keys() if k.startswith("loss_")):
        params, reference_params = list(loss.parameters()), list(reference.parameters())
        grads = torch.autograd.grad(out[key], params, allow_unused=True, retain_graph=True)
        reference_grads = torch.autograd.grad(reference_out[key], reference_params, allow_unused=True,
                                              retain_graph=True)
        assert len(grads) == len(reference_grads)
        for g, g_ref, p in zip(grads, reference_grads, params):
            zero = torch.zeros_like(p)
            torch.testing.assert_close(zero if g is None else g, zero if g_ref is None else g_ref, rtol=0, atol=0,
                                       equal_nan=True)


# ----------------------------------------------------------------------------- SACLoss's defaults
def test_every_sacloss_default_is_csacloss_default():
    actor, qvalue = make_actor(), make_qvalue()
    sac, csac = SACLoss(actor, qvalue), CSACLoss(actor, qvalue)
    for name in ("loss_function", "num_qvalue_nets", "fixed_alpha", "delay_actor", "delay_qvalue", "skip_done_states",
                 "deactivate_vmap", "reduction", "scalar_output_mode", "use_prioritized_weights", "min_log_alpha",
                 "max_log_alpha", "_version"):
        assert getattr(csac, name) == getattr(sac, name), name
    assert csac.loss_function == "smooth_l1"
    assert isinstance(csac.log_alpha, torch.nn.Parameter)
    for name in ("log_alpha", "alpha_init", "target_entropy"):
        torch.testing.assert_close(getattr(csac, name), getattr(sac, name), rtol=0, atol=0)


KINDS = ["normal", "independent_normal", "tanh_normal", "composite"]
# SACLoss itself cannot skip done states of a composite policy (it scatters a TensorDict in
# place); that case is checked against SACLoss on the equivalent one-head policy below.
PARITY_CASES = [(kind, False) for kind in KINDS] + [(kind, True) for kind in KINDS if kind != "composite"]


@pytest.mark.parametrize("kind, skip_done_states", PARITY_CASES)
def test_beta_zero_with_sacloss_defaults_gives_sacloss_outputs_and_gradients(kind, skip_done_states):
    actor, qvalue, action_key, spec = policy(kind)
    sac = SACLoss(actor, qvalue, action_spec=spec, skip_done_states=skip_done_states)
    csac = CSACLoss(actor, qvalue, action_spec=spec, skip_done_states=skip_done_states, beta=0.0)
    align_critics(csac, sac)
    perturb_prior(csac)
    for loss in (sac, csac):
        loss.make_value_estimator(gamma=0.9)
    batch = batch_for(action_key, spec or actor.spec, 16)
    out_sac, out_csac = run(sac, batch), run(csac, batch)
    assert_same_outputs_and_gradients(out_csac, out_sac, csac, sac)
    assert out_csac["kl"] > 0  # computed, only weighted by zero


def test_composite_policy_skipping_done_states_gives_sacloss_on_the_same_one_head_policy():
    """A composite with one TanhNormal head draws what the plain TanhNormal actor draws: CSAC on the
    composite must give SACLoss's outputs and gradients on the plain actor, skipped states included."""
    plain = make_actor()
    composite, _ = make_composite_actor({"head1": (TanhNormal, Bounded(-1, 1, (N_ACT,)), N_ACT)})
    composite.module[0].module.net.load_state_dict(plain.module[0].module[0].state_dict())

    class HeadQ(torch.nn.Module):  # the plain critic, reading the head of the composite action
        def __init__(self, mlp):
            super().__init__()
            self.mlp = mlp

        def forward(self, obs, action):
            return self.mlp(obs, action.get("head1"))

    mlp = MLP(N_OBS + N_ACT, 1, num_cells=[16])
    plain_q = ValueOperator(mlp, in_keys=["observation", "action"])
    composite_q = ValueOperator(HeadQ(mlp), in_keys=["observation", "action"], out_keys=["state_action_value"])
    spec = composite_spec({"head1": (TanhNormal, Bounded(-1, 1, (N_ACT,)), N_ACT)})
    sac = SACLoss(plain, plain_q, skip_done_states=True)
    csac = CSACLoss(composite, composite_q, action_spec=spec, skip_done_states=True, beta=0.0)
    with torch.no_grad():
        for mine, theirs in ((csac.qvalue_network_params, sac.qvalue_network_params),
                             (csac.target_qvalue_network_params, sac.target_qvalue_network_params)):
            mine["module", "mlp"].update_(theirs["module"])
    perturb_prior(csac)
    for loss in (sac, csac):
        loss.make_value_estimator(gamma=0.9)
    plain_batch = batch_for("action", None, 16)
    composite_batch = plain_batch.clone()
    composite_batch["action"] = TensorDict({"head1": plain_batch["action"]}, [16])
    out_sac, out_csac = run(sac, plain_batch), run(csac, composite_batch)
    for key in out_sac.keys():
        torch.testing.assert_close(out_csac[key], out_sac[key], rtol=0, atol=0)
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        grads = torch.autograd.grad(out_csac[key], [csac.log_alpha, *csac.actor_network_params.values(True, True)],
                                    allow_unused=True, retain_graph=True)
        grads_sac = torch.autograd.grad(out_sac[key], [sac.log_alpha, *sac.actor_network_params.values(True, True)],
                                        allow_unused=True, retain_graph=True)
        for g, g_sac in zip(grads, grads_sac):
            assert (g is None and g_sac is None) or torch.equal(g, g_sac)


# ----------------------------------------------------------------------------- skip_done_states
def test_skip_done_states_draws_on_kept_next_states_only_and_bootstraps_the_rest_from_zeros():
    """With skip_done_states, π and π₀ run on the next states not flagged done; there the target is
    the one computed on those states alone, and at a skipped state it bootstraps from a zero action,
    log-prob and KL (SACLoss's convention)."""
    actor, qvalue = make_actor(), make_qvalue()
    skip = CSACLoss(actor, qvalue, beta=0.5, skip_done_states=True, prior_update="manual")
    plain = CSACLoss(actor, qvalue, beta=0.5, prior_update="manual")
    plain.load_state_dict(skip.state_dict())
    perturb_prior(skip)
    plain.prior_actor_network_params.data.copy_(skip.prior_actor_network_params.data)
    for loss in (skip, plain):
        loss.make_value_estimator(gamma=0.9)
    batch = batch_for("action", None, 4, 4)  # [B, T]
    kept = ~batch["next", "done"].squeeze(-1)
    torch.manual_seed(0)
    target = skip._compute_target_v2(batch.clone())
    torch.manual_seed(0)
    target_kept = plain._compute_target_v2(batch[kept].clone())
    torch.testing.assert_close(target[kept], target_kept, rtol=1e-6, atol=1e-6)
    zero_action = batch.select("observation").clone()
    zero_action["action"] = torch.zeros(4, 4, N_ACT)
    q = skip._critic_pass.q_values(batch["next"], skip.target_qvalue_network_params, zero_action["action"],
                                   "action", "state_action_value").min(0)[0].squeeze(-1)
    not_terminated = (~batch["next", "terminated"]).squeeze(-1).float()
    expected = batch["next", "reward"].squeeze(-1) + 0.9 * not_terminated * q
    torch.testing.assert_close(target[~kept], expected[~kept], rtol=1e-6, atol=1e-6)
    assert (~kept & ~batch["next", "terminated"].squeeze(-1)).any()  # a truncated state is among them


# ----------------------------------------------------------------------------- each KL by hand
def gaussian_kl(mu, sig, mu0, sig0):
    """Closed-form KL(N(mu, sig^2) || N(mu0, sig0^2)), elementwise."""
    return torch.log(sig0 / sig) + (sig**2 + (mu - mu0) ** 2) / (2 * sig0**2) - 0.5


def dist_params(loss, params, batch):
    with params.to_module(loss.actor_network):
        return loss.actor_network.get_dist_params(batch.select("observation").clone())


@pytest.mark.parametrize("kind", ["normal", "independent_normal"])
def test_kl_of_a_normal_family_policy_is_the_gaussian_closed_form(kind):
    actor, qvalue, action_key, spec = policy(kind)
    loss = CSACLoss(actor, qvalue, prior_update="manual")
    perturb_prior(loss)
    batch = batch_for(action_key, actor.spec, 32)
    kl = loss.actor_loss(batch.clone())[1]["kl"]
    mine, prior = (dist_params(loss, params, batch) for params in (loss.actor_network_params,
                                                                  loss.prior_actor_network_params))
    expected = gaussian_kl(mine["loc"], mine["scale"], prior["loc"], prior["scale"])
    expected = expected if kind == "normal" else expected.sum(-1)
    torch.testing.assert_close(kl, expected, rtol=1e-5, atol=1e-6)
    assert kl.shape == (32,) and (kl > 0).all()


def test_composite_kl_is_the_sum_of_its_heads_closed_forms():
    actor, qvalue, action_key, spec = policy("composite")
    loss = CSACLoss(actor, qvalue, action_spec=spec, prior_update="manual")
    perturb_prior(loss)
    batch = batch_for(action_key, spec, 32)
    kl = loss.actor_loss(batch.clone())[1]["kl"]
    mine, prior = (dist_params(loss, params, batch) for params in (loss.actor_network_params,
                                                                  loss.prior_actor_network_params))
    expected = 0
    for name, (_, _, size) in COMPOSITE_HEADS.items():
        head_kl = gaussian_kl(*(td["params", name, p] for td in (mine, prior) for p in ("loc", "scale")))
        expected = expected + (head_kl.sum(-1) if size else head_kl)
    torch.testing.assert_close(kl, expected, rtol=1e-5, atol=1e-6)


def test_composite_head_without_closed_form_takes_the_sampled_kl_the_others_the_exact_one():
    """Under kl_estimator="exact", a TruncatedNormal head (no closed form) adds
    log π(a₂|s) − log π₀(a₂|s) at its drawn a₂, the TanhNormal head its closed form."""
    truncated = functools.partial(TruncatedNormal, low=-2.0, high=2.0)
    heads = {"head1": (TanhNormal, Bounded(-1, 1, (2,)), 2), "head2": (truncated, Bounded(-2, 2, (3,)), 3)}
    actor, qvalue = make_composite_actor(heads)
    spec = composite_spec(heads)
    loss = CSACLoss(actor, qvalue, action_spec=spec, prior_update="manual")
    perturb_prior(loss, scale=0.1)
    batch = batch_for("action", spec, 64)
    torch.manual_seed(3)
    kl = loss.actor_loss(batch.clone())[1]["kl"]
    mine, prior = (dist_params(loss, params, batch) for params in (loss.actor_network_params,
                                                                  loss.prior_actor_network_params))
    torch.manual_seed(3)  # replay the draws, head by head: head1's pre-squash Normal, then head2
    D.Normal(mine["params", "head1", "loc"], mine["params", "head1", "scale"]).rsample()
    head2, head2_prior = (truncated(td["params", "head2", "loc"], td["params", "head2", "scale"])
                          for td in (mine, prior))
    sample = head2.rsample()
    expected = gaussian_kl(*(td["params", "head1", p] for td in (mine, prior) for p in ("loc", "scale"))).sum(-1)
    expected = expected + head2.log_prob(sample) - head2_prior.log_prob(sample)
    torch.testing.assert_close(kl, expected, rtol=1e-5, atol=1e-5)


# ----------------------------------------------------------------------------- policies without a KL
def tanh_delta_actor():
    return ProbabilisticActor(
        TensorDictModule(MLP(N_OBS, N_ACT, num_cells=[16]), in_keys=["observation"], out_keys=["param"]),
        in_keys=["param"], spec=Bounded(-1, 1, (N_ACT,)), distribution_class=TanhDelta, return_log_prob=True,
    )


def truncated_normal_actor():
    return ProbabilisticActor(make_actor().module[0], in_keys=["loc", "scale"], spec=Bounded(-1, 1, (N_ACT,)),
                              distribution_class=TruncatedNormal, return_log_prob=True)


@pytest.mark.parametrize("make_policy", [tanh_delta_actor, truncated_normal_actor],
                         ids=["TanhDelta", "TruncatedNormal"])
def test_policy_without_a_kl_is_sacloss_at_beta_zero_without_a_kl_output(make_policy):
    actor, qvalue = make_policy(), make_qvalue()
    sac, csac = SACLoss(actor, qvalue), CSACLoss(actor, qvalue, beta=0.0)
    align_critics(csac, sac)
    for loss in (sac, csac):
        loss.make_value_estimator(gamma=0.9)
    batch = batch_for("action", None, 16)
    out_sac, out_csac = run(sac, batch), run(csac, batch)
    assert_same_outputs_and_gradients(out_csac, out_sac, csac, sac)
    assert "kl" not in out_csac.keys() and "kl" not in csac.out_keys and "beta" in out_csac.keys()


@pytest.mark.parametrize("make_policy, kwargs, message", [
    (tanh_delta_actor, {}, "TanhDelta is deterministic"),
    (tanh_delta_actor, {"kl_estimator": "sample"}, "TanhDelta is deterministic"),
    (truncated_normal_actor, {}, "kl_estimator='exact' needs a closed-form KL"),
    (lambda: make_composite_actor({"head1": (TanhDelta, Bounded(-1, 1, (2,)), 2)})[0], {},
     "TanhDelta is deterministic"),
])
def test_policy_without_a_kl_is_refused_with_beta_above_zero_in_one_line(make_policy, kwargs, message):
    with pytest.raises(ValueError) as err:
        CSACLoss(make_policy(), make_qvalue(), beta=0.1, **kwargs)
    assert message in str(err.value) and "beta=0" in str(err.value) and "\n" not in str(err.value)


# ----------------------------------------------------------------------------- SAC v1
def test_value_network_is_refused_in_one_line_naming_it():
    value = ValueOperator(MLP(N_OBS, 1, num_cells=[8]), in_keys=["observation"])
    for args, kwargs in (((value,), {}), ((), {"value_network": value})):
        with pytest.raises(ValueError) as err:
            CSACLoss(make_actor(), make_qvalue(), *args, **kwargs)
        assert "value_network" in str(err.value) and "\n" not in str(err.value)
