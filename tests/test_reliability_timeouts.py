"""Nothing waits for ever: a collector worker that sends nothing stops the run naming it, and an
unreachable Ray address is an error within its timeout."""
from __future__ import annotations

import multiprocessing
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from recipe_helpers import TINY, TRAIN, collector_workers, env
from test_reliability import _kill, _one_error, _start

from csac_recipe.checkpoint import read_run_state
from csac_recipe.collectors import CollectorWorkerError, _WatchedWorkers


class _QueueBatchLoop:
    """Stands for a TorchRL multi-process collector: its batch loop reads a real queue that the
    (stopped) workers never write to, as TorchRL's ``MultiSyncCollector`` does."""

    def __init__(self, procs):
        self.procs, self.queue = procs, multiprocessing.get_context("spawn").Queue()

    def iterator(self):
        yield self.queue.get()


class _Collector(_WatchedWorkers, _QueueBatchLoop):
    kind = "multi_sync"
    first_batch_s = 0.0


def test_a_stopped_worker_is_named_after_the_timeout_and_killed():
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=time.sleep, args=(60,)) for _ in range(2)]
    for proc in procs:
        proc.start()
    os.kill(procs[1].pid, signal.SIGSTOP)
    try:
        collector = _Collector(procs)
        collector.timeout_s = 1.0
        started = time.monotonic()
        with pytest.raises(CollectorWorkerError) as info:
            next(iter(collector.iterator()))
        assert time.monotonic() - started < 10
        assert str(info.value) == ("collector=multi_sync: no batch for 1 s (collector.timeout_s=1) from worker 1 of 2 "
                                   "(stopped: SIGSTOP or a debugger)")
        procs[1].join(10)
        assert procs[1].exitcode == -signal.SIGKILL  # killed, so that the collector's shutdown does not wait for it
    finally:
        for proc in procs:
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGKILL)
            proc.join(10)


def test_an_unreachable_ray_address_is_an_error_within_its_timeout(tmp_path):
    pytest.importorskip("ray")
    started = time.monotonic()
    proc = subprocess.run([sys.executable, str(TRAIN), *TINY, "collector=ray", "collector.num_workers=1",
                           "collector.ray.address=127.0.0.1:1", "collector.ray.timeout_s=3",
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env(), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert _one_error(proc) == ("error: collector.ray.address=127.0.0.1:1: no Ray cluster answers there within 3 s "
                                "(Connection refused); start the cluster (ray start --head), or use "
                                "collector.ray.address=null for a local Ray")
    assert time.monotonic() - started < 120


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_stopped_multi_sync_worker_stops_the_run_naming_it_after_a_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = _start(run, "collector=multi_sync", "collector.timeout_s=10", "checkpoint.every_frames=200")
    workers = []
    try:
        workers = collector_workers(proc.pid)
        assert len(workers) == 2, workers
        os.kill(workers[-1], signal.SIGSTOP)
        _, stderr = proc.communicate(timeout=180)
    finally:
        for pid in workers:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _kill(proc)
    assert proc.returncode == 1, stderr[-3000:]
    line = _one_error(subprocess.CompletedProcess(proc.args, proc.returncode, "", stderr))
    assert re.fullmatch(r"error: collector=multi_sync: no batch for 10 s \(collector.timeout_s=10\) from worker [01] "
                        r"of 2 \(stopped: SIGSTOP or a debugger\)", line), line
    state = read_run_state(run / "checkpoints")
    assert state["frames"] >= 200 and state["updates"] > 0
