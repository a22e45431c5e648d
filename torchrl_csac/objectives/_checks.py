"""CSACLoss's argument, policy and input checks: each failure is one line naming what is wrong.

The input checks read metadata only (which keys a batch holds, their shapes and dtypes), never a
tensor's values, and run outside ``torch.compile``. They are run once per batch layout: a loss
keeps the layouts it has accepted, which a replay buffer's batches repeat at every update.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, get_args

import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from tensordict.utils import NestedKey, unravel_key
from torch import Tensor
from torchrl.data.tensor_specs import Composite

from torchrl_csac.objectives.kl import missing_kl

# The choices of CSAC's string arguments, as the types of the losses' signatures.
PriorUpdate = Literal["soft", "hard", "step", "manual"]
AlphaTuning = Literal["target_entropy", "meta"]
KLEstimator = Literal["exact", "sample"]
PRIOR_UPDATES = get_args(PriorUpdate)
ALPHA_TUNINGS = get_args(AlphaTuning)
KL_ESTIMATORS = get_args(KLEstimator)
LOSS_FUNCTIONS = ("l1", "l2", "smooth_l1")


def _check_members(num_members, sac_kwargs) -> None:
    if num_members is None:
        return
    if isinstance(num_members, bool) or not isinstance(num_members, int) or num_members < 1:
        raise ValueError(f"num_members={num_members!r}: must be a positive integer (or None for a single run)")
    if sac_kwargs.get("skip_done_states", False):
        raise ValueError("skip_done_states=True is not supported with num_members: a population's batch keeps "
                         "every member's rows")


def _check_arguments(*, beta, target_kl, prior_update, prior_tau, prior_period, kl_estimator, value_network,
                     kl_prior_grad=True, compute_kl=None, alpha_tuning="target_entropy", meta_lr=3e-4,
                     fixed_alpha=False, reduction=None) -> None:
    if value_network is not None:
        raise ValueError(
            "CSACLoss takes no value_network: it is SAC in its v2 form (critics only); leave value_network=None."
        )
    if not beta >= 0:
        raise ValueError(f"beta must be >= 0, got {beta}.")
    if target_kl is not None and not target_kl > 0:
        raise ValueError(f"target_kl must be > 0 (or None), got {target_kl}.")
    if target_kl is not None and not beta > 0:
        raise ValueError(f"beta must be > 0 when target_kl is set (beta adapts in log space), got {beta}.")
    if prior_update not in PRIOR_UPDATES:
        raise ValueError(f"prior_update must be one of {PRIOR_UPDATES}, got {prior_update!r}.")
    if not 0 < prior_tau <= 1:
        raise ValueError(f"prior_tau must be in (0, 1], got {prior_tau}.")
    if not (isinstance(prior_period, int) and prior_period >= 1):
        raise ValueError(f"prior_period must be an integer >= 1, got {prior_period!r}.")
    if kl_estimator not in KL_ESTIMATORS:
        raise ValueError(f"kl_estimator must be one of {KL_ESTIMATORS}, got {kl_estimator!r}.")
    if compute_kl is False and (beta > 0 or target_kl is not None):
        raise ValueError(f"compute_kl=False needs beta=0 and target_kl=None, got beta={beta}, target_kl={target_kl}")
    if not kl_prior_grad and kl_estimator != "sample":
        raise ValueError("kl_prior_grad=False needs kl_estimator='sample': the exact KL has no sample to detach")
    if alpha_tuning not in ALPHA_TUNINGS:
        raise ValueError(f"alpha_tuning must be one of {ALPHA_TUNINGS}, got {alpha_tuning!r}.")
    if not meta_lr > 0:
        raise ValueError(f"meta_lr must be > 0, got {meta_lr}.")
    if alpha_tuning == "meta" and fixed_alpha:
        raise ValueError("alpha_tuning='meta' tunes alpha: it needs fixed_alpha=False.")
    if alpha_tuning == "meta" and reduction == "none":
        raise ValueError("alpha_tuning='meta' steps the actor on a scalar loss: it needs reduction='mean' or "
                         "'sum', got 'none'.")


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


def _check_inputs(loss, tensordict: TensorDictBase, check_action: Callable[[TensorDictBase, str], None]) -> None:
    """Raise on a batch ``loss`` cannot train on, in one line naming the key: a missing key, an
    empty batch, a floating-point network input of another dtype than the network's, or an action
    ``check_action`` refuses.

    A batch is checked in full only when its layout (batch size, and the shape and dtype of each
    input, or its absence) is one the loss has not accepted before; the layouts are forgotten when
    the loss is cast or moved, and when its keys change.
    """
    in_keys = loss.in_keys
    accepted = loss.__dict__.get("_cache_input_layouts")  # LossModule drops "_cache*" on .to()
    if accepted is None or accepted[0] is not in_keys:  # set_keys builds a new in_keys list
        keys = list(dict.fromkeys([*map(unravel_key, in_keys), *(key for key, _ in _network_inputs(loss))]))
        accepted = loss.__dict__["_cache_input_layouts"] = (in_keys, keys, set())
    _, keys, layouts = accepted
    layout = _layout(tensordict, keys)
    if layout in layouts:
        return
    name = type(loss).__name__
    _check_keys(tensordict, in_keys, loss.actor_network, name)
    inputs = _input_tensors(loss, tensordict)
    _check_not_empty(tensordict, inputs, name)
    _check_dtypes(inputs, name)
    check_action(tensordict, name)
    if len(layouts) >= 64:  # a bound for a loss fed ever new layouts
        layouts.clear()
    layouts.add(layout)


def _layout(tensordict: TensorDictBase, keys: list[NestedKey]) -> tuple:
    """The batch size, and the key, shape and dtype of every tensor: read off the whole tree of a
    plain TensorDict (a few microseconds), else off ``keys`` one by one (a lazy stack, say, whose
    every read builds a tensor)."""
    tree = _tree(tensordict) if type(tensordict) is TensorDict else None
    if tree is not None:
        return tensordict.batch_size, tree
    return tensordict.batch_size, *[(key, _leaf_layout(tensordict.get(key, None))) for key in keys]


def _tree(tensordict: TensorDict) -> tuple | None:
    layout = []
    for key, value in tensordict.items():
        if isinstance(value, Tensor):
            layout.append((key, value.shape, value.dtype))
        elif type(value) is TensorDict:
            subtree = _tree(value)
            if subtree is None:
                return None
            layout.append((key, value.batch_size, subtree))
        elif is_tensor_collection(value):
            return None
        else:  # non-tensor data, which no network reads
            layout.append((key, type(value)))
    return tuple(layout)


def _leaf_layout(value) -> tuple | None:
    if value is None:
        return None
    if isinstance(value, Tensor):
        return value.shape, value.dtype
    if is_tensor_collection(value):  # a composite action, say: its leaves
        return tuple((key, leaf.shape, getattr(leaf, "dtype", None)) for key, leaf in value.items(True, True))
    return (type(value),)


def _network_inputs(loss) -> list[tuple[NestedKey, str]]:
    """The keys the networks read, each with the network's name: the actor's inputs at the states
    and at the next states, the critic's at the states, and at the next states but for the action,
    which the actor draws there."""
    internal = _written_inside(loss.actor_network)
    actor_keys = [key for key in map(_as_tuple, loss.actor_network.in_keys) if key not in internal]
    critic_keys = list(map(_as_tuple, loss.qvalue_network.in_keys))
    action = _as_tuple(loss.tensor_keys.action)
    keys = [(key, "actor") for key in actor_keys] + [(("next", *key), "actor") for key in actor_keys]
    keys += [(key, "critic") for key in critic_keys] + [(("next", *key), "critic") for key in critic_keys
                                                       if key != action]
    return [(unravel_key(key), network) for key, network in keys]


def _input_tensors(loss, tensordict: TensorDictBase) -> list[tuple[NestedKey, Tensor, torch.dtype | None, str]]:
    """The batch's tensors the networks read (each leaf of a composite one), each with its key,
    the dtype of the network's parameters and the network's name."""
    dtypes = {"actor": _float_dtype(loss.actor_network_params), "critic": _float_dtype(loss.qvalue_network_params)}
    inputs = []
    for key, network in _network_inputs(loss):
        value = tensordict.get(key, None)
        if isinstance(value, Tensor):
            inputs.append((key, value, dtypes[network], network))
        elif is_tensor_collection(value):
            inputs += [(unravel_key((*_as_tuple(key), *_as_tuple(k))), leaf, dtypes[network], network)
                       for k, leaf in value.items(True, True) if isinstance(leaf, Tensor)]
    return inputs


def _float_dtype(params: TensorDictBase) -> torch.dtype | None:
    return next((p.dtype for p in params.values(True, True) if p.is_floating_point()), None)


def _check_not_empty(tensordict: TensorDictBase, inputs, name: str) -> None:
    if tensordict.batch_size.numel() == 0:
        raise ValueError(
            f"{name} got an empty batch (batch size {list(tensordict.batch_size)}): it needs at least one sample."
        )
    for key, value, _, _ in inputs:
        if value.numel() == 0:
            raise ValueError(
                f"{name} input {key!r} is empty (shape {list(value.shape)}): it needs at least one sample."
            )


def _check_dtypes(inputs, name: str) -> None:
    for key, value, dtype, network in inputs:
        if dtype is not None and value.is_floating_point() and value.dtype != dtype:
            raise TypeError(
                f"{name} input {key!r} is {value.dtype} but the {network}'s parameters are {dtype}; "
                f"cast the input to {dtype} (or the loss to {value.dtype})."
            )


def _check_action_shape(tensordict: TensorDictBase, name: str, action_key: NestedKey, spec) -> None:
    """The batch's action (each leaf of a composite one) must end with the action spec's shape.

    Of a spec with more dims than the action has after the batch dims (an environment's batched
    spec, say), the trailing ones are compared."""
    batch_dims = tensordict.batch_dims
    for key, event_shape in _action_event_shapes(spec, action_key).items():
        value = tensordict.get(key, None)
        if not isinstance(value, Tensor):
            continue
        compared = min(len(event_shape), value.ndim - batch_dims) if batch_dims else len(event_shape)
        if event_shape:
            fits = compared >= 1 and value.shape[value.ndim - compared:] == event_shape[len(event_shape) - compared:]
        else:  # a scalar action: nothing after the batch dims
            fits = batch_dims == 0 or value.ndim == batch_dims
        if not fits:
            raise ValueError(
                f"{name} input {key!r} has shape {list(value.shape)}, expected the batch size "
                f"{list(tensordict.batch_size)} then the action spec's shape {list(event_shape)}."
            )


def _action_event_shapes(spec, action_key: NestedKey) -> dict[NestedKey, torch.Size]:
    """The shape of one action (each leaf's, for a composite one) under ``action_key``, from the
    loss's action spec or the actor's; empty where the spec does not give it. A composite spec's
    own (batch) shape is not part of the action's, as for SACLoss's target entropy."""
    if spec is None:
        return {}
    if not isinstance(spec, Composite):
        return {unravel_key(action_key): spec.shape}
    node = spec
    for part in _as_tuple(action_key):
        if not isinstance(node, Composite) or part not in node.keys():
            return {}
        node = node[part]
    if node is None:
        return {}
    container = len(spec.shape)
    if not isinstance(node, Composite):
        return {unravel_key(action_key): node.shape[container:]}
    return {
        unravel_key((*_as_tuple(action_key), *_as_tuple(key))): leaf.shape[container:]
        for key, leaf in node.items(True, True)
        if leaf is not None
    }


def _check_discrete_action(tensordict: TensorDictBase, name: str, action_key: NestedKey, action_space: str,
                           num_actions: int | None) -> None:
    """A one-hot action ends with ``num_actions``; a categorical one is an int64 index per sample,
    of shape ``batch`` or ``batch + [1]``."""
    value = tensordict.get(action_key, None)
    if not isinstance(value, Tensor):
        return
    key, shape, batch = unravel_key(action_key), list(value.shape), list(tensordict.batch_size)
    if action_space == "one_hot" and num_actions is not None and (not shape or shape[-1] != num_actions):
        raise ValueError(
            f"{name} input {key!r} has shape {shape}: a one-hot action's last dim should be "
            f"num_actions={num_actions} (batch size {batch})."
        )
    if action_space == "categorical":
        if tensordict.batch_dims and shape[tensordict.batch_dims:] not in ([], [1]):
            raise ValueError(
                f"{name} input {key!r} has shape {shape}: a categorical action is one index per sample, "
                f"of shape {batch} or {[*batch, 1]}."
            )
        if value.dtype != torch.int64:
            raise TypeError(f"{name} input {key!r} is {value.dtype}: a categorical action is a torch.int64 index.")


def _check_keys(tensordict: TensorDictBase, in_keys: list[NestedKey], actor_network, name: str) -> None:
    present = set(tensordict.keys(include_nested=True))  # inner nodes too: a composite action is one
    missing = [key for key in map(unravel_key, in_keys) if key not in present]
    if missing:  # only then: the actor's own intermediate keys are not inputs
        internal = _written_inside(actor_network)
        missing = [key for key in missing if _as_tuple(key)[_as_tuple(key)[0] == "next":] not in internal]
    if missing:
        raise KeyError(
            f"{name} input is missing {missing[0]}; it needs {', '.join(sorted(map(str, in_keys)))}."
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
