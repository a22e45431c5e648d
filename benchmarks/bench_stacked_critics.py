"""CSAC's vmapped critic passes two ways: as batched matmuls (the stacked-MLP pass) or through torch.vmap.

Same update as ``bench_loss.py`` (HalfCheetah sizes, the recipe's networks, batch 256, two critics,
fused Adam, SoftUpdate), eager and compiled. ``CSACLoss`` picks the stacked pass in eager mode and
``torch.vmap`` when compiled; here both are timed in both modes, interleaved with ``SACLoss`` in
the same rounds, medians over repeats. This is the measurement behind that choice.

    python benchmarks/bench_stacked_critics.py [--repeats 15] [--updates 40]
"""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from pathlib import Path

import torch
import torch._dynamo
from torchrl.objectives import SACLoss

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_loss import make_batch, make_update, time_updates  # noqa: E402

from torchrl_csac import CSACLoss  # noqa: E402
from torchrl_csac.objectives import _fast_paths  # noqa: E402


class _AlwaysStacked(_fast_paths.DirectCriticPass):
    def values(self, params, inputs, out_key):  # the stacked pass, also under torch.compile
        return self._stacked_mlp(params.get("module"), inputs)


class StackedCSAC(CSACLoss):
    def _make_vmap(self):
        super()._make_vmap()
        self._critic_pass = _AlwaysStacked(**vars(self._critic_pass))


class VmapCSAC(CSACLoss):
    def _make_vmap(self):
        super()._make_vmap()
        self._critic_pass = dataclasses.replace(self._critic_pass, layers=None)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--updates", type=int, default=40)
    args = parser.parse_args()
    print(f"torch {torch.__version__}; batch 256, 2x256 MLPs, HalfCheetah sizes, two vmapped critics; "
          f"medians over {args.repeats} interleaved repeats of {args.updates} updates")
    print(f"{'mode':<10}{'threads':>8}{'SAC ms':>9}{'stacked ms':>12}{'vmap ms':>9}{'stacked/SAC':>13}{'vmap/SAC':>10}")
    batch = make_batch()
    for compiled in (False, True):
        for threads in (1, 2):
            torch.set_num_threads(threads)
            torch._dynamo.reset()
            updates = {name: make_update(cls, compiled)[0]
                       for name, cls in (("SAC", SACLoss), ("stacked", StackedCSAC), ("vmap", VmapCSAC))}
            for update in updates.values():  # warm-up, compilation included
                for _ in range(20):
                    update(batch)
            times = {name: [] for name in updates}
            for _ in range(args.repeats):
                for name, update in updates.items():
                    times[name].append(time_updates(update, batch, args.updates) * 1e3)
            sac, stacked, vmap = (statistics.median(times[name]) for name in ("SAC", "stacked", "vmap"))
            mode = "compiled" if compiled else "eager"
            print(f"{mode:<10}{threads:>8}{sac:>9.2f}{stacked:>12.2f}{vmap:>9.2f}"
                  f"{stacked / sac:>13.3f}{vmap / sac:>10.3f}")


if __name__ == "__main__":
    main()
