"""Why compiling through nn.ReLU loses on this CPU: inductor's kernels write bool tensors slowly.

A SAC/CSAC update compiled through ``nn.ReLU`` saves one bool mask per ReLU for its backward (the
min-cut partitioner prefers a 1-byte mask to recomputing it). On a 2-core x86-64 CPU (torch 2.13) the kernels that
store those masks take ~1.5 ms each for a [2, 256, 256] critic activation, against ~40 µs for the
same kernel writing float32, and they add up to more than the compiled update saves elsewhere.
The recipe's compiled networks use ``torchrl_csac.modules.OpaqueReLU`` instead, which stores no mask.
This script times the
single elementwise kernel ``x <= 0`` compiled with bool / uint8 / float32 output, vectorised
(inductor's default ISA) and scalar (``cpp.simdlen=0``), next to eager, in one process.

    python benchmarks/bench_inductor_masks.py [--repeats 7]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import time

import torch
import torch._dynamo
import torch._inductor.config as inductor_config
from torch._inductor.cpu_vec_isa import pick_vec_isa

SHAPE = (2, 256, 256)  # two vmapped critics, batch 256, 256 hidden units


def median_us(fn, x, repeats: int, calls: int = 100) -> float:
    for _ in range(5):
        fn(x)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn(x)
        times.append((time.perf_counter() - start) / calls)
    return statistics.median(times) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    x = torch.randn(SHAPE)
    outputs = {"bool": torch.bool, "uint8": torch.uint8, "float32": torch.float32}
    print(f"# torch {torch.__version__}, {platform.machine()}, 1 thread, inductor ISA {pick_vec_isa()}; "
          f"kernel: (x <= 0).to(dtype) on a {list(SHAPE)} float32 tensor; median over {args.repeats} x 100 calls")
    print(f"{'output':8s}{'eager us':>10s}{'compiled us':>13s}{'compiled, simdlen=0 us':>24s}")
    for name, dtype in outputs.items():
        def mask(t, dtype=dtype):
            return (t <= 0).to(dtype)

        row = [median_us(mask, x, args.repeats)]
        for simdlen in (None, 0):
            torch._dynamo.reset()
            with inductor_config.patch({"cpp.simdlen": simdlen}):
                row.append(median_us(torch.compile(mask), x, args.repeats))
        print(f"{name:8s}{row[0]:>10.1f}{row[1]:>13.1f}{row[2]:>24.1f}", flush=True)


if __name__ == "__main__":
    main()
