"""Population training throughput: seed-updates per second of one batched update of K members
against a single run's update, with the fraction of this CPU's matmul bound each reaches.

    python benchmarks/bench_population.py                 # K = 1, 2, 5, 10; eager and compiled; 1 thread
    python benchmarks/bench_population.py --threads 1 2 --members 1 5
    python benchmarks/bench_population.py --threads 2 --members 1 2 --processes 2   # + 2 separate processes
    python benchmarks/bench_population.py --precision fp32 bf16 --members 1 5      # + bf16 matmuls

Each row builds the recipe's networks, loss, optimiser and update (``recipes/train.py``'s
``make_update``) for HalfCheetah-v4 (2x256 MLPs, batch 256 per member) and times the update on a
fixed ``[K, 256]`` batch: the median over ``--repeats`` blocks of ``--updates`` updates. ``single``
is the single run's update (TorchRL's ``SACLoss`` / our ``CSACLoss``, as ``population=1`` builds
it); ``K=n`` is ``population=n``'s. The ratio is seed-updates/s over the single run's, measured
in the same process one after the other. The matmul bound is the FLOP count of one update
(counted from the passes it makes, see ``_matmul_flops``) over the rate of one large matmul on the same threads:
the float32 rate, and for ``--precision bf16`` rows (``precision=bf16``: bf16 matmuls, float32 parameters and
loss arithmetic) also the bf16 rate, the bound those rows could reach.

``--processes N`` adds, per loss and mode, the alternative a population replaces: N separate
single-run processes of one thread each, updating at the same time on the same cores. Its
seed-updates/s is the sum of the N processes' rates; compare it with ``K=N`` on N threads.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "recipes"))


def _matmul_gflops(threads: int, dtype: torch.dtype = torch.float32, size: int = 1024) -> float:
    torch.set_num_threads(threads)
    if dtype != torch.float32:
        size = 256  # emulated bf16 (no native support) runs at ~1 GFLOP/s: keep the probe short
    a, b = torch.randn(size, size, dtype=dtype), torch.randn(size, size, dtype=dtype)
    for _ in range(3):
        a @ b
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(10):
            a @ b
        best = min(best, (time.perf_counter() - t) / 10)
    return 2 * size**3 / best / 1e9


def _recipe_config(loss_name: str, members: int, compiled: bool, precision: str = "fp32") -> dict:
    """The recipe's validated config for ``env=halfcheetah loss=<loss_name> population=<members>``,
    composed as the command line composes it (every default and interpolation resolved)."""
    from hydra import compose, initialize_config_dir
    from train import CONF_DIR

    from csac_recipe.config import register, validate

    register()  # conf/ composes from the schema's defaults
    overrides = [f"loss={loss_name}", f"population={members}", "env=halfcheetah", f"compile.enabled={compiled}",
                 f"precision={precision}"]
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return validate(compose("config", overrides=overrides))


def _build(loss_name: str, members: int, compiled: bool, precision: str = "fp32"):
    from tensordict import TensorDict
    from train import make_update

    from csac_recipe.envs import make_env
    from csac_recipe.losses import compile_update, make_loss, make_optimizer, population_scale
    from csac_recipe.models import make_actor_critic

    cfg = _recipe_config(loss_name, members, compiled, precision)
    net_cfg, optim_cfg, loss_cfg = cfg["network"], cfg["optim"], cfg["loss"]
    env = make_env(cfg["env"], num_envs=members)
    actor, qvalue, _ = make_actor_critic(net_cfg, env, compiled=compiled, members=members,
                                         precision=cfg["precision"])
    loss, target_updater = make_loss(loss_cfg, actor, qvalue, env.action_spec_unbatched, members=members)
    optimizer = make_optimizer(optim_cfg, loss)
    update = make_update(loss, optimizer, target_updater, scale=population_scale(loss, members))
    update = compile_update(update, cfg["compile"], loss)
    obs, act = env.observation_spec_unbatched["observation"].shape[-1], env.action_spec_unbatched.shape[-1]
    if not env.is_closed:
        env.close()
    shape = (members, 256) if members > 1 else (256,)
    batch = TensorDict({
        "observation": torch.randn(*shape, obs), "action": torch.rand(*shape, act) * 2 - 1,
        "next": {"observation": torch.randn(*shape, obs), "reward": torch.randn(*shape, 1),
                 "done": torch.zeros(*shape, 1, dtype=torch.bool),
                 "terminated": torch.zeros(*shape, 1, dtype=torch.bool)},
    }, shape)
    return update, batch.select(*loss.in_keys)


def _matmul_flops(loss_name: str, members: int, obs: int = 17, act: int = 6, hidden: int = 256,
                  batch: int = 256) -> int:
    """Matmul FLOPs of one update (2x256 MLPs, two critics), counted from the passes it makes:
    forward (F), and backward for the weights and inputs (2F) or the inputs only (F).

    * target: actor on s' (F), two target critics on (s', a') (2F);
    * critic loss: two critics on (s, a), forward and backward (2 x 3F);
    * actor loss: actor on s (3F), two critics on (s, a~) with their weights detached (2 x 2F);
    * CSAC adds the prior's no-grad pass over [s; s'] (2F of the actor).
    """
    actor = 2 * batch * (obs * hidden + hidden * hidden + hidden * 2 * act)
    critic = 2 * batch * ((obs + act) * hidden + hidden * hidden + hidden)
    total = 4 * actor + 12 * critic + (2 * actor if loss_name == "csac" else 0)
    return members * total


def bench(loss_name: str, members: int, compiled: bool, *, updates: int, repeats: int,
          precision: str = "fp32") -> tuple[float, int]:
    """Median seconds per update, and the update's matmul FLOPs."""
    torch.manual_seed(0)
    torch._dynamo.reset()  # every row's update shares one code object: compile each from scratch
    update, batch = _build(loss_name, members, compiled, precision)
    _warm_up(update, batch, compiled)
    return _median_seconds(update, batch, updates=updates, repeats=repeats), _matmul_flops(loss_name, members)


def _warm_up(update, batch, compiled: bool) -> None:
    for _ in range(10 if compiled else 3):  # compile, warm up
        update(batch)


def _median_seconds(update, batch, *, updates: int, repeats: int) -> float:
    """Median seconds per update over ``repeats`` blocks of ``updates`` updates."""
    blocks = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(updates):
            update(batch)
        blocks.append((time.perf_counter() - t) / updates)
    return statistics.median(blocks)


def _process_worker(loss_name: str, compiled: bool, updates: int, repeats: int, barrier, results) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    update, batch = _build(loss_name, 1, compiled)
    _warm_up(update, batch, compiled)
    barrier.wait()  # every process times the same stretch of wall-clock time
    results.put(_median_seconds(update, batch, updates=updates, repeats=repeats))


def bench_processes(loss_name: str, processes: int, compiled: bool, *, updates: int, repeats: int) -> list[float]:
    """Median seconds per update of each of ``processes`` single-run processes running at once."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # fresh interpreters, as separate runs would be
    barrier, results = ctx.Barrier(processes), ctx.Queue()
    workers = [ctx.Process(target=_process_worker, args=(loss_name, compiled, updates, repeats, barrier, results))
               for _ in range(processes)]
    for w in workers:
        w.start()
    seconds = [results.get() for _ in workers]
    for w in workers:
        w.join()
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loss", nargs="+", default=["sac", "csac"])
    parser.add_argument("--members", nargs="+", type=int, default=[1, 2, 5, 10])
    parser.add_argument("--threads", nargs="+", type=int, default=[1])
    parser.add_argument("--modes", nargs="+", default=["eager", "compiled"])
    parser.add_argument("--precision", nargs="+", default=["fp32"], choices=["fp32", "bf16"])
    parser.add_argument("--updates", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--processes", type=int, default=0,
                        help="also time this many separate single-run processes of one thread each")
    args = parser.parse_args()
    from torchrl_csac.modules import native_bf16

    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads available; "
          f"median of {args.repeats} blocks of {args.updates} updates; batch 256 per member; "
          f"native bf16 matmuls: {'yes' if native_bf16('cpu') else 'no'}")
    print("| loss | precision | mode | threads | K | ms / update | seed-updates/s | vs single fp32 | "
          "bound (fp32 rate) | bound (bf16 rate) |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for threads in args.threads:
        rates = {"fp32": _matmul_gflops(threads)}
        if "bf16" in args.precision:
            rates["bf16"] = _matmul_gflops(threads, torch.bfloat16)
        for loss_name in args.loss:
            for mode in args.modes:
                single = None
                for precision in args.precision:
                    for members in args.members:
                        seconds, flops = bench(loss_name, members, mode == "compiled", updates=args.updates,
                                               repeats=args.repeats, precision=precision)
                        rate = members / seconds
                        single = rate if members == 1 and precision == "fp32" else single
                        achieved = flops / seconds / 1e9
                        bf16_bound = f"{achieved / rates['bf16']:.1%}" if precision == "bf16" else "-"
                        label = "single" if members == 1 else f"K={members}"
                        ratio = f"{rate / single:.2f}x" if single else "-"
                        print(f"| {loss_name} | {precision} | {mode} | {threads} | {label} | {seconds * 1e3:.2f} | "
                              f"{rate:.0f} | {ratio} | {achieved / rates['fp32']:.0%} | {bf16_bound} |", flush=True)
                if args.processes and threads == args.threads[-1]:
                    per_process = bench_processes(loss_name, args.processes, mode == "compiled",
                                                  updates=args.updates, repeats=args.repeats)
                    rate = sum(1 / s for s in per_process)
                    ratio = f"{rate / single:.2f}x" if single else "-"
                    ms = statistics.median(per_process) * 1e3
                    print(f"| {loss_name} | fp32 | {mode} | 1 each | {args.processes} processes | "
                          f"{ms:.2f} (median) | {rate:.0f} | {ratio} | - | - |", flush=True)
        print(f"(matmul rate on {threads} thread(s): " + ", ".join(f"{k} {v:.1f} GFLOP/s" for k, v in rates.items())
              + ")")


if __name__ == "__main__":
    main()
