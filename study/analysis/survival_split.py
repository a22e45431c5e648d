"""How much of a Hopper or Walker2d return is the bonus for staying up, and how far the policy
walked, read from the committed evaluation curves alone (no checkpoint, no replay).

    python study/analysis/survival_split.py RUN [RUN ...] [--last-k 3] [--group-by FIELD]

On these gymnasium tasks a step pays ``healthy_reward + forward_reward_weight * x_velocity -
ctrl_cost``, and with ``terminate_when_unhealthy`` every step of an episode, the last one too, is
paid the healthy reward. So an evaluation's mean return R and mean length L give the forward
reward up to the control cost: ``F = R - healthy_reward * L + C``, where
``0 <= C <= ctrl_cost_weight * L * max |a|^2`` because every action lies in the action box.
The distance walked is ``F * dt / forward_reward_weight``. The script prints both as intervals
(on Hopper and Walker2d the control cost is at most 0.003 and 0.006 per step, so the intervals are
narrow), per run and per algorithm, from the mean of the last ``--last-k`` evaluations.
Tasks with a contact cost (Ant, whose control cost is also too large for a useful bound) are
refused: ``study/analysis/reward_parts.py`` replays a checkpoint instead.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from omegaconf import OmegaConf

from csac_recipe.results import EVAL_TAG, discover_runs, final_returns

LENGTH_TAG = "eval/length"
_REWARD_FIELDS = ("_healthy_reward", "_forward_reward_weight", "_ctrl_cost_weight", "_terminate_when_unhealthy")


@dataclass(frozen=True)
class RewardTerms:
    """The constants of a gymnasium locomotion reward that the split needs."""

    healthy_reward: float
    forward_reward_weight: float
    ctrl_cost_per_step_max: float  # ctrl_cost_weight * max over the action box of |a|^2
    dt: float

    @classmethod
    def of(cls, env_name: str, **env_kwargs) -> RewardTerms:
        """The terms of ``gymnasium.make(env_name, **env_kwargs)`` (a run's ``env.kwargs``)."""
        env = gym.make(env_name, **env_kwargs).unwrapped
        try:
            missing = [name for name in _REWARD_FIELDS if getattr(env, name, None) is None]
            # A contact cost (Ant, Humanoid) is a term the split does not bound.
            unmodelled = getattr(env, "_contact_cost_weight", None) is not None
            if missing or unmodelled or not env._terminate_when_unhealthy:
                raise ValueError(f"{env_name}: the survival split needs a healthy reward paid every step and a "
                                 "small control cost (Hopper, Walker2d); use study/analysis/reward_parts.py instead")
            box = np.maximum(np.square(env.action_space.low), np.square(env.action_space.high))
            return cls(float(env._healthy_reward), float(env._forward_reward_weight),
                       float(env._ctrl_cost_weight * box.sum()), float(env.dt))
        finally:
            env.close()

    def split(self, episode_return: float, length: float) -> dict[str, float]:
        """The survival bonus, and the forward reward and distance (m) as [low, high] intervals."""
        survival = self.healthy_reward * length
        forward_low = episode_return - survival
        forward_high = forward_low + self.ctrl_cost_per_step_max * length
        metres = self.dt / self.forward_reward_weight
        return {"survival": survival, "forward_low": forward_low, "forward_high": forward_high,
                "distance_low": forward_low * metres, "distance_high": forward_high * metres}


def _interval(low: float, high: float, digits: int) -> str:
    return f"{low:.{digits}f}–{high:.{digits}f}"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run folders (a population's members are read as runs)")
    p.add_argument("--last-k", type=int, default=3, help="evaluations averaged per run (default: 3)")
    p.add_argument("--group-by", action="append", default=[], metavar="FIELD",
                   help="config fields added to the algorithm label, as in recipes/results.py")
    args = p.parse_args(argv)
    runs = discover_runs(args.runs, metric=EVAL_TAG, group_by=args.group_by, extra_tags=[LENGTH_TAG],
                         log=lambda _: None)
    runs = [run for run in runs if LENGTH_TAG in run.curves]
    if not runs:
        raise SystemExit(f"no run under {' '.join(args.runs)} logged both {EVAL_TAG} and {LENGTH_TAG}")
    cache = {}  # one env per task and env.kwargs (a run may have changed the reward's weights)

    def terms_of(run) -> RewardTerms:
        kwargs = dict(OmegaConf.load(Path(run.run_dir) / ".hydra" / "config.yaml").env.get("kwargs") or {})
        key = (run.env, tuple(sorted(kwargs.items())))
        if key not in cache:
            cache[key] = RewardTerms.of(run.env, **kwargs)
        return cache[key]

    returns = final_returns(runs, metric=EVAL_TAG, last_k=args.last_k)
    lengths = final_returns(runs, metric=LENGTH_TAG, last_k=args.last_k)
    groups = defaultdict(list)
    for run, ret, length in zip(runs, returns, lengths):
        groups[run.env, run.algorithm].append((run.seed, ret, length, terms_of(run).split(ret, length)))

    print("| env | algorithm | seeds | return | length | survival bonus | forward reward | distance (m) | "
          "distance per seed (m, low end) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    for (env, algorithm), rows in sorted(groups.items()):
        ret = np.array([r[1] for r in rows])
        mean = {key: float(np.mean([r[3][key] for r in rows])) for key in rows[0][3]}
        per_seed = ", ".join(f"{r[3]['distance_low']:.1f}" for r in sorted(rows))
        print(f"| {env} | {algorithm} | {len(rows)} | {ret.mean():.0f} ± {ret.std(ddof=1) if len(rows) > 1 else 0:.0f} "
              f"| {np.mean([r[2] for r in rows]):.0f} | {mean['survival']:.0f} "
              f"| {_interval(mean['forward_low'], mean['forward_high'], 0)} "
              f"| {_interval(mean['distance_low'], mean['distance_high'], 1)} | {per_seed} |")
    print(f"\nMeans of the last {args.last_k} deterministic evaluations per run, then over the runs (return: "
          "mean ± std over the runs). Survival bonus = healthy reward × length; forward reward = return − "
          "survival bonus + control cost, as [no control cost, largest control cost]; distance = forward "
          "reward × dt: the torso's x displacement per episode.")


if __name__ == "__main__":
    main()
