"""Where CSAC's extra time goes in an eager update: CSACLoss with its additions removed one by one.

Same update as ``bench_loss.py`` (HalfCheetah sizes, the recipe's networks, batch 256, two critics,
vmapped or, with ``--loop-critics``, looped over; fused Adam, SoftUpdate), eager. Each row removes
one more of what CSAC adds to SAC, so the drop from the row above is that part's cost *inside* the
update (which exceeds its cost alone; ``bench_loss.py``'s ``+pass ms`` column times the prior's
pass inside a SAC update):

* ``- prior pass``: π₀'s loc/scale over [s; s'] computed once and reused (the pass's cost);
* ``- prior update``: π₀ is not moved towards the actor (the soft schedule's lerp);
* ``- KL``: the KL term is zero (no KL forward or backward);
* ``- key check``: the check of the inputs at the start of ``forward`` (their keys, and the shapes
  and dtypes of a batch layout not seen before) is skipped.

The last row does what SAC does plus CSAC's forward structure, with CSAC's own policy and critic
passes run on tensors (``DirectActorPass``, ``DirectCriticPass``); SACLoss is timed in the same rounds.
Rows are interleaved, medians over repeats. The removals are for measurement only (they change
what the loss computes).

    python benchmarks/bench_csac_parts.py [--repeats 25] [--updates 30] [--loop-critics]
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import torch
from torchrl.objectives import SACLoss

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_loss import make_batch, make_update, time_updates  # noqa: E402

from torchrl_csac import CSACLoss  # noqa: E402
from torchrl_csac.objectives import csac  # noqa: E402


class NoPriorPass(CSACLoss):
    def _prior_pass(self, tensordict):
        if "_cached_prior" not in self.__dict__:
            self.__dict__["_cached_prior"] = super()._prior_pass(tensordict)
        return self.__dict__["_cached_prior"]


class NoPriorUpdate(NoPriorPass):
    def _advance_prior(self):
        pass


class NoKL(NoPriorUpdate):
    def _sample_with_kl(self, tensordict, prior=None):
        dist = self._actor_pass.dist(tensordict, self.actor_network_params)
        action, log_prob = csac.compute_rsample_log_prob(dist)
        return action, log_prob, torch.zeros_like(log_prob.detach())


class NoKeyCheck(NoKL):
    def forward(self, tensordict):
        check, csac._check_inputs = csac._check_inputs, lambda *args: None
        try:
            return super().forward(tensordict)
        finally:
            csac._check_inputs = check


ROWS = {
    "CSACLoss": CSACLoss, "- prior pass": NoPriorPass, "- prior update": NoPriorUpdate, "- KL": NoKL,
    "- key check": NoKeyCheck, "SACLoss": SACLoss,
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=25)
    parser.add_argument("--updates", type=int, default=30)
    parser.add_argument("--loop-critics", action="store_true", help="deactivate_vmap=True, the recipe's eager default")
    args = parser.parse_args()
    batch = make_batch()
    critics = "looped-over" if args.loop_critics else "vmapped"
    print(f"torch {torch.__version__}; eager, {critics} critics, batch 256, 2x256 MLPs, HalfCheetah sizes; "
          f"medians over {args.repeats} interleaved repeats of {args.updates} updates")
    for threads in (1, 2):
        torch.set_num_threads(threads)
        updates = {name: make_update(cls, compiled=False, loop_critics=args.loop_critics)[0]
                   for name, cls in ROWS.items()}
        for update in updates.values():
            time_updates(update, batch, 10)
        times = {name: [] for name in updates}
        for _ in range(args.repeats):
            for name, update in updates.items():
                times[name].append(time_updates(update, batch, args.updates))
        med = {name: statistics.median(t) * 1e3 for name, t in times.items()}
        print(f"\n{threads} thread(s)\n{'row':16s}{'ms':>8s}{'drop ms':>9s}{'/ SACLoss':>11s}")
        previous = None
        for name, ms in med.items():
            drop = "" if previous is None or name == "SACLoss" else f"{previous - ms:9.2f}"
            print(f"{name:16s}{ms:8.2f}{drop:>9s}{ms / med['SACLoss']:11.3f}")
            previous = ms


if __name__ == "__main__":
    main()
