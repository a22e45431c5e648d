"""Config validation for ``recipes/train.py``.

:func:`validate` checks every value of the recipe config before any env or network is built and
raises :class:`ConfigError` with one line naming the key and what is allowed. The keys, their
defaults and allowed values are :mod:`torchrl_csac.recipe.schema`'s; this module adds the checks
that involve several keys, the env registry and the installed packages.

The ``csac`` entry of TorchRL's own ConfigStore lives in :mod:`torchrl_csac.recipe.trainer_configs`
(kept apart: the recipe's ``conf/loss/*.yaml`` must not be matched against TorchRL's schemas).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from torchrl_csac.recipe.schema import (
    ENV_SCHEMAS,
    GROUP_SCHEMAS,
    LOSS_SCHEMAS,
    RecipeConfig,
    checks,
    one_of,
    section_schema,
)

__all__ = ["ConfigError", "check", "resolve_auto", "validate"]


class ConfigError(ValueError):
    """A config value is not allowed; the message is one line naming the key."""


#: CSACLoss presets: conf/loss/<name>.yaml, built as loss=csac is.
CSAC_PRESETS = ("csac", "csac_paper")
#: Losses for discrete action spaces (a categorical actor, one Q value per action).
DISCRETE_LOSSES = ("discrete_sac", "discrete_csac")
# The Python package each robot builder needs (the `robots` extra).
_ROBOT_PACKAGES = {"pandareach": ("panda_gym", "panda-gym"), "quadx_waypoints": ("PyFlyt", "PyFlyt")}


def _check_population(cfg: dict[str, Any]) -> None:
    """``population=K > 1`` trains K runs in one process: what it does not support fails here."""
    members = cfg["population"]
    if members == 1:
        return
    col, rb = cfg["collector"], cfg["replay_buffer"]
    unsupported = [
        ("collector.type", col["type"], col["type"] != "single", "single (each member steps its own env in series)"),
        ("collector.envs_per_worker", col["envs_per_worker"], col["envs_per_worker"] != 1,
         "1 (a population runs one env per member)"),
        ("replay_buffer.prioritized", True, rb["prioritized"], "false"),
        ("replay_buffer.storage", rb["storage"], rb["storage"] != "lazy_tensor", "lazy_tensor"),
        ("optim.clip_grad_norm", cfg["optim"]["clip_grad_norm"], cfg["optim"]["clip_grad_norm"] is not None,
         "null (a global norm would mix the members' gradients)"),
        ("env.shift.at_frames", (cfg["env"].get("shift") or {}).get("at_frames"),
         (cfg["env"].get("shift") or {}).get("at_frames") is not None, "null"),
    ]
    for key, value, bad, allowed in unsupported:
        if bad:
            _fail(key, value, f"{allowed} with population={members}")


#: The largest ``population``: each member is an env, a replay buffer and a network set in one
#: process, and K members are built before the first frame (K = 100000 took minutes, then ~80 GB).
MAX_POPULATION = 256
#: NumPy seeds are 32-bit (``np.random.seed``); member k of a population is seeded ``seed + k``.
MAX_SEED = 2**32 - 1


def _check_ranges(cfg: dict[str, Any]) -> None:
    members = cfg["population"]
    if members > MAX_POPULATION:
        _fail("population", members, f"an integer in [1, {MAX_POPULATION}] (every member's env, replay buffer "
              "and networks live in this one process)")
    if cfg["seed"] + members - 1 > MAX_SEED:
        _fail("seed", cfg["seed"], f"an integer in [0, {MAX_SEED - members + 1}] (NumPy takes 32-bit seeds; "
              f"population={members} seeds seed ... seed+{members - 1})")


#: ``compile.enabled=auto`` compiles the update when a run learns for at least this many frames:
#: compiling costs 17-70 s per process on a CPU, and saves about 2-3 ms per update.
AUTO_COMPILE_MIN_FRAMES = 50_000


def _fail(key: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{key}={value!r} is not allowed: expected {allowed}")


def _check_group(prefix: str, values: Mapping[str, Any], schema: Mapping[str, Any]) -> None:
    for key in values:
        if key not in schema:
            raise ConfigError(
                f"{prefix}{key} is not a known key: expected one of {', '.join(sorted(schema))}"
            )
    for key, check in schema.items():
        if check is None:
            continue
        full = f"{prefix}{key}"
        if key not in values:
            raise ConfigError(f"{full} is missing")
        value = values[key]
        if isinstance(check, Mapping):
            if not isinstance(value, Mapping):
                _fail(full, value, "a config group")
            _check_group(full + ".", value, check)
            continue
        msg = check(value)
        if msg is not None:
            _fail(full, value, msg)


def _check_frame_budget(total: int, warmup: int, resumed: int) -> None:
    """A run must collect frames with its trained policy: ``total_frames`` beyond the random
    warm-up and beyond the frames a resumed run has already collected."""
    if resumed and total <= resumed:
        _fail("total_frames", total, f"more than the {resumed} frames the resumed checkpoint has collected "
              f"(collector.init_random_frames={warmup}): raise total_frames to continue the run")
    if total <= warmup:
        resumed_text = f", the resumed checkpoint has {resumed}" if resumed else ""
        _fail("total_frames", total, f"more than collector.init_random_frames={warmup}{resumed_text} (the run "
              "would end within its random warm-up, before a trained policy acts)")


def validate(cfg: Any, *, resumed_frames: int = 0) -> dict[str, Any]:
    """Check a recipe config, then resolve its ``auto`` values (:func:`resolve_auto`); return it as
    a plain ``dict``.

    ``resumed_frames``: the frames a resumed run's checkpoint has collected (``total_frames``
    must exceed them).

    Raises:
        ConfigError: on the first bad value, with a one-line message naming the key.
    """
    from omegaconf import DictConfig, OmegaConf

    if isinstance(cfg, DictConfig):
        try:
            cfg = OmegaConf.to_container(cfg, resolve=True)
        except Exception as err:  # an interpolation that does not resolve
            raise ConfigError(f"config does not resolve: {str(err).splitlines()[0]}") from None
    cfg = dict(cfg)
    cfg.pop("hydra", None)
    check(cfg, resumed_frames=resumed_frames)
    resolve_auto(cfg)
    _check_resolved(cfg)
    return cfg


def check(cfg: dict[str, Any], *, resumed_frames: int = 0) -> None:
    """Check every value of a plain recipe config as given (``auto`` values included), and the
    rules between values. Raises :class:`ConfigError` in one line."""
    loss = cfg.get("loss")
    if not isinstance(loss, Mapping):
        raise ConfigError(
            "loss is missing: choose loss=csac, loss=sac, loss=td3, loss=discrete_csac or loss=discrete_sac"
        )
    name = loss.get("name")
    if name not in LOSS_SCHEMAS:
        _fail("loss.name", name, one_of(*LOSS_SCHEMAS)(None))
    env = cfg.get("env")
    builder = env.get("builder", "gym") if isinstance(env, Mapping) else "gym"
    if builder not in ENV_SCHEMAS:
        _fail("env.builder", builder, one_of(*ENV_SCHEMAS)(None))
    # Each group's schema is the one its own values select (loss.name, env.builder, collector.type).
    schema = dict(checks(RecipeConfig))
    for group in (*GROUP_SCHEMAS, "loss", "env", "collector"):
        values = cfg.get(group)
        schema[group] = checks(section_schema(group, values if isinstance(values, Mapping) else {}))
    _check_group("", cfg, schema)

    _check_ranges(cfg)
    # Cross-field checks.
    rb, col, loss_cfg = cfg["replay_buffer"], cfg["collector"], cfg["loss"]
    if rb["batch_size"] > rb["size"]:
        _fail("replay_buffer.batch_size", rb["batch_size"], f"at most replay_buffer.size={rb['size']}")
    if rb["prioritized"] and rb["emphasize_recent"]:
        _fail("replay_buffer.emphasize_recent", True, "false with replay_buffer.prioritized=true (one sampler)")
    if rb["emphasize_recent"] and rb["prefetch"]:
        _fail("replay_buffer.prefetch", rb["prefetch"], "0 with replay_buffer.emphasize_recent=true (ERE counts "
              "the updates of a phase; batches drawn ahead would belong to the wrong update)")
    if rb["prioritized"]:
        from torchrl_csac.recipe.replay import prioritized_available

        if not prioritized_available():
            raise ConfigError(
                "replay_buffer.prioritized=true needs TorchRL's C++ extension, which does not load "
                "with this torch build (SumSegmentTreeFp32 is not available): use replay_buffer.prioritized=false"
            )
    workers = 1 if col["type"] == "single" else col["num_workers"]
    envs = workers * col["envs_per_worker"]
    if col["frames_per_batch"] % envs:
        _fail(
            "collector.frames_per_batch",
            col["frames_per_batch"],
            f"a multiple of num_workers*envs_per_worker={envs}",
        )
    if col["type"] == "single" and col["num_workers"] != 1:
        _fail("collector.num_workers", col["num_workers"],
              "1 with collector=single (use collector=multi_sync or multi_async)")
    if col["type"] == "ray":
        from torchrl_csac.recipe.distributed import ray_available

        if not ray_available():
            _fail("collector.type", "ray", "an installed Ray: pip install -e '.[scale]'")
        import torch

        on_cuda = cfg["device"].startswith("cuda") or (cfg["device"] == "auto" and torch.cuda.is_available())
        if on_cuda and not col["ray"]["gpus_per_worker"]:
            _fail("collector.ray.gpus_per_worker", 0, "a number > 0 when the policy runs on CUDA (or device=cpu)")
        shift = (cfg["env"].get("shift") or {}).get("at_frames")
        if shift is not None and col["ray"]["address"] is not None:
            _fail("collector.ray.address", col["ray"]["address"],
                  "null with env.shift (the workers share the shift's frame counter through a local file)")
    if loss_cfg.get("alpha_tuning") == "meta" and loss_cfg["fixed_alpha"]:
        _fail("loss.alpha_tuning", "meta", "target_entropy with loss.fixed_alpha=true (nothing to tune)")
    if loss_cfg["n_steps"] > 1:
        if loss_cfg["value_estimator"] != "td0":
            _fail("loss.n_steps", loss_cfg["n_steps"], f"1 with loss.value_estimator={loss_cfg['value_estimator']} "
                  "(n-step transitions bootstrap with td0)")
        if col["type"] != "single" or col["envs_per_worker"] != 1:
            _fail("loss.n_steps", loss_cfg["n_steps"], "1 unless collector=single with envs_per_worker=1 (the "
                  "n-step windows follow one trajectory stream per replay buffer)")
    if loss_cfg.get("min_alpha") is not None and loss_cfg.get("max_alpha") is not None:
        if loss_cfg["min_alpha"] > loss_cfg["max_alpha"]:
            _fail("loss.min_alpha", loss_cfg["min_alpha"], f"at most loss.max_alpha={loss_cfg['max_alpha']}")
    if loss_cfg["name"] in (*CSAC_PRESETS, "discrete_csac") and loss_cfg["target_kl"] is not None \
            and loss_cfg["beta"] <= 0:
        _fail("loss.beta", loss_cfg["beta"], "a number > 0 when loss.target_kl is set (beta adapts in log space)")
    if loss_cfg["name"] in CSAC_PRESETS and not loss_cfg["kl_prior_grad"] \
            and loss_cfg["kl_estimator"] != "sample":
        _fail("loss.kl_prior_grad", False,
              "true unless loss.kl_estimator=sample (the exact KL has no sample to detach)")
    if loss_cfg["name"] in DISCRETE_LOSSES and cfg["population"] > 1:
        _fail("population", cfg["population"], f"1 with loss={loss_cfg['name']} (populations are continuous-action)")
    _check_population(cfg)
    _check_frame_budget(cfg["total_frames"], col["init_random_frames"], resumed_frames)
    if cfg["compile"]["cudagraphs"] and not str(cfg["device"]).startswith("cuda"):
        _fail("compile.cudagraphs", True, "false unless device=cuda")
    if cfg["device"].startswith("cuda"):
        import torch

        if not torch.cuda.is_available():
            _fail("device", cfg["device"], "'cpu' or 'auto' (CUDA is not available on this machine)")
    if cfg["eval"]["action"] == "mode" and (loss_cfg["name"] == "td3" or loss_cfg["name"] in DISCRETE_LOSSES):
        _fail("eval.action", "mode", f"mean with loss={loss_cfg['name']} (the mode is a TanhNormal policy's)")
    if cfg["eval"]["every_frames"] and not cfg["eval"]["episodes"]:
        _fail("eval.episodes", 0, "an integer >= 1 when eval.every_frames > 0 (set eval.every_frames=0 to disable)")
    if builder != "gym":
        import importlib.util

        module, package = _ROBOT_PACKAGES[builder]
        if importlib.util.find_spec(module) is None:
            _fail("env.builder", builder, f"an installed {package}: pip install -e '.[robots]'")
        return
    shift = cfg["env"]["shift"]
    if shift["at_frames"] is not None:
        from torchrl_csac.recipe.envs import MUJOCO_TASKS

        if cfg["env"]["task"] not in MUJOCO_TASKS:
            _fail("env.shift.at_frames", shift["at_frames"],
                  f"null for a non-MuJoCo task (MuJoCo: {', '.join(MUJOCO_TASKS)})")
    env_name = f"{cfg['env']['task']}-{cfg['env']['version']}"
    import gymnasium

    if env_name not in gymnasium.registry:
        close = [k for k in gymnasium.registry if k.split("-")[0] == cfg["env"]["task"]]
        hint = f"one of {', '.join(sorted(close))}" if close else "a registered gymnasium id (task-version)"
        raise ConfigError(f"env.task/env.version={env_name!r} is not a gymnasium environment: expected {hint}")
    _check_action_space(env_name, loss_cfg["name"], cfg["env"].get("kwargs") or {})




def resolve_auto(cfg: dict[str, Any]) -> None:
    """Replace the ``auto`` values of a checked config by what they mean for this run and machine:
    ``loss.gamma`` from the episode length, ``precision`` from the hardware, ``compile.enabled``
    from the learning frames, and ``loss.deactivate_vmap=null`` from the compile choice."""
    loss_cfg = cfg["loss"]
    if loss_cfg["gamma"] == "auto":
        from torchrl_csac.recipe.schema import auto_gamma

        loss_cfg["gamma"] = auto_gamma(cfg["env"]["max_episode_steps"])
    if cfg["precision"] == "auto":
        from torchrl_csac.modules import native_bf16

        cfg["precision"] = "bf16" if native_bf16(cfg["device"]) else "fp32"
    if cfg["compile"]["enabled"] == "auto":
        learning_frames = cfg["total_frames"] - cfg["collector"]["init_random_frames"]
        cfg["compile"]["enabled"] = learning_frames >= AUTO_COMPILE_MIN_FRAMES
    # TorchRL's critic loop (deactivate_vmap) re-registers TensorDict pytree nodes on every call,
    # which fails a torch.compile guard: the compiled update would recompile at every step.
    if loss_cfg["deactivate_vmap"] is None:
        loss_cfg["deactivate_vmap"] = not cfg["compile"]["enabled"]


def _check_resolved(cfg: dict[str, Any]) -> None:
    """The rules that read resolved values."""
    if cfg["loss"]["deactivate_vmap"] and cfg["compile"]["enabled"]:
        _fail("loss.deactivate_vmap", True,
              "false or null with compile.enabled=true (TorchRL's critic loop recompiles the update at every step)")


def _check_action_space(env_name: str, loss_name: str, env_kwargs: Mapping[str, Any]) -> None:
    """A discrete loss needs a discrete action space, the other losses a continuous (Box) one."""
    import gymnasium

    env = gymnasium.make(env_name, **env_kwargs)
    discrete = isinstance(env.action_space, gymnasium.spaces.Discrete)
    env.close()
    if discrete != (loss_name in DISCRETE_LOSSES):
        allowed = ", ".join(DISCRETE_LOSSES) if discrete else "csac, sac or td3"
        _fail("loss.name", loss_name, f"{allowed} for {env_name}, whose actions are "
              f"{'discrete' if discrete else 'continuous'}")
