"""Logger builder (TorchRL's TensorBoard / CSV loggers, or none) and a per-phase wall-clock timer."""
from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from torchrl.record.loggers import Logger, get_logger

__all__ = ["LOGGERS", "make_logger", "PhaseTimer"]

LOGGERS = ("tensorboard", "csv", "none")


def make_logger(
    logger_cfg: Mapping[str, Any], *, run_dir: str | Path, state_dict: Mapping[str, Any] | None = None
) -> Logger | None:
    """TorchRL logger writing under ``<run_dir>/<logger.subdir>/<logger.exp_name>``.

    ``state_dict`` (from a checkpoint) reattaches to the saved log folder so a resumed run keeps
    appending to the same curves.
    """
    backend = logger_cfg["backend"]
    if backend == "none":
        return None
    return get_logger(
        backend,
        logger_name=str(Path(run_dir) / logger_cfg["subdir"]),
        experiment_name=str(logger_cfg["exp_name"]),
        state_dict=state_dict,
    )


class PhaseTimer:
    """Accumulates wall-clock seconds per named phase; ``pop()`` returns and resets them."""

    def __init__(self) -> None:
        self._totals: dict[str, float] = defaultdict(float)

    @contextmanager
    def __call__(self, phase: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self._totals[phase] += time.perf_counter() - start

    def pop(self) -> dict[str, float]:
        totals, self._totals = dict(self._totals), defaultdict(float)
        return totals
