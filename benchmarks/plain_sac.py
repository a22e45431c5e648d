"""A plain-PyTorch SAC loop in one file, CleanRL style: the reference for benchmarks/bench_recipe.py.

No TensorDict, no TorchRL: gymnasium env, NumPy replay arrays, two separate critic MLPs, a
tanh-Gaussian actor, auto-tuned temperature. Same sizes and schedule as the recipe's defaults:
2x256 ReLU MLPs, Adam 3e-4, batch 256, gamma 0.99, tau 0.005, one critic + one actor + one
temperature update per env step after the random warm-up.

    python benchmarks/plain_sac.py --env HalfCheetah-v4 --frames 3000 --warmup 1000

With ``--eval-every N --out DIR`` it is also the sample-efficiency control for the recipe: every
N frames, ``--eval-episodes`` deterministic episodes (tanh of the mean) on a separate env seeded
``seed + 1_000_003`` as the recipe's, written to ``DIR/curves.csv`` in the layout of
``recipes/results.py`` (tag ``eval/return``, algorithm ``plain_sac``):

    python benchmarks/plain_sac.py --env HalfCheetah-v4 --frames 100000 --warmup 5000 \
        --eval-every 5000 --seed 0 --out runs/plain/halfcheetah_seed0
"""
from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


def mlp(inp: int, out: int, hidden: int = 256) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(inp, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, out)
    )


class Actor(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, low: np.ndarray, high: np.ndarray):
        super().__init__()
        self.net = mlp(obs_dim, 2 * act_dim)
        self.register_buffer("scale", torch.as_tensor((high - low) / 2, dtype=torch.float32))
        self.register_buffer("bias", torch.as_tensor((high + low) / 2, dtype=torch.float32))

    def forward(self, obs):
        mean, log_std = self.net(obs).chunk(2, -1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1)
        return mean, log_std

    def sample(self, obs):
        mean, log_std = self(obs)
        std = log_std.exp()
        u = mean + std * torch.randn_like(mean)
        y = torch.tanh(u)
        log_prob = (-0.5 * ((u - mean) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob = log_prob - torch.log(self.scale * (1 - y.pow(2)) + 1e-6).sum(-1)
        return y * self.scale + self.bias, log_prob

    def act(self, obs):
        mean, _ = self(obs)
        return torch.tanh(mean) * self.scale + self.bias


class SAC:
    def __init__(self, obs_dim, act_dim, low, high, lr=3e-4, gamma=0.99, tau=0.005):
        self.actor = Actor(obs_dim, act_dim, low, high)
        self.q1, self.q2 = mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
        self.q1_t, self.q2_t = mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
        self.q1_t.load_state_dict(self.q1.state_dict())
        self.q2_t.load_state_dict(self.q2.state_dict())
        self.q_opt = torch.optim.Adam([*self.q1.parameters(), *self.q2.parameters()], lr=lr)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.log_alpha = torch.zeros((), requires_grad=True)
        self.a_opt = torch.optim.Adam([self.log_alpha], lr=lr)
        self.target_entropy = -float(act_dim)
        self.gamma, self.tau = gamma, tau
        self.targets = [*self.q1_t.parameters(), *self.q2_t.parameters()]
        self.onlines = [*self.q1.parameters(), *self.q2.parameters()]

    def update(self, obs, act, rew, next_obs, term):
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            next_act, next_logp = self.actor.sample(next_obs)
            x = torch.cat([next_obs, next_act], -1)
            next_q = torch.min(self.q1_t(x), self.q2_t(x)).squeeze(-1) - alpha * next_logp
            target = rew + self.gamma * (1 - term) * next_q
        x = torch.cat([obs, act], -1)
        q_loss = F.mse_loss(self.q1(x).squeeze(-1), target) + F.mse_loss(self.q2(x).squeeze(-1), target)
        self.q_opt.zero_grad(set_to_none=True)
        q_loss.backward()
        self.q_opt.step()

        new_act, logp = self.actor.sample(obs)
        x = torch.cat([obs, new_act], -1)
        pi_loss = (alpha * logp - torch.min(self.q1(x), self.q2(x)).squeeze(-1)).mean()
        self.pi_opt.zero_grad(set_to_none=True)
        pi_loss.backward()
        self.pi_opt.step()

        a_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        self.a_opt.zero_grad(set_to_none=True)
        a_loss.backward()
        self.a_opt.step()

        with torch.no_grad():
            torch._foreach_lerp_(self.targets, self.onlines, self.tau)
        return q_loss.detach(), pi_loss.detach()


def evaluate(agent: SAC, env: gym.Env, episodes: int) -> float:
    """Mean return of ``episodes`` complete episodes with the deterministic action."""
    returns = []
    for _ in range(episodes):
        obs, _ = env.reset()
        done, total = False, 0.0
        while not done:
            with torch.no_grad():
                action = agent.actor.act(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def _write_curve(out: str, env_id: str, seed: int, points: list[tuple[int, float]]) -> None:
    from pathlib import Path

    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    with open(path / "curves.csv", "w") as f:
        f.write("env,algorithm,seed,run_dir,tag,step,value\n")
        for step, value in points:
            f.write(f"{env_id},plain_sac,{seed},{out},eval/return,{step},{value}\n")


def run(env_id="HalfCheetah-v4", frames=3000, warmup=1000, seed=0, threads=1, compile=False,
        buffer_size=1_000_000, batch_size=256, eval_every=0, eval_episodes=5, out=None) -> dict:
    """Train for ``frames`` env steps; return the env steps per second after the warm-up (and,
    with ``eval_every``, the evaluation curve, also written to ``out/curves.csv``)."""
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = gym.make(env_id)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    low, high = env.action_space.low, env.action_space.high
    agent = SAC(obs_dim, act_dim, low, high)
    update = torch.compile(agent.update) if compile else agent.update
    eval_env = gym.make(env_id) if eval_every else None
    if eval_env is not None:
        eval_env.reset(seed=seed + 1_000_003)
    curve: list[tuple[int, float]] = []
    size = min(buffer_size, frames)
    buf_obs = np.zeros((size, obs_dim), np.float32)
    buf_next = np.zeros((size, obs_dim), np.float32)
    buf_act = np.zeros((size, act_dim), np.float32)
    buf_rew = np.zeros(size, np.float32)
    buf_term = np.zeros(size, np.float32)
    obs, _ = env.reset(seed=seed)
    start, update_seconds = None, 0.0
    for step in range(frames):
        if step < warmup:
            action = env.action_space.sample()
        else:
            with torch.no_grad():
                action = agent.actor.sample(torch.as_tensor(obs, dtype=torch.float32)[None])[0][0].numpy()
        next_obs, reward, terminated, truncated, _ = env.step(action)
        i = step % size
        buf_obs[i], buf_act[i], buf_rew[i], buf_next[i], buf_term[i] = obs, action, reward, next_obs, terminated
        obs = next_obs
        if terminated or truncated:  # a time limit is a truncation: bootstrapped through
            obs, _ = env.reset()
        if step >= warmup:
            if start is None:
                start, cpu_start = time.perf_counter(), time.process_time()
            idx = rng.integers(0, min(step + 1, size), batch_size)
            batch = (
                torch.from_numpy(buf_obs[idx]), torch.from_numpy(buf_act[idx]), torch.from_numpy(buf_rew[idx]),
                torch.from_numpy(buf_next[idx]), torch.from_numpy(buf_term[idx]),
            )
            update_start = time.perf_counter()
            update(*batch)
            update_seconds += time.perf_counter() - update_start
        if eval_every and (step + 1) % eval_every == 0:
            curve.append((step + 1, evaluate(agent, eval_env, eval_episodes)))
            if out:
                _write_curve(out, env_id, seed, curve)
            print(f"frames {step + 1}: eval return {curve[-1][1]:.1f}", flush=True)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    env.close()
    n = frames - warmup
    result = {"frames": n, "seconds": elapsed, "fps": n / elapsed, "fps_cpu": n / cpu,
              "update_ms": 1e3 * update_seconds / n}
    if curve:
        result["eval_return"] = curve[-1][1]
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HalfCheetah-v4")
    parser.add_argument("--frames", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--compile", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=0, help="frames between evaluations (0: none)")
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--out", default=None, help="folder for curves.csv")
    args = parser.parse_args()
    print(run(args.env, args.frames, args.warmup, seed=args.seed, threads=args.threads, compile=args.compile,
              eval_every=args.eval_every, eval_episodes=args.eval_episodes, out=args.out))
