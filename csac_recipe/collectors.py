"""Collector builders: ``single`` (``Collector``), ``multi_sync``, ``multi_async`` and ``ray``.

``collector.type=single`` steps the env in the training process. The two multi-process kinds run
``num_workers`` worker processes with ``envs_per_worker`` serial envs each; ``ray`` runs them as
Ray actors, locally or on a cluster (``csac_recipe.distributed``). After every round of updates
the recipe calls :func:`sync_weights`, which pushes the trained policy weights to wherever the
collector runs its copy of the policy (a no-op copy for ``single``).

A worker that dies (``kill -9``, an out-of-memory kill, a crash in its env) raises
:class:`CollectorWorkerError` with one line naming it, at the next batch or weight push, within
about a second even when it dies while the learner waits for it to acknowledge weights: TorchRL's
multi-process collectors would first wait 60 s for the dead worker's acknowledgment. The recipe
saves the learner's state on this error, so that ``resume=`` continues the run.
"""
from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from typing import Any

from torch import nn
from torchrl.collectors import BaseCollector, Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.weight_update import SharedMemWeightSyncScheme

from csac_recipe.envs import env_factory, make_env
from csac_recipe.errors import LearnerIntact

__all__ = ["COLLECTORS", "CollectorStopped", "CollectorWorkerError", "make_collector", "shutdown", "sync_weights"]

COLLECTORS = ("single", "multi_sync", "multi_async", "ray")


class CollectorWorkerError(LearnerIntact):
    """A collector worker died, or sent nothing within the configured time."""


class CollectorStopped(CollectorWorkerError):
    """The workers ended because the signal that stops the run reached them too: Ctrl-C and job
    schedulers signal the whole process group. A stop, not a failure: its exit status is the
    signal's (130 SIGINT, 143 SIGTERM), after the learner's checkpoint."""

    def __init__(self, message: str, signal_name: str):
        super().__init__(message)
        self.signal_name = signal_name
        self.exit_status = 128 + signal.Signals[signal_name].value


def _stop_requested() -> str | None:
    """The signal a run's ``StopOnSignal`` has received, if any."""
    from torchrl.checkpoint import StopOnSignal

    for number in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(number)
        if isinstance(handler, StopOnSignal) and handler.requested:
            return handler.signal_name
    return None


#: How a worker ends when a signal to the process group reaches it: its own handler exits
#: (status 0 or 1), or the signal's default action kills it.
_SIGNALLED_EXITS = (0, 1, -signal.SIGINT, -signal.SIGTERM)


def _how(exitcode: int) -> str:
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit status {exitcode}"


class _WatchedSharedMemScheme(SharedMemWeightSyncScheme):
    """``SharedMemWeightSyncScheme(atomic=True)`` whose wait for the workers' acknowledgments
    checks, every ``poll_s`` seconds, that the workers are alive (``check_workers``, set by the
    collector), so that a worker killed while the learner waits for it is named at once instead of
    after TorchRL's ``WEIGHT_SYNC_TIMEOUT``."""

    poll_s = 0.5
    silent_worker_s = 60.0  # TorchRL's WEIGHT_SYNC_TIMEOUT default

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.check_workers: Callable[[], None] | None = None

    def __getstate__(self):
        return {**super().__getstate__(), "check_workers": None}  # the workers' copies check nothing

    def _wait_for_unacknowledged_workers(self) -> None:
        # TorchRL's private wait (guarded: without these attributes the base wait runs as is).
        pending, queues = getattr(self, "_pending_acks", None), getattr(self, "_ack_queues", None)
        if self.check_workers is not None and isinstance(pending, dict) and isinstance(queues, dict):
            stalled = getattr(self, "_stalled_workers", set())
            waiting = [i for i in pending if i not in stalled and i in queues]
            # A live worker that stays silent is left to TorchRL's own timeout after this one.
            deadline, next_check = time.monotonic() + self.silent_worker_s, 0.0
            while waiting and time.monotonic() < deadline:
                if time.monotonic() >= next_check:
                    self.check_workers()
                    next_check = time.monotonic() + self.poll_s
                waiting = [i for i in waiting if queues[i].empty()]
                if waiting:
                    time.sleep(0.005)
        super()._wait_for_unacknowledged_workers()


class _NoBatch(BaseException):
    """Raised by the alarm in the learner's wait for a batch (a ``BaseException``, so that no
    ``except Exception`` in TorchRL's loop takes it for its own error)."""


def _raise_no_batch(signal_number, frame) -> None:
    raise _NoBatch()


def _stopped(pid: int) -> bool:
    """Whether a process is stopped (SIGSTOP, SIGTSTP) or traced: it runs no code."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as file:
            return file.read().rsplit(")", 1)[1].split()[0] in ("T", "t")
    except (OSError, IndexError):
        return False


class _WatchedWorkers:
    """Mixin for TorchRL's multi-process collectors: checks the worker processes before and after
    every batch and weight push, and raises :class:`CollectorWorkerError` naming a dead one, or
    the workers when no batch comes within ``timeout_s`` seconds (a hung or stopped worker would
    leave the learner in TorchRL's queue read for ever)."""

    kind = "multi"
    #: seconds the learner waits for a batch (``collector.timeout_s``); ``None``: no bound
    timeout_s: float | None = None
    #: the first batch starts the workers (imports, envs): it gets at least this long
    first_batch_s = 600.0

    @contextmanager
    def _bounded_wait(self, seconds: float | None):
        import threading

        if not seconds or threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = signal.signal(signal.SIGALRM, _raise_no_batch)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)

    def _silent(self, waited: float) -> CollectorWorkerError:
        """The error naming the workers that sent nothing; stopped ones are killed, so that the
        collector's shutdown does not wait for them too."""
        procs = list(getattr(self, "procs", ()))
        stopped = [i for i, proc in enumerate(procs) if proc.pid and _stopped(proc.pid)]
        for i in stopped:
            try:
                os.kill(procs[i].pid, signal.SIGKILL)
            except OSError:
                pass
        if stopped:
            who = ", ".join(f"worker {i}" for i in stopped) + f" of {len(procs)} (stopped: SIGSTOP or a debugger)"
        else:
            who = f"none of the {len(procs)} workers (hung)"
        return CollectorWorkerError(f"collector={self.kind}: no batch for {waited:g} s (collector.timeout_s="
                                    f"{self.timeout_s:g}) from {who}")

    def check_workers(self) -> None:
        procs = list(getattr(self, "procs", ()))
        dead = []
        for i, proc in enumerate(procs):
            try:
                alive, exitcode = proc.is_alive(), proc.exitcode
            except ValueError:  # closed by TorchRL, which stops the others when one dies
                continue
            if not alive and exitcode is not None:
                dead.append((i, exitcode))
        if dead:
            stopped = _stop_requested()
            if stopped is None and all(code in _SIGNALLED_EXITS for _, code in dead):
                # The same signal may be on its way to this process: its handler runs once the main
                # thread is back in Python, which this sleep gives it.
                time.sleep(0.3)
                stopped = _stop_requested()
            if stopped is not None:
                raise CollectorStopped(
                    f"collector={self.kind}: stopped by {stopped}, which reached the workers too (a signal to the "
                    "process group, as Ctrl-C and job schedulers send): the learner's state is checkpointed; "
                    "resume= continues the run", stopped)
            # When one worker dies, TorchRL SIGTERMs the others: name a worker that died otherwise.
            i, exitcode = min(dead, key=lambda worker: worker[1] == -signal.SIGTERM)
            raise CollectorWorkerError(f"collector={self.kind}: worker {i} of {len(procs)} died ({_how(exitcode)})")

    def iterator(self):
        batches, first = super().iterator(), True
        while True:
            self.check_workers()
            wait = self.timeout_s and (max(self.timeout_s, self.first_batch_s) if first else self.timeout_s)
            try:
                with self._bounded_wait(wait):
                    batch = next(batches)
            except _NoBatch:
                self.check_workers()  # a worker that died meanwhile is named as such
                raise self._silent(wait) from None
            except StopIteration:
                return
            # TorchRL's "At least one process failed" (RuntimeError), or its close() of a worker it
            # has just terminated and that has not exited yet (ValueError, on a loaded machine):
            # either way a worker died, so name it.
            except (RuntimeError, ValueError):
                self.check_workers()
                raise
            first = False
            yield batch

    def update_policy_weights_(self, *args, **kwargs):
        self.check_workers()
        result = super().update_policy_weights_(*args, **kwargs)
        self.check_workers()  # died while the weights were pushed
        return result


class WatchedMultiSyncCollector(_WatchedWorkers, MultiSyncCollector):
    """``MultiSyncCollector`` that names a dead worker (:class:`CollectorWorkerError`)."""

    kind = "multi_sync"


class WatchedMultiAsyncCollector(_WatchedWorkers, MultiAsyncCollector):
    """``MultiAsyncCollector`` that names a dead worker (:class:`CollectorWorkerError`)."""

    kind = "multi_async"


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
        from csac_recipe.distributed import make_ray_collector

        collector = make_ray_collector(
            collector_cfg, factory, policy, total_frames=total_frames,
            init_random_frames=init_random_frames, device=device,
        )
        sync_weights(collector)  # RayCollector sends the first weights on the first push
    else:
        factories = [factory] * int(collector_cfg["num_workers"])
        cls = WatchedMultiSyncCollector if kind == "multi_sync" else WatchedMultiAsyncCollector
        extra = {"cat_results": "stack"} if kind == "multi_sync" else {}
        # Atomic shared-memory weights: workers keep their own copy and switch to the trained
        # weights only at sync_weights(), never reading a half-written optimizer step.
        scheme = _WatchedSharedMemScheme(atomic=True)
        collector = cls(factories, policy, weight_sync_schemes={"policy": scheme}, **common, **extra)
        scheme.check_workers = collector.check_workers
        collector.timeout_s = float(collector_cfg.get("timeout_s") or 0) or None
    if seed is not None:
        collector.set_seed(int(seed))  # worker i gets a seed derived from this one
    return collector


def sync_weights(collector: BaseCollector) -> None:
    """Push the trained policy weights to the collector's policy copies (workers included)."""
    collector.update_policy_weights_()


def shutdown(collector: BaseCollector, *, failed: bool = False) -> None:
    """Shut the collector down. After a failure (a dead worker) an error while shutting down is
    ignored, so that the failure is what the run reports, and the weight-sync schemes are shut
    down too: TorchRL leaves them to their ``__del__``, which at interpreter exit blocks for ever
    when it has to start a queue thread to tell a worker to stop."""
    try:
        collector.shutdown()
    except Exception:
        if not failed:
            raise
    if failed:
        for scheme in (getattr(collector, "_weight_sync_schemes", None) or {}).values():
            try:
                scheme.shutdown()
            except Exception:
                pass
