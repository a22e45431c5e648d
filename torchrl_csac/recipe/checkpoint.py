"""Run checkpoints through ``torchrl.checkpoint``.

One :class:`~torchrl.checkpoint.Checkpoint` holds everything a resumed run needs:

========================  =====================================================================
``loss``                  networks, target critics, CSAC prior policy, log α, log β, counters
``optimizer``             Adam state of every parameter group
``target_updater``        the ``SoftUpdate`` state
``run_state``             frame / update counters and the run folder the logs go to
``rng``                   Python, NumPy and Torch RNG states (``GlobalRNGState``)
``config``                the unresolved config, for ``resume_config``
``replay_buffer``         only with ``checkpoint.include_replay_buffer=true``
========================  =====================================================================

Saves are atomic (staged folder, then renamed) and rotated (``checkpoint.keep_last``).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from torchrl.checkpoint import Checkpoint, GlobalRNGState, RunCheckpointer, resolve_checkpoint_path

__all__ = ["make_checkpointer", "resolve_checkpoint_path", "read_run_state", "load_run", "complete_resumed_config"]


def make_checkpointer(
    ckpt_cfg: Mapping[str, Any],
    *,
    directory: str | Path,
    loss,
    optimizer,
    target_updater,
    run_state: dict,
    config: Mapping[str, Any],
    replay_buffer=None,
    resume_path: str | Path | None = None,
) -> RunCheckpointer:
    """Bind the run's components to a :class:`RunCheckpointer`.

    Saving every ``checkpoint.every_frames`` frames (``0``: only at the end). When resuming,
    new checkpoints are written next to the resumed one.
    """
    checkpoint = Checkpoint(
        loss=loss,
        optimizer=optimizer,
        target_updater=target_updater,
        run_state=run_state,
        rng=GlobalRNGState(),
        config=dict(config),
    )
    if replay_buffer is not None:
        checkpoint.register("replay_buffer", replay_buffer)
    every = int(ckpt_cfg["every_frames"])
    return RunCheckpointer(
        checkpoint,
        directory=str(directory),
        interval=every if every > 0 else 2**62,
        keep_last=int(ckpt_cfg["keep_last"]),
        exclude=() if ckpt_cfg["include_replay_buffer"] else ("replay_buffer",),
        resume_path=resume_path,
    )


def complete_resumed_config(resumed, composed, conf_dir: str | Path):
    """A resumed run's config (``resume_config``: the checkpoint's saved config with this
    invocation's overrides) completed with the keys it lacks, taken from ``composed`` (this
    invocation's config): the keys the recipe gained after the checkpoint was written.

    Sections of the config groups with several options (``loss``, ``env``, ``collector``, ...)
    keep only their saved keys: which keys such a section has depends on its option, which a
    saved config does not name (a SAC run resumed without ``loss=sac`` must not gain CSAC's
    keys). A key missing there is still reported by ``validate`` and can be given as
    ``key=value``.
    """
    from omegaconf import OmegaConf

    optioned = {d.name for d in Path(conf_dir).iterdir() if d.is_dir() and len(list(d.glob("*.yaml"))) > 1}
    config = OmegaConf.to_container(resumed, resolve=False)
    current = OmegaConf.to_container(composed, resolve=False)

    def fill(into: dict, source: dict, top: bool) -> None:
        for key, value in source.items():
            if top and (key in optioned or key == "hydra"):
                continue
            if key not in into:
                into[key] = value
            elif isinstance(value, dict) and isinstance(into[key], dict):
                fill(into[key], value, top=False)

    fill(config, current, top=True)
    return OmegaConf.create(config)


def read_run_state(path: str | Path) -> dict[str, Any]:
    """The ``run_state`` component (frame counters, run folder) of a checkpoint."""
    return dict(Checkpoint.read_component(resolve_checkpoint_path(path), "run_state"))


def load_run(path: str | Path, *, device: str = "cpu"):
    """Rebuild a run's loss module (actor, critics, targets, prior, α, β) from a checkpoint.

    Returns ``(loss_module, cfg)`` where ``cfg`` is the run's validated config. Use it to
    evaluate or inspect a trained policy: ``loss_module.actor_network`` is the actor.
    """
    from omegaconf import OmegaConf

    from torchrl_csac.recipe.config import validate
    from torchrl_csac.recipe.envs import make_env
    from torchrl_csac.recipe.losses import make_loss
    from torchrl_csac.recipe.models import make_actor_critic

    path = resolve_checkpoint_path(path)
    cfg = validate(OmegaConf.create(Checkpoint.read_component(path, "config")))
    env = make_env(cfg["env"])
    try:
        actor, qvalue, _ = make_actor_critic(
            cfg["network"], env, stochastic=cfg["loss"]["name"] != "td3", device=device
        )
        loss, _ = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched)
    finally:
        env.close()
    Checkpoint(loss=loss).load(path, components={"loss"}, map_location=device)
    return loss, cfg
