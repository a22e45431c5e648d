"""Logger builder (TorchRL's TensorBoard / CSV loggers, or none) and a per-phase wall-clock timer."""
from __future__ import annotations

import os
import time
from collections import defaultdict
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from torchrl.record.loggers import Logger, TensorboardLogger, get_logger

from csac_recipe.errors import LearnerIntact

__all__ = ["LOGGERS", "LoggerNotWritten", "WriteGuardedLogger", "make_logger", "PhaseTimer", "ResumedTensorboardLogger",
           "TrainingMetrics"]

LOGGERS = ("tensorboard", "csv", "none")


def make_logger(
    logger_cfg: Mapping[str, Any],
    *,
    run_dir: str | Path,
    state_dict: Mapping[str, Any] | None = None,
    resumed_at: int | None = None,
) -> Logger | None:
    """TorchRL logger writing under ``<run_dir>/<logger.subdir>/<logger.exp_name>``.

    ``state_dict`` (from a checkpoint) reattaches to the saved log folder so a resumed run keeps
    appending to the same curves. ``resumed_at``: the frame count a resumed run starts from; what
    was logged after it (by the run after that checkpoint, or by the later part of a run resumed
    from an older checkpoint) is dropped from the curves, so that no step appears twice:
    TensorBoard purges it (``SummaryWriter(purge_step=...)``, the events stay in their file), the
    CSV rows move to ``<scalar>.csv.superseded`` next to their file.
    """
    backend = logger_cfg["backend"]
    if backend == "none":
        return None
    log_dir, exp_name = str(Path(run_dir) / logger_cfg["subdir"]), str(logger_cfg["exp_name"])
    if state_dict is not None:
        log_dir, exp_name = state_dict["log_dir"], state_dict["exp_name"]
    if resumed_at is not None and backend == "tensorboard":
        logger = ResumedTensorboardLogger(exp_name=exp_name, log_dir=log_dir, purge_step=resumed_at + 1)
    else:
        if resumed_at is not None and backend == "csv":
            set_aside_csv_rows_after(Path(log_dir) / exp_name / "scalars", resumed_at)
        logger = get_logger(backend, logger_name=log_dir, experiment_name=exp_name, state_dict=state_dict)
    return WriteGuardedLogger(logger, backend=backend, folder=Path(log_dir) / exp_name)


class LoggerNotWritten(LearnerIntact):
    """A logger could not write its files (a full disk, a folder made read-only). The learner is
    intact: the recipe checkpoints it before the run stops."""


def _quiet_writer_thread_errors() -> None:
    """TensorBoard writes in a thread: a full disk prints that thread's traceback, then the next
    write raises the same error in the training loop, where :class:`WriteGuardedLogger` reports it
    in one line. The thread's traceback is left out (once per process)."""
    import threading

    previous = threading.excepthook
    if getattr(previous, "_quiets_tensorboard", False):
        return

    def hook(args):
        if isinstance(args.exc_value, OSError) and type(args.thread).__name__ == "_AsyncWriterThread":
            return
        previous(args)

    hook._quiets_tensorboard = True
    threading.excepthook = hook


class WriteGuardedLogger:
    """A TorchRL logger whose failed writes (``OSError``: a full disk) raise
    :class:`LoggerNotWritten`, one line naming the log folder, instead of an error without a path
    after TensorBoard's writer-thread tracebacks. After that failure, the logger writes nothing
    more (its ``close`` would fail the same way)."""

    def __init__(self, logger: Logger, *, backend: str, folder: Path):
        self.logger, self.backend, self.folder = logger, backend, folder
        self.failed = False
        if backend == "tensorboard":
            _quiet_writer_thread_errors()

    def __getattr__(self, name):
        return getattr(self.logger, name)

    def _guarded(self, method: str, *args, **kwargs):
        if self.failed:
            return None
        try:
            return getattr(self.logger, method)(*args, **kwargs)
        except OSError as err:
            self.failed = True
            self._discard()
            raise LoggerNotWritten(
                f"logger={self.backend}: could not write to {self.folder}: {err.strerror or err}; the curves "
                "logged before are kept there"
            ) from None

    def _discard(self) -> None:
        """Close the logger's files now, dropping what cannot be written: closed at exit instead
        (TorchRL's CSV experiment's ``__del__``), they would print the same error again."""
        experiment = getattr(self.logger, "experiment", None)
        files = getattr(experiment, "files", None)
        for file in list(files.values()) if isinstance(files, dict) else ():
            try:
                file.close()
            except OSError:
                pass
        if isinstance(files, dict):
            files.clear()
        if files is None and experiment is not None and callable(getattr(experiment, "close", None)):
            try:
                experiment.close()
            except Exception:
                pass

    def log_scalar(self, *args, **kwargs):
        return self._guarded("log_scalar", *args, **kwargs)

    def log_metrics(self, *args, **kwargs):
        return self._guarded("log_metrics", *args, **kwargs)

    def log_hparams(self, *args, **kwargs):
        return self._guarded("log_hparams", *args, **kwargs)

    def log_histogram(self, *args, **kwargs):
        return self._guarded("log_histogram", *args, **kwargs)

    def close(self):
        return self._guarded("close")


class ResumedTensorboardLogger(TensorboardLogger):
    """TorchRL's ``TensorboardLogger`` for a resumed run: its ``SummaryWriter`` purges the events
    at and after ``purge_step`` from the curves (TensorBoard hides them)."""

    def __init__(self, exp_name: str, log_dir: str, *, purge_step: int):
        self.purge_step = int(purge_step)
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(log_dir=str(Path(self.log_dir) / self.exp_name), purge_step=self.purge_step)


def set_aside_csv_rows_after(scalars_dir: Path, step: int) -> None:
    """Move the rows logged after ``step`` out of each CSV scalar file under ``scalars_dir``
    (appended to ``<file>.superseded``)."""
    if not scalars_dir.is_dir():
        return
    for path in sorted(scalars_dir.rglob("*.csv")):
        kept, later = [], []
        for line in path.read_text().splitlines(keepends=True):
            head = line.split(",", 1)[0]
            (later if head.strip().lstrip("-").isdigit() and int(head) > step else kept).append(line)
        if not later:
            continue
        with open(path.with_name(path.name + ".superseded"), "a") as file:
            file.writelines(later)
        staged = path.with_name(f".{path.name}.tmp")
        staged.write_text("".join(kept))
        os.replace(staged, path)


class PhaseTimer:
    """Accumulates wall-clock seconds per named phase; ``pop()`` returns and resets them,
    ``cumulative`` keeps the totals since the start."""

    def __init__(self) -> None:
        self._totals: dict[str, float] = defaultdict(float)
        self.cumulative: dict[str, float] = defaultdict(float)

    @contextmanager
    def __call__(self, phase: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            elapsed = time.perf_counter() - start
            self._totals[phase] += elapsed
            self.cumulative[phase] += elapsed

    def pop(self) -> dict[str, float]:
        totals, self._totals = dict(self._totals), defaultdict(float)
        return totals


class TrainingMetrics:
    """What the recipe logs between two logging points: finished training episodes and the
    mean loss outputs of each round of updates. ``pop()`` returns the scalars and resets."""

    def __init__(self) -> None:
        self._returns, self._lengths, self._losses, self._task = [], [], [], []
        self._friction_scale = None

    def add_episodes(self, batch) -> None:
        """Record the episodes that end in a collected (flat) batch (``RewardSum`` return), the
        robot tasks' per-episode metrics and the friction scale the envs ran with."""
        from torchrl_csac.dynamics import logged_scale
        from torchrl_csac.robots import episode_metrics

        done = batch["next", "done"].squeeze(-1)
        if done.any():
            self._returns.append(batch["next", "episode_reward"][done].reshape(-1).float())
            self._lengths.append(batch["next", "step_count"][done].reshape(-1).float())
            self._task.append(episode_metrics(batch))
        scale = logged_scale(batch)
        self._friction_scale = scale if scale is not None else self._friction_scale

    def add_losses(self, mean_out) -> None:
        """Record the mean loss-module output of one round of updates."""
        self._losses.append(mean_out)

    def pop(self) -> dict[str, float]:
        import torch

        scalars: dict[str, float] = {}
        if self._returns:
            scalars["train/episode_return"] = torch.cat(self._returns).mean().item()
            scalars["train/episode_length"] = torch.cat(self._lengths).mean().item()
        if self._losses:
            mean = torch.stack(self._losses).mean(0)
            for key, value in mean.items():
                prefix = "loss/" if key.startswith("loss_") else "train/"
                scalars[prefix + key] = value.float().mean().item()
        scalars.update(_task_scalars("train", self._task))
        if self._friction_scale is not None:
            scalars["train/friction_scale"] = self._friction_scale
        self._returns, self._lengths, self._losses, self._task = [], [], [], []
        return scalars


def _task_scalars(prefix: str, parts: list) -> dict[str, float]:
    """``prefix/<metric>`` for the robot tasks' episode metrics (success, collisions, ...)."""
    from torchrl_csac.robots import task_metrics

    return {f"{prefix}/{name}": value for name, value in task_metrics(parts).items()}
