"""In-process checks of the recipe's parts: async and Ray workers get new weights, compiled
updates agree with eager ones, the compiled networks' ReLU is nn.ReLU's function."""
from __future__ import annotations

import copy

import pytest
import torch
from recipe_helpers import compose, train_in_process, train_module

from csac_recipe.collectors import make_collector, sync_weights
from csac_recipe.config import validate
from csac_recipe.distributed import ray_available
from csac_recipe.envs import make_env
from csac_recipe.losses import compile_update, make_loss, make_optimizer
from csac_recipe.models import make_actor_critic
from torchrl_csac.modules import OpaqueReLU

make_update = train_module().make_update

PENDULUM = {"task": "Pendulum", "version": "v1", "max_episode_steps": 200, "kwargs": {}}
SMALL_NET = {"hidden_sizes": [16, 16], "activation": "relu", "default_policy_scale": 1.0, "scale_lb": 1e-4}


needs_ray = pytest.mark.skipif(not ray_available(), reason="Ray is not installed: pip install -e '.[scale]'")


@pytest.mark.timeout(300)
@pytest.mark.parametrize("kind", ["multi_async", pytest.param("ray", marks=[needs_ray, pytest.mark.slow])])
def test_async_workers_receive_trained_weights(kind):
    """Batches collected after a training round (and a weight push) were produced by the new
    weights: the workers' policy output equals the trained actor's on the same observations.
    ``ray`` runs two Collector actors on a local Ray instance (loopback)."""
    env = make_env(PENDULUM)
    actor, qvalue, policy = make_actor_critic(SMALL_NET, env)
    env.close()
    cfg = validate(compose("env=pendulum", f"collector={kind}", "collector.frames_per_batch=100",
                           "compile.enabled=false", "network.hidden_sizes=[16,16]", "replay_buffer.size=10000",
                           "replay_buffer.batch_size=32"))
    loss, target_updater = make_loss(cfg["loss"], actor, qvalue)
    optimizer = make_optimizer(cfg["optim"], loss)
    update = make_update(loss, optimizer, target_updater)
    collector = make_collector(cfg["collector"], PENDULUM, policy, total_frames=3000, init_random_frames=0, seed=0)
    if kind == "ray":
        assert len(collector.remote_collectors) == 2

    def gap(net, batch):
        """Largest gap between the loc a worker computed and ``net``'s loc on the same inputs."""
        with torch.no_grad():
            loc = net.module[0](batch.select("observation").clone())["loc"]
        return (loc - batch["loc"]).abs().max().item()

    try:
        batches = iter(collector)
        first = next(batches)
        assert gap(actor, first) < 1e-5  # the workers start with the learner's weights
        old_actor = copy.deepcopy(actor)
        for _ in range(50):  # a round of real updates on collected data
            update(first[torch.randint(0, first.numel(), (32,))])
        assert gap(old_actor, first) < 1e-5 < gap(actor, first)  # the learner's weights changed
        sync_weights(collector)
        # Batches already queued were collected with the old weights; the following ones must
        # come from the new weights (closer to the trained actor than to the old one).
        history = []
        for _ in range(30):
            batch = next(batches)
            history.append((gap(actor, batch), gap(old_actor, batch)))
            if len(history) >= 2 and all(new < 1e-4 and old > 10 * new for new, old in history[-2:]):
                break
        else:
            raise AssertionError(f"workers never used the trained weights: {history}")
    finally:
        collector.shutdown()


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("loss_name", ["csac", "sac"])
def test_compiled_update_matches_eager(loss_name):
    """``compile.enabled=true`` wraps the same update in ``torch.compile``, over the networks
    built for it (OpaqueReLU) and with module guards skipped, as the recipe does: same losses,
    same weights after a few steps (inductor draws random numbers like eager with
    fallback_random), and no recompilation after the first step."""
    import torch._dynamo.config as dynamo_config
    import torch._inductor.config as inductor_config

    env = make_env(PENDULUM)
    cfg = validate(compose("env=pendulum", f"loss={loss_name}", "network.hidden_sizes=[16,16]", "compile.enabled=true"))
    torch.manual_seed(0)
    actor, qvalue, _ = make_actor_critic(SMALL_NET, env)
    data = env.rollout(300, break_when_any_done=False)
    env.close()
    compiled_nets = make_actor_critic(SMALL_NET, env, compiled=True)[:2]
    assert any(isinstance(m, OpaqueReLU) for m in compiled_nets[1].modules())
    modules = []
    for nets in ((actor, qvalue), compiled_nets):
        loss, target_updater = make_loss(cfg["loss"], *nets)
        modules.append((loss, make_update(loss, make_optimizer(cfg["optim"], loss), target_updater)))
    (eager_loss, eager), (comp_loss, compiled) = modules
    comp_loss.load_state_dict(eager_loss.state_dict())  # the same parameter names either way
    compiled = compile_update(compiled, cfg["compile"], comp_loss)
    old = inductor_config.fallback_random, dynamo_config.error_on_recompile
    inductor_config.fallback_random = True
    try:
        for step in range(3):
            batch = data[torch.arange(step * 64, step * 64 + 64)]
            torch.manual_seed(step)
            out_e = eager(batch.clone())
            torch.manual_seed(step)
            dynamo_config.error_on_recompile = step > 0  # the first step compiles; later ones reuse it
            out_c = compiled(batch.clone())
            for key in out_e.keys():
                torch.testing.assert_close(out_c[key], out_e[key], rtol=1e-4, atol=1e-5, msg=key)
    finally:
        inductor_config.fallback_random, dynamo_config.error_on_recompile = old
    sd_e, sd_c = eager_loss.state_dict(), comp_loss.state_dict()
    for key in sd_e:
        torch.testing.assert_close(sd_c[key], sd_e[key], rtol=1e-4, atol=1e-5, msg=key)


def test_opaque_relu_gives_relu_values_and_gradients_through_the_critic_ensemble():
    """OpaqueReLU under torch.vmap over stacked weights (as TorchRL's critic ensemble calls it)
    and autograd: the same outputs and the same gradients, bit for bit, as torch.relu."""
    weights = torch.randn(2, 7, 4, requires_grad=True)  # two critics
    inputs = torch.randn(5, 7, requires_grad=True)
    inputs.data[0, :] = 0.0  # include pre-activations that are exactly 0
    grad_out = torch.randn(2, 5, 4)
    results = []
    for relu in (torch.relu, OpaqueReLU()):
        out = torch.vmap(lambda w, x, relu=relu: relu(x @ w), in_dims=(0, None))(weights, inputs)
        results.append((out, *torch.autograd.grad(out, (weights, inputs), grad_out)))
    for expected, got in zip(*results):
        assert torch.equal(got, expected)


@pytest.mark.timeout(300)
def test_train_summary_splits_steady_state_frame_time_by_phase(tmp_path):
    tiny = ["env=pendulum", "total_frames=600", "collector.init_random_frames=200",
            "collector.frames_per_batch=100", "network.hidden_sizes=[16,16]", "replay_buffer.batch_size=32",
            "logger=none", "eval=none", "checkpoint.every_frames=0", "progress_bar=false"]
    summary = train_in_process(tmp_path, *tiny)
    phases = summary["train_phase_ms"]
    assert {"collect", "sample", "update"} <= set(phases)
    assert all(phases[name] > 0 for name in ("collect", "sample", "update"))
    # the phases are parts of the same steady-state window as train_fps
    assert sum(phases.values()) <= 1e3 / summary["train_fps"] * 1.01


def test_resumed_config_gains_keys_added_after_the_checkpoint_but_not_another_options_keys():
    from omegaconf import OmegaConf
    from recipe_helpers import CONF

    from csac_recipe.checkpoint import complete_resumed_config

    # A SAC run's config as an older recipe saved it: no compile.module_guards yet.
    saved = OmegaConf.to_container(compose("loss=sac", "compile.enabled=true"), resolve=False)
    del saved["compile"]["module_guards"]
    # Resumed with the default loss group (csac) composed: only the missing plain key is filled.
    composed = compose("compile.enabled=true")
    config = complete_resumed_config(OmegaConf.create(saved), composed, CONF)
    assert config.compile.module_guards is False and config.compile.enabled is True
    assert config.loss == OmegaConf.create(saved["loss"])  # no CSAC keys (beta, prior_update, ...)
    assert validate(config)["loss"]["name"] == "sac"
    # Without the completion the old config fails validation on the missing key.
    with pytest.raises(ValueError, match="compile.module_guards is missing"):
        validate(OmegaConf.create(saved))


def test_mode_evaluation_policy_acts_with_the_actors_squashed_mode_and_current_weights():
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from csac_recipe.envs import make_env
    from csac_recipe.models import evaluation_policy, make_actor_critic
    from torchrl_csac.modules import TanhNormalMode

    cfg = validate(compose("env=pendulum", "loss=sac", "eval.action=mode"))
    env = make_env(cfg["env"])
    actor, _, _ = make_actor_critic(cfg["network"], env)
    policy = evaluation_policy(actor, "mode")
    assert evaluation_policy(actor, "mean") is actor
    td = TensorDict({"observation": torch.randn(16, 3)}, [16])
    with torch.no_grad():
        before = policy(td.clone())["action"]
        for p in actor.parameters():  # a later update of the actor reaches the evaluation policy
            p.copy_(0.05 * torch.randn_like(p))
        out = policy(td.clone())
        params = actor.module[0](td.clone())
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            mean_action = actor(td.clone())["action"]
    low, high = env.action_spec_unbatched.space.low, env.action_spec_unbatched.space.high
    torch.testing.assert_close(out["action"], TanhNormalMode(low, high)(params["loc"], params["scale"]))
    assert not torch.allclose(out["action"], before)
    assert not torch.allclose(out["action"], mean_action)  # a wide policy's mode is not tanh of its mean
    env.close()
