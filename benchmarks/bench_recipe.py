"""End-to-end env steps per second: recipe SAC / CSAC (eager, compiled) vs a plain-PyTorch loop.

Every row is one fresh subprocess on the same machine, run one after the other in one
invocation, with the same thread count (default 1), one update per env step, batch 256, 2x256
MLPs, HalfCheetah-v4. Rows:

* ``plain``: ``benchmarks/plain_sac.py`` (CleanRL style: gymnasium + NumPy buffer + nn.Modules);
* ``recipe``: ``recipes/train.py``'s ``train()`` (TorchRL env/collector/buffer, our loop) with
  ``loss=sac`` (TorchRL's ``SACLoss``) and ``loss=csac``; logging, eval and checkpoints off;
* ``recipe-async``: the same with ``collector=multi_async collector.num_workers=1``: one worker
  process steps the env while the learner updates (two processes, so two cores in use; compare
  frames per CPU-second too);
* ``sactrainer``: TorchRL's own config-based ``SACTrainer`` (ConfigStore entries, as in
  ``sota-implementations/sac_trainer``) on the same sizes, ``loss@loss=sac`` and ``csac``;
* ``--bf16`` adds ``recipe:<loss>:<mode>:bf16`` rows, the recipe with ``precision=bf16`` (bf16
  matmuls, float32 parameters and loss arithmetic), measured over ``--bf16-frames`` frames in
  batches of ``--bf16-batch`` (where bf16 is emulated, an update takes most of a second).

Speeds are measured after the random warm-up (steady state). ``frames/CPU-s`` counts the CPU time
of every process of a row (a recipe-async worker's over its whole run, per frame). The ``update``
and ``sample`` columns split each row's wall time per frame by phase (the recipe's own phase
timers; the plain loop times its update calls). The "bound" column is the rate
one update per step would reach if the update ran at the measured dense-matmul rate of this CPU
(FLOPs of one SAC update counted with ``torch.utils.flop_counter.FlopCounterMode``).

    python benchmarks/bench_recipe.py                # the committed benchmarks/bench_recipe.txt
    python benchmarks/bench_recipe.py --frames 1000 --no-compile   # a quick look
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "recipes"), str(ROOT / "benchmarks")]


def _recipe(loss: str, compiled: bool, frames: int, warmup: int, batch: int, threads: int, env: str,
            collector: tuple[str, ...] = (), precision: str = "fp32") -> dict:
    from hydra import compose, initialize_config_dir
    from train import train

    from csac_recipe.config import register, validate

    register()
    task, version = env.rsplit("-", 1)
    overrides = [
        f"loss={loss}", f"env.task={task}", f"env.version={version}",
        f"total_frames={warmup + batch + frames}", f"collector.init_random_frames={warmup}",
        f"collector.frames_per_batch={batch}", f"replay_buffer.size={warmup + batch + frames}",
        "logger=none", "eval=none", "checkpoint.every_frames=0", "progress_bar=false",
        f"threads={threads}", f"compile.enabled={str(compiled).lower()}", f"precision={precision}", *collector,
    ]
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = validate(compose("config", overrides=overrides))
    children_before = _children_cpu_seconds()
    with tempfile.TemporaryDirectory() as run_dir:
        summary = train(cfg, run_dir=run_dir)
    phases = summary["train_phase_ms"]
    # Worker processes (recipe-async): their CPU time, known once they are joined, per collected
    # frame over the whole run, added to the learner's CPU time per frame.
    worker_cpu_per_frame = (_children_cpu_seconds() - children_before) / summary["frames"]
    fps_cpu = 1.0 / (1.0 / summary["train_fps_cpu"] + worker_cpu_per_frame)
    return {"fps": summary["train_fps"], "fps_cpu": fps_cpu, "updates": summary["updates"],
            "update_ms": phases.get("update", float("nan")), "sample_ms": phases.get("sample", float("nan"))}


def _children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _plain(compiled: bool, frames: int, warmup: int, threads: int, env: str) -> dict:
    import plain_sac

    # plain_sac times from its first update on; give it the same measured frames.
    out = plain_sac.run(env, frames=warmup + frames, warmup=warmup, threads=threads, compile=compiled)
    return {"fps": out["fps"], "fps_cpu": out["fps_cpu"], "updates": frames, "update_ms": out["update_ms"],
            "sample_ms": float("nan")}


def _sactrainer(loss: str, frames: int, warmup: int, batch: int, threads: int, env: str) -> dict:
    """TorchRL's SACTrainer from its ConfigStore (our tests/configs trainer yaml, resized)."""
    import gymnasium as gym
    import torch
    from hydra import compose, initialize_config_dir
    from torchrl.trainers.algorithms.configs import instantiate_trainer

    import csac_recipe.trainer_configs  # noqa: F401

    torch.set_num_threads(threads)
    probe = gym.make(env)
    obs, act = probe.observation_space.shape[0], probe.action_space.shape[0]
    probe.close()
    total = warmup + frames
    overrides = [
        f"loss={loss}",
        f"networks.policy_network.in_features={obs}", f"networks.policy_network.out_features={2 * act}",
        "networks.policy_network.num_cells=[256,256]", f"networks.qvalue_network.in_features={obs + act}",
        "networks.qvalue_network.num_cells=[256,256]", f"training_env.create_env_fn.base_env.env_name={env}",
        "transform0.max_steps=1000", f"collector.total_frames={total}", f"collector.frames_per_batch={batch}",
        f"collector.init_random_frames={warmup}", f"replay_buffer.storage.max_size={total}",
        "replay_buffer.batch_size=256", f"trainer.optim_steps_per_batch={batch}",
    ]
    if loss == "csac":
        overrides += ["loss.beta=0.01", "loss.prior_update=soft"]
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        with initialize_config_dir(str(ROOT / "tests" / "configs"), version_base="1.3"):
            cfg = compose("torchrl_sac_trainer", overrides=overrides)
        trainer = instantiate_trainer(cfg)
        stamps = []
        trainer.register_op("post_steps", lambda: stamps.append((time.perf_counter(), time.process_time())))
        try:
            trainer.train()
        finally:
            trainer.collector.shutdown()
    # One stamp per collected batch; the warm-up batches run no updates. Time the batches
    # after the first learning one, like the recipe rows.
    learn = stamps[warmup // batch:]
    if len(learn) < 2:
        return {"fps": float("nan"), "fps_cpu": float("nan"), "updates": 0}
    n = (len(learn) - 1) * batch
    return {"fps": n / (learn[-1][0] - learn[0][0]), "fps_cpu": n / (learn[-1][1] - learn[0][1]),
            "updates": (len(stamps) - warmup // batch) * batch}


def _one(args) -> None:
    kind, loss, mode, *precision = args.one.split(":")
    compiled = mode == "compiled"
    if kind == "plain":
        out = _plain(compiled, args.frames, args.warmup, args.threads, args.env)
    elif kind in ("recipe", "recipe-async"):
        # recipe-async: one MultiAsyncCollector worker process steps the env while the learner
        # updates (a second core; each process keeps the same torch thread count).
        collector = ("collector=multi_async", "collector.num_workers=1") if kind == "recipe-async" else ()
        out = _recipe(loss, compiled, args.frames, args.warmup, args.batch, args.threads, args.env, collector,
                      *precision)
    else:
        out = _sactrainer(loss, args.frames, args.warmup, args.batch, args.threads, args.env)
    print("RESULT " + json.dumps(out))


def matmul_rate(dtype, n: int = 2000) -> float:
    """GFLOP/s of 256-sized dense matmuls in ``dtype``."""
    import torch

    a, b = torch.randn(256, 256, dtype=dtype), torch.randn(256, 256, dtype=dtype)
    for _ in range(5):
        a @ b
    start = time.perf_counter()
    for _ in range(n):
        a @ b
    return 2 * 256**3 * n / (time.perf_counter() - start) / 1e9


def matmul_bound(env: str, threads: int) -> tuple[float, float, float]:
    """(GFLOP/s of 256-sized dense matmuls, FLOPs of one plain SAC update, updates/s bound)."""
    import gymnasium as gym
    import plain_sac
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    torch.set_num_threads(threads)
    probe = gym.make(env)
    obs, act = probe.observation_space.shape[0], probe.action_space.shape[0]
    agent = plain_sac.SAC(obs, act, probe.action_space.low, probe.action_space.high)
    probe.close()
    batch = [torch.randn(256, obs), torch.rand(256, act) * 2 - 1, torch.randn(256), torch.randn(256, obs),
             torch.zeros(256)]
    with FlopCounterMode(display=False) as counter:
        agent.update(*batch)
    flops = counter.get_total_flops()
    rate = matmul_rate(torch.float32) * 1e9
    return rate / 1e9, flops, rate / flops


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HalfCheetah-v4")
    parser.add_argument("--frames", type=int, default=1500, help="measured frames per row (after warm-up)")
    parser.add_argument("--warmup", type=int, default=1000, help="random warm-up frames")
    parser.add_argument("--batch", type=int, default=500, help="collector frames_per_batch (recipe, SACTrainer)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--no-compile", action="store_true", help="skip the torch.compile rows")
    parser.add_argument("--no-trainer", action="store_true", help="skip the SACTrainer rows")
    parser.add_argument("--no-async", action="store_true", help="skip the async-collector recipe rows")
    parser.add_argument("--repeats", type=int, default=2, help="rounds over all rows (best is reported)")
    parser.add_argument("--bf16", action="store_true", help="add the precision=bf16 recipe rows")
    parser.add_argument("--bf16-frames", type=int, default=100, help="measured frames of a bf16 row")
    parser.add_argument("--bf16-batch", type=int, default=50, help="collector frames_per_batch of a bf16 row")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        return _one(args)

    rows = ["plain:sac:eager", "recipe:sac:eager", "recipe:csac:eager"]
    if not args.no_async:
        rows += ["recipe-async:sac:eager", "recipe-async:csac:eager"]
    if not args.no_trainer:
        rows += ["sactrainer:sac:eager", "sactrainer:csac:eager"]
    if not args.no_compile:
        rows += ["plain:sac:compiled", "recipe:sac:compiled", "recipe:csac:compiled"]
    if args.bf16:
        rows += [f"recipe:{loss}:{mode}:bf16" for mode in ("eager", "compiled")[:1 if args.no_compile else 2]
                 for loss in ("sac", "csac")]
    import torch

    from torchrl_csac.modules import native_bf16

    gflops, flops, bound = matmul_bound(args.env, args.threads)
    print(f"# bench_recipe: {args.env}, {args.frames} measured frames after {args.warmup} random ones, "
          f"1 update/frame, batch 256, 2x256 MLPs, {args.threads} thread(s)")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load average at start {os.getloadavg()[0]:.1f}")
    print(f"# matmul 256x256x256: {gflops:.1f} GFLOP/s; one SAC update = {flops / 1e6:.1f} MFLOP "
          f"-> bound {bound:.0f} updates/s")
    if args.bf16:
        bf16_gflops = matmul_rate(torch.bfloat16, n=20)
        print(f"# bf16 matmul 256x256x256: {bf16_gflops:.1f} GFLOP/s (native bf16: "
              f"{'yes' if native_bf16('cpu') else 'no, emulated'}) -> bound {bf16_gflops * 1e9 / flops:.0f} updates/s")
    results: dict[str, dict] = {}
    for _ in range(args.repeats):  # interleaved rounds: drift in machine load hits every row
        for row in rows:
            frames, batch = (args.bf16_frames, args.bf16_batch) if row.endswith(":bf16") else (args.frames, args.batch)
            cmd = [sys.executable, __file__, "--one", row, "--env", args.env, "--frames", str(frames),
                   "--warmup", str(args.warmup), "--batch", str(batch), "--threads", str(args.threads)]
            start = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tempfile.gettempdir())
            wall = time.perf_counter() - start
            lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
            if proc.returncode or not lines:
                err = proc.stderr.strip().splitlines()
                print(f"{row:24s} FAILED: {err[-1] if err else proc.returncode}")
                continue
            res = json.loads(lines[-1][7:])
            entry = results.setdefault(row, {"rounds": [], "wall": 0.0})
            entry["rounds"].append(res)
            entry["wall"] = max(entry["wall"], wall)
    for entry in results.values():
        rounds = entry["rounds"]
        entry["all"] = [r["fps"] for r in rounds]
        entry["fps"], entry["fps_cpu"] = max(entry["all"]), max(r["fps_cpu"] for r in rounds)
        best = max(rounds, key=lambda r: r["fps"])  # the phases of the reported round
        entry["update_ms"] = best.get("update_ms", float("nan"))
        entry["sample_ms"] = best.get("sample_ms", float("nan"))
    print(f"# load average at end {os.getloadavg()[0]:.1f} (2.0 = both cores busy before this benchmark)")
    base = results.get("plain:sac:eager", {}).get("fps")
    base_c = results.get("plain:sac:compiled", {}).get("fps")
    cbase = results.get("plain:sac:eager", {}).get("fps_cpu")
    print(f"{'row':24s} {'frames/s':>9s} {'vs plain eager':>15s} {'vs plain same mode':>19s} {'of bound':>9s} "
          f"{'process s':>10s} {'frames/CPU-s':>12s} {'CPU vs plain':>12s} {'ms/frame':>9s} {'update':>7s} "
          f"{'sample':>7s} {'rest':>6s}  all rounds (wall)")
    for row, res in results.items():
        same = base_c if row.endswith("compiled") else base
        # the plain loop's sampling (NaN: not timed apart) is part of its rest
        rest = 1e3 / res["fps"] - res["update_ms"] - (0.0 if math.isnan(res["sample_ms"]) else res["sample_ms"])
        print(f"{row:24s} {res['fps']:9.1f} {res['fps'] / base if base else float('nan'):14.2f}x "
              f"{res['fps'] / same if same else float('nan'):18.2f}x {res['fps'] / bound:8.1%} {res['wall']:10.1f} "
              f"{res['fps_cpu']:12.1f} {res['fps_cpu'] / cbase if cbase else float('nan'):11.2f}x "
              f"{1e3 / res['fps']:9.2f} {res['update_ms']:7.2f} {res['sample_ms']:7.2f} "
              f"{rest:6.2f}  "
              + " ".join(f"{v:.1f}" for v in res["all"]))
    print("# ms/frame = 1000 / frames/s; update = wall ms per frame inside the update (loss forward, backward,\n"
          "# optimizer and target steps), sample = replay sampling (plain: NumPy indexing, inside rest),\n"
          "# rest = everything else (env step, policy inference, collector, replay writes)")


if __name__ == "__main__":
    main()
