"""Evaluate trained checkpoints again, with a chosen deterministic action.

The recipe evaluates while it trains, with ``eval.action``. This module replays that evaluation
on saved checkpoints, so that evaluation-only choices (``mean`` against ``mode``) are compared on
the very same policies, on the same evaluation episodes, without training anything twice.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from csac_recipe.errors import StartupError

ACTIONS = ("mean", "mode")


def run_name(path: str | Path) -> str:
    """The run folder's name: ``RUN`` of ``RUN/checkpoints[/checkpoint-N]``."""
    path = Path(path).resolve()
    parts = [part for part in path.parts if part != "checkpoints" and not part.startswith("checkpoint-")]
    return parts[-1] if parts else str(path)


def checkpoint_frames(path: str | Path) -> int:
    """The env frames a checkpoint was saved at."""
    from csac_recipe.checkpoint import read_run_state

    return int(read_run_state(path)["frames"])


def evaluate_checkpoint(
    path: str | Path, *, actions: Sequence[str] = ACTIONS, episodes: int = 10, seed: int = 0
) -> list[dict[str, Any]]:
    """Evaluate every member of the run saved at ``path`` with each of ``actions``.

    Each action is played on a fresh evaluation env seeded with ``seed``, so the actions of one
    member meet the same initial states: the comparison is paired. Returns one row per member
    and action: ``env``, ``loss``, ``seed`` (the member's training seed), ``frames``, ``action``,
    ``return`` (mean of ``episodes`` episodes), ``return_std`` and ``length``.
    """
    from csac_recipe.checkpoint import load_run
    from csac_recipe.envs import env_id, make_env
    from csac_recipe.models import evaluation_policy
    from csac_recipe.population import evaluate_members

    for action in actions:
        if action not in ACTIONS:
            raise StartupError(f"action={action!r}: allowed are {', '.join(ACTIONS)}")
    loss, cfg = load_run(path)
    if "mode" in actions and cfg["loss"]["name"] not in ("csac", "sac"):
        raise StartupError(f"action=mode: the run at {path} has loss={cfg['loss']['name']}; "
                           "the mode is a TanhNormal policy's (csac or sac)")
    if (cfg["env"].get("shift") or {}).get("at_frames") is not None:
        raise StartupError(f"the run at {path} has a friction shift (env.shift); evaluate it in training instead")
    members, frames = int(cfg["population"]), checkpoint_frames(path)
    max_steps = int(cfg["env"]["max_episode_steps"])
    rows = []
    for action in actions:
        policy = evaluation_policy(loss.actor_network, action)
        env = make_env(cfg["env"], num_envs=members, seed=seed)
        try:
            results = evaluate_members(env, policy, members=members, episodes=episodes, max_steps=max_steps)
        finally:
            if not env.is_closed:
                env.close()
        for member, result in enumerate(results):
            rows.append({
                "env": env_id(cfg["env"]),
                "loss": cfg["loss"]["name"],
                "seed": int(cfg["seed"]) + member,
                "frames": frames,
                "action": action,
                "return": result["return"],
                "return_std": result["return_std"],
                "length": result["length"],
            })
    return rows


def paired_summary(rows: Iterable[dict[str, Any]]) -> str:
    """A markdown table, a line per (run, env, frames): each action's mean ± std return over
    members, and the members' mean paired ``mode`` − ``mean`` difference, with how many members
    scored higher with the mode."""
    import statistics

    table: dict[tuple, dict[str, dict[int, float]]] = {}
    for row in rows:
        key = (row["run"], row["env"], row["frames"])
        table.setdefault(key, {}).setdefault(row["action"], {})[row["seed"]] = row["return"]

    def mean_std(values: list[float]) -> str:
        std = statistics.stdev(values) if len(values) > 1 else 0.0
        return f"{statistics.fmean(values):.0f} ± {std:.0f}"

    lines = ["| run | env | frames | members | " + " | ".join(f"`{a}`" for a in ACTIONS)
             + " | mode − mean (members where higher) |",
             "|---|---|---:|---:|" + "---:|" * len(ACTIONS) + "---:|"]
    for (name, env, frames), by_action in sorted(table.items()):
        cells = [mean_std(list(by_action[a].values())) if a in by_action else "–" for a in ACTIONS]
        diff = "–"
        if "mean" in by_action and "mode" in by_action:
            seeds = sorted(set(by_action["mean"]) & set(by_action["mode"]))
            deltas = [by_action["mode"][s] - by_action["mean"][s] for s in seeds]
            diff = f"{statistics.fmean(deltas):+.0f} ({sum(d > 0 for d in deltas)}/{len(deltas)})"
        lines.append(f"| {name} | {env} | {frames} | {len(next(iter(by_action.values())))} | "
                     + " | ".join(cells) + f" | {diff} |")
    return "\n".join(lines)
