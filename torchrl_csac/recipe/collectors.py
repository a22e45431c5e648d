"""Collector builders: ``single`` (``Collector``), ``multi_sync``, ``multi_async`` and ``ray``.

``collector.type=single`` steps the env in the training process. The two multi-process kinds run
``num_workers`` worker processes with ``envs_per_worker`` serial envs each; ``ray`` runs them as
Ray actors, locally or on a cluster (``torchrl_csac.recipe.distributed``). After every round of updates
the recipe calls :func:`sync_weights`, which pushes the trained policy weights to wherever the
collector runs its copy of the policy (a no-op copy for ``single``).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from torch import nn
from torchrl.collectors import BaseCollector, Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.weight_update import SharedMemWeightSyncScheme

from torchrl_csac.recipe.envs import env_factory, make_env

__all__ = ["COLLECTORS", "make_collector", "sync_weights"]

COLLECTORS = ("single", "multi_sync", "multi_async", "ray")


def make_collector(
    collector_cfg: Mapping[str, Any],
    env_cfg: Mapping[str, Any],
    policy: nn.Module,
    *,
    total_frames: int,
    init_random_frames: int,
    seed: int | None,
    device: str = "cpu",
    frame_counter=None,
) -> BaseCollector:
    """Build the configured collector.

    Args:
        collector_cfg: the ``collector`` group (``type``, ``frames_per_batch``, ``num_workers``,
            ``envs_per_worker``).
        env_cfg: the ``env`` group, as a plain mapping (it is pickled to the workers).
        policy: the exploration policy; the collector keeps its weights in sync through
            :func:`sync_weights`.
        total_frames: frames this collector yields (the remaining budget when resuming).
        init_random_frames: frames of uniformly random actions before the policy acts.
        seed: seed of the collector envs (each worker offsets it).
        device: device the policy runs on.
        frame_counter: the run's shared frame counter for the friction shift (``None``: no shift).
    """
    kind = collector_cfg["type"]
    envs_per_worker = int(collector_cfg["envs_per_worker"])
    common = dict(
        frames_per_batch=int(collector_cfg["frames_per_batch"]),
        total_frames=int(total_frames),
        init_random_frames=int(init_random_frames),
        device=device,
        storing_device="cpu",
    )
    if kind == "single":
        # Seed before the collector's first reset, so the first observation is seeded too.
        env = make_env(env_cfg, num_envs=envs_per_worker, device="cpu", seed=seed, frame_counter=frame_counter)
        return Collector(env, policy, **common)
    factory = env_factory(env_cfg, num_envs=envs_per_worker, frame_counter=frame_counter)
    if kind == "ray":
        from torchrl_csac.recipe.distributed import make_ray_collector

        collector = make_ray_collector(
            collector_cfg, factory, policy, total_frames=total_frames,
            init_random_frames=init_random_frames, device=device,
        )
        sync_weights(collector)  # RayCollector sends the first weights on the first push
    else:
        factories = [factory] * int(collector_cfg["num_workers"])
        cls = MultiSyncCollector if kind == "multi_sync" else MultiAsyncCollector
        extra = {"cat_results": "stack"} if kind == "multi_sync" else {}
        # Atomic shared-memory weights: workers keep their own copy and switch to the trained
        # weights only at sync_weights(), never reading a half-written optimizer step.
        schemes = {"policy": SharedMemWeightSyncScheme(atomic=True)}
        collector = cls(factories, policy, weight_sync_schemes=schemes, **common, **extra)
    if seed is not None:
        collector.set_seed(int(seed))  # worker i gets a seed derived from this one
    return collector


def sync_weights(collector: BaseCollector) -> None:
    """Push the trained policy weights to the collector's policy copies (workers included)."""
    collector.update_policy_weights_()
