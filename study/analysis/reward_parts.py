"""Where a trained MuJoCo policy's return comes from: gymnasium's reward terms and the distance
walked, per member of each checkpoint, with the deterministic action (tanh of the mean).

    python study/analysis/reward_parts.py RUN/checkpoints [RUN/checkpoints ...] --episodes 5

On Ant-v4 a policy that stands still is paid about 1 per step for staying up (``reward_survive``)
and loses little to ``reward_ctrl``, so its return nears 1000 without walking; the distance and
``reward_forward`` columns tell such a policy from one that walks. Plays gymnasium's env directly
(the recipe's env has no observation transform, so the actor sees what it saw in training) to
read the reward terms from ``info``. Prints a markdown table, a line per run and member.
"""
from __future__ import annotations

import argparse
import statistics

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from csac_recipe.checkpoint import load_run
from csac_recipe.envs import env_id
from csac_recipe.evaluation import run_name


def play(policy, env_name: str, members: int, *, episodes: int, seed: int, max_steps: int) -> list[dict[str, float]]:
    """Each member's per-episode means: return, x distance, length and every ``reward_*`` term."""
    envs = [gym.make(env_name) for _ in range(members)]
    totals = [[] for _ in range(members)]
    for episode in range(episodes):
        obs = [env.reset(seed=seed + episode)[0] for env in envs]
        start = [env.unwrapped.data.qpos[0] for env in envs]
        sums = [{"return": 0.0, "length": 0} for _ in envs]
        live = [True] * members
        for _ in range(max_steps):
            td = TensorDict({"observation": torch.as_tensor(np.stack(obs), dtype=torch.float32)}, batch_size=[members])
            if members == 1:
                td = td[0]
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                actions = policy(td)["action"].reshape(members, -1).numpy()
            for k, env in enumerate(envs):
                if not live[k]:
                    continue
                obs[k], reward, terminated, truncated, info = env.step(actions[k])
                sums[k]["return"] += float(reward)
                sums[k]["length"] += 1
                for key, value in info.items():
                    if key.startswith("reward_"):
                        sums[k][key] = sums[k].get(key, 0.0) + float(value)
                live[k] = not (terminated or truncated)
            if not any(live):
                break
        for k, env in enumerate(envs):
            sums[k]["distance"] = float(env.unwrapped.data.qpos[0] - start[k])
            totals[k].append(sums[k])
    for env in envs:
        env.close()
    return [{key: statistics.fmean(ep[key] for ep in eps) for key in eps[0]} for eps in totals]


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+", help="checkpoints, or checkpoints/ folders (their newest)")
    p.add_argument("--episodes", type=int, default=5, help="episodes per member (default: 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default: 0)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for path in args.checkpoints:
        loss, cfg = load_run(path)
        members = int(cfg["population"])
        results = play(loss.actor_network, env_id(cfg["env"]), members, episodes=args.episodes, seed=args.seed,
                       max_steps=int(cfg["env"]["max_episode_steps"]))
        for k, result in enumerate(results):
            rows.append({"run": run_name(path), "seed": int(cfg["seed"]) + k, **result})
    terms = sorted({key for row in rows for key in row if key.startswith("reward_")})
    head = ["run", "seed", "return", "distance (m)", "length", *terms]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
    for row in rows:
        cells = [row["run"], str(row["seed"]), f"{row['return']:.0f}", f"{row['distance']:.2f}", f"{row['length']:.0f}"]
        print("| " + " | ".join(cells + [f"{row.get(t, float('nan')):.0f}" for t in terms]) + " |")
    print(f"\nMeans over {args.episodes} episodes per member (seeds {args.seed}–{args.seed + args.episodes - 1}), "
          "deterministic action (tanh of the mean); distance: the torso's x displacement over an episode.")


if __name__ == "__main__":
    main()
