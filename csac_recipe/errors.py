"""The recipe's errors, and how the command line reports them: one line, ``error: ...``.

Every error a user can cause or meet (a config value, a damaged checkpoint, a run folder in use
or not writable, a dead collector worker, a NaN loss) ends the command line with one line on
stderr and an exit status: ``2`` when the run is refused at start-up, ``1`` when it fails while
training, ``130`` on a second SIGINT/SIGTERM, ``130``/``143`` on a SIGINT/SIGTERM during set-up
(before the run trains: nothing is saved, no run folder is left). A run stopped by its first signal saves a checkpoint
and exits with the shell's status for that signal (``130`` SIGINT, ``143`` SIGTERM), so that
``train.py ... && next`` and job schedulers tell a stopped run from a finished one.
``TORCHRL_CSAC_DEBUG=1`` prints the traceback above that line.
"""
from __future__ import annotations

import os
import signal
import sys
import traceback
from contextlib import contextmanager

__all__ = ["DEBUG_ENV", "Interrupted", "RecipeError", "StartupError", "command_line", "error_line", "interruptible",
           "one_line_errors", "stopped_status"]

#: Environment variable: ``1`` prints the full traceback above the one-line error.
DEBUG_ENV = "TORCHRL_CSAC_DEBUG"


class RecipeError(RuntimeError):
    """An error a user can cause or meet while training; its message is one line."""

    exit_status = 1


class LearnerIntact(RecipeError):
    """The run must stop, but the learner's state is sound (a collector worker or a logger
    failed, not the update): the training loop checkpoints it before the error ends the run, so
    that ``resume=`` continues from there."""


class StartupError(RecipeError):
    """The run is refused before anything is trained or written (exit status 2)."""

    exit_status = 2


def debugging() -> bool:
    return os.environ.get(DEBUG_ENV, "").strip().lower() not in ("", "0", "false", "no")


def error_line(err: BaseException) -> str:
    """The one line that reports ``err``: the recipe's own message, an OS error's reason and
    path, or the type and first line of anything else."""
    from torchrl.checkpoint import CheckpointError

    from csac_recipe.config import ConfigError

    if isinstance(err, (RecipeError, ConfigError)):
        text = str(err)
    elif isinstance(err, OSError) and err.strerror:
        paths = [str(p) for p in (err.filename, err.filename2) if p is not None]
        text = f"{err.strerror}: {' -> '.join(paths)}" if paths else err.strerror
    elif isinstance(err, CheckpointError):
        text = f"checkpoint: {err}"
    else:
        text = f"{type(err).__name__}: {err} ({DEBUG_ENV}=1 prints the traceback)"
    lines = [line.strip() for line in text.splitlines() if line.strip()] or [type(err).__name__]
    return "error: " + " ".join(lines)


def stopped_status(stopped_by: str) -> int:
    """The exit status of a run that ended as ``stopped_by`` says (``"done"`` or a signal name such
    as ``"SIGTERM"``): 0 when it finished, else 128 + the signal's number, as a shell reports a
    process that the signal ended."""
    return 0 if stopped_by == "done" else 128 + signal.Signals[stopped_by].value


def exit_status(err: BaseException) -> int:
    from csac_recipe.config import ConfigError

    if isinstance(err, ConfigError):
        return 2
    return int(getattr(err, "exit_status", 1))


def _report(err: BaseException) -> int:
    if debugging():
        traceback.print_exception(err)
    print(error_line(err), file=sys.stderr, flush=True)
    return exit_status(err)


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM that arrived while no stop was being handled (during set-up, or while
    the last checkpoint is written): the command line ends at once, as the signal asks."""

    def __init__(self, signal_name: str):
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.run_folder = _hydra_run_folder()  # Hydra forgets it as the exception leaves its run


def _hydra_run_folder() -> tuple[str, str | None, str] | None:
    """``(run folder, Hydra's subfolder, log name)`` of the Hydra run in progress, if any."""
    try:
        from hydra.core.hydra_config import HydraConfig

        if not HydraConfig.initialized():
            return None
        hydra_cfg = HydraConfig.get()
        return str(hydra_cfg.runtime.output_dir), hydra_cfg.output_subdir, f"{hydra_cfg.job.name}.log"
    except Exception:
        return None


def _raise_interrupted(signal_number: int, frame) -> None:
    raise Interrupted(signal.Signals(signal_number).name)


@contextmanager
def interruptible():
    """SIGINT and SIGTERM raise :class:`Interrupted` in the block (a run's ``StopOnSignal``
    replaces this while it trains): the first signal during set-up is an interruption, reported
    as such, after the block's cleanups (no run folder is left). Python's own SIGINT handler would
    raise a plain ``KeyboardInterrupt``, and SIGTERM would end the process without a line."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)


def _interrupted(err: KeyboardInterrupt) -> int:
    if debugging():
        traceback.print_exception(err)
    if isinstance(err, Interrupted):
        print(f"error: interrupted by {err.signal_name}: nothing was saved since the last checkpoint (none, if "
              "the run had not started training)", file=sys.stderr, flush=True)
        return 128 + signal.Signals[err.signal_name].value
    print("error: interrupted by a second signal: nothing was saved since the last checkpoint",
          file=sys.stderr, flush=True)
    return 130


@contextmanager
def one_line_errors():
    """Report an exception escaping the block in one line on stderr and exit with its status."""
    try:
        yield
    except KeyboardInterrupt as err:  # a second SIGINT/SIGTERM (the first one stops at the next batch)
        sys.exit(_interrupted(err))
    except Exception as err:
        sys.exit(_report(err))


def _remove_unused_run_folder(err: Interrupted) -> None:
    """After an interruption while Hydra was still writing the run folder (before the recipe's
    own start-up, which cleans up after itself), remove that folder if it holds only Hydra's files."""
    if err.run_folder is None:
        return
    try:
        from csac_recipe.runs import remove_if_unused

        folder, subdir, log_name = err.run_folder
        remove_if_unused(folder, hydra_subdir=subdir, log_name=log_name)
    except Exception:  # a second fault while reporting the first: keep the folder
        pass


def command_line(main) -> None:
    """Run a ``@hydra.main`` function as the command line, reporting in one line the errors Hydra
    meets before the function runs (a run folder that cannot be created or written): Hydra is
    asked to raise them (``HYDRA_FULL_ERROR``) rather than print its own traceback. Hydra's usage
    errors (an unknown group option, a malformed override) keep Hydra's message."""
    user_full_error = bool(os.environ.get("HYDRA_FULL_ERROR"))
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        with interruptible():
            main()
    except KeyboardInterrupt as err:
        if isinstance(err, Interrupted):
            _remove_unused_run_folder(err)
        sys.exit(_interrupted(err))
    except Exception as err:
        from hydra.errors import CompactHydraException
        from omegaconf.errors import OmegaConfBaseException

        if user_full_error:
            raise
        if isinstance(err, CompactHydraException):
            if debugging():
                traceback.print_exception(err)
            sys.stderr.write(f"error: {err}\n")
            if isinstance(err.__cause__, OmegaConfBaseException):
                sys.stderr.write(f"{err.__cause__}\n")
            sys.exit(2)
        sys.exit(_report(err))
