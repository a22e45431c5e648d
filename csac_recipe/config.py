"""The recipe's config: every key of ``csac-train`` (``recipes/train.py``), declared once.

Each config section is a pydantic model; each key one field with its type, default, range and a
one-line help. The keys of CSAC's own losses are not written here: they are read off
``CSACLoss``'s and ``DiscreteCSACLoss``'s signatures (type, default) and docstrings (help), and
their values are checked by the loss's own argument checks, so a new loss keyword needs no edit
here. Everything else reads from this module:

- Hydra: :func:`register` stores each section's defaults in Hydra's ConfigStore as
  ``schema/<section>/<option>``; every ``conf/<group>/<option>.yaml`` starts from one of them.
  The stored nodes are plain, untyped: a wrong value reaches :func:`validate`, which names it in
  one line, instead of stopping in Hydra's multi-line merge error. (The options stay files in
  ``conf/``, not ConfigStore entries of the groups themselves, because TorchRL's trainer configs
  store entries of the same names, ``loss/sac`` and others, in the same global ConfigStore.)
- :func:`validate` = :func:`check` (types and ranges by pydantic, then the rules between keys),
  :func:`resolve_auto` (the ``auto`` values), then the rules on the resolved values.
- ``docs/recipe.md``'s key tables are :func:`doc_tables`' output
  (``python -m csac_recipe.config --write docs/recipe.md``; a test keeps the page current).
"""
import importlib.util
import inspect
import re
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, create_model, field_validator
from pydantic.fields import FieldInfo

from csac_recipe.collectors import COLLECTORS
from csac_recipe.loggers import LOGGERS
from csac_recipe.losses import VALUE_ESTIMATORS, own_keywords
from csac_recipe.models import ACTIVATIONS, EVAL_ACTIONS, SCALE_MAPPINGS
from csac_recipe.replay import STORAGES
from torchrl_csac.objectives import _checks
from torchrl_csac.objectives.csac import CSACLoss
from torchrl_csac.objectives.discrete_csac import DiscreteCSACLoss

__all__ = [
    "ConfigError", "RecipeConfig", "LOSS_SCHEMAS", "ENV_SCHEMAS", "GROUP_SCHEMAS", "PRIOR_KEYS",
    "validate", "check", "resolve_auto", "register", "defaults", "section_schema", "doc_tables", "update_doc",
]


class ConfigError(ValueError):
    """A config value is not allowed; the message is one line naming the key."""


class Section(BaseModel):
    """A config section: unknown keys are refused, values are not converted (``true`` is not an
    integer, ``"1"`` not a number), and inf and nan are refused everywhere (no key gives them a
    meaning; an inf learning rate passes every bound and fails only once the run has started)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def key(default: Any, help: str, *, allowed: str | None = None, **constraints) -> Any:
    """A config key: its default, what it does, and its range (pydantic's ``gt``, ``ge``, ...);
    ``allowed`` states in words what a custom check admits."""
    extra = {"allowed": allowed} if allowed else None
    if isinstance(default, (list, dict)):
        return Field(default_factory=lambda: type(default)(default), description=help, json_schema_extra=extra,
                     **constraints)
    return Field(default, description=help, json_schema_extra=extra, **constraints)


Probability = Annotated[float, Field(gt=0, le=1)]
Auto = Literal["auto"]

# ---------------------------------------------------------------------------------------------
# Top level (conf/config.yaml adds the groups through its defaults list).


class CompileConfig(Section):
    enabled: Auto | bool = key("auto", "`torch.compile` the update; `auto` compiles when the run learns for at "
                               "least 50k frames (`total_frames - collector.init_random_frames`)")
    mode: Literal["default", "reduce-overhead", "max-autotune", "max-autotune-no-cudagraphs"] | None = key(
        None, "`torch.compile` mode")
    cudagraphs: bool = key(False, "CUDA only: wrap the update in TorchRL's `CudaGraphModule`")
    module_guards: bool = key(False, "`true` keeps Dynamo's checks of every `nn.Module` attribute at each call "
                              "(slower)")


class DebugConfig(Section):
    nan_at_frame: int | None = key(None, "test hook: from this frame on, the sampled rewards are NaN", ge=0)


#: The largest ``population``: each member is an env, a replay buffer and a network set in one
#: process, and K members are built before the first frame (K = 100000 took minutes, then ~80 GB).
MAX_POPULATION = 256
#: NumPy seeds are 32-bit (``np.random.seed``); member k of a population is seeded ``seed + k``.
MAX_SEED = 2**32 - 1

# ---------------------------------------------------------------------------------------------
# loss


class LossConfig(Section):
    """Keys of every loss."""

    name: str = key("", "the loss (set by the option; selects this section's keys)")
    gamma: Auto | Probability = key("auto", "discount; `auto`: 1 - 5 / env.max_episode_steps within [0.95, 0.995] "
                                    "(0.995 for 1000-step MuJoCo episodes; study/docs/sample_efficiency.md)")
    value_estimator: Literal[tuple(VALUE_ESTIMATORS)] = key("td0", "return estimate of the critic target")
    lmbda: float = key(0.95, "λ of `td_lambda`", ge=0, le=1)
    n_steps: int = key(1, "n-step returns through `torchrl_csac.transforms.NStepTransform` in the replay buffer "
                       "(`td0` only); 1: one-step targets", ge=1)
    num_qvalue_nets: int = key(2, "number of critics", ge=1)
    loss_function: Literal[_checks.LOSS_FUNCTIONS] = key("l2", "critic regression loss")
    target_update_eps: float = key(0.995, "target critics: `SoftUpdate(eps)`, target <- eps·target + "
                                   "(1 - eps)·online", ge=0, lt=1)
    deactivate_vmap: bool | None = key(None, "`true`: critics in a loop; `false`: vmapped; `null`: a loop in "
                                       "eager, vmap when compiled")
    extra_kwargs: dict[str, Any] = key({}, "any other argument of the loss constructor")


class _TemperatureKeys(Section):
    alpha_init: float = key(0.01, "initial temperature α (`SACLoss`'s own default is 1.0; "
                            "study/docs/sample_efficiency.md)", gt=0)
    min_alpha: float | None = key(None, "lower bound of α", ge=0)
    max_alpha: float | None = key(None, "upper bound of α", gt=0)
    fixed_alpha: bool = key(False, "keep α at `alpha_init`")
    target_entropy: Auto | float = key("auto", "target of the α loss")


class SACLossConfig(_TemperatureKeys, LossConfig):
    """``loss=sac``: TorchRL's ``SACLoss``."""

    name: Literal["sac"] = key("sac", "the loss (set by the option; selects this section's keys)")
    target_entropy_per_action_dim: float = key(-0.5, "the `auto` target entropy per action dim (`SACLoss`'s own "
                                               "`auto` is -1 per dim)")
    alpha_tuning: Literal[_checks.ALPHA_TUNINGS] = key("target_entropy", "how α adapts: towards `target_entropy`, "
                                                       "or Meta-SAC's meta-gradient (Wang & Ni, 2020)")
    meta_lr: float = key("${optim.lr_actor}", "`meta`: the learning rate of the actor step the meta-objective "
                         "looks through", gt=0)


class DiscreteSACLossConfig(_TemperatureKeys, LossConfig):
    """``loss=discrete_sac``: TorchRL's ``DiscreteSACLoss``."""

    name: Literal["discrete_sac"] = key("discrete_sac", "the loss (set by the option; selects this section's keys)")
    alpha_init: float = key(1.0, "initial temperature α (`DiscreteSACLoss`'s default)", gt=0)
    target_entropy_weight: float = key(0.98, "the `auto` target entropy is this fraction of the uniform "
                                       "policy's, log(number of actions)", gt=0)


class TD3LossConfig(LossConfig):
    """``loss=td3``: TorchRL's ``TD3Loss``."""

    name: Literal["td3"] = key("td3", "the loss (set by the option; selects this section's keys)")
    policy_noise: float = key(0.2, "std of the target policy smoothing noise", ge=0)
    noise_clip: float = key(0.5, "clip of the target policy smoothing noise", ge=0)
    exploration_noise: float = key(0.1, "std of the Gaussian noise added to collected actions", ge=0)
    policy_delay: int = key(2, "the actor and the targets are updated every this many critic updates", ge=1)


#: Choices of CSAC's losses that the recipe does not offer, and why.
_CHOICES_LEFT_OUT = {"manual": "the recipe never calls `update_prior()`"}
#: Keywords of CSAC's losses that the recipe sets itself: ``compute_kl=False`` builds ``loss=sac``
#: for a population, ``num_members`` is ``population``.
_SET_BY_THE_RECIPE = frozenset({"compute_kl", "num_members"})


def _docstring_help(cls: type) -> dict[str, str]:
    """``{keyword: its description}`` from the ``Keyword Args:`` section of ``cls``'s docstring,
    up to its "Defaults to", as Markdown."""
    section = re.search(r"\n( *)Keyword Args:\n(.*?)(?:\n\s*\n\1\S|\Z)", cls.__doc__ or "", flags=re.S)
    indent = (section[1] if section else "") + "    "
    entries = re.findall(rf"^{indent}(\w+) \([^)]*\): (.*?)(?=^{indent}\S|\Z)", section[2] if section else "",
                         flags=re.S | re.M)
    greek = {r"\alpha": "α", r"\beta": "β", r"\tau": "τ", r"\pi_0": "π₀", r"\pi_\theta": "π_θ", r"\pi": "π",
             r"\log": "log ", r"\leftarrow": "←", r"\,": " "}
    helps = {}
    for name, text in entries:
        text = " ".join(text.split()).split(" Defaults to")[0]
        text = re.sub(r":math:`([^`]*)`", lambda m: _replace_all(m[1], greek).strip(), text)
        text = re.sub(r":\w+:`~?(?:[\w.]+\.)?(\w+)`", r"`\1`", text).replace("``", "`")
        helps[name] = text
    return helps


def _replace_all(text: str, table: Mapping[str, str]) -> str:
    for old, new in table.items():
        text = text.replace(old, new)
    return text


def _numeric(hint: Any) -> bool:
    """Whether a type is a number, or an optional one (whose range the loss checks)."""
    return hint in (int, float) or any(a in (int, float) for a in get_args(hint))


def loss_keys(cls: type, base: type[Section]) -> dict[str, tuple[Any, FieldInfo]]:
    """The keyword arguments of a CSAC loss that ``base`` does not declare, as pydantic fields:
    the signature's type and default, the docstring's help."""
    helps = _docstring_help(cls)
    fields = {}
    for name, hint, default in own_keywords(cls):
        if name in _SET_BY_THE_RECIPE or name in base.model_fields:
            continue
        help = helps.get(name, "")
        if get_origin(hint) is Literal and set(get_args(hint)) & set(_CHOICES_LEFT_OUT):
            left_out = [c for c in get_args(hint) if c in _CHOICES_LEFT_OUT]
            hint = Literal[tuple(c for c in get_args(hint) if c not in _CHOICES_LEFT_OUT)]
            help += " " + " ".join(f"Not `{c}` here: {_CHOICES_LEFT_OUT[c]}." for c in left_out)
        checked_by = {"checked_by": cls.__name__} if _numeric(hint) else None
        fields[name] = (hint, Field(default, description=help, json_schema_extra=checked_by))
    return fields


CSACLossConfig = create_model(
    "CSACLossConfig", __base__=SACLossConfig, __doc__="``loss=csac``: :class:`torchrl_csac.CSACLoss`.",
    name=(Literal["csac", "csac_paper"], key("csac", "the loss (set by the option; selects this section's keys)")),
    **loss_keys(CSACLoss, SACLossConfig),
)
DiscreteCSACLossConfig = create_model(
    "DiscreteCSACLossConfig", __base__=DiscreteSACLossConfig,
    __doc__="``loss=discrete_csac``: :class:`torchrl_csac.DiscreteCSACLoss`.",
    name=(Literal["discrete_csac"], key("discrete_csac", "the loss (set by the option; selects this section's keys)")),
    **loss_keys(DiscreteCSACLoss, DiscreteSACLossConfig),
)

#: ``loss.name`` -> its section. ``csac_paper`` is a preset of ``csac``'s keys.
LOSS_SCHEMAS: dict[str, type[Section]] = {
    "sac": SACLossConfig, "csac": CSACLossConfig, "csac_paper": CSACLossConfig, "td3": TD3LossConfig,
    "discrete_sac": DiscreteSACLossConfig, "discrete_csac": DiscreteCSACLossConfig,
}
#: The keys of both CSAC losses, in CSACLoss's order: the KL weight and the prior's schedule.
PRIOR_KEYS = tuple(name for name in CSACLossConfig.model_fields
                   if name in DiscreteCSACLossConfig.model_fields and name not in DiscreteSACLossConfig.model_fields)
#: CSACLoss presets: conf/loss/<name>.yaml, built as loss=csac is.
CSAC_PRESETS = ("csac", "csac_paper")
#: Losses for discrete action spaces (a categorical actor, one Q value per action).
DISCRETE_LOSSES = ("discrete_sac", "discrete_csac")

# ---------------------------------------------------------------------------------------------
# env

Version = Annotated[str, Field(pattern=r"^v\d+$")]
_VERSION = "a gymnasium version such as 'v4' or 'v5'"


class ShiftConfig(Section):
    at_frames: int | None = key(None, "MuJoCo tasks only: the frame at which the friction starts to change; "
                                "`null`: never", ge=0)
    friction_scale: float = key(2.5, "geom friction × this", gt=0)
    ramp_frames: int = key(0, "`0`: a step change; N: a linear ramp over N frames", ge=0)


class GymEnvConfig(Section):
    """A gymnasium task (``builder`` absent)."""

    task: str = key("", "gymnasium task name; with `version`, a registered id", min_length=1)
    version: Version = key("v4", "`env.version=v5` for the MuJoCo v5 tasks", allowed=_VERSION)
    max_episode_steps: int = key(1000, "time limit; reaching it is a truncation, not a termination", ge=1)
    kwargs: dict[str, Any] = key({}, "extra `gymnasium.make` arguments")
    shift: ShiftConfig = key(ShiftConfig(), "friction shift")


class PandaReachConfig(Section):
    """panda-gym's PandaReach-v3 (``builder: pandareach``)."""

    builder: Literal["pandareach"] = key("pandareach", "the robot env builder")
    task: str = key("PandaReach", "a label: the builder makes PandaReach-v3 (PandaReachDense-v3 if dense)",
                    min_length=1)
    version: Version = key("v3", "a label", allowed=_VERSION)
    dense: bool = key(False, "`true`: the reward is minus the distance to the goal")
    max_episode_steps: int = key(50, "panda-gym's time limit (a truncation); success terminates", ge=1)
    kwargs: dict[str, Any] = key({}, "extra `gymnasium.make` arguments, e.g. `{control_type: joints}`")


class QuadXWaypointsConfig(Section):
    """PyFlyt's QuadX-Waypoints-v4 (``builder: quadx_waypoints``)."""

    builder: Literal["quadx_waypoints"] = key("quadx_waypoints", "the robot env builder")
    task: str = key("QuadX-Waypoints", "a label: the builder makes PyFlyt/QuadX-Waypoints-v4", min_length=1)
    version: Version = key("v4", "a label", allowed=_VERSION)
    num_targets: int = key(4, "waypoints per episode", ge=1)
    context_length: int = key(2, "waypoints visible to the policy", ge=1)
    max_episode_steps: int = key(300, "10 s at 30 Hz; collisions terminate", ge=1)
    kwargs: dict[str, Any] = key({}, "extra `gymnasium.make` arguments")


#: ``env.builder`` -> its section (``gym`` when the section has no ``builder``).
ENV_SCHEMAS: dict[str, type[Section]] = {
    "gym": GymEnvConfig, "pandareach": PandaReachConfig, "quadx_waypoints": QuadXWaypointsConfig,
}
# The Python package each robot builder needs (the `robots` extra).
_ROBOT_PACKAGES = {"pandareach": ("panda_gym", "panda-gym"), "quadx_waypoints": ("PyFlyt", "PyFlyt")}

# ---------------------------------------------------------------------------------------------
# The other groups.


class CollectorConfig(Section):
    type: Literal[tuple(c for c in COLLECTORS if c != "ray")] = key("single", "the collector (set by the option)")
    frames_per_batch: int = key(1000, "env steps between rounds of updates, a multiple of "
                                "`num_workers × envs_per_worker`", ge=1)
    num_workers: int = key(1, "worker processes or actors (`1` with `single`)", ge=1)
    envs_per_worker: int = key(1, "envs stepped in series (`SerialEnv`) per worker", ge=1)
    init_random_frames: int = key(5000, "warm-up with uniformly random actions and no updates", ge=0)
    utd_ratio: float = key(1.0, "gradient updates per env step", gt=0)
    timeout_s: float = key(300, "`multi_sync`/`multi_async`: a worker that sends no batch for this long (a hung "
                           "or stopped process) stops the run after a checkpoint; the first batch, which starts "
                           "the workers, gets at least 600 s", gt=0)


class RayConfig(Section):
    address: str | None = key(None, "`null` starts a local Ray; `auto`, `host:port` or `ray://host:port` joins a "
                              "cluster", min_length=1)
    sync: bool = key(False, "`true`: one batch from every worker per round; `false`: first come, first served")
    cpus_per_worker: float = key(1, "CPUs Ray reserves per worker", gt=0)
    gpus_per_worker: float = key(0, "GPUs per worker (> 0 when the policy runs on CUDA)", ge=0)
    object_store_mb: int = key(256, "object store of a local Ray (75 is Ray's smallest)", ge=75)
    timeout_s: float = key(300, "a worker that has not answered for this long, or has died, stops the run", gt=0)


class RayCollectorConfig(CollectorConfig):
    type: Literal["ray"] = key("ray", "the collector (set by the option)")
    num_workers: int = key(2, "Collector actors", ge=1)
    ray: RayConfig = key(RayConfig(), "the Ray cluster and its workers")


class ReplayBufferConfig(Section):
    storage: Literal[STORAGES] = key("lazy_tensor", "in memory, or memory-mapped files in `<run>/replay_buffer` "
                                     "(set by the option)")
    size: int = key(1_000_000, "capacity in transitions", ge=1)
    batch_size: int = key(256, "transitions per update, at most `size`", ge=1)
    prefetch: int = key(0, "batches sampled ahead; `0`: none", ge=0)
    prioritized: bool = key(False, "prioritized sampling, TD errors as priorities (set by the option)")
    alpha: float = key(0.6, "prioritized sampling: priority exponent", ge=0)
    beta: float = key(0.4, "prioritized sampling: importance-weight exponent", ge=0)
    emphasize_recent: bool = key(False, "Emphasizing Recent Experience: the k-th of the K updates after each "
                                 "collected batch samples the newest c_k transitions (set by the option)")
    recent_eta: Probability = key(0.996, "ERE: c_k = max(N·eta^(1000k/K), recent_min), N = `size`")
    recent_min: int = key(5000, "ERE: the smallest window c_k", ge=1)


class OptimConfig(Section):
    lr_actor: float = key(3.0e-4, "actor learning rate", gt=0)
    lr_critic: float = key(1.0e-3, "critic learning rate", gt=0)
    lr_alpha: float = key(3.0e-4, "learning rate of log α", gt=0)
    lr_beta: float = key(3.0e-4, "learning rate of log β (only with `loss.target_kl`)", gt=0)
    eps: float = key(1.0e-8, "Adam ε", gt=0)
    weight_decay: float = key(0.0, "Adam weight decay", ge=0)
    clip_grad_norm: float | None = key(None, "gradient norm clipping", gt=0)
    fused: bool = key(True, "the fused Adam kernel (a faster optimiser step on CPU)")


class NetworkConfig(Section):
    hidden_sizes: list[Annotated[int, Field(gt=0)]] = key(
        [256, 256], "hidden layers of the actor and of each critic", min_length=1,
        allowed="a non-empty list of positive integers, e.g. [256,256]")
    activation: Literal[tuple(ACTIVATIONS)] = key("relu", "with `compile.enabled=true`, ReLU becomes "
                                                  "`OpaqueReLU` (same values and gradients)")
    scale_mapping: Literal[SCALE_MAPPINGS] = key("biased_softplus", "policy std: TorchRL's `NormalParamExtractor` "
                                                 "(biased softplus), or a log-std squashed into `log_std_bounds`")
    default_policy_scale: float = key(1.0, "biased softplus: the std at zero pre-activation", gt=0)
    scale_lb: float = key(1.0e-4, "biased softplus: lower bound of the std", gt=0)
    log_std_bounds: list[float] = key([-5.0, 2.0], "`tanh_log_std`: range of the log-std",
                                      allowed="a pair [low, high] of numbers with low < high")

    @field_validator("log_std_bounds")
    @classmethod
    def _low_below_high(cls, bounds: list[float]) -> list[float]:
        if len(bounds) != 2 or not bounds[0] < bounds[1]:
            raise ValueError("not a pair [low, high] with low < high")
        return bounds


class LoggerConfig(Section):
    backend: Literal[LOGGERS] = key("tensorboard", "TorchRL's TensorboardLogger, CSVLogger, or nothing "
                                    "(set by the option)")
    subdir: str = key("tb", "folder of the logs in the run folder", min_length=1)
    exp_name: str = key("${loss.name}_${env.task}-${env.version}_seed${seed}", "name of the log folder", min_length=1)
    every_frames: int = key(1000, "frames between log points (every evaluation is logged too)", ge=1)


class EvalConfig(Section):
    every_frames: int = key(10_000, "frames between deterministic evaluations on a separate env; `0` disables "
                            "them", ge=0)
    episodes: int = key(5, "complete episodes per evaluation (>= 1 when evaluating)", ge=0)
    action: Literal[EVAL_ACTIONS] = key("mean", "the deterministic action: `mean` is tanh of the Gaussian mean, "
                                        "`mode` the mode of the squashed density (Chen et al., 2024; `csac` and "
                                        "`sac` only)")


class CheckpointConfig(Section):
    every_frames: int = key(50_000, "frames between checkpoints; `0`: only at the end and on SIGINT/SIGTERM", ge=0)
    keep_last: int = key(2, "checkpoints kept", ge=1)
    include_replay_buffer: bool = key(False, "also save the replay buffer (about 0.4 GB for 1M HalfCheetah steps)")


#: The config groups with one section, by group name.
GROUP_SCHEMAS: dict[str, type[Section]] = {
    "replay_buffer": ReplayBufferConfig, "optim": OptimConfig, "network": NetworkConfig, "logger": LoggerConfig,
    "eval": EvalConfig, "checkpoint": CheckpointConfig,
}


#: The groups whose section one of their values selects: group -> (that key, its value when the
#: group does not give it, value -> section).
SELECTED_GROUPS: dict[str, tuple[str, str | None, dict[str, type[Section]]]] = {
    "loss": ("name", None, LOSS_SCHEMAS),
    "env": ("builder", "gym", ENV_SCHEMAS),
    "collector": ("type", "single", {**{c: CollectorConfig for c in COLLECTORS if c != "ray"},
                                     "ray": RayCollectorConfig}),
}


def _selected(group: str, values: Any) -> Any:
    """The value that picks a selected group's section (``loss.name``, ...), given or defaulted."""
    key, default, _ = SELECTED_GROUPS[group]
    return values.get(key, default) if isinstance(values, Mapping) else getattr(values, key, default)


def _choice(group: str) -> Any:
    """A selected group's type: a union of its sections, tagged by the value that picks one."""
    options = SELECTED_GROUPS[group][2]

    def tag(values: Any) -> str | None:
        picked = _selected(group, values)
        return picked if isinstance(picked, str) and picked in options else None

    members = tuple(Annotated[cls, Tag(name)] for name, cls in options.items())
    return Annotated[Union[members], Discriminator(tag)]  # noqa: UP007  (a runtime tuple of members)



class RecipeConfig(Section):
    """The whole recipe config: the top-level keys, then one section per config group."""

    seed: int = key(0, "seeds Python, NumPy, Torch and the envs", ge=0)
    population: int = key(1, "K > 1 trains K independent runs (seeds `seed` ... `seed+K-1`) in one process, one "
                          "batched update for all", ge=1)
    device: str = key("auto", "where the networks and the update run; `auto` is CUDA when available",
                      pattern=r"^(auto|cpu|cuda(:\d+)?|mps)$", allowed="'auto', 'cpu', 'cuda', 'cuda:N' or 'mps'")
    total_frames: int = key(1_000_000, "env steps of the whole run", ge=1)
    resume: str | None = key(None, "a checkpoint, or a `checkpoints/` folder (its newest checkpoint), to continue",
                             min_length=1)
    precision: Literal["fp32", "bf16", "auto"] = key(
        "fp32", "the networks' matmuls: `fp32`; `bf16` (autocast, fp32 parameters and loss arithmetic); `auto`: "
        "bf16 where the hardware multiplies bf16 natively (docs/performance.md)")
    threads: int = key(1, "`torch.set_num_threads`; `0` keeps torch's default (the small MLP updates run fastest "
                       "on one thread)", ge=0)
    progress_bar: bool = key(True, "frames, frames per second and the latest evaluation return, on stderr")
    compile: CompileConfig = key(CompileConfig(), "torch.compile of the update")
    debug: DebugConfig = key(DebugConfig(), "test hooks")
    replay_buffer: ReplayBufferConfig = key(ReplayBufferConfig(), "conf/replay_buffer")
    optim: OptimConfig = key(OptimConfig(), "conf/optim")
    network: NetworkConfig = key(NetworkConfig(), "conf/network")
    logger: LoggerConfig = key(LoggerConfig(), "conf/logger")
    eval: EvalConfig = key(EvalConfig(), "conf/eval")
    checkpoint: CheckpointConfig = key(CheckpointConfig(), "conf/checkpoint")
    env: _choice("env") = key(GymEnvConfig(), "the task (conf/env)")
    loss: _choice("loss") = key(CSACLossConfig(), "the objective (conf/loss)")
    collector: _choice("collector") = key(CollectorConfig(), "conf/collector")


#: The config groups, and the top-level keys (those of ``conf/config.yaml`` itself).
GROUPS = (*GROUP_SCHEMAS, *SELECTED_GROUPS)
TOP_LEVEL = tuple(name for name in RecipeConfig.model_fields if name not in GROUPS)


def section_schema(group: str, values: Mapping[str, Any]) -> type[Section] | None:
    """The section of a config group, from the values that select it (``loss.name``,
    ``env.builder``, ``collector.type``); ``None`` for an unknown name or group."""
    if group not in SELECTED_GROUPS:
        return GROUP_SCHEMAS.get(group)
    picked = _selected(group, values)
    return SELECTED_GROUPS[group][2].get(picked) if isinstance(picked, str) else None


def _subsection(section: type[Section], name: str, value: Any) -> type[Section] | None:
    """The section that key ``name`` of ``section`` holds, given its value; ``None`` for a plain key."""
    if section is RecipeConfig and name in SELECTED_GROUPS:
        return section_schema(name, value if isinstance(value, Mapping) else {})
    return _section_type(section.model_fields[name])


def defaults(cls: type[Section]) -> dict[str, Any]:
    """A section's defaults as a plain dict (what Hydra composes from; ``${...}`` interpolations
    kept as they are)."""
    return cls.model_construct().model_dump(warnings=False)


# ---------------------------------------------------------------------------------------------
# Validation


def _fail(key: str, value: Any, allowed: str) -> typing.NoReturn:
    raise ConfigError(f"{key}={value!r} is not allowed: expected {allowed}")


def validate(cfg: Any, *, resumed_frames: int = 0) -> dict[str, Any]:
    """Check a recipe config (:func:`check`), then resolve its ``auto`` values
    (:func:`resolve_auto`); return it as a plain ``dict``.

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
    cfg = check(cfg, resumed_frames=resumed_frames)
    resolve_auto(cfg)
    _check_resolved(cfg)
    return cfg


def check(cfg: Mapping[str, Any], *, resumed_frames: int = 0) -> dict[str, Any]:
    """Check every value of a plain recipe config as given (``auto`` values included) and the
    rules between values; return the checked config as a plain ``dict`` (numbers given as integers
    for a number key become floats). Raises :class:`ConfigError` in one line."""
    loss = cfg.get("loss")
    if not isinstance(loss, Mapping):
        raise ConfigError(
            "loss is missing: choose loss=csac, loss=sac, loss=td3, loss=discrete_csac or loss=discrete_sac"
        )
    for group, (selector, _, options) in SELECTED_GROUPS.items():
        if section_schema(group, cfg.get(group)) is None:
            _fail(f"{group}.{selector}", _selected(group, cfg.get(group)), "one of " + ", ".join(map(repr, options)))
    missing = _first_missing(cfg, RecipeConfig)
    if missing:
        raise ConfigError(f"{missing} is missing")
    try:
        checked = RecipeConfig.model_validate(cfg).model_dump()
    except ValidationError as err:
        raise ConfigError(_one_line(err, cfg)) from None
    _check_loss_arguments(checked["loss"], cfg["loss"])
    _check_rules(checked, resumed_frames)
    return checked


def _first_missing(values: Mapping[str, Any], section: type[Section], prefix: str = "") -> str | None:
    """The first key of ``section`` that ``values`` lacks (a config is given whole: Hydra composes
    every key, and a default is not filled in behind the user's back)."""
    for name, field in section.model_fields.items():
        if name not in values:
            return prefix + name
        value = values[name]
        nested = _subsection(section, name, value)
        if nested is not None and isinstance(value, Mapping):
            missing = _first_missing(value, nested, f"{prefix}{name}.")
            if missing:
                return missing
    return None


def _one_line(err: ValidationError, cfg: Mapping[str, Any]) -> str:
    """The first error of a validation, as ``key=value is not allowed: expected <what is allowed>``."""
    error = err.errors()[0]
    if error["type"] == "extra_forbidden":
        path, _, section, _ = _locate(error["loc"][:-1], cfg)
        return (f"{path + '.' if path else ''}{error['loc'][-1]} is not a known key: expected one of "
                f"{', '.join(sorted(section.model_fields))}")
    path, field, section, value = _locate(error["loc"], cfg)
    if field is None:
        return f"{path}={value!r} is not allowed: {error['msg']}"
    if section is not None:
        return f"{path}={value!r} is not allowed: expected a config group"
    allowed = allowed_text(field)
    if error["type"] == "finite_number":
        allowed = f"a finite value: {allowed}"
    checked_by = (field.json_schema_extra or {}).get("checked_by")
    if checked_by:  # the range is the loss's own check, which its help states
        allowed += f" ({checked_by}: {field.description})"
    return f"{path}={value!r} is not allowed: expected {allowed}"


def _locate(loc: tuple, cfg: Mapping[str, Any]) -> tuple[str, FieldInfo | None, type[Section] | None, Any]:
    """A pydantic error location as the config key it names: its dotted path, its field, the
    section it is (``None`` for a plain key) and the value given. The union tags and member labels
    pydantic puts in a location are skipped."""
    section, field, value, names = RecipeConfig, None, cfg, []
    parts = list(loc)
    while parts:
        part = parts.pop(0)
        if not isinstance(part, str) or section is None or part not in section.model_fields:
            continue  # a list index, or a member label of a union such as "literal['auto']"
        field = section.model_fields[part]
        names.append(part)
        value = value.get(part) if isinstance(value, Mapping) else None
        if section is RecipeConfig and part in SELECTED_GROUPS:
            parts = parts[1:]  # the union's tag
        section = _subsection(section, part, value)
    return ".".join(names), field, section, value


def _section_type(field: FieldInfo) -> type[Section] | None:
    annotation = field.annotation
    return annotation if isinstance(annotation, type) and issubclass(annotation, Section) else None


def _check_loss_arguments(loss_cfg: dict[str, Any], given_cfg: Mapping[str, Any]) -> None:
    """A CSAC loss's own argument checks (ranges and the rules between its keywords), on the
    loss group's values; ``loss=sac`` is checked as the ``CSACLoss`` at ``beta=0`` it may be built as."""
    name = loss_cfg["name"]
    if name not in (*CSAC_PRESETS, "sac", "discrete_csac"):
        return
    loss_class = DiscreteCSACLoss if name == "discrete_csac" else CSACLoss
    given = {"value_network": None, "kl_estimator": "exact",
             **{name: default for name, _, default in own_keywords(loss_class)}, **loss_cfg}
    if name == "sac":
        given.update(beta=0.0, target_kl=None, compute_kl=False)
    wanted = inspect.signature(_checks._check_arguments).parameters
    try:
        _checks._check_arguments(**{k: given[k] for k in wanted if k in given})
    except ValueError as err:
        message = str(err).rstrip(".")
        named = re.match(r"\w+", message)[0]
        checker = "CSACLoss(beta=0), as which loss=sac is built" if name == "sac" else loss_class.__name__
        if named in loss_cfg:
            raise ConfigError(f"loss.{named}={given_cfg.get(named, loss_cfg[named])!r} is not allowed by "
                              f"{checker}: {message}") from None
        raise ConfigError(f"loss: {message}") from None


def _check_rules(cfg: dict[str, Any], resumed_frames: int) -> None:
    """The rules between keys, and what the machine must provide (packages, CUDA, the env)."""
    members, loss_cfg = cfg["population"], cfg["loss"]
    rb, col = cfg["replay_buffer"], cfg["collector"]
    if members > MAX_POPULATION:
        _fail("population", members, f"an integer in [1, {MAX_POPULATION}] (every member's env, replay buffer "
              "and networks live in this one process)")
    if cfg["seed"] + members - 1 > MAX_SEED:
        _fail("seed", cfg["seed"], f"an integer in [0, {MAX_SEED - members + 1}] (NumPy takes 32-bit seeds; "
              f"population={members} seeds seed ... seed+{members - 1})")
    if rb["batch_size"] > rb["size"]:
        _fail("replay_buffer.batch_size", rb["batch_size"], f"at most replay_buffer.size={rb['size']}")
    if rb["prioritized"] and rb["emphasize_recent"]:
        _fail("replay_buffer.emphasize_recent", True, "false with replay_buffer.prioritized=true (one sampler)")
    if rb["emphasize_recent"] and rb["prefetch"]:
        _fail("replay_buffer.prefetch", rb["prefetch"], "0 with replay_buffer.emphasize_recent=true (ERE counts "
              "the updates of a phase; batches drawn ahead would belong to the wrong update)")
    if rb["prioritized"]:
        from csac_recipe.replay import prioritized_available

        if not prioritized_available():
            raise ConfigError(
                "replay_buffer.prioritized=true needs TorchRL's C++ extension, which does not load "
                "with this torch build (SumSegmentTreeFp32 is not available): use replay_buffer.prioritized=false"
            )
    envs = (1 if col["type"] == "single" else col["num_workers"]) * col["envs_per_worker"]
    if col["frames_per_batch"] % envs:
        _fail("collector.frames_per_batch", col["frames_per_batch"],
              f"a multiple of num_workers*envs_per_worker={envs}")
    if col["type"] == "single" and col["num_workers"] != 1:
        _fail("collector.num_workers", col["num_workers"],
              "1 with collector=single (use collector=multi_sync or multi_async)")
    if col["type"] == "ray":
        _check_ray(cfg)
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
    if loss_cfg["name"] in DISCRETE_LOSSES and members > 1:
        _fail("population", members, f"1 with loss={loss_cfg['name']} (populations are continuous-action)")
    _check_population(cfg)
    _check_frame_budget(cfg["total_frames"], col["init_random_frames"], resumed_frames)
    if cfg["compile"]["cudagraphs"] and not cfg["device"].startswith("cuda"):
        _fail("compile.cudagraphs", True, "false unless device=cuda")
    if cfg["device"].startswith("cuda"):
        import torch

        if not torch.cuda.is_available():
            _fail("device", cfg["device"], "'cpu' or 'auto' (CUDA is not available on this machine)")
    if cfg["eval"]["action"] == "mode" and (loss_cfg["name"] == "td3" or loss_cfg["name"] in DISCRETE_LOSSES):
        _fail("eval.action", "mode", f"mean with loss={loss_cfg['name']} (the mode is a TanhNormal policy's)")
    if cfg["eval"]["every_frames"] and not cfg["eval"]["episodes"]:
        _fail("eval.episodes", 0, "an integer >= 1 when eval.every_frames > 0 (set eval.every_frames=0 to disable)")
    _check_env(cfg)


def _check_ray(cfg: dict[str, Any]) -> None:
    from csac_recipe.distributed import ray_available

    ray_cfg = cfg["collector"]["ray"]
    if not ray_available():
        _fail("collector.type", "ray", "an installed Ray: pip install -e '.[scale]'")
    import torch

    on_cuda = cfg["device"].startswith("cuda") or (cfg["device"] == "auto" and torch.cuda.is_available())
    if on_cuda and not ray_cfg["gpus_per_worker"]:
        _fail("collector.ray.gpus_per_worker", 0, "a number > 0 when the policy runs on CUDA (or device=cpu)")
    if (cfg["env"].get("shift") or {}).get("at_frames") is not None and ray_cfg["address"] is not None:
        _fail("collector.ray.address", ray_cfg["address"],
              "null with env.shift (the workers share the shift's frame counter through a local file)")


def _check_population(cfg: dict[str, Any]) -> None:
    """``population=K > 1`` trains K runs in one process: what it does not support fails here."""
    members = cfg["population"]
    if members == 1:
        return
    col, rb = cfg["collector"], cfg["replay_buffer"]
    shift = (cfg["env"].get("shift") or {}).get("at_frames")
    unsupported = [
        ("collector.type", col["type"], col["type"] != "single", "single (each member steps its own env in series)"),
        ("collector.envs_per_worker", col["envs_per_worker"], col["envs_per_worker"] != 1,
         "1 (a population runs one env per member)"),
        ("replay_buffer.prioritized", True, rb["prioritized"], "false"),
        ("replay_buffer.storage", rb["storage"], rb["storage"] != "lazy_tensor", "lazy_tensor"),
        ("optim.clip_grad_norm", cfg["optim"]["clip_grad_norm"], cfg["optim"]["clip_grad_norm"] is not None,
         "null (a global norm would mix the members' gradients)"),
        ("env.shift.at_frames", shift, shift is not None, "null"),
    ]
    for name, value, bad, allowed in unsupported:
        if bad:
            _fail(name, value, f"{allowed} with population={members}")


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


def _check_env(cfg: dict[str, Any]) -> None:
    """The env's packages are installed, the task exists, and its action space fits the loss."""
    env_cfg, loss_name = cfg["env"], cfg["loss"]["name"]
    builder = env_cfg.get("builder", "gym")
    if builder != "gym":
        module, package = _ROBOT_PACKAGES[builder]
        if importlib.util.find_spec(module) is None:
            _fail("env.builder", builder, f"an installed {package}: pip install -e '.[robots]'")
        return
    if env_cfg["shift"]["at_frames"] is not None:
        from csac_recipe.envs import MUJOCO_TASKS

        if env_cfg["task"] not in MUJOCO_TASKS:
            _fail("env.shift.at_frames", env_cfg["shift"]["at_frames"],
                  f"null for a non-MuJoCo task (MuJoCo: {', '.join(MUJOCO_TASKS)})")
    env_name = f"{env_cfg['task']}-{env_cfg['version']}"
    import gymnasium

    if env_name not in gymnasium.registry:
        close = [k for k in gymnasium.registry if k.split("-")[0] == env_cfg["task"]]
        hint = f"one of {', '.join(sorted(close))}" if close else "a registered gymnasium id (task-version)"
        raise ConfigError(f"env.task/env.version={env_name!r} is not a gymnasium environment: expected {hint}")
    env = gymnasium.make(env_name, **(env_cfg.get("kwargs") or {}))
    discrete = isinstance(env.action_space, gymnasium.spaces.Discrete)
    env.close()
    if discrete != (loss_name in DISCRETE_LOSSES):
        allowed = ", ".join(DISCRETE_LOSSES) if discrete else "csac, sac or td3"
        _fail("loss.name", loss_name, f"{allowed} for {env_name}, whose actions are "
              f"{'discrete' if discrete else 'continuous'}")


# ---------------------------------------------------------------------------------------------
# The auto values: a separate step, after the checks.

#: ``compile.enabled=auto`` compiles the update when a run learns for at least this many frames:
#: compiling costs 17-70 s per process on a CPU, and saves about 2-3 ms per update.
AUTO_COMPILE_MIN_FRAMES = 50_000


def auto_gamma(max_episode_steps: int) -> float:
    """``gamma=auto``: the discount whose horizon is a fifth of the episode, ``1 - 5 / T``, within
    [0.95, 0.995] (the heuristic of TD-MPC2 and SimbaV2: 0.995 for 1000-step MuJoCo episodes)."""
    horizon = max_episode_steps / 5
    return min(max((horizon - 1) / horizon, 0.95), 0.995)


def resolve_auto(cfg: dict[str, Any]) -> None:
    """Replace the ``auto`` values of a checked config by what they mean for this run and machine:
    ``loss.gamma`` from the episode length, ``precision`` from the hardware, ``compile.enabled``
    from the learning frames, and ``loss.deactivate_vmap=null`` from the compile choice."""
    loss_cfg = cfg["loss"]
    if loss_cfg["gamma"] == "auto":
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


# ---------------------------------------------------------------------------------------------
# Hydra, and the key tables of docs/recipe.md


def _nodes() -> dict[str, type[Section]]:
    """``schema/...`` ConfigStore name -> section."""
    nodes = {"config": RecipeConfig, "collector/default": CollectorConfig, "collector/ray": RayCollectorConfig}
    nodes.update({f"loss/{name}": cls for name, cls in LOSS_SCHEMAS.items() if name != "csac_paper"})
    nodes.update({f"env/{name}": cls for name, cls in ENV_SCHEMAS.items()})
    nodes.update({f"{group}/default": cls for group, cls in GROUP_SCHEMAS.items()})
    return nodes


def register() -> None:
    """Store every section's defaults in Hydra's ConfigStore as ``schema/<section>/<option>``
    (idempotent); ``conf/`` composes from them. The top-level node holds the top-level keys only:
    ``conf/config.yaml``'s defaults list adds the groups."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for path, cls in _nodes().items():
        group, _, name = path.rpartition("/")
        node = defaults(cls)
        if cls is RecipeConfig:
            node = {name: value for name, value in node.items() if name in TOP_LEVEL}
        store.store(group="schema/" + group if group else "schema", name=name, node=node)


def _describe(annotation: Any, metadata: Sequence[Any] = ()) -> list[str]:
    """What a type admits, in words, as alternatives (``["'auto'", "a number in (0.0, 1.0]"]``)."""
    if get_origin(annotation) is Annotated:
        base, *more = get_args(annotation)
        return _describe(base, [*metadata, *(m for info in more for m in getattr(info, "metadata", [info]))])
    if get_origin(annotation) in (Union, types.UnionType):
        return [text for arg in get_args(annotation) for text in _describe(arg, metadata)]
    if get_origin(annotation) is Literal:
        return [repr(v) for v in get_args(annotation)]
    if annotation is type(None):
        return ["null"]
    if annotation is bool:
        return ["true", "false"]
    bounds = {name: getattr(m, name) for m in metadata for name in ("gt", "ge", "lt", "le", "min_length")
              if getattr(m, name, None) is not None}
    if annotation in (int, float):
        return [_number_text(annotation, bounds)]
    if annotation is str:
        return ["a non-empty string" if bounds.get("min_length") else "a string"]
    if get_origin(annotation) is dict:
        return ["a mapping"]
    return [getattr(annotation, "__name__", str(annotation))]


def _number_text(kind: type, bounds: Mapping[str, Any]) -> str:
    low = bounds.get("ge", bounds.get("gt"))
    high = bounds.get("le", bounds.get("lt"))
    if kind is int:
        if low is None:
            return "an integer"
        return f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
    if low is None and high is None:
        return "a number"
    left = "(" if "gt" in bounds else "["
    right = "inf)" if high is None else (f"{float(high)})" if "lt" in bounds else f"{float(high)}]")
    return f"a number in {left}{float(low if low is not None else -float('inf'))}, {right}"


def allowed_text(field: FieldInfo) -> str:
    """What a key admits, in words (the doc tables' "allowed" column, the errors' "expected")."""
    extra = field.json_schema_extra or {}
    if "allowed" in extra:
        return extra["allowed"]
    words = _describe(field.annotation, field.metadata)
    if "null" in words and len(words) > 1:
        return _null_or(field)
    if get_origin(field.annotation) is Literal and len(words) > 1:
        return "one of " + ", ".join(words)
    return _join(words)


def _null_or(field: FieldInfo) -> str:
    rest = [a for a in get_args(field.annotation) if a is not type(None)]
    words = _describe(rest[0] if len(rest) == 1 else Union[tuple(rest)], field.metadata)  # noqa: UP007
    if len(rest) == 1 and get_origin(rest[0]) is Literal and len(words) > 1:
        return "null or one of " + ", ".join(words)
    return "null or " + _join(words)


def _join(words: Sequence[str]) -> str:
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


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


def markdown_table(cls: type[Section], prefix: str = "", *, skip: Sequence[str] = ()) -> str:
    """The ``| key | default | allowed | what |`` table of a section (nested sections flattened)."""
    rows = ["| key | default | allowed | what |", "|---|---|---|---|"]

    def add(section: type[Section], pre: str) -> None:
        for name, field in section.model_fields.items():
            if name in skip and not pre:
                continue
            if _section_type(field) is not None:
                add(_section_type(field), f"{pre}{name}.")
                continue
            default = field.get_default(call_default_factory=True)
            if name in ("name", "builder", "type") and get_origin(field.annotation) is Literal:
                allowed = "set by the option"
            else:
                allowed = allowed_text(field)
                if (field.json_schema_extra or {}).get("checked_by"):
                    allowed += f"; the range is `{field.json_schema_extra['checked_by']}`'s check"
            rows.append(f"| `{prefix}{pre}{name}` | {_format_default(default)} | {allowed} | {field.description} |")

    add(cls, "")
    return "\n".join(rows)


def _names(cls: type[Section]) -> tuple[str, ...]:
    return tuple(cls.model_fields)


#: The tables of docs/recipe.md: marker name -> (section, key prefix, keys left out).
DOC_TABLES: dict[str, tuple[type[Section], str, tuple[str, ...]]] = {
    "top": (RecipeConfig, "", GROUPS),
    "env-gym": (GymEnvConfig, "", ()),
    "env-pandareach": (PandaReachConfig, "", ("builder",)),
    "env-quadx_waypoints": (QuadXWaypointsConfig, "", ("builder",)),
    "loss-common": (LossConfig, "", ("name",)),
    "loss-sac": (SACLossConfig, "", _names(LossConfig)),
    "loss-csac": (CSACLossConfig, "", _names(SACLossConfig)),
    "loss-discrete_sac": (DiscreteSACLossConfig, "", _names(LossConfig)),
    "loss-td3": (TD3LossConfig, "", _names(LossConfig)),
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
    """``text`` (docs/recipe.md) with every marked table replaced by the declaration's current one."""
    tables = doc_tables()

    def replace(match: re.Match) -> str:
        return f"<!-- schema:{match[1]} -->\n{tables[match[1]]}\n<!-- /schema -->"

    return re.sub(r"<!-- schema:([\w-]+) -->\n.*?<!-- /schema -->", replace, text, flags=re.S)


if __name__ == "__main__":  # python -m csac_recipe.config [--write docs/recipe.md]
    import sys
    from pathlib import Path

    if sys.argv[1:2] == ["--write"]:
        page = Path(sys.argv[2])
        page.write_text(update_doc(page.read_text()))
    else:
        for marker, table in doc_tables().items():
            print(f"<!-- schema:{marker} -->\n{table}\n<!-- /schema -->\n")
