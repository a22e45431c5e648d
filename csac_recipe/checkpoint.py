"""Run checkpoints through ``torchrl.checkpoint``, verified before they are restored.

One :class:`~torchrl.checkpoint.Checkpoint` holds everything a resumed run needs:

========================  =====================================================================
``loss``                  networks, target critics, CSAC prior policy, log α, log β, counters
``optimizer``             Adam state of every parameter group
``target_updater``        the ``SoftUpdate`` state
``run_state``             frame / update counters and the run folder the logs go to
``rng``                   Python, NumPy and Torch RNG states (``GlobalRNGState``)
``config``                the unresolved config, for ``resume_config``
``replay_buffer``         only with ``checkpoint.include_replay_buffer=true``
========================  =====================================================================

Saves are atomic (staged folder, then renamed) and rotated (``checkpoint.keep_last``).

What this module adds to ``torchrl.checkpoint``:

- **An inventory** (:class:`VerifiedCheckpoint`): every checkpoint holds ``inventory.json``, the
  size and SHA-256 of each of its files, written into the staged folder before it is renamed into
  place. TorchRL's manifest lists the files but not their sizes or contents, and loading a
  truncated tensor file extends it with zeros: a damaged checkpoint would resume silently.
- **Verification before anything is read** (:func:`find_checkpoint`, :func:`check_checkpoint`,
  :class:`VerifiedRunCheckpointer`): a ``checkpoints/`` folder resumes from its newest intact
  checkpoint, naming the damaged ones it skipped; a damaged checkpoint given by path is refused.
- **Nothing skipped is overwritten**: before a resumed run writes, the checkpoints newer than the
  one it resumed (damaged, or the future of an older checkpoint resumed on purpose) are renamed
  out of the rotation (``<name>.damaged``, ``<name>.superseded``), and leftovers of an interrupted
  save (``.<name>.stage-*``, ``.<name>.delete-*``) are removed.
- **Group choices**: the manifest's metadata records the run's config-group choices (``env``,
  ``loss``, ...), so ``resume=`` can tell a repeated choice from a switch
  (:func:`resumed_run_config`).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    GlobalRNGState,
    RunCheckpointer,
    StateDictCheckpointAdapter,
    resume_config,
)

from csac_recipe.errors import RecipeError, StartupError

__all__ = [
    "CheckpointDamaged", "CheckpointNotWritten", "CheckpointRefused", "DATA_SUFFIXES", "INVENTORY",
    "SWITCHABLE_GROUPS", "DataOnlyStateDictAdapter", "ResumePoint", "VerifiedCheckpoint", "VerifiedRunCheckpointer",
    "check_checkpoint", "checkpoints_in", "complete_resumed_config", "find_checkpoint", "load_run",
    "make_checkpointer", "read_run_state", "refuse_code", "refuse_shape_changes", "remove_leftovers",
    "resolve_checkpoint_path", "resumed_run_config", "run_folder_of", "set_run_folder",
]

#: The file of a checkpoint that records the size and SHA-256 of each of its other files.
INVENTORY = "inventory.json"
_MANIFEST = "manifest.json"
_ROTATED = re.compile(r"checkpoint-(\d+)(\.torchrl)?")
#: Temporary folders of a save (torchrl.checkpoint's and this module's): staged, being deleted,
#: moved aside while replaced, or a zip being written.
_LEFTOVER = re.compile(r"\..+\.(stage|delete|backup|archive)-[0-9a-f]{32}")

#: Config groups a resumed run may switch to another option (``logger=tensorboard``,
#: ``eval=none``, ...): they set how the run is collected, evaluated, logged and saved. The other
#: groups (``env``, ``loss``, ``network``, ``optim``, ``replay_buffer``) define what it learns and
#: come from the checkpoint.
SWITCHABLE_GROUPS = ("collector", "eval", "logger", "checkpoint")


class CheckpointDamaged(StartupError):
    """A checkpoint is missing a file, or a file differs from its recorded size or SHA-256."""


class CheckpointRefused(StartupError):
    """A checkpoint holds a file that is not data (a pickle, a ``torch.save`` file): loading it
    could run code, so nothing of it is loaded."""


# ---------------------------------------------------------------------------------------------
# What a checkpoint may hold

#: The only files a checkpoint may hold: JSON (read with ``json``) and raw tensor bytes (mapped
#: with ``torch.from_file``). Everything else that TorchRL and tensordict can write into one (a
#: non-tensor entry's ``other.pickle``, a replay buffer's ``prefetch.pkl``, a ``torch.save`` file)
#: is read with pickle, which runs whatever code the file names. The SHA-256 inventory does not
#: help: whoever edits a checkpoint can rewrite it.
DATA_SUFFIXES = (".json", ".memmap")


def _code_files(path: Path) -> list[str]:
    """The files of a checkpoint (a folder, or an archive) that are not data."""
    if path.is_dir():
        names = [p.relative_to(path).as_posix() for p in sorted(path.rglob("*")) if p.is_file() or p.is_symlink()]
        links = {p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_symlink()}
    else:
        import zipfile

        try:
            with zipfile.ZipFile(path) as archive:
                names = [n for n in archive.namelist() if not n.endswith("/")]
        except (OSError, zipfile.BadZipFile):
            return []  # not an archive: the manifest check says what it is
        links = set()
    return [n for n in names if n in links or not n.endswith(DATA_SUFFIXES)]


def refuse_code(path: str | Path) -> None:
    """Refuse a checkpoint that holds anything but JSON and tensor files, before anything of it is
    read (:class:`CheckpointRefused`, naming the first such file). A symbolic link counts as code:
    it could lead the loader to a file outside the checkpoint."""
    path = Path(path)
    found = _code_files(path)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise CheckpointRefused(
            f"checkpoint {path} holds {found[0]}{more}, which is not data (a pickle or another file that can run code "
            f"when loaded): refused, nothing was loaded; a checkpoint may hold only {' and '.join(DATA_SUFFIXES)} files"
        )


# ---------------------------------------------------------------------------------------------
# The inventory


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for chunk in iter(lambda: file.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_inventory(root: Path) -> None:
    """Record the size and SHA-256 of every file below ``root`` in ``root/inventory.json``."""
    files = {
        path.relative_to(root).as_posix(): {"size": path.stat().st_size, "sha256": _sha256(path)}
        for path in sorted(root.rglob("*"))
        if path.is_file()
    }
    with open(root / INVENTORY, "w", encoding="utf-8") as file:
        json.dump({"files": files}, file, indent=1, sort_keys=True)
        file.write("\n")


def check_checkpoint(path: str | Path) -> str | None:
    """What is wrong with the checkpoint at ``path``, in a few words, or ``None`` when it is
    intact. Reads the manifest and the inventory and hashes every file; loads nothing.

    A checkpoint written without an inventory (by an older recipe) is checked for the files its
    manifest lists."""
    path = Path(path)
    if not path.exists():
        return "it does not exist"
    if not path.is_dir():  # an archive: TorchRL's manifest check only
        return None if Checkpoint.is_checkpoint(path) else "it is not a readable checkpoint archive"
    if not (path / _MANIFEST).is_file():
        return f"{_MANIFEST} is missing"
    try:
        manifest = Checkpoint.manifest(path)
    except (CheckpointError, OSError, TypeError, ValueError):
        return f"{_MANIFEST} is unreadable (truncated or not a checkpoint manifest)"
    listed = [
        f"{record['path']}/{name}" for record in manifest["components"].values() for name in record["files"]
    ]
    metadata = manifest.get("metadata")
    if not (isinstance(metadata, Mapping) and metadata.get("inventory")):
        missing = [name for name in listed if not (path / name).is_file()]
        return f"{missing[0]} is missing" if missing else None
    try:
        with open(path / INVENTORY, encoding="utf-8") as file:
            inventory = json.load(file)["files"]
        records = {str(k): (int(v["size"]), str(v["sha256"])) for k, v in inventory.items()}
    except FileNotFoundError:
        return f"{INVENTORY} is missing"
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return f"{INVENTORY} is unreadable"
    problems = [f"{name} is not in {INVENTORY}" for name in listed if name not in records]
    for name, (size, digest) in sorted(records.items()):
        file = path / name
        if not file.is_file():
            problems.append(f"{name} is missing")
        elif file.stat().st_size != size:
            problems.append(f"{name} has {file.stat().st_size} bytes, expected {size}")
        elif _sha256(file) != digest:
            problems.append(f"{name} does not match its recorded SHA-256")
    problems += [f"{name} is not data (it could run code when loaded)" for name in _code_files(path)]
    if not problems:
        return None
    return problems[0] + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "")


def _free_name(path: Path, tag: str) -> Path:
    """``<path>.<tag>``, or ``<path>.<tag>-N`` if that name is taken."""
    candidate, n = path.with_name(f"{path.name}.{tag}"), 1
    while candidate.exists():
        candidate, n = path.with_name(f"{path.name}.{tag}-{n}"), n + 1
    return candidate


class DataOnlyStateDictAdapter(StateDictCheckpointAdapter):
    """TorchRL's state-dict adapter, reading its tensordict payload with pickle disabled
    (``allow_pickle=False``): a non-tensor entry's ``other.pickle`` is an error, not code that
    runs. (:func:`refuse_code` refuses such a checkpoint before this is reached.)"""

    def load(self, component, path: Path, *, map_location, tensor_load_kwargs, args, kwargs):
        payload = path / self.state_directory
        if not payload.is_dir() or tensor_load_kwargs:
            return super().load(component, path, map_location=map_location, tensor_load_kwargs=tensor_load_kwargs,
                                args=args, kwargs=kwargs)
        import tensordict
        from torchrl.checkpoint._checkpoint import _decode_state_dict_value

        tensors = tensordict.load(payload, allow_pickle=False)
        with open(path / self.schema_filename, encoding="utf-8") as file:
            schema = json.load(file)
        component.load_state_dict(_decode_state_dict_value(schema, tensors, map_location), *args, **kwargs)
        return None


class VerifiedCheckpoint(Checkpoint):
    """TorchRL's :class:`~torchrl.checkpoint.Checkpoint` whose directory saves also hold
    ``inventory.json``, the size and SHA-256 of each file, written before the checkpoint is
    renamed into place (so a checkpoint without one is damaged). :func:`check_checkpoint`
    verifies it.

    Args:
        manifest_metadata: JSON-compatible entries added to the metadata of every save's manifest
            (the recipe records its config-group choices there).
        **kwargs: as for ``Checkpoint``.
    """

    def __init__(self, *, manifest_metadata: Mapping[str, Any] | None = None, **kwargs):
        super().__init__(**kwargs)
        self.manifest_metadata = dict(manifest_metadata or {})

    def _resolve_adapter(self, component):
        adapter = super()._resolve_adapter(component)
        if type(adapter) is StateDictCheckpointAdapter:
            return DataOnlyStateDictAdapter(adapter.payload_format, archive_compression=adapter.archive_compression)
        return adapter

    def save(self, path, *, format=None, metadata=None, **kwargs) -> Path:
        metadata = {**self.manifest_metadata, **(metadata or {})}
        if (format or self.format) != "directory":
            return super().save(path, format=format, metadata=metadata, **kwargs)
        destination = Path(path).expanduser().absolute()
        staged = destination.with_name(f".{destination.name}.stage-{uuid.uuid4().hex}")
        try:
            super().save(staged, format="directory", metadata={**metadata, "inventory": INVENTORY}, **kwargs)
            write_inventory(staged)
            if destination.exists():  # never written over: kept under another name
                os.replace(destination, _free_name(destination, "replaced"))
            os.replace(staged, destination)
        finally:
            if staged.exists():
                shutil.rmtree(staged, ignore_errors=True)
        return destination


class CheckpointNotWritten(RecipeError):
    """A checkpoint could not be written (a full disk, a folder that cannot be written)."""


def _tensor_bytes(value) -> int:
    import torch

    if isinstance(value, torch.Tensor):
        return value.numel() * value.element_size()
    if isinstance(value, Mapping):
        return sum(_tensor_bytes(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(_tensor_bytes(v) for v in value)
    return 0


def _buffer_bytes(buffer) -> int:
    """The bytes a replay buffer's dump writes: its storage at full capacity."""
    if isinstance(getattr(buffer, "buffers", None), list):  # a population's buffers
        return sum(_buffer_bytes(b) for b in buffer.buffers)
    storage = getattr(getattr(buffer, "_storage", None), "_storage", None)
    if storage is None:
        return 0
    try:
        return int(storage.bytes()) if hasattr(storage, "bytes") else _tensor_bytes(storage)
    except Exception:
        return 0


def expected_bytes(checkpoint: Checkpoint, exclude=()) -> int:
    """About how many bytes a save of ``checkpoint`` writes (its tensors, plus room for JSON)."""
    total = 0
    for name, value in checkpoint.components.items():
        if name in exclude:
            continue
        if hasattr(value, "_storage") or isinstance(getattr(value, "buffers", None), list):
            total += _buffer_bytes(value)
        elif callable(getattr(value, "state_dict", None)):
            try:
                total += _tensor_bytes(value.state_dict())
            except Exception:
                pass
    return int(total * 1.1) + 2**20


def _free_bytes(folder: Path) -> int | None:
    """Free bytes of the file system ``folder`` is (or will be) on."""
    for candidate in (folder, *folder.parents):
        if candidate.exists():
            try:
                return shutil.disk_usage(candidate).free
            except OSError:
                return None
    return None


class VerifiedRunCheckpointer(RunCheckpointer):
    """TorchRL's :class:`~torchrl.checkpoint.RunCheckpointer` that verifies the checkpoint it
    resumes from before restoring anything (:class:`CheckpointDamaged` otherwise), and reports a
    save that fails on the file system as :class:`CheckpointNotWritten`, naming the folder."""

    def restore(self, *, map_location: Any = None) -> bool:
        if self.resume_path is not None:
            refuse_code(self.resume_path)
            problem = check_checkpoint(self.resume_path)
            if problem is not None:
                raise CheckpointDamaged(f"checkpoint {self.resume_path} is damaged: {problem}")
        restored = super().restore(map_location=map_location)
        state = self.checkpoint.components.get("run_state")
        if restored and self.resume_path is not None and isinstance(state, dict) and "run_dir" in state:
            state["run_dir"] = str(run_folder_of(self.resume_path))  # the copy's folder, not the recorded one
        return restored

    def save(self, step: int, *, force: bool = False) -> Path | None:
        where = self.rotation.directory if self.rotation is not None else None
        due = step != self._last_step if force else step - self._last_step >= self.interval
        if where is not None and due:
            # Tensors are written through mmap: on a full disk the write is a SIGBUS that kills
            # the process, not an error. Check the room first.
            needed, free = expected_bytes(self.checkpoint, self.exclude), _free_bytes(Path(where))
            if free is not None and needed > free:
                raise CheckpointNotWritten(
                    f"could not write the checkpoint at {step} frames to {where}: No space left on device (it needs "
                    f"about {needed / 2**20:.1f} MiB, {free / 2**20:.1f} MiB are free); {self._kept()}")
        try:
            return super().save(step, force=force)
        except OSError as err:
            why = f"{err.strerror}: {err.filename}" if err.strerror and err.filename else (err.strerror or str(err))
            raise CheckpointNotWritten(
                f"could not write the checkpoint at {step} frames to {where or '?'}: {why}; {self._kept()}") from err

    def _kept(self) -> str:
        """What a failed save leaves: the newest checkpoint written before it, if any can be read."""
        try:
            kept = self.rotation.latest() if self.rotation is not None else None
        except OSError:  # the checkpoints folder is not a folder, or cannot be listed
            kept = None
        return f"kept: {kept}" if kept else "no earlier checkpoint"


def make_checkpointer(
    ckpt_cfg: Mapping[str, Any],
    *,
    directory: str | Path,
    loss,
    optimizer,
    target_updater,
    run_state: dict,
    config: Mapping[str, Any],
    replay_buffer=None,
    resume_path: str | Path | None = None,
    choices: Mapping[str, str] | None = None,
) -> RunCheckpointer:
    """Bind the run's components to a :class:`VerifiedRunCheckpointer`.

    Saving every ``checkpoint.every_frames`` frames (``0``: only at the end). When resuming,
    new checkpoints are written next to the resumed one. ``choices`` (the config-group choices,
    e.g. ``{"env": "pendulum"}``) go into every manifest's metadata.
    """
    checkpoint = VerifiedCheckpoint(
        manifest_metadata={"choices": dict(choices)} if choices else None,
        loss=loss,
        optimizer=optimizer,
        target_updater=target_updater,
        run_state=run_state,
        rng=GlobalRNGState(),
        config=dict(config),
    )
    if replay_buffer is not None:
        checkpoint.register("replay_buffer", replay_buffer)
    every = int(ckpt_cfg["every_frames"])
    return VerifiedRunCheckpointer(
        checkpoint,
        directory=str(directory),
        interval=every if every > 0 else 2**62,
        keep_last=int(ckpt_cfg["keep_last"]),
        exclude=() if ckpt_cfg["include_replay_buffer"] else ("replay_buffer",),
        resume_path=resume_path,
    )


# ---------------------------------------------------------------------------------------------
# Finding the checkpoint to resume from


def checkpoints_in(folder: str | Path) -> list[tuple[int, Path]]:
    """``(step, path)`` of every rotated checkpoint in ``folder`` (``checkpoint-<step>``),
    readable or not, oldest first."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = []
    for path in folder.iterdir():
        match = _ROTATED.fullmatch(path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found)


def is_checkpoint_path(path: Path) -> bool:
    """A single checkpoint (intact or not), rather than a folder of checkpoints."""
    if path.is_file():
        return True
    return path.is_dir() and any((path / name).exists() for name in (_MANIFEST, INVENTORY, "components"))


@dataclass
class ResumePoint:
    """The checkpoint a run resumes from, and the checkpoints newer than it in its folder."""

    path: Path
    #: ``(path, what is wrong)`` of the damaged checkpoints newer than ``path``
    damaged: list[tuple[Path, str]] = field(default_factory=list)
    #: intact checkpoints newer than ``path`` (an older checkpoint resumed on purpose)
    superseded: list[Path] = field(default_factory=list)

    def set_aside(self) -> list[str]:
        """Rename the newer checkpoints out of the rotation, so that the resumed run neither
        deletes nor writes over them; returns one line per checkpoint, saying so."""
        lines = []
        for path, problem in self.damaged:
            kept = _free_name(path, "damaged")
            os.replace(path, kept)
            lines.append(f"warning: skipped damaged checkpoint {path}: {problem}; kept as {kept.name}, "
                         f"resuming from {self.path.name}")
        for path in self.superseded:
            kept = _free_name(path, "superseded")
            os.replace(path, kept)
            lines.append(f"warning: {path.name} is newer than the resumed {self.path.name}: kept as {kept.name}, "
                         "out of the rotation")
        self.damaged, self.superseded = [], []
        return lines


def find_checkpoint(path: str | Path) -> ResumePoint:
    """The checkpoint to resume from: ``path`` itself, verified, or the newest intact checkpoint
    of a ``checkpoints/`` folder (or of a run folder holding one).

    Raises:
        CheckpointDamaged: ``path`` is a damaged checkpoint, or a folder without an intact one.
        StartupError: there is no checkpoint at ``path``.
    """
    path = Path(path).expanduser().absolute()
    if is_checkpoint_path(path):
        refuse_code(path)
        problem = check_checkpoint(path)
        if problem is not None:
            intact = (p for _, p in reversed(checkpoints_in(path.parent)) if p != path and check_checkpoint(p) is None)
            newest = next(intact, None)
            hint = f"; the newest intact checkpoint next to it is {newest}" if newest else ""
            raise CheckpointDamaged(f"checkpoint {path} is damaged: {problem}{hint}")
        match = _ROTATED.fullmatch(path.name)
        point = ResumePoint(path)
        if match:
            for step, newer in checkpoints_in(path.parent):
                if step > int(match.group(1)):
                    problem = check_checkpoint(newer)
                    if problem is None:
                        point.superseded.append(newer)
                    else:
                        point.damaged.append((newer, problem))
        return point
    folder = path / "checkpoints" if not checkpoints_in(path) and (path / "checkpoints").is_dir() else path
    candidates = checkpoints_in(folder)
    if not candidates:
        raise StartupError(f"resume={path}: no checkpoint there (expected a checkpoint or a checkpoints/ folder)")
    damaged = []
    for _, candidate in reversed(candidates):
        refuse_code(candidate)  # refused, not skipped: someone put it there
        problem = check_checkpoint(candidate)
        if problem is None:
            return ResumePoint(candidate, damaged=damaged)
        damaged.append((candidate, problem))
    raise CheckpointDamaged(
        f"no intact checkpoint in {folder}: " + "; ".join(f"{p.name}: {problem}" for p, problem in damaged)
    )


def resolve_checkpoint_path(path: str | Path) -> Path:
    """The checkpoint at ``path``, or the newest intact checkpoint of a ``checkpoints/`` folder
    (:func:`find_checkpoint`; raises :class:`CheckpointDamaged` for a damaged one)."""
    return find_checkpoint(path).path


def remove_leftovers(folder: str | Path) -> list[str]:
    """Remove what an interrupted save left in a checkpoints folder (staged or half-deleted
    checkpoints); returns a line naming them, if any. Only for a folder this run owns."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed, size = [], 0
    for path in sorted(folder.iterdir()):
        if _LEFTOVER.fullmatch(path.name):
            if path.is_dir() and not path.is_symlink():
                size += sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
                shutil.rmtree(path)
            else:
                size += path.lstat().st_size
                path.unlink()
            removed.append(path.name)
    if not removed:
        return []
    return [f"note: removed {len(removed)} leftover(s) of an interrupted save from {folder} "
            f"({size / 2**20:.1f} MiB): {', '.join(removed)}"]


# ---------------------------------------------------------------------------------------------
# The config of a resumed run


def recorded_run_folder(path: str | Path) -> str | None:
    """The run folder a checkpoint's ``run_state`` records (where its run logged)."""
    state = Checkpoint.read_component(path, "run_state", default={})
    return state.get("run_dir") if isinstance(state, Mapping) else None


def run_folder_of(path: str | Path) -> Path:
    """The run folder a run resumed from the checkpoint at ``path`` writes into: the folder that
    holds its ``checkpoints/`` folder, wherever the checkpoint was written. A copied run (``cp -a``,
    a folder received from another machine) then logs into the copy, never into the original's
    folder, whose absolute path the checkpoint records. A checkpoint outside a ``checkpoints/``
    folder keeps its recorded folder (:func:`set_run_folder` sets it)."""
    path = Path(path).absolute()
    if path.parent.name == "checkpoints":
        return path.parent.parent
    recorded = recorded_run_folder(path)
    return Path(recorded) if recorded else path.parent


def read_run_state(path: str | Path) -> dict[str, Any]:
    """The ``run_state`` component (frame counters, run folder) of a checkpoint; its ``run_dir`` is
    the folder a resumed run writes into (:func:`run_folder_of`)."""
    path = resolve_checkpoint_path(path)
    state = dict(Checkpoint.read_component(path, "run_state"))
    state["run_dir"] = str(run_folder_of(path))
    return state


def set_run_folder(path: str | Path, run_dir: str | Path) -> None:
    """Point an intact checkpoint's recorded run folder (``run_state.run_dir``, where a resumed
    run writes its logs) at ``run_dir``, and record the new file in its inventory: a fork of a run
    resumes from a copy of one of its checkpoints into a folder of its own. Editing the file by
    hand would leave the checkpoint damaged (its size and SHA-256 no longer match)."""
    path = Path(path)
    problem = check_checkpoint(path)
    if problem is not None:
        raise CheckpointDamaged(f"checkpoint {path} is damaged: {problem}")
    record = Checkpoint.manifest(path)["components"]["run_state"]
    value = path / record["path"] / "value.json"
    state = json.loads(value.read_text(encoding="utf-8"))
    state["run_dir"] = str(Path(run_dir).absolute())
    staged = value.with_name(f".{value.name}.stage-{uuid.uuid4().hex}")
    staged.write_text(json.dumps(state, indent=2, sort_keys=True), encoding="utf-8")
    os.replace(staged, value)
    if (path / INVENTORY).exists():
        inventory = json.loads((path / INVENTORY).read_text(encoding="utf-8"))
        name = value.relative_to(path).as_posix()
        inventory["files"][name] = {"size": value.stat().st_size, "sha256": _sha256(value)}
        staged = path / f".{INVENTORY}.stage-{uuid.uuid4().hex}"
        staged.write_text(json.dumps(inventory, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(staged, path / INVENTORY)


def recorded_choices(path: str | Path) -> dict[str, str]:
    """The config-group choices a checkpoint's manifest records (none before the recipe recorded them)."""
    metadata = Checkpoint.manifest(path).get("metadata")
    choices = metadata.get("choices") if isinstance(metadata, Mapping) else None
    return dict(choices) if isinstance(choices, Mapping) else {}


def config_groups(conf_dir: str | Path) -> dict[str, list[str]]:
    """The recipe's config groups and their options: ``{"env": ["ant", ...], ...}``."""
    return {
        d.name: sorted(p.stem for p in d.glob("*.yaml"))
        for d in sorted(Path(conf_dir).iterdir())
        if d.is_dir() and any(d.glob("*.yaml"))
    }


def split_overrides(overrides: Sequence[str], groups) -> tuple[dict[str, str], list[str]]:
    """``(group choices, key=value overrides)`` of a command line's overrides."""
    choices, values = {}, []
    for override in overrides:
        key, separator, value = override.partition("=")
        group = key.lstrip("+~").split("@")[0]
        if separator and group in groups:
            choices[group] = value
        else:
            values.append(override)
    return choices, values


def _leaves(node, prefix="") -> dict[str, Any]:
    if isinstance(node, Mapping):
        out = {}
        for key, value in node.items():
            out.update(_leaves(value, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): node}


def _infer_choice(group: str, options: list[str], saved_section, conf_dir) -> str | None:
    """For a checkpoint that does not record its choices: the option of ``group`` sharing the
    most values with the saved section, or ``None`` on a tie."""
    from omegaconf import OmegaConf

    if len(options) == 1:
        return options[0]
    saved = _leaves(saved_section if isinstance(saved_section, Mapping) else {})
    scores = {}
    for option in options:
        section = OmegaConf.to_container(_compose([f"{group}={option}"], conf_dir)[group], resolve=False)
        scores[option] = sum(1 for k, v in _leaves(section).items() if k in saved and saved[k] == v)
    best = max(scores.values())
    winners = [o for o, s in scores.items() if s == best]
    return winners[0] if len(winners) == 1 else None


def _compose(overrides: list[str], conf_dir):
    """The recipe config composed with ``overrides`` (inside a running Hydra app, or not)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from csac_recipe.config import register

    register()
    if GlobalHydra.instance().is_initialized():
        return compose("config", overrides=overrides)
    with initialize_config_dir(str(Path(conf_dir).resolve()), version_base="1.3"):
        return compose("config", overrides=overrides)


def resumed_run_config(composed, checkpoint: str | Path, overrides: Sequence[str], conf_dir: str | Path):
    """The config of a run resumed from ``checkpoint`` by a command line with ``overrides``.

    The saved config is the base, with the ``key=value`` overrides on top
    (``torchrl.checkpoint.resume_config``) and the keys the recipe gained since filled in
    (:func:`complete_resumed_config`). A group choice (``env=pendulum``, ``eval=none``) either is
    the checkpoint's own (nothing changes), or switches one of :data:`SWITCHABLE_GROUPS` to that
    option (its section as this command line composes it), or is refused.

    Returns:
        ``(config, choices)``: the config (a ``DictConfig``) and the group choices it has.

    Raises:
        ConfigError: a group choice that a resumed run takes from its checkpoint differs from it.
    """
    from omegaconf import OmegaConf

    from csac_recipe.config import ConfigError

    groups = config_groups(conf_dir)
    given, values = split_overrides(overrides, groups)
    saved_cfg = Checkpoint.read_component(checkpoint, "config", default={})
    choices = recorded_choices(checkpoint)
    switched, refused = [], []
    for group, option in given.items():
        saved = choices.get(group) or _infer_choice(group, groups[group], saved_cfg.get(group), conf_dir)
        if saved == option:
            continue
        if group in SWITCHABLE_GROUPS:
            switched.append(group)
        else:
            refused.append((group, option, saved))
    if refused:
        fixed = [g for g in groups if g not in SWITCHABLE_GROUPS]
        wrong = ", ".join(
            f"{g}={o} (the checkpoint's is {s})" if s else f"{g}={o} (the checkpoint does not match conf/{g}/{o}.yaml)"
            for g, o, s in refused
        )
        raise ConfigError(
            f"{wrong}: a resumed run takes {', '.join(fixed)} from its checkpoint; drop the choice or start a new run "
            f"(it may switch {', '.join(SWITCHABLE_GROUPS)}; key=value overrides apply to any group)"
        )
    resumed = resume_config(composed, checkpoint, overrides=values)
    for group in switched:
        resumed[group] = OmegaConf.to_container(composed[group], resolve=False)
    config = complete_resumed_config(resumed, composed, conf_dir)
    return config, {**choices, **given}


#: Keys whose value fixes the shape of a tensor in a checkpoint: the members of a population, the
#: networks' layers and critics, the env's observation and action sizes. ``replay_buffer.*`` count
#: only for a checkpoint that holds the buffer.
SHAPE_KEYS = ("population", "network.hidden_sizes", "loss.num_qvalue_nets", "loss.n_steps", "env.task",
              "env.version", "env.builder")
_BUFFER_SHAPE_KEYS = ("replay_buffer.size", "replay_buffer.storage")


def refuse_shape_changes(plain: Mapping[str, Any], checkpoint: str | Path) -> None:
    """Refuse a resumed run whose config (``plain``, validated) changes a key that fixes the shape
    of what ``checkpoint`` holds (:data:`SHAPE_KEYS`): restoring it would fail on the first tensor
    of another shape, after the run started. Raises ``ConfigError`` naming the key."""
    from omegaconf import OmegaConf

    from csac_recipe.config import ConfigError

    saved = Checkpoint.read_component(checkpoint, "config", default=None)
    if not isinstance(saved, Mapping):
        return
    try:
        saved = OmegaConf.to_container(OmegaConf.create(dict(saved)), resolve=True)
    except Exception:  # an interpolation of an older recipe: the restore still checks the shapes
        return
    keys = list(SHAPE_KEYS)
    holds_buffer = "replay_buffer" in Checkpoint.manifest(checkpoint)["components"]
    if holds_buffer and plain["checkpoint"]["include_replay_buffer"]:
        keys += _BUFFER_SHAPE_KEYS

    def select(cfg, key):
        for part in key.split("."):
            if not isinstance(cfg, Mapping) or part not in cfg:
                return None
            cfg = cfg[part]
        return cfg

    for key in keys:
        then, now = select(saved, key), select(plain, key)
        if then is not None and now is not None and then != now:
            raise ConfigError(
                f"{key}={now!r} is not allowed: expected {then!r}, the resumed checkpoint's (it fixes the shapes of "
                "the tensors the checkpoint holds): drop the override, or start a new run"
            )


def complete_resumed_config(resumed, composed, conf_dir: str | Path):
    """A resumed run's config (``resume_config``: the checkpoint's saved config with this
    invocation's overrides) completed with the keys it lacks, taken from ``composed`` (this
    invocation's config): the keys the recipe gained after the checkpoint was written.

    Sections of the config groups with several options (``loss``, ``env``, ``collector``, ...)
    are completed from their own schema instead (the one the saved ``loss.name``, ``env.builder``
    or ``collector.type`` selects), with its defaults: a SAC run resumed without ``loss=sac`` must
    not gain CSAC's keys.
    """
    from omegaconf import OmegaConf

    from csac_recipe.config import defaults, section_schema

    optioned = {d.name for d in Path(conf_dir).iterdir() if d.is_dir() and len(list(d.glob("*.yaml"))) > 1}
    config = OmegaConf.to_container(resumed, resolve=False)
    current = OmegaConf.to_container(composed, resolve=False)

    def fill(into: dict, source: dict, top: bool) -> None:
        for key, value in source.items():
            if top and (key in optioned or key == "hydra"):
                continue
            if key not in into:
                into[key] = value
            elif isinstance(value, dict) and isinstance(into[key], dict):
                fill(into[key], value, top=False)

    fill(config, current, top=True)
    for group in optioned:
        saved = config.get(group)
        cls = section_schema(group, saved) if isinstance(saved, dict) else None
        if cls is not None:
            fill(saved, defaults(cls), top=False)
    return OmegaConf.create(config)


def load_run(path: str | Path, *, device: str = "cpu"):
    """Rebuild a run's loss module (actor, critics, targets, prior, α, β) from a checkpoint.

    Returns ``(loss_module, cfg)`` where ``cfg`` is the run's validated config. Use it to
    evaluate or inspect a trained policy: ``loss_module.actor_network`` is the actor (for a
    population, the members' ensemble actor, member dim first). A damaged
    checkpoint raises :class:`CheckpointDamaged`; a folder gives its newest intact checkpoint.
    """
    from omegaconf import OmegaConf

    from csac_recipe.config import validate
    from csac_recipe.envs import make_env
    from csac_recipe.losses import make_loss
    from csac_recipe.models import make_actor_critic

    path = resolve_checkpoint_path(path)
    cfg = validate(OmegaConf.create(Checkpoint.read_component(path, "config")))
    members = cfg["population"]  # a population's loss holds every member (ensemble networks)
    env = make_env(cfg["env"], num_envs=members)
    try:
        actor, qvalue, _ = make_actor_critic(
            cfg["network"], env, stochastic=cfg["loss"]["name"] != "td3", device=device, members=members,
            precision=cfg.get("precision", "fp32"),
        )
        loss, _ = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched, members=members)
    finally:
        if not env.is_closed:  # a batched env starts lazily: it may never have started
            env.close()
    VerifiedCheckpoint(loss=loss).load(path, components={"loss"}, map_location=device)
    return loss, cfg
