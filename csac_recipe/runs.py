"""Starting a run of the command line: its run folder, its checkpoint, its config.

:func:`start_run` does what comes before training, in an order that never loses data:

1. locks the run folder (:class:`RunFolderLock`): a run folder belongs to one live run; a second
   run into it is refused with one line naming the other run's PID. The lock is an ``flock`` on
   ``<run folder>/run.lock``, which the kernel releases when its process dies (even by
   ``kill -9``), so a killed run's lock file never blocks a resume;
2. a new run refuses a run folder that already holds an earlier run's checkpoints;
3. with ``resume=``, locks the resumed run's folder too, finds its checkpoint and verifies it
   before reading anything (:func:`csac_recipe.checkpoint.find_checkpoint`), then builds
   the config (:func:`csac_recipe.checkpoint.resumed_run_config`);
4. validates the config (with the resumed frame count: a run must have frames left to learn);
5. only then changes files: sets aside the checkpoints newer than the resumed one and removes
   leftovers of an interrupted save.

A run refused at start-up removes the run folder Hydra created for it, when that folder holds
nothing but Hydra's own files.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import socket
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

from csac_recipe.errors import Interrupted, StartupError

__all__ = ["LOCK_NAME", "Run", "RunFolderCallback", "RunFolderInUse", "RunFolderLock", "remove_if_unused", "start_run"]

#: The lock file of a run folder (removed when the run ends).
LOCK_NAME = "run.lock"
_HYDRA_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}


class RunFolderInUse(StartupError):
    """Another live run holds the run folder's lock."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunFolderLock:
    """An exclusive lock on a run folder for the life of this process.

    ``acquire()`` takes ``flock`` on ``<folder>/run.lock`` and writes this process's PID, host
    and command line into it; it raises :class:`RunFolderInUse` naming the holder if another
    process holds it. The kernel drops the lock when the holder exits or is killed, so a lock file
    left by a dead run is taken over. On file systems without ``flock`` the PID in the file is
    checked instead (on the same host). Re-entrant within a process.
    """

    _held: dict[Path, list] = {}  # path -> [fd, count]

    def __init__(self, folder: str | Path):
        self.folder = Path(folder).absolute()
        self.path = self.folder / LOCK_NAME

    def acquire(self) -> RunFolderLock:
        held = self._held.get(self.path)
        if held is not None:
            held[1] += 1
            return self
        self.folder.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                import fcntl

                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = self._read(fd)
                os.close(fd)
                raise RunFolderInUse(self._in_use(holder)) from None
            except (ImportError, OSError) as err:  # no flock here: fall back on the PID
                if isinstance(err, OSError) and err.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                    os.close(fd)
                    raise
                holder = self._read(fd)
                if holder.get("host") == socket.gethostname() and holder.get("pid") not in (None, os.getpid()) \
                        and _pid_alive(int(holder["pid"])):
                    os.close(fd)
                    raise RunFolderInUse(self._in_use(holder)) from None
            # The previous holder removes the file as it releases: lock the file now at that path.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        holder = {"pid": os.getpid(), "host": socket.gethostname(),
                  "started": time.strftime("%Y-%m-%d %H:%M:%S"), "command": " ".join(sys.argv)[:500]}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(holder) + "\n").encode(), 0)
        self._held[self.path] = [fd, 1]
        return self

    def release(self) -> None:
        held = self._held.get(self.path)
        if held is None:
            return
        held[1] -= 1
        if held[1]:
            return
        del self._held[self.path]
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        os.close(held[0])  # closing drops the flock

    @staticmethod
    def _read(fd: int) -> dict[str, Any]:
        try:
            holder = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        except ValueError:
            return {}
        return holder if isinstance(holder, dict) else {}

    def _in_use(self, holder: dict[str, Any]) -> str:
        who = f"PID {holder.get('pid', 'unknown')}"
        if holder.get("host") and holder["host"] != socket.gethostname():
            who += f" on {holder['host']}"
        since = f", since {holder['started']}" if holder.get("started") else ""
        return (f"run folder {self.folder} is in use by another run ({who}{since}): "
                "wait for it to end, or choose another hydra.run.dir")


def remove_if_unused(folder: str | Path, *, hydra_subdir: str | None = ".hydra", log_name: str = "train.log") -> bool:
    """Remove a run folder that holds nothing but what Hydra wrote as the run started (its
    ``.hydra/`` files and an empty log), and the parent folders Hydra created for it below the
    working directory; returns whether it was removed."""
    folder = Path(folder).absolute()
    if not folder.is_dir():
        return False
    allowed = {log_name} | ({hydra_subdir} if hydra_subdir else set())
    if not {p.name for p in folder.iterdir()} <= allowed:
        return False
    hydra = folder / hydra_subdir if hydra_subdir else None
    if hydra is not None and hydra.exists():
        if not hydra.is_dir() or not {p.name for p in hydra.iterdir()} <= _HYDRA_FILES:
            return False
    log = folder / log_name
    if log.exists() and (not log.is_file() or log.stat().st_size):
        return False
    shutil.rmtree(folder)
    cwd, parent = Path.cwd().absolute(), folder.parent
    while cwd in parent.parents:
        try:
            parent.rmdir()
        except OSError:
            break
        parent = parent.parent
    return True


class RunFolderCallback(Callback):
    """Hydra callback (``hydra.callbacks``) that checks and locks a single run's folder before Hydra
    writes its ``.hydra/`` files into it, so that a refused run leaves another run's ``.hydra/``
    untouched (Hydra turns a callback's exceptions into warnings: a refusal exits here, with its
    one line). :func:`start_run` takes the same (re-entrant) lock, with or without it::

        hydra:
          callbacks:
            run_folder:
              _target_: csac_recipe.runs.RunFolderCallback
    """

    def __init__(self) -> None:
        self._lock: RunFolderLock | None = None

    def on_run_start(self, config, **kwargs) -> None:
        from omegaconf import OmegaConf

        from csac_recipe.errors import one_line_errors

        try:
            run_dir = Path(str(OmegaConf.select(config, "hydra.run.dir", throw_on_resolution_failure=True)))
        except Exception:  # a run folder this callback cannot resolve: start_run still checks it
            return
        with one_line_errors():
            lock = RunFolderLock(run_dir).acquire()
            try:
                if not OmegaConf.select(config, "resume", default=None):
                    refuse_earlier_checkpoints(run_dir)
            except BaseException:
                lock.release()
                raise
            self._lock = lock

    def on_run_end(self, config, **kwargs) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None


def refuse_earlier_checkpoints(run_dir: Path) -> None:
    """A new run does not start in a run folder that holds an earlier run's checkpoints."""
    from csac_recipe.checkpoint import checkpoints_in

    found = checkpoints_in(run_dir / "checkpoints")
    if found:
        raise StartupError(
            f"run folder {run_dir} already holds the checkpoints of an earlier run (newest: {found[-1][1].name}): "
            f"continue it with resume={run_dir / 'checkpoints'}, or choose another hydra.run.dir"
        )


@dataclass
class Run:
    """What :func:`start_run` hands to ``train``."""

    dir: str
    cfg: dict
    saved_cfg: dict
    resume_path: Path | None
    choices: dict


def _warn(lines) -> None:
    for line in lines:
        print(line, file=sys.stderr, flush=True)


@contextmanager
def start_run(cfg, hydra_cfg, conf_dir: str | Path):
    """Start a command-line run (see the module's docstring); yields a :class:`Run`.

    Args:
        cfg: the config Hydra composed for this command line.
        hydra_cfg: Hydra's config of the run (``HydraConfig.get()``).
        conf_dir: the recipe's ``conf/`` folder.
    """
    from hydra.utils import to_absolute_path
    from omegaconf import OmegaConf

    from csac_recipe.checkpoint import (
        config_groups,
        find_checkpoint,
        is_checkpoint_path,
        read_run_state,
        recorded_run_folder,
        refuse_shape_changes,
        remove_leftovers,
        resumed_run_config,
    )
    from csac_recipe.config import validate

    run_dir = Path(hydra_cfg.runtime.output_dir)
    locks: list[RunFolderLock] = []
    owns_run_dir = started = False
    notes: list[str] = []

    def lock(folder: Path) -> None:
        locks.append(RunFolderLock(folder).acquire())

    try:
        lock(run_dir)
        owns_run_dir = True
        groups = config_groups(conf_dir)
        choices = {g: str(o) for g, o in hydra_cfg.runtime.choices.items() if g in groups and o is not None}
        resume, resumed_frames = None, 0
        if cfg.resume:
            where = Path(to_absolute_path(cfg.resume))
            folder = where.parent if is_checkpoint_path(where) else where
            lock(folder.parent if folder.name == "checkpoints" else folder)
            resume = find_checkpoint(where)
            cfg, choices = resumed_run_config(cfg, resume.path, list(hydra_cfg.overrides.task), conf_dir)
            state = read_run_state(resume.path)
            resumed_frames = int(state["frames"])
            lock(Path(state["run_dir"]))
            recorded = recorded_run_folder(resume.path)
            if recorded and Path(recorded).absolute() != Path(state["run_dir"]):
                notes.append(f"note: {resume.path.name} was written in run folder {recorded}; this run writes into "
                             f"{state['run_dir']}, the folder that holds it")
        else:
            refuse_earlier_checkpoints(run_dir)
        plain = validate(cfg, resumed_frames=resumed_frames)
        if resume is not None:
            refuse_shape_changes(plain, resume.path)
            _warn(notes)
            _warn(resume.set_aside())
        _warn(remove_leftovers((resume.path.parent if resume is not None else run_dir / "checkpoints")))
        started = True
        yield Run(dir=str(run_dir), cfg=plain, saved_cfg=OmegaConf.to_container(cfg, resolve=False),
                  resume_path=resume.path if resume is not None else None, choices=choices)
    except BaseException as err:
        # An interruption while the run sets up (its envs, networks, workers) leaves no folder
        # either: remove_if_unused keeps a folder that holds anything the run wrote.
        if (not started or isinstance(err, Interrupted)) and owns_run_dir:
            for held in reversed(locks):
                held.release()
            locks.clear()
            remove_if_unused(run_dir, hydra_subdir=hydra_cfg.output_subdir, log_name=f"{hydra_cfg.job.name}.log")
        raise
    finally:
        for held in reversed(locks):
            held.release()
