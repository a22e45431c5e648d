"""The recipe's config schema: every key of ``recipes/train.py``'s config, once.

Each config section is a dataclass whose fields hold the key's type, default, allowed values and a
one-line description. The allowed values come from the modules that use them (the loss, collector,
logger, storage and activation choices). Everything else reads from here:

- Hydra: :func:`register` stores each dataclass's defaults in Hydra's ConfigStore under
  ``schema/<section>/<option>``; every ``conf/<group>/<option>.yaml`` starts from one of them and
  sets only what its option changes.
- :func:`torchrl_csac.recipe.config.validate` checks each value against its field's ``allowed``.
- ``docs/recipe.md``'s key tables are :func:`markdown_table`'s output
  (``python -m torchrl_csac.recipe.schema`` prints them; a test keeps the page current).

The nodes stored for Hydra are untyped: a wrong value reaches :func:`validate`, which names the key
and what is allowed in one line, rather than stopping in Hydra's multi-line merge error.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from torchrl_csac.objectives._checks import ALPHA_TUNINGS, KL_ESTIMATORS, LOSS_FUNCTIONS, PRIOR_UPDATES
from torchrl_csac.objectives.csac import CSACLoss
from torchrl_csac.recipe.collectors import COLLECTORS
from torchrl_csac.recipe.loggers import LOGGERS
from torchrl_csac.recipe.losses import VALUE_ESTIMATORS
from torchrl_csac.recipe.models import ACTIVATIONS, EVAL_ACTIONS, SCALE_MAPPINGS
from torchrl_csac.recipe.replay import STORAGES

__all__ = ["LOSS_SCHEMAS", "ENV_SCHEMAS", "RecipeConfig", "register", "checks", "markdown_table"]

Check = Callable[[Any], "str | None"]

# ---------------------------------------------------------------------------------------------
# Checks: each returns None when the value is allowed, else the text of what is allowed.


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v) -> bool:
    # inf and nan are refused everywhere: no key gives them a meaning, and an inf learning rate or
    # ratio passes every bound and fails only once the run has started
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def one_of(*choices) -> Check:
    return lambda v: None if v in choices else "one of " + ", ".join(repr(c) for c in choices)


def integer(lo: int | None = None, hi: int | None = None) -> Check:
    def check(v):
        if _is_int(v) and (lo is None or v >= lo) and (hi is None or v <= hi):
            return None
        return f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"

    return check


def number(lo: float, hi: float | None = None, *, lo_open=False, hi_open=False) -> Check:
    def check(v):
        if _is_num(v) and v == v:
            above = v > lo if lo_open else v >= lo
            below = True if hi is None else (v < hi if hi_open else v <= hi)
            if above and below:
                return None
        left = "(" if lo_open else "["
        right = "inf)" if hi is None else (f"{hi})" if hi_open else f"{hi}]")
        return f"a number in {left}{lo}, {right}"

    return check


def any_number(v) -> str | None:
    return None if _is_num(v) else "a number"


def boolean(v) -> str | None:
    return None if isinstance(v, bool) else "true or false"


def optional(check: Check) -> Check:
    def wrapped(v):
        if v is None:
            return None
        msg = check(v)
        return None if msg is None else f"null or {msg}"

    return wrapped


def string(v) -> str | None:
    return None if isinstance(v, str) and v else "a non-empty string"


def mapping(v) -> str | None:
    return None if isinstance(v, Mapping) else "a mapping"


def _hidden_sizes(v) -> str | None:
    ok = isinstance(v, Sequence) and not isinstance(v, str) and len(v) > 0 and all(_is_int(x) and x > 0 for x in v)
    return None if ok else "a non-empty list of positive integers, e.g. [256,256]"


def _log_std_bounds(v) -> str | None:
    ok = (isinstance(v, Sequence) and not isinstance(v, str) and len(v) == 2 and all(_is_num(x) for x in v)
          and v[0] < v[1])
    return None if ok else "a pair [low, high] of numbers with low < high"


def _target_entropy(v) -> str | None:
    return None if v == "auto" or _is_num(v) else "'auto' or a number"


def _device(v) -> str | None:
    ok = isinstance(v, str) and re.fullmatch(r"auto|cpu|cuda(:\d+)?|mps", v)
    return None if ok else "'auto', 'cpu', 'cuda', 'cuda:N' or 'mps'"


def _version(v) -> str | None:
    return None if isinstance(v, str) and re.fullmatch(r"v\d+", v) else "a gymnasium version such as 'v4' or 'v5'"


def _gamma(v) -> str | None:
    ok = v == "auto" or (_is_num(v) and 0 < v <= 1)
    return None if ok else "'auto' or a number in (0.0, 1.0]"


def auto_gamma(max_episode_steps: int) -> float:
    """``gamma=auto``: the discount whose horizon is a fifth of the episode, ``1 - 5 / T``, within
    [0.95, 0.995] (the heuristic of TD-MPC2 and SimbaV2: 0.995 for 1000-step MuJoCo episodes)."""
    horizon = max_episode_steps / 5
    return min(max((horizon - 1) / horizon, 0.95), 0.995)


def _compile_enabled(v) -> str | None:
    return None if v == "auto" or isinstance(v, bool) else "'auto', true or false"


class _Never:
    """A value no check allows: ``check(_NEVER)`` is the check's text of what is allowed."""


_NEVER = _Never()


def allowed_text(check: Check) -> str:
    return check(_NEVER) or ""


def key(default: Any, allowed: Check | None, what: str) -> Any:
    """A config key: its default, its check (``None``: checked elsewhere) and what it does."""
    meta = {"allowed": allowed, "what": what}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def section(cls: type, what: str) -> Any:
    """A nested section (``env.shift``, ``collector.ray``, ``compile``)."""
    return field(default_factory=cls, metadata={"allowed": None, "what": what, "section": True})


# ---------------------------------------------------------------------------------------------
# Top level (conf/config.yaml adds the groups through its defaults list).


@dataclass
class CompileConfig:
    enabled: Any = key("auto", _compile_enabled, "`torch.compile` the update; `auto` compiles when the run "
                       "learns for at least 50k frames (`total_frames - collector.init_random_frames`)")
    mode: str | None = key(None, optional(one_of("default", "reduce-overhead", "max-autotune",
                                                  "max-autotune-no-cudagraphs")), "`torch.compile` mode")
    cudagraphs: bool = key(False, boolean, "CUDA only: wrap the update in TorchRL's `CudaGraphModule`")
    module_guards: bool = key(False, boolean, "`true` keeps Dynamo's checks of every `nn.Module` attribute "
                              "at each call (slower)")


@dataclass
class DebugConfig:
    nan_at_frame: int | None = key(None, optional(integer(0)), "test hook: from this frame on, the sampled "
                                   "rewards are NaN")


@dataclass
class RecipeConfig:
    seed: int = key(0, integer(0), "seeds Python, NumPy, Torch and the envs")
    population: int = key(1, integer(1), "K > 1 trains K independent runs (seeds `seed` ... `seed+K-1`) in "
                          "one process, one batched update for all")
    device: str = key("auto", _device, "where the networks and the update run; `auto` is CUDA when available")
    total_frames: int = key(1_000_000, integer(1), "env steps of the whole run")
    resume: str | None = key(None, optional(string), "a checkpoint, or a `checkpoints/` folder (its newest "
                             "checkpoint), to continue")
    precision: str = key("fp32", one_of("fp32", "bf16", "auto"), "the networks' matmuls: `fp32`; `bf16` "
                         "(autocast, fp32 parameters and loss arithmetic); `auto`: bf16 where the hardware "
                         "multiplies bf16 natively (docs/performance.md)")
    threads: int = key(1, integer(0), "`torch.set_num_threads`; `0` keeps torch's default (the small MLP "
                       "updates run fastest on one thread)")
    progress_bar: bool = key(True, boolean, "frames, frames per second and the latest evaluation return, "
                             "on stderr")
    compile: CompileConfig = section(CompileConfig, "torch.compile of the update")
    debug: DebugConfig = section(DebugConfig, "test hooks")


# ---------------------------------------------------------------------------------------------
# loss


@dataclass
class LossConfig:
    """Keys of every loss."""

    name: str = key("", None, "the loss (set by the option; selects this schema)")
    gamma: Any = key("auto", _gamma, "discount; `auto`: 1 - 5 / env.max_episode_steps within [0.95, 0.995] (0.995 "
                     "for 1000-step MuJoCo episodes; study/docs/sample_efficiency.md)")
    value_estimator: str = key("td0", one_of(*VALUE_ESTIMATORS), "return estimate of the critic target")
    lmbda: float = key(0.95, number(0.0, 1.0), "λ of `td_lambda`")
    n_steps: int = key(1, integer(1), "n-step returns through `torchrl_csac.transforms.NStepTransform` in the "
                       "replay buffer (`td0` only); 1: one-step targets")
    num_qvalue_nets: int = key(2, integer(1), "number of critics")
    loss_function: str = key("l2", one_of(*LOSS_FUNCTIONS), "critic regression loss")
    target_update_eps: float = key(0.995, number(0.0, 1.0, hi_open=True),
                                   "target critics: `SoftUpdate(eps)`, target <- eps·target + (1 - eps)·online")
    deactivate_vmap: bool | None = key(None, optional(boolean), "`true`: critics in a loop; `false`: vmapped; "
                                       "`null`: a loop in eager, vmap when compiled")
    extra_kwargs: dict = key({}, mapping, "any other argument of the loss constructor")


@dataclass
class _TemperatureKeys:
    alpha_init: float = key(0.01, number(0.0, lo_open=True), "initial temperature α (`SACLoss`'s own "
                            "default is 1.0; study/docs/sample_efficiency.md)")
    min_alpha: float | None = key(None, optional(number(0.0)), "lower bound of α")
    max_alpha: float | None = key(None, optional(number(0.0, lo_open=True)), "upper bound of α")
    fixed_alpha: bool = key(False, boolean, "keep α at `alpha_init`")
    target_entropy: Any = key("auto", _target_entropy, "target of the α loss")


#: CSACLoss's constructor defaults, which the recipe keeps for the prior's keys.
_CSAC = {name: p.default for name, p in inspect.signature(CSACLoss.__init__).parameters.items()}


@dataclass
class _PriorKeys:
    beta: float = key(_CSAC["beta"], number(0.0), "KL weight β (the paper's τ); `0` is SAC")
    target_kl: float | None = key(_CSAC["target_kl"], optional(number(0.0, lo_open=True)),
                                  "a number makes β adapt towards this KL (nats), with `optim.lr_beta`")
    prior_update: str = key(_CSAC["prior_update"], one_of(*PRIOR_UPDATES), "how the prior policy follows the actor")
    prior_tau: float = key(_CSAC["prior_tau"], number(0.0, 1.0, lo_open=True),
                           "`soft`: prior <- (1 - prior_tau)·prior + prior_tau·policy after each update")
    prior_period: int = key(_CSAC["prior_period"], integer(1), "`hard`: prior <- policy every this many updates")


@dataclass
class SACLossConfig(_TemperatureKeys, LossConfig):
    """``loss=sac``: TorchRL's ``SACLoss``."""

    name: str = key("sac", None, "the loss (set by the option; selects this schema)")
    target_entropy_per_action_dim: float = key(-0.5, any_number, "the `auto` target entropy per action dim "
                                               "(`SACLoss`'s own `auto` is -1 per dim)")
    alpha_tuning: str = key("target_entropy", one_of(*ALPHA_TUNINGS), "how α adapts: towards `target_entropy`, "
                            "or Meta-SAC's meta-gradient (Wang & Ni, 2020)")
    meta_lr: float = key("${optim.lr_actor}", number(0.0, lo_open=True), "`meta`: the learning rate of the actor "
                         "step the meta-objective looks through")


@dataclass
class CSACLossConfig(_PriorKeys, SACLossConfig):
    """``loss=csac``: :class:`torchrl_csac.CSACLoss`."""

    name: str = key("csac", None, "the loss (set by the option; selects this schema)")
    kl_estimator: str = key(_CSAC["kl_estimator"], one_of(*KL_ESTIMATORS), "closed-form KL of the pre-tanh "
                            "Gaussians, or a one-sample estimate")
    kl_prior_grad: bool = key(_CSAC["kl_prior_grad"], boolean, "`sample` only: `false` scores log π₀ at the "
                              "detached sample without gradient (`csac_paper`)")


@dataclass
class DiscreteSACLossConfig(_TemperatureKeys, LossConfig):
    """``loss=discrete_sac``: TorchRL's ``DiscreteSACLoss``."""

    name: str = key("discrete_sac", None, "the loss (set by the option; selects this schema)")
    alpha_init: float = key(1.0, number(0.0, lo_open=True), "initial temperature α (`DiscreteSACLoss`'s default)")
    target_entropy_weight: float = key(0.98, number(0.0, lo_open=True), "the `auto` target entropy is this "
                                       "fraction of the uniform policy's, log(number of actions)")


@dataclass
class DiscreteCSACLossConfig(_PriorKeys, DiscreteSACLossConfig):
    """``loss=discrete_csac``: :class:`torchrl_csac.DiscreteCSACLoss`."""

    name: str = key("discrete_csac", None, "the loss (set by the option; selects this schema)")


@dataclass
class TD3LossConfig(LossConfig):
    """``loss=td3``: TorchRL's ``TD3Loss``."""

    name: str = key("td3", None, "the loss (set by the option; selects this schema)")
    policy_noise: float = key(0.2, number(0.0), "std of the target policy smoothing noise")
    noise_clip: float = key(0.5, number(0.0), "clip of the target policy smoothing noise")
    exploration_noise: float = key(0.1, number(0.0), "std of the Gaussian noise added to collected actions")
    policy_delay: int = key(2, integer(1), "the actor and the targets are updated every this many critic updates")


#: ``loss.name`` -> its schema. ``csac_paper`` is a preset of ``csac``'s keys.
LOSS_SCHEMAS: dict[str, type] = {
    "sac": SACLossConfig,
    "csac": CSACLossConfig,
    "csac_paper": CSACLossConfig,
    "td3": TD3LossConfig,
    "discrete_sac": DiscreteSACLossConfig,
    "discrete_csac": DiscreteCSACLossConfig,
}

# ---------------------------------------------------------------------------------------------
# env


@dataclass
class ShiftConfig:
    at_frames: int | None = key(None, optional(integer(0)), "MuJoCo tasks only: the frame at which the "
                                "friction starts to change; `null`: never")
    friction_scale: float = key(2.5, number(0.0, lo_open=True), "geom friction × this")
    ramp_frames: int = key(0, integer(0), "`0`: a step change; N: a linear ramp over N frames")


@dataclass
class GymEnvConfig:
    """A gymnasium task (``builder`` absent)."""

    task: str = key("", string, "gymnasium task name; with `version`, a registered id")
    version: str = key("v4", _version, "`env.version=v5` for the MuJoCo v5 tasks")
    max_episode_steps: int = key(1000, integer(1), "time limit; reaching it is a truncation, not a termination")
    kwargs: dict = key({}, mapping, "extra `gymnasium.make` arguments")
    shift: ShiftConfig = section(ShiftConfig, "friction shift")


@dataclass
class PandaReachConfig:
    """panda-gym's PandaReach-v3 (``builder: pandareach``)."""

    builder: str = key("pandareach", None, "the robot env builder")
    task: str = key("PandaReach", string, "a label: the builder makes PandaReach-v3 (PandaReachDense-v3 if dense)")
    version: str = key("v3", _version, "a label")
    dense: bool = key(False, boolean, "`true`: the reward is minus the distance to the goal")
    max_episode_steps: int = key(50, integer(1), "panda-gym's time limit (a truncation); success terminates")
    kwargs: dict = key({}, mapping, "extra `gymnasium.make` arguments, e.g. `{control_type: joints}`")


@dataclass
class QuadXWaypointsConfig:
    """PyFlyt's QuadX-Waypoints-v4 (``builder: quadx_waypoints``)."""

    builder: str = key("quadx_waypoints", None, "the robot env builder")
    task: str = key("QuadX-Waypoints", string, "a label: the builder makes PyFlyt/QuadX-Waypoints-v4")
    version: str = key("v4", _version, "a label")
    num_targets: int = key(4, integer(1), "waypoints per episode")
    context_length: int = key(2, integer(1), "waypoints visible to the policy")
    max_episode_steps: int = key(300, integer(1), "10 s at 30 Hz; collisions terminate")
    kwargs: dict = key({}, mapping, "extra `gymnasium.make` arguments")


#: ``env.builder`` -> its schema (``gym`` when the section has no ``builder``).
ENV_SCHEMAS: dict[str, type] = {
    "gym": GymEnvConfig,
    "pandareach": PandaReachConfig,
    "quadx_waypoints": QuadXWaypointsConfig,
}

# ---------------------------------------------------------------------------------------------
# The other groups.


@dataclass
class CollectorConfig:
    type: str = key("single", one_of(*COLLECTORS), "the collector (set by the option)")
    frames_per_batch: int = key(1000, integer(1), "env steps between rounds of updates, a multiple of "
                                "`num_workers × envs_per_worker`")
    num_workers: int = key(1, integer(1), "worker processes or actors (`1` with `single`)")
    envs_per_worker: int = key(1, integer(1), "envs stepped in series (`SerialEnv`) per worker")
    init_random_frames: int = key(5000, integer(0), "warm-up with uniformly random actions and no updates")
    utd_ratio: float = key(1.0, number(0.0, lo_open=True), "gradient updates per env step")
    timeout_s: float = key(300, number(0.0, lo_open=True), "`multi_sync`/`multi_async`: a worker that sends no "
                           "batch for this long (a hung or stopped process) stops the run after a checkpoint; "
                           "the first batch, which starts the workers, gets at least 600 s")


@dataclass
class RayConfig:
    address: str | None = key(None, optional(string), "`null` starts a local Ray; `auto`, `host:port` or "
                              "`ray://host:port` joins a cluster")
    sync: bool = key(False, boolean, "`true`: one batch from every worker per round; `false`: first come, "
                     "first served")
    cpus_per_worker: float = key(1, number(0.0, lo_open=True), "CPUs Ray reserves per worker")
    gpus_per_worker: float = key(0, number(0.0), "GPUs per worker (> 0 when the policy runs on CUDA)")
    object_store_mb: int = key(256, integer(75), "object store of a local Ray (75 is Ray's smallest)")
    timeout_s: float = key(300, number(0.0, lo_open=True), "a worker that has not answered for this long, or "
                           "has died, stops the run")


@dataclass
class RayCollectorConfig(CollectorConfig):
    type: str = key("ray", one_of(*COLLECTORS), "the collector (set by the option)")
    num_workers: int = key(2, integer(1), "Collector actors")
    ray: RayConfig = section(RayConfig, "the Ray cluster and its workers")


@dataclass
class ReplayBufferConfig:
    storage: str = key("lazy_tensor", one_of(*STORAGES), "in memory, or memory-mapped files in "
                       "`<run>/replay_buffer` (set by the option)")
    size: int = key(1_000_000, integer(1), "capacity in transitions")
    batch_size: int = key(256, integer(1), "transitions per update, at most `size`")
    prefetch: int = key(0, integer(0), "batches sampled ahead; `0`: none")
    prioritized: bool = key(False, boolean, "prioritized sampling, TD errors as priorities (set by the option)")
    alpha: float = key(0.6, number(0.0), "prioritized sampling: priority exponent")
    beta: float = key(0.4, number(0.0), "prioritized sampling: importance-weight exponent")
    emphasize_recent: bool = key(False, boolean, "Emphasizing Recent Experience: the k-th of the K updates after "
                                 "each collected batch samples the newest c_k transitions (set by the option)")
    recent_eta: float = key(0.996, number(0.0, 1.0, lo_open=True),
                            "ERE: c_k = max(N·eta^(1000k/K), recent_min), N = `size`")
    recent_min: int = key(5000, integer(1), "ERE: the smallest window c_k")


@dataclass
class OptimConfig:
    lr_actor: float = key(3.0e-4, number(0.0, lo_open=True), "actor learning rate")
    lr_critic: float = key(1.0e-3, number(0.0, lo_open=True), "critic learning rate")
    lr_alpha: float = key(3.0e-4, number(0.0, lo_open=True), "learning rate of log α")
    lr_beta: float = key(3.0e-4, number(0.0, lo_open=True), "learning rate of log β (only with `loss.target_kl`)")
    eps: float = key(1.0e-8, number(0.0, lo_open=True), "Adam ε")
    weight_decay: float = key(0.0, number(0.0), "Adam weight decay")
    clip_grad_norm: float | None = key(None, optional(number(0.0, lo_open=True)), "gradient norm clipping")
    fused: bool = key(True, boolean, "the fused Adam kernel (a faster optimiser step on CPU)")


@dataclass
class NetworkConfig:
    hidden_sizes: list = key([256, 256], _hidden_sizes, "hidden layers of the actor and of each critic")
    activation: str = key("relu", one_of(*ACTIVATIONS), "with `compile.enabled=true`, ReLU becomes "
                          "`OpaqueReLU` (same values and gradients)")
    scale_mapping: str = key("biased_softplus", one_of(*SCALE_MAPPINGS), "policy std: TorchRL's "
                             "`NormalParamExtractor` (biased softplus), or a log-std squashed into `log_std_bounds`")
    default_policy_scale: float = key(1.0, number(0.0, lo_open=True), "biased softplus: the std at zero "
                                      "pre-activation")
    scale_lb: float = key(1.0e-4, number(0.0, lo_open=True), "biased softplus: lower bound of the std")
    log_std_bounds: list = key([-5.0, 2.0], _log_std_bounds, "`tanh_log_std`: range of the log-std")


@dataclass
class LoggerConfig:
    backend: str = key("tensorboard", one_of(*LOGGERS), "TorchRL's TensorboardLogger, CSVLogger, or nothing "
                       "(set by the option)")
    subdir: str = key("tb", string, "folder of the logs in the run folder")
    exp_name: str = key("${loss.name}_${env.task}-${env.version}_seed${seed}", string, "name of the log folder")
    every_frames: int = key(1000, integer(1), "frames between log points (every evaluation is logged too)")


@dataclass
class EvalConfig:
    every_frames: int = key(10_000, integer(0), "frames between deterministic evaluations on a separate env; "
                            "`0` disables them")
    episodes: int = key(5, integer(0), "complete episodes per evaluation (>= 1 when evaluating)")
    action: str = key("mean", one_of(*EVAL_ACTIONS), "the deterministic action: `mean` is tanh of the Gaussian "
                      "mean, `mode` the mode of the squashed density (Chen et al., 2024; `csac` and `sac` only)")


@dataclass
class CheckpointConfig:
    every_frames: int = key(50_000, integer(0), "frames between checkpoints; `0`: only at the end and on "
                            "SIGINT/SIGTERM")
    keep_last: int = key(2, integer(1), "checkpoints kept")
    include_replay_buffer: bool = key(False, boolean, "also save the replay buffer (about 0.4 GB for 1M "
                                      "HalfCheetah steps)")


#: The config groups with one schema, by group name.
GROUP_SCHEMAS: dict[str, type] = {
    "replay_buffer": ReplayBufferConfig,
    "optim": OptimConfig,
    "network": NetworkConfig,
    "logger": LoggerConfig,
    "eval": EvalConfig,
    "checkpoint": CheckpointConfig,
}

# ---------------------------------------------------------------------------------------------


def section_schema(group: str, values: Mapping[str, Any]) -> type | None:
    """The schema of a config group's section, from the values that select it (``loss.name``,
    ``env.builder``, ``collector.type``); ``None`` for an unknown name or group."""
    if group == "loss":
        return LOSS_SCHEMAS.get(values.get("name"))
    if group == "env":
        return ENV_SCHEMAS.get(values.get("builder", "gym"))
    if group == "collector":
        return RayCollectorConfig if values.get("type") == "ray" else CollectorConfig
    return GROUP_SCHEMAS.get(group)


def checks(cls: type) -> dict[str, Any]:
    """``{key: check}`` of a schema, nested sections as nested dicts (a ``None`` check: the key is
    checked elsewhere)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get("section"):
            out[f.name] = checks(f.default_factory)
        else:
            out[f.name] = f.metadata["allowed"]
    return out


def defaults(cls: type) -> dict[str, Any]:
    """The schema's defaults as a plain dict (what Hydra composes from)."""
    return dataclasses.asdict(cls())


def _nodes() -> dict[str, type]:
    """``schema/...`` ConfigStore name -> schema."""
    nodes = {"config": RecipeConfig, "collector/default": CollectorConfig, "collector/ray": RayCollectorConfig}
    nodes.update({f"loss/{name}": cls for name, cls in LOSS_SCHEMAS.items() if name != "csac_paper"})
    nodes.update({f"env/{name}": cls for name, cls in ENV_SCHEMAS.items()})
    nodes.update({f"{group}/default": cls for group, cls in GROUP_SCHEMAS.items()})
    return nodes


def register() -> None:
    """Store every schema's defaults in Hydra's ConfigStore as ``schema/<section>/<option>``
    (idempotent); ``conf/`` composes from them."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for path, cls in _nodes().items():
        group, _, name = path.rpartition("/")
        store.store(group="schema/" + group if group else "schema", name=name, node=defaults(cls))


def _format_default(value: Any) -> str:
    if value == "":
        return "per option"
    if value is None:
        return "`null`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, int) and value >= 10_000:
        return f"`{value:_}`"
    return f"`{value}`"


def markdown_table(cls: type, prefix: str = "", *, skip: Sequence[str] = ()) -> str:
    """The ``| key | default | allowed | what |`` table of a schema (nested sections flattened)."""
    rows = ["| key | default | allowed | what |", "|---|---|---|---|"]

    def add(schema: type, pre: str) -> None:
        for f in dataclasses.fields(schema):
            if f.name in skip and not pre:
                continue
            if f.metadata.get("section"):
                add(f.default_factory, f"{pre}{f.name}.")
                continue
            default = f.default_factory() if f.default is dataclasses.MISSING else f.default
            allowed = allowed_text(f.metadata["allowed"]) if f.metadata["allowed"] else "set by the option"
            rows.append(f"| `{prefix}{pre}{f.name}` | {_format_default(default)} | {allowed} | {f.metadata['what']} |")

    add(cls, "")
    return "\n".join(rows)


#: The tables of docs/recipe.md: marker name -> (schema, key prefix, keys left out).
DOC_TABLES: dict[str, tuple[type, str, tuple[str, ...]]] = {
    "top": (RecipeConfig, "", ()),
    "env-gym": (GymEnvConfig, "", ()),
    "env-pandareach": (PandaReachConfig, "", ("builder",)),
    "env-quadx_waypoints": (QuadXWaypointsConfig, "", ("builder",)),
    "loss-common": (LossConfig, "", ("name",)),
    "loss-sac": (SACLossConfig, "", tuple(f.name for f in dataclasses.fields(LossConfig))),
    "loss-csac": (CSACLossConfig, "", tuple(f.name for f in dataclasses.fields(SACLossConfig))),
    "loss-discrete_sac": (DiscreteSACLossConfig, "", tuple(f.name for f in dataclasses.fields(LossConfig))),
    "loss-td3": (TD3LossConfig, "", tuple(f.name for f in dataclasses.fields(LossConfig))),
    "collector": (CollectorConfig, "", ()),
    "collector-ray": (RayConfig, "collector.ray.", ()),
    "replay_buffer": (ReplayBufferConfig, "", ()),
    "optim": (OptimConfig, "", ()),
    "network": (NetworkConfig, "", ()),
    "logger": (LoggerConfig, "logger.", ()),
    "eval": (EvalConfig, "eval.", ()),
    "checkpoint": (CheckpointConfig, "checkpoint.", ()),
}


def doc_tables() -> dict[str, str]:
    """Marker name -> the markdown table ``docs/recipe.md`` shows between
    ``<!-- schema:NAME -->`` and ``<!-- /schema -->``."""
    return {name: markdown_table(cls, prefix, skip=skip) for name, (cls, prefix, skip) in DOC_TABLES.items()}


def update_doc(text: str) -> str:
    """``text`` (docs/recipe.md) with every marked table replaced by the schema's current one."""
    tables = doc_tables()

    def replace(match: re.Match) -> str:
        return f"<!-- schema:{match[1]} -->\n{tables[match[1]]}\n<!-- /schema -->"

    return re.sub(r"<!-- schema:([\w-]+) -->\n.*?<!-- /schema -->", replace, text, flags=re.S)


if __name__ == "__main__":  # python -m torchrl_csac.recipe.schema [--write docs/recipe.md]
    import sys
    from pathlib import Path

    if sys.argv[1:2] == ["--write"]:
        page = Path(sys.argv[2])
        page.write_text(update_doc(page.read_text()))
    else:
        for name, table in doc_tables().items():
            print(f"<!-- schema:{name} -->\n{table}\n<!-- /schema -->\n")
