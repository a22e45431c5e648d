"""Time one update (forward + backward + Adam step + target update) of CSACLoss vs TorchRL's SACLoss.

HalfCheetah sizes (17 observations, 6 actions), 2x256 MLPs, batch 256, two critics. Both losses are
timed side by side in one process: their repeats are interleaved so that machine noise hits both,
and each figure is the median over repeats. The FLOPs of one update are counted with
torch.utils.flop_counter.FlopCounterMode and divided by the dense-matmul rate measured in the same
run to give the update's physical bound on this CPU.

    python benchmarks/bench_loss.py [--repeats 15] [--updates 50] [--no-compile]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import warnings

import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torch.utils.flop_counter import FlopCounterMode
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from torchrl_csac import CSACLoss

N_OBS, N_ACT, BATCH, CELLS = 17, 6, 256, [256, 256]
warnings.filterwarnings("ignore", category=UserWarning)


def make_networks():
    actor = ProbabilisticActor(
        TensorDictModule(nn.Sequential(MLP(N_OBS, 2 * N_ACT, num_cells=CELLS), NormalParamExtractor()),
                         in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Bounded(-1, 1, (N_ACT,)), distribution_class=TanhNormal,
    )
    qvalue = ValueOperator(MLP(N_OBS + N_ACT, 1, num_cells=CELLS), in_keys=["observation", "action"])
    return actor, qvalue


def make_batch():
    return TensorDict({
        "observation": torch.randn(BATCH, N_OBS),
        "action": torch.rand(BATCH, N_ACT) * 2 - 1,
        "next": {"observation": torch.randn(BATCH, N_OBS), "reward": torch.randn(BATCH, 1),
                 "done": torch.zeros(BATCH, 1, dtype=torch.bool),
                 "terminated": torch.zeros(BATCH, 1, dtype=torch.bool)},
    }, [BATCH])


def make_update(loss_cls, compiled: bool):
    actor, qvalue = make_networks()
    loss = loss_cls(actor, qvalue, loss_function="l2")
    loss.make_value_estimator(gamma=0.99)
    updater = SoftUpdate(loss, eps=0.995)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)

    def step(batch):
        out = loss(batch)
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        optim.zero_grad(set_to_none=False)
        total.backward()
        return out

    fwd_bwd = torch.compile(step) if compiled else step

    def update(batch):
        fwd_bwd(batch)
        optim.step()
        updater.step()

    return update, step


def time_updates(update, batch, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        update(batch)
    return (time.perf_counter() - start) / n


class _GlobalOnly:
    """Stands in for FlopCounterMode's per-module tracker, which compares modules with ``==``:
    a loss's TensorDictParams answer that with a TensorDict, so we count globally only."""

    parents = {"Global"}

    def __enter__(self):
        return self

    def __exit__(self, *args):
        return None


def update_flops(step, batch) -> int:
    counter = FlopCounterMode(display=False)
    counter.mod_tracker = _GlobalOnly()
    with counter:
        step(batch)
    return counter.get_total_flops()


def matmul_rate(repeats: int = 20) -> float:
    """Dense float32 matmul rate (FLOP/s) at the update's own sizes (batch 256 x 256 units)."""
    a, b = torch.randn(BATCH, 256), torch.randn(256, 256)
    for _ in range(10):
        a @ b
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(200):
            a @ b
        rates.append(2 * BATCH * 256 * 256 * 200 / (time.perf_counter() - start))
    return statistics.median(rates)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {platform.processor() or platform.machine()}, "
          f"{torch.get_num_threads()} default threads; batch {BATCH}, 2x256 MLPs, HalfCheetah sizes")
    batch = make_batch()
    modes = [False] if args.no_compile else [False, True]
    header = f"{'mode':9s}{'threads':>8s}{'SAC ms':>9s}{'CSAC ms':>9s}{'CSAC/SAC':>10s}" \
             f"{'SAC GF':>8s}{'CSAC GF':>9s}{'matmul GF/s':>13s}{'SAC/bound':>11s}{'CSAC/bound':>11s}"
    print(header)
    for compiled in modes:
        updates = {name: make_update(cls, compiled) for name, cls in (("SAC", SACLoss), ("CSAC", CSACLoss))}
        flops = {name: update_flops(step, batch) for name, (_, step) in updates.items()}
        for threads in (1, 2):
            torch.set_num_threads(threads)
            for update, _ in updates.values():  # warm-up (and compilation)
                time_updates(update, batch, 10)
            times = {name: [] for name in updates}
            for _ in range(args.repeats):
                for name, (update, _) in updates.items():
                    times[name].append(time_updates(update, batch, args.updates))
            med = {name: statistics.median(t) for name, t in times.items()}
            rate = matmul_rate()
            bound = {name: flops[name] / rate for name in updates}
            print(
                f"{'compiled' if compiled else 'eager':9s}{threads:>8d}{med['SAC'] * 1e3:>9.2f}"
                f"{med['CSAC'] * 1e3:>9.2f}{med['CSAC'] / med['SAC']:>10.3f}{flops['SAC'] / 1e9:>8.3f}"
                f"{flops['CSAC'] / 1e9:>9.3f}{rate / 1e9:>13.1f}{bound['SAC'] / med['SAC']:>11.2f}"
                f"{bound['CSAC'] / med['CSAC']:>11.2f}",
                flush=True,
            )
    print(f"medians over {args.repeats} repeats of {args.updates} updates; GF = GFLOP per update "
          "(forward + backward, FlopCounterMode); x/bound = (GF / matmul rate) / measured time")


if __name__ == "__main__":
    main()
