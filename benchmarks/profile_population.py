"""Where a population's update spends its time: the operator profile of one update of K members
against a single run's, by kind of operator.

    python benchmarks/profile_population.py                # SAC, K = 1 and 5, eager, 1 thread
    python benchmarks/profile_population.py --loss csac --members 1 10

Each row is the self CPU time per update (torch.profiler, median-free: the sum over ``--updates``
updates divided by their number) of one kind of operator: ``matmul`` (mm, addmm, bmm, baddbmm),
``elementwise`` (activations and their gradients, Adam, the target and prior lerps, copies, losses)
and ``other`` (everything else: views, autograd bookkeeping, TensorDict and loss plumbing). A kind
whose time grows K-fold is per-member work that batching cannot save; only the time that stays
fixed is paid once for all K members, and it bounds what a population can gain:
``K * T_1 / T_K``, printed as ``seed-updates/s vs single``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

MATMUL = {"aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm"}
ELEMENTWISE = {
    "aten::clamp_min", "aten::threshold_backward", "aten::relu", "aten::copy_", "aten::add_", "aten::add",
    "aten::mul", "aten::mul_", "aten::sub", "aten::lerp_", "aten::_fused_adam_", "aten::cat", "aten::sum",
    "aten::mse_loss", "aten::mse_loss_backward", "aten::tanh", "aten::tanh_backward", "aten::exp", "aten::log",
    "aten::softplus", "aten::softplus_backward", "aten::clamp", "aten::min", "aten::neg", "aten::pow",
    "aten::mean", "aten::div", "aten::where", "aten::fill_", "aten::zero_", "aten::_foreach_lerp_",
}


def profile(loss: str, members: int, updates: int) -> dict[str, float]:
    from bench_population import _build
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    update, batch = _build(loss, members, compiled=False)
    for _ in range(10):
        update(batch)
    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(updates):
            update(batch)
    kinds = {"matmul": 0.0, "elementwise": 0.0, "other": 0.0}
    for event in prof.key_averages():
        kind = "matmul" if event.key in MATMUL else "elementwise" if event.key in ELEMENTWISE else "other"
        kinds[kind] += event.self_cpu_time_total / 1e3 / updates  # ms per update
    kinds["total"] = sum(kinds.values())
    return kinds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--loss", default="sac", choices=["sac", "csac"])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 5])
    parser.add_argument("--updates", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {k: profile(args.loss, k, args.updates) for k in args.members}
    base_k = args.members[0]
    base = rows[base_k]
    print(f"torch {torch.__version__}, 1 thread, loss={args.loss}, batch 256 per member, 2x256 MLPs; "
          f"self CPU ms per update (torch.profiler, {args.updates} updates)")
    print("| K | matmul | elementwise | other | total | seed-updates/s vs single |")
    print("|---:|---:|---:|---:|---:|---:|")
    for k, row in rows.items():
        speedup = (k / base_k) * base["total"] / row["total"]
        print(f"| {k} | {row['matmul']:.2f} | {row['elementwise']:.2f} | {row['other']:.2f} | "
              f"{row['total']:.2f} | {speedup:.2f}x |")
    for k, row in rows.items():
        if k == base_k:
            continue
        growth = {kind: row[kind] / base[kind] for kind in ("matmul", "elementwise", "other")}
        print(f"K={k} over K={base_k}: " + ", ".join(f"{kind} x{g:.2f}" for kind, g in growth.items()))
    share = base["other"] / base["total"]
    ceilings = ", ".join(f"K={k}: {1 / (1 - share + share * base_k / k):.2f}x" for k in args.members if k != base_k)
    print(f"Single run: {100 * base['matmul'] / base['total']:.0f}% matmul, "
          f"{100 * base['elementwise'] / base['total']:.0f}% elementwise, {100 * share:.0f}% other. "
          f"Ceiling if 'other' were paid once for all members and matmul and elementwise grew K-fold: {ceilings}.")


if __name__ == "__main__":
    main()
