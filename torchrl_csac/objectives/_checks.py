"""CSACLoss's argument, policy and input checks: each failure is one line naming what is wrong."""

from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.utils import NestedKey, unravel_key
from torchrl.data.tensor_specs import Composite

from torchrl_csac.objectives.kl import missing_kl

PRIOR_UPDATES = ("soft", "hard", "step", "manual")
KL_ESTIMATORS = ("exact", "sample")
LOSS_FUNCTIONS = ("l1", "l2", "smooth_l1")


def _check_arguments(*, beta, target_kl, prior_update, prior_tau, prior_period, kl_estimator, value_network) -> None:
    if value_network is not None:
        raise ValueError(
            "CSACLoss takes no value_network: it is SAC in its v2 form (critics only); leave value_network=None."
        )
    if not beta >= 0:
        raise ValueError(f"beta must be >= 0, got {beta}.")
    if target_kl is not None and not (target_kl > 0 and beta > 0):
        raise ValueError(
            f"target_kl must be > 0 and beta > 0 when beta adapts, got target_kl={target_kl}, beta={beta}."
        )
    if prior_update not in PRIOR_UPDATES:
        raise ValueError(f"prior_update must be one of {PRIOR_UPDATES}, got {prior_update!r}.")
    if not 0 < prior_tau <= 1:
        raise ValueError(f"prior_tau must be in (0, 1], got {prior_tau}.")
    if not (isinstance(prior_period, int) and prior_period >= 1):
        raise ValueError(f"prior_period must be an integer >= 1, got {prior_period!r}.")
    if kl_estimator not in KL_ESTIMATORS:
        raise ValueError(f"kl_estimator must be one of {KL_ESTIMATORS}, got {kl_estimator!r}.")


def _check_loss_function(loss_function) -> None:
    if loss_function not in LOSS_FUNCTIONS:
        raise ValueError(f"loss_function must be one of {LOSS_FUNCTIONS}, got {loss_function!r}.")


def _check_policy(actor_network, action_spec, kl_estimator, weighs_kl: bool) -> bool:
    """Raise on a policy CSACLoss cannot train; return whether the KL is computed for it.

    A policy without a KL (a deterministic one, or one without a closed form under
    ``kl_estimator="exact"``) is accepted when the KL has no weight (``beta=0``): the loss is
    then SACLoss's.
    """
    spec = action_spec if action_spec is not None else getattr(actor_network, "spec", None)
    if isinstance(spec, Composite):
        keys = getattr(actor_network, "dist_sample_keys", None) or ["action"]
        spec = spec.get(keys[0], None) if len(keys) == 1 else spec
    leaves = list(spec.values(True, True)) if isinstance(spec, Composite) else [spec]
    for leaf in leaves:
        if leaf is not None and leaf.domain != "continuous":
            raise ValueError(
                f"CSACLoss needs a continuous action spec, got {type(leaf).__name__} "
                f"(domain {leaf.domain!r}); allowed: Bounded or Unbounded."
            )
    dist_classes = [m.distribution_class for m in actor_network.modules() if hasattr(m, "distribution_class")]
    reason = missing_kl(dist_classes[-1], kl_estimator) if dist_classes else None
    if reason is not None and weighs_kl:
        raise ValueError(f"{reason}; with beta=0 (no target_kl) CSACLoss accepts it and is SACLoss.")
    return reason is None


def _check_keys(tensordict: TensorDictBase, in_keys: list[NestedKey], actor_network) -> None:
    present = set(tensordict.keys(include_nested=True))  # inner nodes too: a composite action is one
    missing = [key for key in map(unravel_key, in_keys) if key not in present]
    if missing:  # only then: the actor's own intermediate keys are not inputs
        internal = _written_inside(actor_network)
        missing = [key for key in missing if _as_tuple(key)[_as_tuple(key)[0] == "next":] not in internal]
    if missing:
        raise KeyError(
            f"CSACLoss input is missing {missing[0]}; it needs {', '.join(sorted(map(str, in_keys)))}."
        )


def _written_inside(actor_network) -> set[tuple]:
    """The actor's inputs that one of its own modules writes: a composite actor reads its
    parameters as one node (``"params"``) written leaf by leaf, which TorchRL still lists as an
    input of the actor, and so of the loss."""
    written = [_as_tuple(key) for module in actor_network.modules() for key in getattr(module, "out_keys", ())]
    reads = map(_as_tuple, actor_network.in_keys)
    return {key for key in reads if any(out[: len(key)] == key for out in written)}


def _as_tuple(key: NestedKey) -> tuple:
    key = unravel_key(key)
    return key if isinstance(key, tuple) else (key,)
