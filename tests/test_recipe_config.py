"""Config groups compose, values are validated before anything is built (the command line exits
with one line), and ``loss=csac`` is in TorchRL's ConfigStore."""
from __future__ import annotations

import subprocess
import sys

import pytest
from recipe_helpers import CONF, ROOT, TRAIN, compose, env

from csac_recipe.config import AUTO_COMPILE_MIN_FRAMES, ConfigError, validate
from csac_recipe.distributed import ray_available

GROUPS = sorted(p.name for p in CONF.iterdir() if p.is_dir())


def test_config_has_every_section_and_the_compile_options():
    cfg = compose()
    for key in ("env", "loss", "collector", "replay_buffer", "optim", "network", "logger", "eval",
                "seed", "device", "total_frames", "compile"):
        assert key in cfg, key
    assert set(cfg.compile) == {"enabled", "mode", "cudagraphs", "module_guards"}


def test_defaults_are_csac_on_halfcheetah_v4_with_the_usual_sac_hyperparameters():
    """2x256 MLPs, Adam (3e-4 for the actor), batch 256 from a 1e6 replay, gamma 0.995 (auto),
    target smoothing 0.995, one update per env step after random warm-up frames; a default run
    (1e6 frames) is long enough for ``compile.enabled=auto`` to compile its update."""
    cfg = validate(compose())
    assert (cfg["env"]["task"], cfg["env"]["version"], cfg["loss"]["name"]) == ("HalfCheetah", "v4", "csac")
    assert cfg["network"]["hidden_sizes"] == [256, 256]
    assert cfg["optim"]["lr_actor"] == 3e-4
    assert cfg["replay_buffer"]["batch_size"] == 256 and cfg["replay_buffer"]["size"] == 1_000_000
    assert cfg["loss"]["gamma"] == 0.995 and cfg["loss"]["target_update_eps"] == 0.995
    assert cfg["collector"]["utd_ratio"] == 1.0 and cfg["collector"]["init_random_frames"] > 0
    assert compose().compile.enabled == "auto" and cfg["compile"]["enabled"] is True


@pytest.mark.parametrize("loss", ["sac", "csac"])
def test_sample_efficiency_defaults_are_pinned(loss):
    """The defaults of study/docs/sample_efficiency.md: initial temperature 0.01, auto-tuned towards
    -dim(A)/2 (SACLoss's own: 1.0 and -dim(A)); gamma from the episode length (0.995 for
    HalfCheetah's 1000 steps); 1000-frame collection rounds (one update per frame);
    TorchRL's biased-softplus policy scale; 5000 random frames; 5 evaluation episodes; a critic
    learning rate of 1e-3 (CleanRL's; the actor's and α's stay at 3e-4)."""
    cfg = validate(compose(f"loss={loss}"))
    assert cfg["loss"]["alpha_init"] == 0.01 and cfg["loss"]["fixed_alpha"] is False
    assert cfg["loss"]["target_entropy"] == "auto" and cfg["loss"]["target_entropy_per_action_dim"] == -0.5
    assert cfg["loss"]["loss_function"] == "l2"
    assert compose(f"loss={loss}").loss.gamma == "auto" and cfg["loss"]["gamma"] == 0.995  # 1000-step episodes
    assert cfg["collector"]["frames_per_batch"] == 1000 and cfg["collector"]["utd_ratio"] == 1.0
    assert cfg["collector"]["init_random_frames"] == 5000
    assert cfg["network"]["scale_mapping"] == "biased_softplus"
    assert cfg["eval"]["episodes"] == 5
    assert cfg["optim"]["lr_critic"] == 1e-3 and cfg["optim"]["lr_actor"] == cfg["optim"]["lr_alpha"] == 3e-4


@pytest.mark.parametrize("loss", ["sac", "csac"])
def test_auto_target_entropy_is_half_a_nat_below_zero_per_action_dim(loss):
    from csac_recipe.envs import make_env
    from csac_recipe.losses import make_loss
    from csac_recipe.models import make_actor_critic

    cfg = validate(compose("env=halfcheetah", f"loss={loss}"))
    env = make_env(cfg["env"])
    actor, qvalue, _ = make_actor_critic(cfg["network"], env)
    built, _ = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched)
    assert built.target_entropy.item() == -3.0  # HalfCheetah: 6 action dims
    assert built.log_alpha.exp().item() == pytest.approx(0.01)
    cfg["loss"]["target_entropy"] = -1.25
    built, _ = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched)
    assert built.target_entropy.item() == -1.25
    env.close()


@pytest.mark.parametrize("learning_frames,compiled",
                         [(AUTO_COMPILE_MIN_FRAMES - 1, False), (AUTO_COMPILE_MIN_FRAMES, True)])
def test_compile_auto_compiles_only_runs_that_learn_long_enough(learning_frames, compiled):
    """``compile.enabled=auto`` counts the frames after the random warm-up."""
    cfg = validate(compose("env=pendulum", "collector.init_random_frames=1000",
                           f"total_frames={1000 + learning_frames}"))
    assert cfg["compile"]["enabled"] is compiled


@pytest.mark.parametrize(
    "group,option",
    [(g, p.stem) for g in GROUPS for p in sorted((CONF / g).glob("*.yaml"))],
)
def test_every_group_option_composes_and_validates(group, option):
    overrides = [f"{group}={option}"]
    if (group, option) == ("env", "cartpole"):  # discrete actions: the discrete losses
        overrides.append("loss=discrete_csac")
    if group == "loss" and option.startswith("discrete_"):
        overrides.append("env=cartpole")
    if (group, option) == ("replay_buffer", "prioritized"):
        from csac_recipe.replay import prioritized_available

        if not prioritized_available():
            with pytest.raises(ConfigError, match="replay_buffer.prioritized"):
                validate(compose(*overrides))
            return
    if (group, option) == ("collector", "ray") and not ray_available():
        with pytest.raises(ConfigError, match="collector.type='ray'.*pip install"):
            validate(compose(*overrides))
        return
    validate(compose(*overrides))


def test_env_version_override_selects_v5():
    assert validate(compose("env=hopper", "env.version=v5"))["env"]["version"] == "v5"


BAD = [
    ("loss.prior_update=foo", "loss.prior_update='foo'", "one of 'soft', 'hard', 'step'"),
    ("loss.prior_update=manual", "loss.prior_update='manual'", "one of 'soft', 'hard', 'step'"),
    ("~loss.meta_lr", "loss.meta_lr is missing", ""),
    ("~env.shift", "env.shift is missing", ""),
    ("collector.type=foo", "collector.type='foo'", "'single', 'multi_sync', 'multi_async', 'ray'"),
    ("loss.name=[]", "loss.name=[]", "'sac', 'csac'"),
    ("loss.beta=inf", "loss.beta=inf", "a finite value: a number (CSACLoss: weight of the KL penalty"),
    ("loss.prior_tau=abc", "loss.prior_tau='abc'", "in (0, 1]"),
    ("loss.kl_estimator=mc", "loss.kl_estimator", "'exact', 'sample'"),
    ("loss.beta=-1", "loss.beta=-1", "by CSACLoss: beta must be >= 0"),
    ("loss.target_kl=0", "loss.target_kl=0", "target_kl must be > 0"),
    ("loss.prior_tau=1.5", "loss.prior_tau=1.5", "prior_tau must be in (0, 1]"),
    ("loss.prior_period=0", "loss.prior_period=0", "prior_period must be an integer >= 1"),
    ("loss.beta=true", "loss.beta=True", "expected a number"),
    ("loss=discrete_csac env=cartpole loss.prior_tau=0", "loss.prior_tau=0", "by DiscreteCSACLoss"),
    ("loss.target_kl=0.1 loss.beta=0", "loss.beta=0 is not allowed", "beta must be > 0 when target_kl is set"),
    ("loss.kl_prior_grad=false", "loss.kl_prior_grad=False", "kl_estimator='sample'"),
    ("+loss.lr=0.1", "loss.lr is not a known key", "prior_tau"),
    ("optim.lr_actor=1e999", "optim.lr_actor=inf", "(0.0, inf)"),
    ("loss.gamma=1.5", "loss.gamma=1.5", "'auto' or a number in (0.0, 1.0]"),
    ("loss.loss_function=huber", "loss.loss_function", "'l1', 'l2', 'smooth_l1'"),
    ("loss.value_estimator=gae", "loss.value_estimator", "'td0', 'td1', 'td_lambda'"),
    ("collector.frames_per_batch=0", "collector.frames_per_batch=0", ">= 1"),
    ("collector.utd_ratio=0", "collector.utd_ratio=0", "(0.0, inf)"),
    ("replay_buffer.batch_size=2000000", "replay_buffer.batch_size", "at most replay_buffer.size"),
    ("replay_buffer.storage=disk", "replay_buffer.storage", "'lazy_tensor', 'lazy_memmap'"),
    ("network.activation=gelu", "network.activation", "'relu'"),
    ("network.hidden_sizes=[]", "network.hidden_sizes", "positive integers"),
    ("logger.backend=wandb", "logger.backend", "'tensorboard', 'csv', 'none'"),
    ("seed=-3", "seed=-3", ">= 0"),
    ("total_frames=0", "total_frames=0", ">= 1"),
    ("compile.enabled=maybe", "compile.enabled='maybe'", "'auto', true or false"),
    ("device=tpu", "device='tpu'", "'auto', 'cpu'"),
    ("compile.mode=fast", "compile.mode", "'default'"),
    ("compile.cudagraphs=true", "compile.cudagraphs", "device=cuda"),
    ("compile.enabled=true loss.deactivate_vmap=true", "loss.deactivate_vmap=True",
     "false or null with compile.enabled"),
    ("env.version=v99", "HalfCheetah-v99", "HalfCheetah-v4"),
    ("env=pendulum env.version=v0", "env.task/env.version='Pendulum-v0' is not a gymnasium environment", "Pendulum-v1"),
    ("eval.episodes=-1", "eval.episodes", ">= 0"),
    ("eval.action=median", "eval.action='median'", "'mean', 'mode'"),
    ("loss.n_steps=0", "loss.n_steps=0", ">= 1"),
    ("loss.alpha_tuning=dual", "loss.alpha_tuning='dual'", "'target_entropy', 'meta'"),
    ("loss=csac_paper loss.alpha_tuning=meta", "loss.alpha_tuning='meta'", "fixed_alpha=False"),
    ("loss=sac loss.alpha_tuning=meta loss.fixed_alpha=true", "loss.alpha_tuning='meta'", "fixed_alpha=False"),
    ("loss.n_steps=3 loss.value_estimator=td_lambda", "loss.n_steps=3", "1 with loss.value_estimator=td_lambda"),
    ("loss.n_steps=3 collector=multi_sync", "loss.n_steps=3", "1 unless collector=single"),
    ("replay_buffer=ere replay_buffer.recent_eta=0", "replay_buffer.recent_eta=0", "(0.0, 1.0]"),
    ("replay_buffer=ere replay_buffer.prioritized=true", "replay_buffer.emphasize_recent=True", "false with"),
    ("replay_buffer=ere replay_buffer.prefetch=2", "replay_buffer.prefetch=2", "0 with replay_buffer.emphasize_recent"),
    ("loss=td3 eval.action=mode", "eval.action='mode'", "mean with loss=td3"),
    ("optim.lr_actor=0", "optim.lr_actor=0", "(0.0, inf)"),
    ("checkpoint.keep_last=0", "checkpoint.keep_last=0", ">= 1"),
    ("collector=multi_sync collector.frames_per_batch=999", "collector.frames_per_batch=999", "multiple of"),
]


BAD_RAY = [
    ("collector=ray collector.ray.timeout_s=0", "collector.ray.timeout_s=0", "(0.0, inf)"),
    ("collector=ray collector.ray.sync=maybe", "collector.ray.sync='maybe'", "true or false"),
    ("collector=ray collector.ray.address=auto env.shift.at_frames=1000", "collector.ray.address='auto'",
     "null with env.shift"),
]


@pytest.mark.parametrize(
    "override,key,allowed",
    BAD + [pytest.param(*b, marks=pytest.mark.skipif(not ray_available(), reason="Ray is not installed"))
           for b in BAD_RAY],
    ids=[b[0] for b in BAD + BAD_RAY],
)
def test_bad_values_raise_one_line_naming_the_key(override, key, allowed):
    with pytest.raises(ConfigError) as info:
        validate(compose(*override.split()))
    message = str(info.value)
    assert "\n" not in message
    assert key in message and allowed in message, message


@pytest.mark.parametrize("loss", ["csac", "sac", "td3"])
def test_critic_loop_by_default_in_eager_and_vmap_when_compiled(loss):
    """``loss.deactivate_vmap=null`` loops over the critics in eager (faster on CPU) and vmaps them
    under torch.compile (TorchRL's loop makes the compiled update recompile at every step)."""
    assert validate(compose(f"loss={loss}", "compile.enabled=false"))["loss"]["deactivate_vmap"] is True
    assert validate(compose(f"loss={loss}", "compile.enabled=true"))["loss"]["deactivate_vmap"] is False
    assert validate(compose(f"loss={loss}", "loss.deactivate_vmap=false"))["loss"]["deactivate_vmap"] is False


def test_option_of_the_chosen_loss_is_validated():
    """A key only one loss group has (TD3's ``policy_delay``) is checked like the common ones."""
    with pytest.raises(ConfigError, match=r"loss.policy_delay=0 is not allowed"):
        validate(compose("loss=td3", "loss.policy_delay=0"))


def test_command_line_exits_2_with_one_line_on_a_bad_value_before_building_anything(tmp_path):
    """A value ``validate`` refuses (every such message is pinned above, in-process): the command
    line prints it as one ``error:`` line, without a traceback, and exits with status 2."""
    proc = subprocess.run(
        [sys.executable, str(TRAIN), "loss.prior_update=foo", f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    expected = "error: loss.prior_update='foo' is not allowed: expected one of 'soft', 'hard', 'step'"
    assert lines[-1].startswith(expected), lines
    assert not any("Traceback" in line for line in lines)
    assert not (tmp_path / "run" / "checkpoints").exists()


# TorchRL's ConfigStore holds schemas named like our groups (loss/sac, collector/multi_sync,
# logger/csv, ...): once csac_recipe.trainer_configs (and with it TorchRL's store) is imported,
# Hydra matches conf/*.yaml against them. These checks therefore run in a subprocess, which keeps
# the ConfigStore of this test process clean (restoring the store afterwards is not enough: the
# cached module import would not register loss/csac again).
_TRAINER_SCRIPT = r"""
import os, sys, tempfile
import torch
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
import csac_recipe.trainer_configs  # noqa: F401
from torchrl.trainers.algorithms.configs import instantiate_trainer
from torchrl_csac import CSACLoss

repo = ConfigStore.instance().repo
assert "csac.yaml" in repo["loss"] and "sac.yaml" in repo["loss"], sorted(repo["loss"])
os.chdir(tempfile.mkdtemp())
with initialize_config_dir(sys.argv[1], version_base="1.3"):
    cfg = compose("torchrl_sac_trainer", overrides=["loss.beta=0.05", "loss.prior_update=hard", "loss.prior_period=10"])
trainer = instantiate_trainer(cfg)
try:
    loss = trainer.loss_module
    assert isinstance(loss, CSACLoss), type(loss)
    assert loss.prior_update == "hard" and abs(float(loss._beta) - 0.05) < 1e-6
    before = {k: v.clone() for k, v in loss.actor_network_params.flatten_keys().items()}
    trainer.train()
    after = loss.actor_network_params.flatten_keys()
    assert any(not torch.equal(before[k], after[k]) for k in before.keys()), "actor did not train"
finally:
    trainer.collector.shutdown()
print("CSAC-TRAINER-OK")
"""


@pytest.mark.slow  # a subprocess importing TorchRL's trainer stack, then a short training
@pytest.mark.timeout(300)
def test_torchrl_sac_trainer_trains_csac_by_switching_the_loss(tmp_path):
    """``loss/csac`` is in TorchRL's ConfigStore, and TorchRL's config-based SACTrainer, composed
    from its own ConfigStore entries, gets a CSACLoss from ``loss@loss: csac`` and trains it."""
    proc = subprocess.run(
        [sys.executable, "-c", _TRAINER_SCRIPT, str(ROOT / "tests" / "configs")],
        cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=280,
    )
    assert proc.returncode == 0 and "CSAC-TRAINER-OK" in proc.stdout, proc.stderr[-3000:]


@pytest.mark.parametrize("overrides,message", [
    (("env=cartpole", "loss=sac"),
     "loss.name='sac' is not allowed: expected discrete_sac, discrete_csac for CartPole-v1"),
    (("env=pendulum", "loss=discrete_csac"), "loss.name='discrete_csac' is not allowed: expected csac, sac or td3"),
    (("env=cartpole", "loss=discrete_sac", "population=2"), "population=2 is not allowed: expected 1 with loss"),
])
def test_a_loss_that_does_not_fit_the_action_space_fails_in_one_line(overrides, message):
    with pytest.raises(ConfigError) as err:
        validate(compose(*overrides))
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_docs_key_tables_are_the_declarations():
    """docs/recipe.md shows every key table as ``python -m csac_recipe.config`` prints it."""
    from csac_recipe.config import doc_tables, update_doc

    page = (ROOT / "docs" / "recipe.md").read_text()
    for name in doc_tables():
        assert f"<!-- schema:{name} -->" in page, name
    assert update_doc(page) == page, "stale: python -m csac_recipe.config --write docs/recipe.md"


def _sections():
    from csac_recipe import config

    return [config.CollectorConfig, config.RayCollectorConfig, *config.LOSS_SCHEMAS.values(),
            *config.ENV_SCHEMAS.values(), *config.GROUP_SCHEMAS.values()]


@pytest.mark.parametrize("cls", _sections(), ids=lambda c: c.__name__)
def test_every_key_says_what_it_does_and_its_default_is_allowed(cls):
    """Each key has a help line and an "allowed" text, and its own default passes its section's
    validation (``env.task`` has no default: each env option sets it; ``${...}`` values are
    interpolations, resolved before validation)."""
    from csac_recipe.config import allowed_text, defaults

    values = defaults(cls)
    for name, field in cls.model_fields.items():
        assert field.description, f"{cls.__name__}.{name} has no help"
        assert allowed_text(field), f"{cls.__name__}.{name} has no allowed text"
    values = {k: v for k, v in values.items() if v != "" and not str(v).startswith("${")}
    cls.model_validate(values)


def test_each_option_file_sets_only_keys_its_section_has():
    """A conf/<group>/<option>.yaml starts from a section and changes some of its values: a key the
    section lacks (a typo in the file) is caught here rather than at a user's start-up."""
    from omegaconf import OmegaConf

    from csac_recipe import config

    for path in sorted(CONF.glob("*/*.yaml")):
        cfg = OmegaConf.to_container(OmegaConf.load(path))
        defaults_list = cfg.pop("defaults")
        base = next(d for d in defaults_list if d.startswith("/schema/") or d == "pandareach")
        if base == "pandareach":
            cls = config.PandaReachConfig
        else:
            node = base.removeprefix("/schema/").removesuffix("@_here_")
            cls = config._nodes()[node]
        known = set(cls.model_fields)
        assert set(cfg) <= known, f"{path.relative_to(CONF)}: {sorted(set(cfg) - known)} not in {cls.__name__}"


@pytest.mark.parametrize("loss_class", ["CSACLoss", "DiscreteCSACLoss"])
def test_csac_keys_are_the_losss_own_signature_defaults_and_docstring(loss_class):
    """The keys CSAC adds to the loss group are read off the loss class: each keyword argument
    (but those the recipe sets itself) is a key, with the signature's default and type and the
    docstring's description."""
    import inspect

    import torchrl_csac
    from csac_recipe import config

    cls = getattr(torchrl_csac, loss_class)
    section = config.CSACLossConfig if loss_class == "CSACLoss" else config.DiscreteCSACLossConfig
    own = [name for name, p in inspect.signature(cls.__init__).parameters.items()
           if p.kind is p.KEYWORD_ONLY and name not in ("compute_kl", "num_members")]
    assert set(own) <= set(section.model_fields)
    recipe = config.defaults(section)
    for name in own:
        if name in config.SACLossConfig.model_fields:  # alpha_tuning, meta_lr: the SAC arm has them too
            continue
        assert recipe[name] == inspect.signature(cls.__init__).parameters[name].default, name
        assert section.model_fields[name].description, name
    assert "(0, 1]" in section.model_fields["prior_tau"].description


def test_a_new_csac_keyword_becomes_a_key_with_no_edit_of_the_config():
    """Adding a keyword argument to the loss (with its docstring line) gives the recipe a key of
    that type, default and description."""
    from csac_recipe.config import SACLossConfig, loss_keys
    from torchrl_csac.objectives.csac import CSACLoss

    class Extended(CSACLoss):
        """A loss with one more keyword.

        Keyword Args:
            prior_lag (int, optional): updates the prior waits before it follows the actor.
                Defaults to ``3``.
        """

        def __init__(self, actor_network, qvalue_network, *, prior_lag: int = 3, **kwargs):
            super().__init__(actor_network, qvalue_network, **kwargs)

    fields = loss_keys(Extended, SACLossConfig)
    annotation, field = fields["prior_lag"]
    assert annotation is int and field.default == 3
    assert field.description == "updates the prior waits before it follows the actor."


@pytest.mark.parametrize("env,gamma", [("halfcheetah", 0.995), ("pendulum", 0.975), ("cartpole", 0.99)])
def test_auto_gamma_sets_the_horizon_to_a_fifth_of_the_episode(env, gamma):
    loss = "discrete_sac" if env == "cartpole" else "sac"
    cfg = validate(compose(f"env={env}", f"loss={loss}", "loss.gamma=auto"))
    assert cfg["loss"]["gamma"] == pytest.approx(gamma)
    assert validate(compose(f"env={env}", f"loss={loss}", "loss.gamma=auto", "env.max_episode_steps=50"))[
        "loss"]["gamma"] == pytest.approx(0.95)  # the lower bound


def test_every_continuous_loss_preset_takes_the_automatic_gamma():
    for loss in ("sac", "csac", "csac_paper", "td3"):
        assert validate(compose("env=halfcheetah", f"loss={loss}"))["loss"]["gamma"] == pytest.approx(0.995), loss
