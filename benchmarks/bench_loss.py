"""Time one update (forward + backward + Adam step + target update) of CSACLoss vs TorchRL's SACLoss.

HalfCheetah sizes (17 observations, 6 actions), the recipe's networks (2x256 ReLU MLPs, a TanhNormal
actor with a biased-softplus scale, as csac_recipe.models builds them), batch 256, two critics.
Both losses are timed side by side in one process: their repeats are interleaved so that machine
noise hits both, and each figure is the median over repeats. Eager rows run the critics both ways
TorchRL offers: ``vmap`` (SACLoss's default) and ``loop`` (``deactivate_vmap=True``, the recipe's
eager default); compiled rows use ``vmap`` (the loop recompiles at every call under torch.compile)
with the recipe's compile settings and networks (``OpaqueReLU`` for ReLU, see csac_recipe.models),
and once more with Dynamo's nn.Module guards kept (``compiled+g``, ``compile.module_guards=true``).
Adam is fused, as in the recipe.
The FLOPs of one update are counted with torch.utils.flop_counter.FlopCounterMode and divided by
the dense-matmul rate measured in the same run to give the update's physical bound on this CPU.
The work CSAC adds that no implementation can skip is the prior's forward pass over the 512
states and next states (the KL needs pi_0 at both). A SAC update that also runs that pass (the
actor's network with its own weights, no gradients, on the batch's [s; s'], before the loss,
compiled with the rest in the compiled rows) is timed in the same rounds: ``floor`` =
(SAC + pass) / SAC is the CSAC/SAC ratio of a CSAC whose every other addition were free. The pass
is timed inside the update, not alone: alone, its weights and buffers stay hot in the cache and it
takes markedly less time than it can inside an update.

    python benchmarks/bench_loss.py [--repeats 15] [--updates 50] [--no-compile] [--no-discrete] [--no-continuous]
    python benchmarks/bench_loss.py --bf16-only --repeats 3 --updates 3   # the precision rows alone

``--bf16`` (or ``--bf16-only``) adds the precision rows: each loss's update with float32 networks
and with bf16 ones (``torchrl_csac.modules.MixedPrecision`` around each MLP, as ``precision=bf16``
builds them), side by side, with the fraction of the float32 and of the bf16 matmul rate each reaches.

The discrete pair, DiscreteCSACLoss vs TorchRL's DiscreteSACLoss, follows at CartPole sizes (4
observations, 2 actions; a categorical actor and a critic with one value per action, 2x256 ReLU
MLPs as the recipe's env=cartpole builds them, batch 256), with its own floor: a DiscreteSACLoss
update plus the prior's no-grad pass over [s; s'].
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
from torchrl.data import Bounded, OneHot
from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import DiscreteSACLoss, SACLoss, SoftUpdate

from csac_recipe.losses import compile_update
from torchrl_csac import CSACLoss, DiscreteCSACLoss
from torchrl_csac.modules import MixedPrecision, OpaqueReLU, native_bf16

N_OBS, N_ACT, BATCH, CELLS = 17, 6, 256, [256, 256]
RECIPE_COMPILE = {"mode": None, "cudagraphs": False, "module_guards": False}  # conf/config.yaml's
warnings.filterwarnings("ignore", category=UserWarning)


def make_networks(compiled: bool = False, bf16: bool = False):
    relu = OpaqueReLU if compiled else nn.ReLU
    wrap = MixedPrecision if bf16 else (lambda net: net)
    body = nn.Sequential(
        wrap(MLP(N_OBS, 2 * N_ACT, num_cells=CELLS, activation_class=relu)),
        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4),
    )
    low, high = -torch.ones(N_ACT), torch.ones(N_ACT)
    actor = ProbabilisticActor(
        TensorDictModule(body, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"], spec=Bounded(low, high, (N_ACT,)), distribution_class=TanhNormal,
        distribution_kwargs={"low": low, "high": high, "tanh_loc": False},
    )
    qvalue = ValueOperator(wrap(MLP(N_OBS + N_ACT, 1, num_cells=CELLS, activation_class=relu)),
                           in_keys=["observation", "action"])
    return actor, qvalue


def make_batch():
    return TensorDict({
        "observation": torch.randn(BATCH, N_OBS),
        "action": torch.rand(BATCH, N_ACT) * 2 - 1,
        "next": {"observation": torch.randn(BATCH, N_OBS), "reward": torch.randn(BATCH, 1),
                 "done": torch.zeros(BATCH, 1, dtype=torch.bool),
                 "terminated": torch.zeros(BATCH, 1, dtype=torch.bool)},
    }, [BATCH])


def make_update(loss_cls, compiled: bool, loop_critics: bool = False, module_guards: bool = False,
                prior_pass: bool = False, bf16: bool = False):
    """One update of ``loss_cls``; with ``prior_pass``, plus CSAC's one unavoidable addition:
    a no-grad pass of a second actor network over the batch's states and next states."""
    actor, qvalue = make_networks(compiled, bf16)
    prior_net = make_networks(compiled)[0].module[0].module
    loss = loss_cls(actor, qvalue, loss_function="l2", deactivate_vmap=loop_critics)
    return _timed_update(loss, prior_net if prior_pass else None, compiled, module_guards)


def _timed_update(loss, prior_net, compiled: bool, module_guards: bool = False):
    """``(update, step)`` of ``loss``: ``step`` is the forward and backward (compiled when asked),
    with the prior's no-grad pass over [s; s'] first when ``prior_net`` is given; ``update`` adds
    the fused Adam step and the target update."""
    loss.make_value_estimator(gamma=0.99)
    updater = SoftUpdate(loss, eps=0.995)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4, fused=True)  # as the recipe's optim group

    def step(batch):
        prior_out = None
        if prior_net is not None:  # where CSAC runs it: before the loss terms; returned, so not compiled away
            with torch.no_grad():
                prior_out = prior_net(torch.cat([batch["observation"], batch["next", "observation"]]))
        out = loss(batch)
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        optim.zero_grad(set_to_none=False)
        total.backward()
        return out, prior_out

    fwd_bwd = compile_update(step, {**RECIPE_COMPILE, "enabled": compiled, "module_guards": module_guards}, loss)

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


def matmul_rate(dtype: torch.dtype = torch.float32, repeats: int = 20, rounds: int = 200) -> float:
    """Dense matmul rate (FLOP/s) in ``dtype`` at the update's own sizes (batch 256 x 256 units)."""
    a, b = torch.randn(BATCH, 256, dtype=dtype), torch.randn(256, 256, dtype=dtype)
    for _ in range(3):
        a @ b
    rates = []
    for _ in range(repeats if rounds > 1 else 3):
        start = time.perf_counter()
        for _ in range(rounds):
            a @ b
        rates.append(2 * BATCH * 256 * 256 * rounds / (time.perf_counter() - start))
    return statistics.median(rates)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--no-compile", action="store_true")
    parser.add_argument("--no-discrete", action="store_true")
    parser.add_argument("--no-continuous", action="store_true", help="the discrete rows only")
    parser.add_argument("--bf16", action="store_true", help="add the float32 vs bf16 precision rows")
    parser.add_argument("--bf16-only", action="store_true", help="the precision rows only")
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {platform.processor() or platform.machine()}, "
          f"{torch.get_num_threads()} default threads")
    if args.bf16_only:
        return precision_rows(args)
    if args.bf16:
        precision_rows(args)
    if not args.no_continuous:
        continuous_rows(args)
    if not args.no_discrete:
        discrete_rows(args)


def continuous_rows(args) -> None:
    print(f"batch {BATCH}, 2x256 MLPs, HalfCheetah sizes")
    batch = make_batch()
    header = f"{'mode':11s}{'critics':>8s}{'threads':>8s}{'SAC ms':>9s}{'CSAC ms':>9s}{'CSAC/SAC':>10s}" \
             f"{'+pass ms':>10s}{'floor':>7s}{'SAC GF':>8s}{'CSAC GF':>9s}{'GF ratio':>9s}" \
             f"{'matmul GF/s':>13s}{'SAC/bound':>11s}{'CSAC/bound':>11s}"
    print(header)
    # (mode, compiled, loop critics, module guards kept)
    configs = [("eager", False, False, False), ("eager", False, True, False)]
    if not args.no_compile:
        configs += [("compiled", True, False, False), ("compiled+g", True, False, True)]
    for mode, compiled, loop, guards in configs:
        # Every update's step shares one code object: with module guards kept, each is a separate
        # cache entry, and the rows together would pass Dynamo's recompile limit.
        torch._dynamo.reset()
        updates = {
            name: make_update(cls, compiled, loop, guards) for name, cls in (("SAC", SACLoss), ("CSAC", CSACLoss))
        }
        flops = {name: update_flops(step, batch) for name, (_, step) in updates.items()}
        sac_and_pass = make_update(SACLoss, compiled, loop, guards, prior_pass=True)[0]
        for threads in (1, 2):
            torch.set_num_threads(threads)
            timed = {**{name: update for name, (update, _) in updates.items()}, "SAC+pass": sac_and_pass}
            for fn in timed.values():  # warm-up (and compilation)
                time_updates(fn, batch, 10)
            times = {name: [] for name in timed}
            for _ in range(args.repeats):
                for name, fn in timed.items():
                    times[name].append(time_updates(fn, batch, args.updates))
            med = {name: statistics.median(t) for name, t in times.items()}
            rate = matmul_rate()
            bound = {name: flops[name] / rate for name in updates}  # seconds at the matmul rate
            print(
                f"{mode:11s}{'loop' if loop else 'vmap':>8s}{threads:>8d}"
                f"{med['SAC'] * 1e3:>9.2f}{med['CSAC'] * 1e3:>9.2f}{med['CSAC'] / med['SAC']:>10.3f}"
                f"{med['SAC+pass'] * 1e3:>10.2f}{med['SAC+pass'] / med['SAC']:>7.3f}"
                f"{flops['SAC'] / 1e9:>8.3f}{flops['CSAC'] / 1e9:>9.3f}{flops['CSAC'] / flops['SAC']:>9.3f}"
                f"{rate / 1e9:>13.1f}{bound['SAC'] / med['SAC']:>11.2f}"
                f"{bound['CSAC'] / med['CSAC']:>11.2f}",
                flush=True,
            )
    print(f"medians over {args.repeats} repeats of {args.updates} updates; GF = GFLOP per update "
          "(forward + backward, FlopCounterMode); x/bound = (GF / matmul rate) / measured time;\n"
          "GF ratio = CSAC GF / SAC GF, the CSAC/SAC time ratio of two updates that both ran at the bound;\n"
          "+pass = a SAC update that also runs the prior's no-grad forward over [s; s']; "
          "floor = (SAC + pass) / SAC, CSAC/SAC if all else CSAC adds were free;\n"
          "compiled+g = compiled with Dynamo's guards on nn.Module state kept (compile.module_guards=true)")


def precision_rows(args) -> None:
    """Each loss's update on float32 and on bf16 networks, one thread, interleaved repeats."""
    torch.set_num_threads(1)
    batch = make_batch()
    rates = {"fp32": matmul_rate(), "bf16": matmul_rate(torch.bfloat16, rounds=1)}
    print(f"precision rows: 1 thread; matmul 256x256 {rates['fp32'] / 1e9:.1f} GFLOP/s fp32, "
          f"{rates['bf16'] / 1e9:.1f} GFLOP/s bf16 (native bf16: {'yes' if native_bf16('cpu') else 'no'})")
    print(f"{'mode':9s}{'loss':>6s}{'fp32 ms':>10s}{'bf16 ms':>10s}{'bf16 speed-up':>15s}"
          f"{'fp32/fp32 bound':>17s}{'bf16/bf16 bound':>17s}{'bf16/fp32 bound':>17s}")
    for mode, compiled in (("eager", False), ("compiled", True))[: 1 if args.no_compile else 2]:
        for name, cls in (("SAC", SACLoss), ("CSAC", CSACLoss)):
            torch._dynamo.reset()
            updates = {p: make_update(cls, compiled, bf16=p == "bf16") for p in ("fp32", "bf16")}
            flops = update_flops(updates["fp32"][1], batch)
            for update, _ in updates.values():
                time_updates(update, batch, 3 if compiled else 1)
            times = {p: [] for p in updates}
            for _ in range(args.repeats):
                for p, (update, _) in updates.items():
                    times[p].append(time_updates(update, batch, args.updates))
            med = {p: statistics.median(t) for p, t in times.items()}
            print(f"{mode:9s}{name:>6s}{med['fp32'] * 1e3:>10.2f}{med['bf16'] * 1e3:>10.2f}"
                  f"{med['fp32'] / med['bf16']:>14.2f}x{flops / rates['fp32'] / med['fp32']:>17.0%}"
                  f"{flops / rates['bf16'] / med['bf16']:>17.0%}{flops / rates['fp32'] / med['bf16']:>17.0%}",
                  flush=True)
    print(f"medians over {args.repeats} repeats of {args.updates} updates; "
          "x bound = (update FLOPs / matmul rate) / time")


D_OBS, D_ACT = 4, 2  # CartPole


def make_discrete_update(loss_cls, compiled: bool, loop_critics: bool = False, prior_pass: bool = False):
    relu = OpaqueReLU if compiled else nn.ReLU
    def net(out):
        return MLP(D_OBS, out, num_cells=CELLS, activation_class=relu)
    spec = OneHot(D_ACT)
    actor = ProbabilisticActor(TensorDictModule(net(D_ACT), in_keys=["observation"], out_keys=["logits"]),
                               in_keys=["logits"], spec=spec, distribution_class=OneHotCategorical)
    qvalue = ValueOperator(net(D_ACT), in_keys=["observation"], out_keys=["action_value"])
    loss = loss_cls(actor, qvalue, action_space=spec, num_actions=D_ACT, loss_function="l2",
                    deactivate_vmap=loop_critics)
    return _timed_update(loss, net(D_ACT) if prior_pass else None, compiled)[0]


def discrete_rows(args) -> None:
    batch = TensorDict({
        "observation": torch.randn(BATCH, D_OBS),
        "action": torch.nn.functional.one_hot(torch.randint(D_ACT, (BATCH,)), D_ACT),
        "next": {"observation": torch.randn(BATCH, D_OBS), "reward": torch.randn(BATCH, 1),
                 "done": torch.zeros(BATCH, 1, dtype=torch.bool),
                 "terminated": torch.zeros(BATCH, 1, dtype=torch.bool)},
    }, [BATCH])
    print(f"\ndiscrete (CartPole sizes: {D_OBS} observations, {D_ACT} actions), 1 thread")
    print(f"{'mode':11s}{'critics':>8s}{'SAC ms':>9s}{'CSAC ms':>9s}{'CSAC/SAC':>10s}{'+pass ms':>10s}{'floor':>7s}")
    torch.set_num_threads(1)
    configs = [("eager", False, False), ("eager", False, True)]
    configs += [] if args.no_compile else [("compiled", True, False)]
    for mode, compiled, loop in configs:
        torch._dynamo.reset()
        timed = {"SAC": make_discrete_update(DiscreteSACLoss, compiled, loop),
                 "CSAC": make_discrete_update(DiscreteCSACLoss, compiled, loop),
                 "SAC+pass": make_discrete_update(DiscreteSACLoss, compiled, loop, prior_pass=True)}
        for fn in timed.values():
            time_updates(fn, batch, 10)
        times = {name: [] for name in timed}
        for _ in range(args.repeats):
            for name, fn in timed.items():
                times[name].append(time_updates(fn, batch, args.updates))
        med = {name: statistics.median(t) for name, t in times.items()}
        print(f"{mode:11s}{'loop' if loop else 'vmap':>8s}{med['SAC'] * 1e3:>9.2f}{med['CSAC'] * 1e3:>9.2f}"
              f"{med['CSAC'] / med['SAC']:>10.3f}{med['SAC+pass'] * 1e3:>10.2f}{med['SAC+pass'] / med['SAC']:>7.3f}",
              flush=True)


if __name__ == "__main__":
    main()
