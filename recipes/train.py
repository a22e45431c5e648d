"""Train CSAC (or the SAC / TD3 baselines) with TorchRL: ``python recipes/train.py``.

Defaults: CSAC on HalfCheetah-v4, 2x256 MLPs, Adam 3e-4 (critics 1e-3), batch 256, gamma 0.995,
1e6 replay, one update per env step after 5000 random frames. Everything is a Hydra override, e.g.

    python recipes/train.py loss=sac env=hopper seed=1
    python recipes/train.py env=pendulum total_frames=20000 collector.init_random_frames=1000
    python recipes/train.py resume=outputs/.../checkpoints
    python recipes/train.py -m loss.beta=0,0.01,0.1 seed=0,1,2
    python recipes/train.py loss=sac population=5      # seeds 0-4 in one process

The loop (explicit rather than TorchRL's SACTrainer; docs/recipe.md says why):

    for batch in collector:                       # env steps with the exploration policy
        replay_buffer.extend(batch)               # (population=K: each member's rows to its buffer)
        repeat utd_ratio * len(batch) times:      # after the random warm-up; one update steps all members
            loss = loss_module(replay_buffer.sample())
            sum(loss_*).backward(); optimizer.step(); target_critics.soft_update()
        push weights to the collector; evaluate, log, checkpoint every N frames
"""
from __future__ import annotations

import random
import sys
import time
from pathlib import Path

import hydra
import numpy as np
import torch
import tqdm
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from torchrl.checkpoint import StopOnSignal

from torchrl_csac.dynamics import make_frame_counter
from torchrl_csac.recipe.checkpoint import make_checkpointer, read_run_state
from torchrl_csac.recipe.collectors import CollectorWorkerError, make_collector, shutdown, sync_weights
from torchrl_csac.recipe.envs import make_env
from torchrl_csac.recipe.errors import RecipeError, command_line, one_line_errors, stopped_status
from torchrl_csac.recipe.loggers import PhaseTimer, TrainingMetrics, make_logger
from torchrl_csac.recipe.losses import (
    apply_learning_rates,
    compile_update,
    loss_terms,
    make_loss,
    make_optimizer,
    population_scale,
    q_means,
)
from torchrl_csac.recipe.models import evaluation_policy, make_actor_critic
from torchrl_csac.recipe.population import (
    MemberReplayBuffers,
    PopulationLogger,
    PopulationMetrics,
    evaluate_members,
    member_dirs,
    nonfinite_members,
    write_member_configs,
)
from torchrl_csac.recipe.replay import make_replay_buffer
from torchrl_csac.recipe.runs import start_run
from torchrl_csac.recipe.schema import register as register_schema

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
register_schema()  # conf/ composes from the schema's defaults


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


def train(cfg: dict, *, run_dir: str, saved_cfg: dict | None = None, resume_path=None, choices=None) -> dict:
    """Run the recipe on a validated config (``torchrl_csac.recipe.config.validate``); return a summary.

    ``resume_path``: a verified checkpoint to continue (``torchrl_csac.recipe.checkpoint.find_checkpoint``);
    ``choices``: the config-group choices, recorded in every checkpoint."""
    if cfg["threads"]:
        torch.set_num_threads(cfg["threads"])
    device = cfg["device"]
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    seed, members = cfg["seed"], cfg["population"]
    random.seed(seed), np.random.seed(seed), torch.manual_seed(seed)
    loss_cfg, col_cfg = cfg["loss"], cfg["collector"]

    # Counters and the run folder; a resumed run keeps the folder its logs are in.
    run_state = {"frames": 0, "updates": 0, "run_dir": str(run_dir), "eval_frame": 0, "last_eval_return": None}
    if resume_path is not None:
        run_state["run_dir"] = read_run_state(resume_path)["run_dir"]

    # Networks, loss, optimiser, buffer.
    # The friction shift reads one frame count shared by every collector env (workers included).
    shift = cfg["env"].get("shift") or {}
    frame_counter = make_frame_counter() if shift.get("at_frames") is not None else None
    eval_env = make_env(cfg["env"], num_envs=members, device="cpu", seed=seed + 1_000_003,
                        frame_counter=frame_counter, count_frames=False)
    actor, qvalue, exploration_policy = make_actor_critic(
        cfg["network"],
        eval_env,
        stochastic=loss_cfg["name"] != "td3",
        exploration_noise=loss_cfg.get("exploration_noise", 0.1),
        device=device,
        compiled=cfg["compile"]["enabled"],
        members=members,
        precision=cfg["precision"],
    )
    eval_policy = evaluation_policy(actor, cfg["eval"]["action"])
    loss_module, target_updater = make_loss(loss_cfg, actor, qvalue, eval_env.action_spec_unbatched,
                                            members=members)
    optimizer = make_optimizer(cfg["optim"], loss_module)
    updates_per_batch = max(1, round(cfg["collector"]["utd_ratio"] * cfg["collector"]["frames_per_batch"]))
    buffer_kwargs = {"run_dir": run_state["run_dir"], "device": device, "updates_per_phase": updates_per_batch,
                     "n_steps": loss_cfg["n_steps"], "gamma": loss_cfg["gamma"]}
    if members > 1:
        replay_buffer = MemberReplayBuffers(cfg["replay_buffer"], members, **buffer_kwargs)
    else:
        replay_buffer = make_replay_buffer(cfg["replay_buffer"], **buffer_kwargs)

    checkpointer = make_checkpointer(
        cfg["checkpoint"],
        directory=Path(run_dir) / "checkpoints",
        loss=loss_module,
        optimizer=optimizer,
        target_updater=target_updater,
        run_state=run_state,
        config=saved_cfg if saved_cfg is not None else cfg,
        replay_buffer=replay_buffer if cfg["checkpoint"]["include_replay_buffer"] else None,
        resume_path=resume_path,
        choices=choices,
    )
    if checkpointer.restore(map_location=device):
        apply_learning_rates(optimizer, cfg["optim"])  # the config wins over the saved rates
    frames = run_state["frames"]
    if frame_counter is not None:
        frame_counter.set(frames)
    # A resumed run's curves continue from its checkpoint: what was logged after it is dropped.
    resumed_at = frames if resume_path else None
    if members > 1:  # a logger per member folder, each with the member's own config
        dirs = member_dirs(run_state["run_dir"], seed, members)
        write_member_configs(saved_cfg if saved_cfg is not None else cfg, dirs, run_state["run_dir"])
        logger = PopulationLogger(cfg["logger"], dirs, seed=seed, resumed_at=resumed_at)
    else:
        logger = make_logger(cfg["logger"], run_dir=run_state["run_dir"], resumed_at=resumed_at)

    # Frame counts are per member: a population's collector steps K envs, K frames per step.
    warmup = col_cfg["init_random_frames"]
    collector = make_collector(
        dict(col_cfg, envs_per_worker=members, frames_per_batch=col_cfg["frames_per_batch"] * members)
        if members > 1 else col_cfg,
        cfg["env"],
        exploration_policy,
        total_frames=max(cfg["total_frames"] - frames, 1) * members,
        init_random_frames=max(warmup - frames, 0) * members,
        seed=seed + frames,
        device=device,
        frame_counter=frame_counter,
    )

    clip = cfg["optim"]["clip_grad_norm"]
    scale = population_scale(loss_module, members)
    update = make_update(loss_module, optimizer, target_updater, clip_grad_norm=clip, scale=scale)
    # TD3 updates its actor and targets every `policy_delay` critic updates.
    policy_delay = loss_cfg.get("policy_delay", 1)
    critic_update = make_update(loss_module, optimizer, target_updater, clip_grad_norm=clip, update_actor=False,
                                scale=scale)
    update, critic_update = (compile_update(fn, cfg["compile"], loss_module) for fn in (update, critic_update))

    timer, metrics = PhaseTimer(), TrainingMetrics()
    if members > 1:
        metrics = PopulationMetrics(members, per_member_outputs=scale == 1.0)
    pbar = tqdm.tqdm(
        total=cfg["total_frames"], initial=frames, unit="frames", disable=not cfg["progress_bar"],
        dynamic_ncols=True, file=sys.stderr,
    )
    nan_at = cfg["debug"]["nan_at_frame"]

    def learn(n_updates: int):
        """``n_updates`` gradient steps on replay samples; returns the mean loss output and the
        last sample (for the Q-value log)."""
        total, outs = None, []
        for _ in range(n_updates):
            with timer("sample"):
                sample = replay_buffer.sample().to(device)
                if nan_at is not None and frames >= nan_at:  # test hook
                    sample["next", "reward"].fill_(float("nan"))
            with timer("update"):
                run_state["updates"] += 1
                out = (update if run_state["updates"] % policy_delay == 0 else critic_update)(sample)
            if cfg["replay_buffer"]["prioritized"]:
                replay_buffer.update_tensordict_priority(sample)
            total = out if total is None else total + out
            outs.append(out)
        mean = total / n_updates
        if not all(torch.isfinite(mean[key]).all() for key in loss_terms(mean)):
            where = _first_non_finite(outs, frames, first_update=run_state["updates"] - n_updates + 1)
            if members > 1:
                where += f" in population member(s) {nonfinite_members(loss_module, members)} (seed + index)"
            raise NonFiniteLoss(where)
        return mean, sample

    def run_eval() -> list[dict]:
        """Each member's evaluation scalars (one dict for a single run)."""
        episodes, max_steps = cfg["eval"]["episodes"], cfg["env"]["max_episode_steps"]
        with timer("eval"):
            results = evaluate_members(eval_env, eval_policy, members=members, episodes=episodes, max_steps=max_steps)
        mean_return = sum(r["return"] for r in results) / len(results)
        run_state["eval_frame"], run_state["last_eval_return"] = frames, mean_return
        pbar.set_postfix(eval_return=f"{mean_return:.1f}", refresh=False)
        return [{f"eval/{k}": v for k, v in result.items()} for result in results]

    def log(member_scalars: list[dict], shared: dict) -> None:
        """Log each member's scalars with the shared ones (timings, speed) to its curves."""
        if members > 1:
            logger.log_metrics([{**shared, **mine} for mine in member_scalars], step=frames)
        else:
            logger.log_metrics({**shared, **member_scalars[0]}, step=frames)

    logged = (frames, time.perf_counter())  # (frames, time) at the last log point
    update_credit, sample = 0.0, None
    # (time, frames, CPU time, phase totals) after the first / last learning round
    train_start = train_end = None
    eval_every, log_every = cfg["eval"]["every_frames"], cfg["logger"]["every_frames"]
    stop_reason = "done"

    stop, failed = StopOnSignal(), False
    try:
        with stop:
            batches = iter(collector)
            while frames < cfg["total_frames"]:
                with timer("collect"):
                    batch = next(batches, None)
                if batch is None:
                    break
                # [T] for a single run, [K, T] (member, time) for a population.
                batch = batch.reshape(members, -1) if members > 1 else batch.reshape(-1)
                # The buffer keeps only what the loss reads: fewer keys make every sample and
                # every TensorDict op in the update cheaper.
                replay_buffer.extend(batch.select(*loss_module.in_keys))
                new_frames = batch.shape[-1]  # per member
                frames = run_state["frames"] = frames + new_frames
                metrics.add_episodes(batch)

                # Learning: utd_ratio updates per collected frame once past the warm-up, then the
                # new policy weights go to the collector (and its workers).
                if frames >= warmup and len(replay_buffer) >= cfg["replay_buffer"]["batch_size"]:
                    update_credit += col_cfg["utd_ratio"] * new_frames
                    n_updates = int(update_credit)
                    update_credit -= n_updates
                    if n_updates:
                        mean_out, sample = learn(n_updates)
                        metrics.add_losses(mean_out)
                    with timer("sync"):
                        sync_weights(collector)
                    train_end = (time.perf_counter(), frames, time.process_time(), dict(timer.cumulative))
                    train_start = train_start or train_end

                # Evaluation (complete deterministic episodes, separate env) and logging.
                evals = run_eval() if eval_every and frames - run_state["eval_frame"] >= eval_every else None
                if logger is not None and (evals or frames - logged[0] >= log_every):
                    now = time.perf_counter()
                    trained = metrics.pop()
                    trained = trained if members > 1 else [trained]
                    member_scalars = [{**e, **t} for e, t in zip(evals or [{}] * members, trained)]
                    shared = {f"time/{k}": v for k, v in timer.pop().items()}
                    if sample is not None:
                        shared.update({f"train/q{i}_mean": q for i, q in enumerate(q_means(loss_module, sample))})
                    shared["perf/fps"] = (frames - logged[0]) / max(now - logged[1], 1e-9)  # per member
                    shared["train/updates"] = run_state["updates"]
                    log(member_scalars, shared)
                    logged = (frames, now)
                pbar.update(new_frames)

                with timer("checkpoint"):
                    if _params_finite(loss_module):
                        checkpointer.save(frames)
                if stop.requested:
                    stop_reason = stop.signal_name
                    break
        # Final evaluation (unless the last one is current) and checkpoint.
        if eval_every and stop_reason == "done" and run_state["eval_frame"] < frames:
            final = run_eval()
            if logger is not None:
                log(final, {})
        ckpt = checkpointer.save(frames, force=True) if _params_finite(loss_module) else None
    except CollectorWorkerError:
        # The learner is intact: keep its latest state, so that `resume=` continues from here.
        failed = True
        if _params_finite(loss_module):
            checkpointer.save(frames, force=True)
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
        for env in (eval_env,):
            if not env.is_closed:
                env.close()
        if logger is not None:
            logger.close()

    measured = train_start is not None and train_end[1] > train_start[1]
    measured_frames = train_end[1] - train_start[1] if measured else 0
    return {
        "frames": frames,
        "updates": run_state["updates"],
        "stopped_by": stop_reason,
        "last_eval_return": run_state["last_eval_return"],
        "train_fps": measured_frames / (train_end[0] - train_start[0]) if measured else float("nan"),
        "train_fps_cpu": measured_frames / (train_end[2] - train_start[2]) if measured else float("nan"),
        # wall-clock ms per frame of each phase over the same steady-state window
        "train_phase_ms": {
            phase: 1e3 * (seconds - train_start[3].get(phase, 0.0)) / measured_frames
            for phase, seconds in train_end[3].items()
        } if measured else {},
        "checkpoint": str(ckpt or (checkpointer.rotation.latest() if checkpointer.rotation else "")),
        "run_dir": run_state["run_dir"],
    }


def _params_finite(module: torch.nn.Module) -> bool:
    return bool(torch.stack([p.detach().isfinite().all() for p in module.parameters()]).all())


def _first_non_finite(outs: list, frames: int, *, first_update: int) -> str:
    """The first update of a round whose loss terms are not finite: ``loss_x=nan at frame F (update U)``."""
    for i, out in enumerate(outs):
        for key in loss_terms(out):
            if not torch.isfinite(out[key]).all():
                return f"{key}={out[key].item()} at frame {frames} (update {first_update + i})"
    return f"a non-finite mean at frame {frames}"


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> None:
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


if __name__ == "__main__":
    command_line(main)
