"""Collection on Ray workers (``collector=ray``), through TorchRL's own ``RayCollector``.

``num_workers`` remote ``Collector`` actors step their envs and send batches back to the trainer,
which extends its replay buffer as with the local collectors. After every round of updates the
recipe pushes the policy weights to the workers (TorchRL's ``RayWeightSyncScheme``).

Ray starts locally when ``collector.ray.address`` is null, or joins the cluster at that address
("auto", "host:port", "ray://host:port"). When the recipe already runs inside a Ray job (Hydra's
Ray launcher), the collector uses that job's cluster.

TorchRL's Ray collector waits on its workers without a timeout, and the async one keeps going on
the workers that still answer. :class:`BoundedRayCollector` bounds those waits: a dead worker, a
worker silent for ``collector.ray.timeout_s`` seconds, or a batch or weight push that takes longer
raises :class:`CollectorWorkerError` with one line naming the worker.
"""
from __future__ import annotations

import queue
import re
import threading
import time
import warnings
from collections.abc import Mapping
from typing import Any

from torch import nn
from torchrl.collectors.distributed import RayCollector

from csac_recipe.collectors import CollectorWorkerError

__all__ = ["BoundedRayCollector", "CollectorWorkerError", "ray_available", "make_ray_collector"]


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def make_ray_collector(
    collector_cfg: Mapping[str, Any],
    env_factory,
    policy: nn.Module,
    *,
    total_frames: int,
    init_random_frames: int,
    device: str,
):
    """A :class:`BoundedRayCollector` of ``num_workers`` remote ``Collector`` actors.

    Args:
        collector_cfg: the ``collector`` group, with its ``ray`` block (``address``, ``sync``,
            ``cpus_per_worker``, ``gpus_per_worker``, ``object_store_mb``, ``timeout_s``).
        env_factory: a picklable env constructor (``csac_recipe.envs.env_factory``); each worker
            steps the ``envs_per_worker`` serial envs it builds.
        policy: the exploration policy; a copy goes to each worker.
        total_frames: frames the collector yields.
        init_random_frames: random-action frames, split evenly across the workers.
        device: device the workers run the policy on.
    """
    from torchrl.collectors import Collector

    ray_cfg = collector_cfg["ray"]
    init: dict[str, Any] = {"log_to_driver": False}
    if ray_cfg["address"] is None:  # a private local instance, sized for this run only
        workers = int(collector_cfg["num_workers"])
        init.update(
            num_cpus=max(workers * float(ray_cfg["cpus_per_worker"]), 1),
            num_gpus=workers * float(ray_cfg["gpus_per_worker"]),
            include_dashboard=False,
            object_store_memory=int(ray_cfg["object_store_mb"]) * 1024**2,
        )
    else:
        init["address"] = ray_cfg["address"]
        _wait_for_cluster(str(ray_cfg["address"]), float(ray_cfg["timeout_s"]))
    with warnings.catch_warnings():
        # RayCollector warns that async random warm-up frames are split across workers: intended.
        warnings.filterwarnings("ignore", message="async distributed data collection with init_random_frames")
        return BoundedRayCollector(
            [env_factory] * int(collector_cfg["num_workers"]),
            policy,
            collector_class=Collector,
            frames_per_batch=int(collector_cfg["frames_per_batch"]),
            total_frames=int(total_frames),
            init_random_frames=int(init_random_frames),
            sync=bool(ray_cfg["sync"]),
            device=device,
            storing_device="cpu",
            ray_init_config=init,
            remote_configs={
                "num_cpus": float(ray_cfg["cpus_per_worker"]),
                "num_gpus": float(ray_cfg["gpus_per_worker"]),
            },
            timeout_s=float(ray_cfg["timeout_s"]),
        )


#: The longest wait for a Ray cluster's address to accept a connection (within collector.ray.timeout_s).
CONNECT_S = 30.0


def _wait_for_cluster(address: str, timeout_s: float) -> None:
    """Wait until ``host:port`` (or ``ray://host:port``) accepts a TCP connection, for at most
    ``min(timeout_s, CONNECT_S)`` seconds; raise :class:`CollectorWorkerError` naming the address
    otherwise. ``ray.init`` retries an unreachable address for ever. (``auto`` is left to Ray,
    which fails at once when it finds no cluster.)"""
    import socket

    target = address.removeprefix("ray://")
    host, separator, port = target.rpartition(":")
    if not separator or not port.isdigit():
        return
    host = host.strip("[]") or "127.0.0.1"
    bound = min(timeout_s, CONNECT_S)
    deadline, why = time.monotonic() + bound, "no answer"
    while True:
        left = deadline - time.monotonic()
        try:
            with socket.create_connection((host, int(port)), timeout=max(min(left, 5.0), 0.1)):
                return
        except OSError as err:
            why = err.strerror or type(err).__name__
        if time.monotonic() + 0.5 > deadline:
            raise CollectorWorkerError(
                f"collector.ray.address={address}: no Ray cluster answers there within {bound:g} s ({why}); "
                "start the cluster (ray start --head), or use collector.ray.address=null for a local Ray"
            )
        time.sleep(0.5)


class _Liveness:
    """One ``__ray_ready__`` probe in flight per worker. An actor answers it between batches, so
    a probe unanswered for ``timeout_s`` seconds marks a hung worker, and a failed one a dead worker;
    checking never blocks the trainer."""

    def __init__(self, workers: list, timeout_s: float):
        self.workers, self.timeout_s = workers, timeout_s
        self.probes = [self._probe(worker) for worker in workers]

    @staticmethod
    def _probe(worker):
        return worker.__ray_ready__.remote(), time.monotonic()

    def check(self, wait_s: float = 0.0) -> None:
        """Raise :class:`CollectorWorkerError` for a dead or silent worker; waits at most
        ``wait_s`` for each probe."""
        import ray
        from ray.exceptions import RayActorError

        if not ray.is_initialized():  # the collector shut down after an error: it reports it
            return
        for i, (ref, sent) in enumerate(self.probes):
            try:
                answered = ray.wait([ref], timeout=wait_s)[0]
            except Exception:  # Ray went down meanwhile: the iterator's own error follows
                return
            if answered:
                try:
                    ray.get(ref)
                except RayActorError:
                    raise CollectorWorkerError(f"collector=ray: {_worker_name(i, self.workers)} died") from None
                self.probes[i] = self._probe(self.workers[i])
            elif time.monotonic() - sent > self.timeout_s:
                raise CollectorWorkerError(
                    f"collector=ray: {_worker_name(i, self.workers)} has not answered for "
                    f"collector.ray.timeout_s={self.timeout_s:g} s (hung or unreachable)"
                )


def _cause(err) -> str:
    # Ray's message embeds the worker's traceback: its first exception line is the root cause.
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    for line in lines:
        if re.match(r"[A-Za-z_][\w.]*(Error|Exception): ", line):
            return line
    return lines[-1] if lines else type(err).__name__


def _worker_name(i: int, workers: list) -> str:
    return f"worker {i} of {len(workers)}"


def _which(workers: list, err) -> str:
    """The worker a Ray error names (by its actor id), or "one of the N workers"."""
    dead = getattr(err, "actor_id", None)
    if dead is not None:
        for i, worker in enumerate(workers):
            if worker._actor_id.hex() == dead:
                return _worker_name(i, workers)
    return f"one of the {len(workers)} workers"


class BoundedRayCollector(RayCollector):
    """TorchRL's ``RayCollector`` whose waits on the workers are bounded.

    Batches and weight pushes run in a daemon thread while the caller checks the workers every
    second: a dead worker, a worker that has not answered for ``timeout_s`` seconds, or a batch or
    push that takes longer than that raises :class:`CollectorWorkerError` naming the worker. The
    worker checks start after the first batch, so env start-up on the workers is not a hang.

    Args:
        *args, **kwargs: as for ``RayCollector``.
        timeout_s (float): the bound, in seconds. Defaults to 300.
    """

    def __init__(self, *args, timeout_s: float = 300.0, **kwargs):
        from ray.exceptions import RayActorError

        try:
            super().__init__(*args, **kwargs)
        except RayActorError as err:  # e.g. an env that cannot be built on a worker node
            raise CollectorWorkerError(f"collector=ray: a worker failed to start: {_cause(err)}") from None
        self.timeout_s = float(timeout_s)
        self._workers = list(self.remote_collectors)  # the collector empties its list on shutdown
        self._liveness: _Liveness | None = None

    def iterator(self):
        batches, done = super().iterator(), object()
        while True:
            batch = self._bounded(lambda: next(batches, done), "no batch from the workers")
            if batch is done:
                return
            self._liveness = self._liveness or _Liveness(self._workers, self.timeout_s)
            self._liveness.check()
            yield batch

    def update_policy_weights_(self, *args, **kwargs):
        push = super().update_policy_weights_
        return self._bounded(lambda: push(*args, **kwargs), "weight push not acknowledged")

    def _bounded(self, fn, what: str):
        out: queue.Queue = queue.Queue(maxsize=1)

        def run():  # a daemon thread, so a worker that never answers cannot block the exit
            try:
                out.put((fn(), None))
            except BaseException as err:  # handed to the calling thread
                out.put((None, err))

        threading.Thread(target=run, name="ray-collector-call", daemon=True).start()
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                result, err = out.get(timeout=1.0)
                break
            except queue.Empty:
                if self._liveness is not None:
                    self._liveness.check()
                if time.monotonic() > deadline:
                    raise CollectorWorkerError(
                        f"collector=ray: {what} within collector.ray.timeout_s={self.timeout_s:g} s"
                    ) from None
        if err is None:
            return result
        from ray.exceptions import RayActorError

        if isinstance(err, RayActorError):
            how = f"failed: {_cause(err)}" if getattr(err, "actor_init_failed", False) else "died"
            raise CollectorWorkerError(f"collector=ray: {_which(self._workers, err)} {how}") from None
        # A failed weight push (the transport's socket closed): name the dead worker if any.
        _Liveness(self._workers, self.timeout_s).check(wait_s=5.0)
        raise err
