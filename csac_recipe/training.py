"""The recipe's training loop, ``train()``, and its command line, ``main()`` (``csac-train``).

    for batch in collector:                       # env steps with the exploration policy
        replay_buffer.extend(batch)               # (population=K: each member's rows to its buffer)
        repeat utd_ratio * len(batch) times:      # after the random warm-up; one update steps all members
            loss = loss_module(replay_buffer.sample())
            sum(loss_*).backward(); optimizer.step(); target_critics.soft_update()
        push weights to the collector; evaluate, log, checkpoint every N frames

A single run and a population (``population=K``) share this loop: :class:`~csac_recipe.population.Members`
picks each component for K once (one replay buffer or one per member, one logger or one per
member folder), and the loop sees every batch with its member dim first (``[K, T]``, K = 1 for a
single run).
"""
from __future__ import annotations

import random
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import torch
import tqdm
from torchrl.checkpoint import StopOnSignal

from csac_recipe.checkpoint import make_checkpointer, read_run_state
from csac_recipe.collectors import make_collector, shutdown, sync_weights
from csac_recipe.envs import make_env
from csac_recipe.errors import LearnerIntact, RecipeError, command_line, one_line_errors, stopped_status
from csac_recipe.loggers import PhaseTimer
from csac_recipe.losses import (
    apply_learning_rates,
    compile_update,
    loss_terms,
    make_loss,
    make_optimizer,
    population_scale,
    q_means,
)
from csac_recipe.models import evaluation_policy, make_actor_critic
from csac_recipe.population import Members, nonfinite_members
from torchrl_csac.dynamics import make_frame_counter

__all__ = ["CONF_DIR", "NonFiniteLoss", "cli", "main", "make_update", "train"]


def _conf_dir() -> str:
    """The recipe's ``conf/``: shipped inside the installed package (a wheel), or the checkout's
    top-level ``conf/`` (an editable install, or ``recipes/train.py`` run from a checkout)."""
    packaged = resources.files("csac_recipe") / "conf"
    if packaged.is_dir():
        return str(packaged)
    return str(Path(__file__).resolve().parents[1] / "conf")


CONF_DIR = _conf_dir()


class NonFiniteLoss(RecipeError):
    """A loss term became NaN or inf: the run stops without saving."""


def make_update(loss_module, optimizer, target_updater, *, clip_grad_norm=None, update_actor=True, scale=1.0):
    """One gradient step on the sum of the ``loss_*`` terms (without ``loss_actor`` for the TD3
    critic-only steps), then the soft update of the target critics. ``scale``: the factor that
    makes a population's objective the sum of its members' (``population_scale``)."""
    params = [p for group in optimizer.param_groups for p in group["params"]]

    def update(batch):
        out = loss_module(batch)
        terms = [out[k] for k in loss_terms(out) if update_actor or k != "loss_actor"]
        optimizer.zero_grad(set_to_none=True)
        objective = torch.stack(terms).sum()
        (objective * scale if scale != 1.0 else objective).backward()
        if clip_grad_norm:
            torch.nn.utils.clip_grad_norm_(params, clip_grad_norm)
        optimizer.step()
        if update_actor:
            target_updater.step()
        return out.detach()

    return update


@dataclass
class SteadyState:
    """Wall-clock time, CPU time and phase totals from the end of the first learning round to the
    end of the latest one: the run's speed without the warm-up and the compilation."""

    start: tuple | None = None
    end: tuple | None = None

    def mark(self, frames: int, timer: PhaseTimer) -> None:
        self.end = (time.perf_counter(), frames, time.process_time(), dict(timer.cumulative))
        self.start = self.start or self.end

    def summary(self) -> dict:
        if self.start is None or self.end[1] <= self.start[1]:
            return {"train_fps": float("nan"), "train_fps_cpu": float("nan"), "train_phase_ms": {}}
        (wall0, frames0, cpu0, phases0), (wall1, frames1, cpu1, phases1) = self.start, self.end
        frames = frames1 - frames0
        return {
            "train_fps": frames / (wall1 - wall0),
            "train_fps_cpu": frames / (cpu1 - cpu0),
            # wall-clock ms per frame of each phase over the same window
            "train_phase_ms": {phase: 1e3 * (s - phases0.get(phase, 0.0)) / frames for phase, s in phases1.items()},
        }


@dataclass
class Schedule:
    """When the loop evaluates and logs: every ``eval_every`` and ``log_every`` frames (per member)."""

    eval_every: int
    log_every: int
    last_log: tuple[int, float] = field(default_factory=lambda: (0, time.perf_counter()))

    def eval_due(self, frames: int, eval_frame: int) -> bool:
        return bool(self.eval_every) and frames - eval_frame >= self.eval_every

    def log_due(self, frames: int, evaluated: bool) -> bool:
        return evaluated or frames - self.last_log[0] >= self.log_every


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def train(cfg: dict, *, run_dir: str, saved_cfg: dict | None = None, resume_path=None, choices=None) -> dict:
    """Run the recipe on a validated config (``csac_recipe.config.validate``); return a summary.

    ``resume_path``: a verified checkpoint to continue (``csac_recipe.checkpoint.find_checkpoint``);
    ``choices``: the config-group choices, recorded in every checkpoint."""
    if cfg["threads"]:
        torch.set_num_threads(cfg["threads"])
    device = ("cuda" if torch.cuda.is_available() else "cpu") if cfg["device"] == "auto" else cfg["device"]
    seed_everything(cfg["seed"])
    members = Members(cfg["population"], cfg["seed"])
    loss_cfg, col_cfg, rb_cfg = cfg["loss"], cfg["collector"], cfg["replay_buffer"]
    config_to_save = saved_cfg if saved_cfg is not None else cfg

    # The counters a checkpoint saves; a resumed run keeps the folder its logs are in.
    run_state = {"frames": 0, "updates": 0, "run_dir": str(run_dir), "eval_frame": 0, "last_eval_return": None}
    if resume_path is not None:
        run_state["run_dir"] = read_run_state(resume_path)["run_dir"]

    # Envs, networks, loss, optimiser, replay buffer. The friction shift reads one frame count
    # shared by every collector env (workers included).
    shift = cfg["env"].get("shift") or {}
    frame_counter = make_frame_counter() if shift.get("at_frames") is not None else None
    eval_env = make_env(cfg["env"], num_envs=members.count, device="cpu", seed=cfg["seed"] + 1_000_003,
                        frame_counter=frame_counter, count_frames=False)
    actor, qvalue, exploration_policy = make_actor_critic(
        cfg["network"], eval_env, stochastic=loss_cfg["name"] != "td3",
        exploration_noise=loss_cfg.get("exploration_noise", 0.1), device=device,
        compiled=cfg["compile"]["enabled"], members=members.count, precision=cfg["precision"],
    )
    eval_policy = evaluation_policy(actor, cfg["eval"]["action"])
    loss_module, target_updater = make_loss(loss_cfg, actor, qvalue, eval_env.action_spec_unbatched,
                                            members=members.count)
    optimizer = make_optimizer(cfg["optim"], loss_module)
    updates_per_batch = max(1, round(col_cfg["utd_ratio"] * col_cfg["frames_per_batch"]))
    replay_buffer = members.replay_buffer(rb_cfg, run_dir=run_state["run_dir"], device=device,
                                          updates_per_phase=updates_per_batch, n_steps=loss_cfg["n_steps"],
                                          gamma=loss_cfg["gamma"])

    # Restore the checkpoint to resume; the logs continue from its frame (later points are dropped).
    checkpointer = make_checkpointer(
        cfg["checkpoint"], directory=Path(run_dir) / "checkpoints", loss=loss_module, optimizer=optimizer,
        target_updater=target_updater, run_state=run_state, config=config_to_save,
        replay_buffer=members.checkpointed(replay_buffer) if cfg["checkpoint"]["include_replay_buffer"] else None,
        resume_path=resume_path, choices=choices,
    )
    if cfg["debug"]["nan_at_frame"] is not None:
        replay_buffer = NaNRewardsFrom(replay_buffer, cfg["debug"]["nan_at_frame"], run_state)
    if checkpointer.restore(map_location=device):
        apply_learning_rates(optimizer, cfg["optim"])  # the config wins over the saved rates
    start_frames = run_state["frames"]
    if frame_counter is not None:
        frame_counter.set(start_frames)
    logger = members.logger(cfg["logger"], run_state["run_dir"], config_to_save,
                            resumed_at=start_frames if resume_path else None)

    # Frame counts are per member: a population's collector steps K envs, K frames per step.
    warmup = col_cfg["init_random_frames"]
    collector = make_collector(
        members.collector_config(col_cfg), cfg["env"], exploration_policy,
        total_frames=max(cfg["total_frames"] - start_frames, 1) * members.count,
        init_random_frames=max(warmup - start_frames, 0) * members.count,
        seed=cfg["seed"] + start_frames, device=device, frame_counter=frame_counter,
    )

    # The update, compiled when asked; TD3 updates its actor and targets every `policy_delay` steps.
    clip, scale = cfg["optim"]["clip_grad_norm"], population_scale(loss_module, members.count)
    update = make_update(loss_module, optimizer, target_updater, clip_grad_norm=clip, scale=scale)
    critic_update = make_update(loss_module, optimizer, target_updater, clip_grad_norm=clip, update_actor=False,
                                scale=scale)
    update, critic_update = (compile_update(fn, cfg["compile"], loss_module) for fn in (update, critic_update))
    policy_delay = loss_cfg.get("policy_delay", 1)

    timer, steady = PhaseTimer(), SteadyState()
    metrics = members.metrics(per_member_outputs=scale == 1.0)
    schedule = Schedule(cfg["eval"]["every_frames"], cfg["logger"]["every_frames"], (start_frames, time.perf_counter()))
    pbar = tqdm.tqdm(total=cfg["total_frames"], initial=start_frames, unit="frames",
                     disable=not cfg["progress_bar"], dynamic_ncols=True, file=sys.stderr)

    def evaluate() -> list[dict]:
        with timer("eval"):
            results = members.evaluate(eval_env, eval_policy, episodes=cfg["eval"]["episodes"],
                                       max_steps=cfg["env"]["max_episode_steps"])
        run_state["eval_frame"] = run_state["frames"]
        run_state["last_eval_return"] = sum(r["return"] for r in results) / len(results)
        pbar.set_postfix(eval_return=f"{run_state['last_eval_return']:.1f}", refresh=False)
        return [{f"eval/{k}": v for k, v in result.items()} for result in results]

    update_credit, sample, stop_reason, failed = 0.0, None, "done", False
    stop = StopOnSignal()
    try:
        with stop:
            batches = iter(collector)
            while run_state["frames"] < cfg["total_frames"]:
                with timer("collect"):
                    batch = next(batches, None)
                if batch is None:
                    break
                batch = members.split(batch)  # [K, T]: member, time
                # The buffer keeps only what the loss reads: fewer keys, cheaper samples and updates.
                replay_buffer.extend(batch.select(*loss_module.in_keys))
                run_state["frames"] += batch.shape[-1]
                frames = run_state["frames"]
                metrics.add_episodes(batch)

                # Learning: utd_ratio updates per collected frame once past the warm-up, then the
                # new policy weights go to the collector (and its workers).
                if frames >= warmup and len(replay_buffer) >= rb_cfg["batch_size"]:
                    update_credit += col_cfg["utd_ratio"] * batch.shape[-1]
                    n_updates, update_credit = int(update_credit), update_credit - int(update_credit)
                    if n_updates:
                        outs = []
                        for _ in range(n_updates):
                            with timer("sample"):
                                sample = replay_buffer.sample().to(device)
                            with timer("update"):
                                run_state["updates"] += 1
                                step = update if run_state["updates"] % policy_delay == 0 else critic_update
                                outs.append(step(sample))
                            if rb_cfg["prioritized"]:
                                replay_buffer.update_tensordict_priority(sample)
                        metrics.add_losses(_finite_mean(outs, run_state, loss_module, members))
                    with timer("sync"):
                        sync_weights(collector)
                    steady.mark(frames, timer)

                # Evaluation (complete deterministic episodes, separate env) and logging.
                evals = evaluate() if schedule.eval_due(frames, run_state["eval_frame"]) else None
                if logger.active and schedule.log_due(frames, evals is not None):
                    now = time.perf_counter()
                    shared = {f"time/{k}": v for k, v in timer.pop().items()}
                    if sample is not None:
                        shared.update({f"train/q{i}_mean": q for i, q in enumerate(q_means(loss_module, sample))})
                    shared["perf/fps"] = (frames - schedule.last_log[0]) / max(now - schedule.last_log[1], 1e-9)
                    shared["train/updates"] = run_state["updates"]
                    own = [{**e, **t} for e, t in zip(evals or [{}] * members.count, metrics.pop())]
                    logger.log(own, shared, step=frames)
                    schedule.last_log = (frames, now)
                pbar.update(batch.shape[-1])

                with timer("checkpoint"):
                    if _params_finite(loss_module):
                        checkpointer.save(frames)
                if stop.requested:
                    stop_reason = stop.signal_name
                    break
        # Final evaluation (unless the last one is current) and checkpoint.
        if schedule.eval_every and stop_reason == "done" and run_state["eval_frame"] < run_state["frames"]:
            logger.log(evaluate(), {}, step=run_state["frames"])
        ckpt = checkpointer.save(run_state["frames"], force=True) if _params_finite(loss_module) else None
    except LearnerIntact:
        # A worker or a logger failed, not the update: keep the learner's latest state, so that
        # `resume=` continues from here.
        failed = True
        if _params_finite(loss_module):
            checkpointer.save(run_state["frames"], force=True)
        raise
    except NonFiniteLoss as err:
        failed = True
        latest = checkpointer.rotation.latest() if checkpointer.rotation is not None else None
        raise NonFiniteLoss(
            f"non-finite loss {err}; stopped without saving; last good checkpoint: {latest or 'none'}"
        ) from None
    finally:
        pbar.close()
        shutdown(collector, failed=failed)
        if not eval_env.is_closed:
            eval_env.close()
        logger.close()

    return {
        "frames": run_state["frames"],
        "updates": run_state["updates"],
        "stopped_by": stop_reason,
        "last_eval_return": run_state["last_eval_return"],
        **steady.summary(),
        "checkpoint": str(ckpt or (checkpointer.rotation.latest() if checkpointer.rotation else "")),
        "run_dir": run_state["run_dir"],
    }


class NaNRewardsFrom:
    """The replay buffer with NaN rewards in every sample from frame ``at_frame`` on: the
    ``debug.nan_at_frame`` test of the non-finite-loss stop. Everything else is the buffer's."""

    def __init__(self, buffer, at_frame: int, run_state: dict) -> None:
        self.buffer, self.at_frame, self.run_state = buffer, at_frame, run_state

    def sample(self, *args, **kwargs):
        sample = self.buffer.sample(*args, **kwargs)
        if self.run_state["frames"] >= self.at_frame:
            sample["next", "reward"].fill_(float("nan"))
        return sample

    def __len__(self) -> int:
        return len(self.buffer)

    def __getattr__(self, name):
        return getattr(self.buffer, name)


def _finite_mean(outs: list, run_state: dict, loss_module, members: Members):
    """The mean loss output of a round of updates; :class:`NonFiniteLoss` naming the first
    non-finite update (and the population members with non-finite parameters)."""
    mean = sum(outs[1:], outs[0]) / len(outs)
    if all(torch.isfinite(mean[key]).all() for key in loss_terms(mean)):
        return mean
    frames, first = run_state["frames"], run_state["updates"] - len(outs) + 1
    where = first_non_finite(outs, frames, first_update=first)
    if members.count > 1:
        where += f" in population member(s) {nonfinite_members(loss_module, members.count)} (seed + index)"
    raise NonFiniteLoss(where)


def _params_finite(module: torch.nn.Module) -> bool:
    return bool(torch.stack([p.detach().isfinite().all() for p in module.parameters()]).all())


def first_non_finite(outs: list, frames: int, *, first_update: int) -> str:
    """The first update of a round whose loss terms are not finite: ``loss_x=nan at frame F (update U)``."""
    for i, out in enumerate(outs):
        for key in loss_terms(out):
            if not torch.isfinite(out[key]).all():
                return f"{key}={out[key].item()} at frame {frames} (update {first_update + i})"
    return f"a non-finite mean at frame {frames}"


def main(cfg) -> None:
    """The command line's body, given Hydra's composed config."""
    from hydra.core.hydra_config import HydraConfig

    from csac_recipe.runs import start_run

    # One line per error (TORCHRL_CSAC_DEBUG=1: the traceback too). start_run locks the run folder,
    # verifies the checkpoint to resume and validates the config before anything is written.
    with one_line_errors(), start_run(cfg, HydraConfig.get(), CONF_DIR) as run:
        summary = train(run.cfg, run_dir=run.dir, saved_cfg=run.saved_cfg, resume_path=run.resume_path,
                        choices=run.choices)
    last_return = summary["last_eval_return"]
    evaluated = "no evaluation yet" if last_return is None else f"eval return {last_return:.1f}"
    print(
        f"finished: {summary['frames']} frames, {summary['updates']} updates, {evaluated}, "
        f"stopped by {summary['stopped_by']}, checkpoint {summary['checkpoint']}"
    )
    # A stopped run is not a finished one: exit 130/143. A finished run returns normally: Hydra's
    # sweep launchers (joblib, submitit, Ray) take a SystemExit, even with status 0, for a job that
    # produced no result.
    status = stopped_status(summary["stopped_by"])
    if status:
        sys.exit(status)


def hydra_main():
    """``main`` under ``@hydra.main`` with the recipe's ``conf/`` (every Hydra override and flag)."""
    import hydra

    from csac_recipe.config import register as register_schema

    register_schema()  # conf/ composes from the schema's defaults
    return hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")(main)


def cli() -> None:
    """The ``csac-train`` console script: ``csac-train env=pendulum loss.beta=0.1``, ``-m`` sweeps,
    ``resume=``: what ``python recipes/train.py`` accepts."""
    command_line(hydra_main())
