"""Population training: K independent runs in one batched update (``population=K``).

The loss-level tests pin what makes a population K runs rather than one: no member's update
depends on another member's data or parameters, and a population of one is the single run.
"""
from __future__ import annotations

import copy

import pytest
import torch
from loss_builders import N_ACT, N_OBS, make_batch
from recipe_helpers import TINY, compose, csv_scalar, train_in_process
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SoftUpdate, TD3Loss

from torchrl_csac import CSACLoss
from torchrl_csac.modules import EnsembleLinear, EnsembleMLP


def _population_nets(members: int):
    actor = ProbabilisticActor(
        TensorDictModule(nn.Sequential(EnsembleMLP(members, N_OBS, 2 * N_ACT, [16, 16]), NormalParamExtractor()),
                         in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Bounded(-1, 1, (N_ACT,)), distribution_class=TanhNormal,
    )
    qvalue = ValueOperator(EnsembleMLP(members, N_OBS + N_ACT, 1, [16, 16]), in_keys=["observation", "action"])
    return actor, qvalue


def _population_loss(members: int, **kwargs) -> CSACLoss:
    loss = CSACLoss(*_population_nets(members), num_members=members, **kwargs)
    loss.make_value_estimator(gamma=0.99)
    return loss


def _step(loss, batch, seed=0):
    """One optimiser step (Adam on every trained parameter, then the target update) from a fixed
    RNG state; returns the loss output."""
    optim = torch.optim.Adam([p for p in loss.parameters() if p.requires_grad], lr=1e-2)
    target_updater = SoftUpdate(loss, eps=0.9)
    torch.manual_seed(seed)
    out = loss(batch)
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    optim.step()
    target_updater.step()
    return out


def _member(params, k: int, member_dim: int = 0):
    return [p.detach().select(member_dim, k).clone() for p in params]


# --------------------------------------------------------------------------------- ensemble layers
def test_ensemble_linear_member_output_and_gradient_ignore_other_members():
    torch.manual_seed(0)
    layer = EnsembleLinear(3, 5, 4)
    x = torch.randn(3, 7, 2, 5, requires_grad=True)
    out = layer(x)
    out[0].sum().backward()
    grad0 = layer.weight.grad[0].clone()
    other = copy.deepcopy(layer)
    with torch.no_grad():
        other.weight[2].mul_(-3.0)
    x2 = x.detach().clone()
    x2[2] = 100.0
    x2.requires_grad_()
    out2 = other(x2)
    out2[0].sum().backward()
    assert torch.equal(out2[0], out[0])
    assert torch.equal(other.weight.grad[0], grad0)
    assert out.shape == (3, 7, 2, 4)
    # member k is an nn.Linear with that member's weight and bias
    expected = nn.functional.linear(x[1], layer.weight[1], layer.bias[1, 0])
    torch.testing.assert_close(out[1], expected)


def test_ensemble_layer_refuses_an_input_without_the_member_dim_first():
    with pytest.raises(ValueError, match="member dim"):
        EnsembleLinear(3, 5, 4)(torch.randn(4, 5))


def test_ensemble_members_are_initialised_like_nn_linear():
    layer = EnsembleLinear(4, 100, 50)
    bound = 100 ** -0.5
    assert layer.weight.abs().max() <= bound and layer.weight.abs().max() > 0.9 * bound
    assert not torch.equal(layer.weight[0], layer.weight[1])


# --------------------------------------------------------------------------------- the loss
@pytest.mark.parametrize(
    "kwargs", [{"beta": 0.05}, {"beta": 0.05, "target_kl": 0.02}, {"beta": 0.0, "compute_kl": False},
               {"beta": 0.05, "alpha_tuning": "meta"},
               {"beta": 0.5, "fixed_alpha": True, "alpha_init": 0.2, "prior_update": "step",  # csac_paper
                "kl_estimator": "sample", "kl_prior_grad": False}]
)
def test_population_member_update_is_bit_for_bit_independent_of_the_other_members(kwargs):
    torch.manual_seed(1)
    loss = _population_loss(3, **kwargs)
    batch = make_batch(3, 16, done_every=5)
    changed_loss, changed_batch = copy.deepcopy(loss), batch.clone()
    changed_batch[2] = make_batch(16)  # member 2's data ...
    with torch.no_grad():  # ... and parameters (actor, critics, temperature) differ
        for p in changed_loss.actor_network_params.values(True, True):
            p[2].normal_()
        for p in changed_loss.qvalue_network_params.values(True, True):
            p[:, 2].normal_()
        changed_loss.log_alpha[2] = 3.0

    _step(loss, batch)
    _step(changed_loss, changed_batch)
    for same, changed in (
        (loss.actor_network_params.values(True, True), changed_loss.actor_network_params.values(True, True)),
        (loss.prior_actor_network_params.values(True, True),
         changed_loss.prior_actor_network_params.values(True, True)),
    ):
        for a, b in zip(_member(same, 0), _member(changed, 0)):
            assert torch.equal(a, b)
    for name in ("qvalue_network_params", "target_qvalue_network_params"):
        for a, b in zip(_member(getattr(loss, name).values(True, True), 0, 1),
                        _member(getattr(changed_loss, name).values(True, True), 0, 1)):
            assert torch.equal(a, b)
    assert torch.equal(loss.log_alpha[:2], changed_loss.log_alpha[:2])
    assert not torch.equal(loss.log_alpha[2], changed_loss.log_alpha[2])


def test_population_of_one_is_the_single_run():
    """Same weights, same batch, same RNG: the K=1 population's losses, metrics and gradients are
    the single run's (a population's loss is the sum of its members' own losses)."""
    torch.manual_seed(2)
    pop = _population_loss(1, beta=0.05, target_kl=0.02)
    actor = ProbabilisticActor(
        TensorDictModule(nn.Sequential(MLP(N_OBS, 2 * N_ACT, num_cells=[16, 16], activation_class=nn.ReLU),
                                       NormalParamExtractor()), in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Bounded(-1, 1, (N_ACT,)), distribution_class=TanhNormal,
    )
    qvalue = ValueOperator(MLP(N_OBS + N_ACT, 1, num_cells=[16, 16], activation_class=nn.ReLU),
                           in_keys=["observation", "action"])
    single = CSACLoss(actor, qvalue, beta=0.05, target_kl=0.02)
    single.make_value_estimator(gamma=0.99)
    with torch.no_grad():  # the single run takes the population's only member's weights
        for name in ("actor_network_params", "qvalue_network_params", "target_qvalue_network_params",
                     "prior_actor_network_params"):
            mine, theirs = getattr(single, name), getattr(pop, name)
            dim = 0 if name.startswith(("actor", "prior")) else 1
            for (key, p), q in zip(mine.items(True, True), theirs.values(True, True)):
                q = q.select(dim, 0)
                p.copy_(q.squeeze(-2) if key[-1] == "bias" else q)
    batch = make_batch(1, 32, done_every=7)
    torch.manual_seed(5)
    out_pop = pop(batch)
    torch.manual_seed(5)
    out_single = single(batch[0])
    for key in ("loss_actor", "loss_qvalue", "loss_alpha", "loss_beta", "alpha", "entropy", "kl", "beta"):
        torch.testing.assert_close(out_pop[key].reshape(()), out_single[key].reshape(()), rtol=1e-5, atol=1e-6)
    sum(v for k, v in out_pop.items() if k.startswith("loss_")).backward()
    sum(v for k, v in out_single.items() if k.startswith("loss_")).backward()
    grads_single = [p.grad for p in single.actor_network_params.values(True, True)]
    grads_pop = [p.grad[0] for p in pop.actor_network_params.values(True, True)]
    for g, h in zip(grads_single, grads_pop):
        torch.testing.assert_close(h.reshape(g.shape), g, rtol=1e-4, atol=1e-6)
    torch.testing.assert_close(pop.log_alpha.grad, single.log_alpha.grad.reshape(1))


def test_population_coefficients_are_per_member():
    loss = _population_loss(4, beta=0.1, target_kl=0.05, alpha_init=0.5)
    assert loss.log_alpha.shape == (4,) and loss.log_beta.shape == (4,)
    out = loss(make_batch(4, 8))
    assert {k: tuple(out[k].shape) for k in ("alpha", "entropy", "kl", "beta")} == {
        "alpha": (4,), "entropy": (4,), "kl": (4,), "beta": (4,)}
    assert out["loss_qvalue"].shape == ()


def test_population_loss_refuses_what_it_cannot_batch():
    with pytest.raises(ValueError, match="skip_done_states"):
        _population_loss(2, skip_done_states=True)
    with pytest.raises(ValueError, match="num_members"):
        _population_loss(0)
    with pytest.raises(ValueError, match="compute_kl=False needs beta=0"):
        _population_loss(2, beta=0.1, compute_kl=False)


def test_population_td3_member_update_is_independent_of_the_other_members():
    """TD3Loss needs no option: its ``[K, batch]`` losses average over members, which only
    scales each member's gradient (the recipe multiplies by K)."""
    torch.manual_seed(3)
    actor = TensorDictModule(EnsembleMLP(3, N_OBS, N_ACT, [16]), in_keys=["observation"], out_keys=["action"])
    qvalue = ValueOperator(EnsembleMLP(3, N_OBS + N_ACT, 1, [16]), in_keys=["observation", "action"])
    loss = TD3Loss(actor, qvalue, action_spec=Bounded(-1, 1, (N_ACT,)), delay_actor=True, delay_qvalue=True)
    loss.make_value_estimator(gamma=0.99)
    batch = make_batch(3, 16)
    changed_loss, changed_batch = copy.deepcopy(loss), batch.clone()
    changed_batch[1] = make_batch(16)
    _step(loss, batch)
    _step(changed_loss, changed_batch)
    for a, b in zip(_member(loss.actor_network_params.values(True, True), 0),
                    _member(changed_loss.actor_network_params.values(True, True), 0)):
        assert torch.equal(a, b)


# --------------------------------------------------------------------------------- the recipe
@pytest.mark.parametrize("override,key", [
    ("collector=multi_sync", "collector.type"),
    ("replay_buffer.storage=lazy_memmap", "replay_buffer.storage"),
    ("optim.clip_grad_norm=1.0", "optim.clip_grad_norm"),
    ("env.shift.at_frames=1000", "env.shift.at_frames"),
])
def test_population_config_refuses_what_it_does_not_support_in_one_line(override, key):
    from csac_recipe.config import ConfigError, validate

    cfg = compose("env=halfcheetah", "population=3", override)
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert str(err.value).startswith(key) and "population=3" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("loss", ["sac", "csac", "td3", "csac_paper"])
def test_population_run_writes_one_run_folder_per_member(tmp_path, loss):
    from csac_recipe.results import discover_runs

    run = tmp_path / "run"
    summary = train_in_process(run, *TINY, f"loss={loss}", "population=2", "seed=4")
    # frames per member; one batched update per frame from the batch that reaches the warm-up (200) on
    assert summary["frames"] == 400 and summary["updates"] == 300
    members = sorted(p.name for p in (run / "members").iterdir())
    assert members == ["seed4", "seed5"]
    returns = [csv_scalar(run / "members" / m, "eval/return") for m in members]
    assert [step for step, _ in returns[0]] == [200, 400]
    assert returns[0] != returns[1]  # two runs, not one logged twice
    notes = []
    runs = discover_runs([run], log=notes.append)  # the population's own folder is not a run
    assert not notes
    assert sorted(r.seed for r in runs) == [4, 5] and {r.algorithm for r in runs} == {loss}
    assert (run / "checkpoints").is_dir()


@pytest.mark.timeout(400)
def test_population_resumes_every_member_from_the_shared_checkpoint(tmp_path):
    """``resume=`` continues the whole population: the checkpointed weights of every member are
    loaded (learning rates too small to move them leave them exactly as saved), the counters go
    on, and each member's logs continue in its own run folder."""
    from recipe_helpers import run_train

    from csac_recipe.checkpoint import load_run, read_run_state, resolve_checkpoint_path

    first = tmp_path / "first"
    train_in_process(first, *TINY, "loss=csac", "population=2")
    ckpt = resolve_checkpoint_path(first / "checkpoints")
    assert read_run_state(ckpt)["frames"] == 400
    saved, cfg = load_run(ckpt)
    assert saved.num_members == 2 and cfg["population"] == 2
    saved = saved.state_dict()
    tiny_lr = [f"optim.{k}=1e-30" for k in ("lr_actor", "lr_critic", "lr_alpha")]
    proc = run_train(tmp_path / "second", f"resume={first / 'checkpoints'}", "total_frames=600", *tiny_lr)
    assert "finished: 600 frames, 500 updates" in proc.stdout, proc.stdout
    resumed = read_run_state(first / "checkpoints")
    assert resumed["frames"] == 600 and resumed["updates"] == 500
    for member in ("seed0", "seed1"):
        steps = [step for step, _ in csv_scalar(first / "members" / member, "eval/return")]
        assert steps == [200, 400, 600], (member, steps)
    final = load_run(first / "checkpoints")[0].state_dict()
    online = [k for k in saved if k.startswith(("actor_network_params", "qvalue_network_params"))]
    assert online
    for key in online:
        assert final[key].shape[0] == 2, key  # both members' weights
        torch.testing.assert_close(final[key], saved[key], rtol=0, atol=0, msg=key)


def test_population_trains_with_the_sac_family_options_together(tmp_path):
    """n-step returns and ERE per member buffer, mode evaluation and the Meta-SAC temperature per
    member, all in one population run."""
    run = tmp_path / "run"
    summary = train_in_process(run, *TINY, "loss=csac", "population=2", "loss.n_steps=3", "replay_buffer=ere",
                               "replay_buffer.recent_min=50", "eval.action=mode", "loss.alpha_tuning=meta")
    assert summary["frames"] == 400 and summary["updates"] == 300
    for member in ("seed0", "seed1"):
        assert [step for step, _ in csv_scalar(run / "members" / member, "eval/return")] == [200, 400]
        alphas = [value for _, value in csv_scalar(run / "members" / member, "train/alpha")]
        assert alphas[-1] != alphas[0]  # the meta-gradient moved each member's temperature


def test_population_nan_names_the_member(tmp_path):
    from train import NonFiniteLoss  # noqa: F401  (recipe module imported by train_in_process)

    with pytest.raises(Exception, match=r"population member\(s\) \[0, 1\]"):
        train_in_process(tmp_path / "run", *TINY, "population=2", "debug.nan_at_frame=300")


@pytest.mark.slow
@pytest.mark.timeout(1500)
def test_each_population_member_learns_pendulum(tmp_path):
    run = tmp_path / "run"
    train_in_process(run, "env=pendulum", "loss=sac", "population=3", "total_frames=6000",
                     "collector.init_random_frames=1000", "collector.frames_per_batch=200",
                     "eval.every_frames=1000", "eval.episodes=5", "logger=csv", "progress_bar=false",
                     "compile.enabled=false", "optim.lr_critic=3e-4")
    # Critics at 3e-4: the MuJoCo default of 1e-3 left one of these three members at -1014 after
    # 6000 Pendulum frames; this test is about the population's mechanics, not that default.
    for member in ("seed0", "seed1", "seed2"):
        final = csv_scalar(run / "members" / member, "eval/return")[-1][1]
        assert final > -600.0, (member, final)  # a random policy scores about -1200


def test_population_evaluation_counts_each_members_first_episode_to_its_own_end():
    """The members step together and stop once all have finished: each member's return and length
    are those of its first episode in a full-length rollout of the batched env (same seeds)."""
    from tensordict.nn import TensorDictModule

    from csac_recipe.envs import make_env
    from csac_recipe.population import evaluate_population

    env_cfg = {"task": "Hopper", "version": "v4", "max_episode_steps": 1000}
    policy = TensorDictModule(lambda obs: 0.3 * torch.tanh(obs[..., :3]), in_keys=["observation"],
                              out_keys=["action"])
    (result,) = [evaluate_population(make_env(env_cfg, num_envs=3, seed=7), policy, members=3, episodes=1,
                                     max_steps=1000)]
    rollout = make_env(env_cfg, num_envs=3, seed=7).rollout(1000, policy, break_when_any_done=False)
    done = rollout["next", "done"].squeeze(-1).long()
    first = (done.cumsum(1) - done) == 0  # steps up to and including each member's first done
    lengths = first.sum(1)
    returns = (rollout["next", "reward"].squeeze(-1) * first).sum(1)
    assert [r["length"] for r in result] == lengths.tolist()
    assert [r["return"] for r in result] == pytest.approx(returns.tolist(), rel=1e-5)
    assert len(set(lengths.tolist())) > 1 and lengths.max() < 1000  # each ended at its own termination


def test_population_evaluation_reports_each_members_task_metrics_of_its_own_episode():
    """On a robot task each member's ``success_rate`` is that of its own episodes: the success flag
    at the step where its first episode ends, in a rollout of the batched env with the same seeds."""
    pytest.importorskip("panda_gym", reason="needs the robots extra")
    from tensordict.nn import TensorDictModule

    from csac_recipe.envs import make_env
    from csac_recipe.population import evaluate_population

    env_cfg = {"builder": "pandareach", "task": "PandaReach", "version": "v3", "max_episode_steps": 20,
               "dense": False}
    # Towards the goal (desired minus achieved): some members succeed within 20 steps, some not.
    policy = TensorDictModule(lambda obs: (obs[..., 9:12] - obs[..., 6:9]).clamp(-1, 1),
                              in_keys=["observation"], out_keys=["action"])
    result = evaluate_population(make_env(env_cfg, num_envs=4, seed=11), policy, members=4, episodes=1,
                                 max_steps=20)
    rollout = make_env(env_cfg, num_envs=4, seed=11).rollout(20, policy, break_when_any_done=False)
    done = rollout["next", "done"].squeeze(-1).long()
    first_end = ((done.cumsum(1) - done) == 0).sum(1) - 1  # index of each member's first done
    success = rollout["next", "is_success"].squeeze(-1)[torch.arange(4), first_end].float()
    assert [r["success_rate"] for r in result] == success.tolist()
    assert [r["length"] for r in result] == (first_end + 1).tolist()
    assert 0 < success.sum() < 4


def test_member_replay_buffers_dump_and_load_each_members_own_data(tmp_path):
    from tensordict import TensorDict

    from csac_recipe.config import validate
    from csac_recipe.population import MemberReplayBuffers

    rb_cfg = validate(compose("population=3", "replay_buffer.size=50", "replay_buffer.batch_size=4"))["replay_buffer"]
    make = lambda members: MemberReplayBuffers(rb_cfg, members, run_dir=tmp_path)  # noqa: E731
    saved = make(3)
    batch = TensorDict({"x": torch.arange(3 * 7, dtype=torch.float32).reshape(3, 7, 1)}, [3, 7])
    saved.extend(batch)
    saved.dump(tmp_path / "rb")
    restored = make(3)
    restored.load(tmp_path / "rb")
    assert len(restored) == 7
    for k in range(3):
        torch.testing.assert_close(restored.buffers[k][:]["x"], batch[k]["x"])
    assert restored.sample().shape == (3, 4)
    with pytest.raises(ValueError, match="holds 3 member replay buffers; this population has 2"):
        make(2).load(tmp_path / "rb")


@pytest.mark.timeout(300)
def test_population_resume_restores_every_members_replay_buffer_when_saved(tmp_path):
    from recipe_helpers import run_train

    from csac_recipe.checkpoint import resolve_checkpoint_path
    from csac_recipe.config import validate
    from csac_recipe.population import MemberReplayBuffers

    first = tmp_path / "first"
    overrides = (*TINY, "population=2", "checkpoint.include_replay_buffer=true")
    train_in_process(first, *overrides, "eval=none")
    proc = run_train(tmp_path / "second", f"resume={first / 'checkpoints'}", "total_frames=500")
    assert "finished: 500 frames" in proc.stdout, proc.stdout
    (component,) = resolve_checkpoint_path(first / "checkpoints").glob("components/*-replay_buffer")
    buffers = MemberReplayBuffers(validate(compose(*overrides))["replay_buffer"], 2, run_dir=tmp_path)
    buffers.load(component)
    assert [len(b) for b in buffers.buffers] == [500, 500]  # 400 restored + 100 collected after the resume
