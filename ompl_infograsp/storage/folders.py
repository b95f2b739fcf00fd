"""Output folders that never destroy what this program did not write.

Every folder the program makes holds a marker file, :data:`MARKER`, naming the command that made
it (``plan``, ``trials``, ``bench``), a fingerprint of the work it holds, and the files it wrote.
The rules, checked by :func:`claim` *before any work is done*:

* a path that does not exist, or an empty folder, is free;
* an existing file, symbolic link or anything else that is not a folder is refused;
* a non-empty folder is refused unless its marker says this command made it, and
  - ``plan`` (a result folder, replaced whole): it holds nothing besides the files the earlier run
    wrote (a file a user added is never deleted: the folder is then refused);
  - ``trials``/``bench`` (resumable folders, files replaced one by one, nothing deleted): its
    fingerprint equals this run's (the same config), so resuming cannot mix two experiments.

A refusal is a ``ConfigError`` naming the key the path came from (``--out`` or ``output.dir``):
exit 2, one line, nothing written. Result folders are written into a hidden temporary sibling
and renamed into place (:func:`publish`); single files by :func:`atomic_file`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from .. import interrupts
from ..errors import ConfigError

MARKER = ".ompl-infograsp.json"
#: What result folders written before the marker existed hold (recognised by result.json's schema).
_LEGACY_PLAN_FILES = frozenset({"result.json", "trajectory.csv", "figure.png", "view.html"})
_LEGACY_SCHEMA_PREFIX = "ompl_infograsp/result/"


def _canonical(data: Any) -> Any:
    """JSON-ready data with every number as a float (``5`` and ``5.0`` are the same setting)."""
    if isinstance(data, dict):
        return {str(k): _canonical(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_canonical(v) for v in data]
    if isinstance(data, (int, float)) and not isinstance(data, bool):
        return float(data)
    return data


def fingerprint(data: Any) -> str:
    """A short stable hash of JSON-ready data (e.g. a validated config); numbers compare by value."""
    blob = json.dumps(_canonical(data), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _read_marker(folder: Path) -> dict[str, Any] | None:
    try:
        data = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _legacy_plan(folder: Path, names: set[str]) -> bool:
    """A result folder of an earlier version (no marker): result.json with our schema, nothing else."""
    if "result.json" not in names or not names <= _LEGACY_PLAN_FILES:
        return False
    try:
        schema = json.loads((folder / "result.json").read_text()).get("schema", "")
    except (OSError, ValueError, AttributeError):
        return False
    return isinstance(schema, str) and schema.startswith(_LEGACY_SCHEMA_PREFIX)


@dataclass(frozen=True)
class Claim:
    """A checked output folder: where, for which command, and whether earlier work is in it."""

    path: Path
    kind: str
    key: str
    fingerprint: str
    existing: bool

    def recheck(self) -> None:
        """Check again just before writing (the folder may have changed while the run worked)."""
        claim(self.path, self.kind, self.key, self.fingerprint)

    def discard_if_unused(self, logs: Iterable[str]) -> None:
        """Remove the folder again if this run made it (it did not exist, or was empty, when
        claimed) and it still holds nothing but the marker and empty ``logs``: an interrupt or a
        failure before the first finished job left such a folder, and a later run of an edited
        config was then refused ("holds trials of another configuration"). Anything else in it
        stays (only those files are removed, and the folder only if it is then empty)."""
        if self.existing or not self.path.is_dir():
            return
        names = {c.name for c in self.path.iterdir()}
        ours = {MARKER} | {n for n in logs if (self.path / n).is_file() and (self.path / n).stat().st_size == 0}
        if not names <= ours:
            return
        for n in names:
            (self.path / n).unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            self.path.rmdir()

    def open(self) -> None:
        """Make a resumable folder (``trials``/``bench``) and write its marker."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _made(self.key, self.path, exc) from None
        write_marker(self.path, self.kind, self.fingerprint, ())


def claim(path: str | os.PathLike[str], kind: str, key: str, fp: str = "") -> Claim:
    """Check that ``path`` may receive the output of command ``kind`` (module docstring)."""
    if not str(path).strip():            # Path("") is ".": the working folder was claimed
        raise ConfigError(key, "must be a folder path, got an empty string")
    p = Path(path)
    if p.is_symlink():
        raise ConfigError(key, f"{p} is a symbolic link; give the real folder")
    if not p.exists():
        _check_creatable(p, key)
        return Claim(p, kind, key, fp, False)
    if not p.is_dir():
        raise ConfigError(key, f"{p} exists and is not a folder; nothing was written")
    try:
        names = {c.name for c in p.iterdir()}
    except OSError as exc:
        raise ConfigError(key, f"{p} cannot be read: {exc.strerror}") from None
    if not names:
        return Claim(p, kind, key, fp, False)
    marker = _read_marker(p)
    if marker is None:
        if kind == "plan" and _legacy_plan(p, names):
            return Claim(p, kind, key, fp, True)
        if kind == "trials" and "trials.jsonl" in names:  # a trials folder of an earlier version
            return Claim(p, kind, key, fp, True)
        raise ConfigError(key, f"{p} is a non-empty folder that ompl-infograsp did not make; "
                               "choose a new or empty folder (nothing was written)")
    made_by = marker.get("kind")
    if made_by != kind:
        raise ConfigError(key, f"{p} holds the output of 'ompl-infograsp {made_by}', not of "
                               f"'{kind}'; choose another folder (nothing was written)")
    if kind == "plan":
        ours = set(marker.get("files", [])) | {MARKER}
        foreign = sorted(names - ours)
        if foreign:
            raise ConfigError(key, f"{p} holds an earlier result and files it did not write "
                                   f"({', '.join(foreign[:3])}); move them or choose another folder")
    elif fp and marker.get("fingerprint") not in (None, fp):
        raise ConfigError(key, f"{p} holds {kind} of another configuration; resume only with the "
                               "same config and options, or choose another folder")
    return Claim(p, kind, key, fp, True)


def _check_creatable(p: Path, key: str) -> None:
    """``p`` (absent) can be made: its nearest existing ancestor is a folder this process may
    write into. Checked before any work: a path under a file or in a read-only place (``/proc``,
    a read-only mount, a folder without write permission) failed only when the results were
    written, with an OSError traceback, the work lost."""
    ancestor = p.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        if ancestor.is_symlink():          # a dangling link: its target does not exist
            raise ConfigError(key, f"{ancestor} is a broken symbolic link; nothing was written")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(key, f"{ancestor} is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError(key, f"cannot create {p}: {ancestor} is not writable")


def _made(key: str, what: Path, exc: OSError) -> ConfigError:
    """A folder that could not be made after all (the place changed, a full disk): the key's error."""
    return ConfigError(key, f"cannot write {what}: {exc.strerror or exc}")


def write_marker(folder: Path, kind: str, fp: str, files: Iterable[str]) -> None:
    """The marker that lets a later run recognise (and only then replace or resume) the folder."""
    data = {"made_by": "ompl-infograsp", "kind": kind, "fingerprint": fp, "files": sorted(files)}
    with atomic_file(folder / MARKER) as f:
        json.dump(data, f, indent=1)


@contextlib.contextmanager
def staging(target: Claim) -> Iterator[Path]:
    """A hidden temporary sibling of ``target.path`` to write a result folder into.

    Removed again (it is ours) if the block raises, an interrupt included; on success the caller
    :func:`publish` es it.
    """
    try:
        target.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.path.name}.", suffix=".partial", dir=target.path.parent))
    except OSError as exc:
        raise _made(target.key, target.path, exc) from None
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def publish(tmp: Path, target: Claim) -> None:
    """Rename the finished folder ``tmp`` into place (replacing only our own earlier result)."""
    try:
        write_marker(tmp, target.kind, target.fingerprint, (c.name for c in tmp.iterdir() if c.name != MARKER))
        os.chmod(tmp, 0o755)
        target.recheck()
        with _signals_held():  # the two renames happen together or not at all
            interrupts.check()  # a Ctrl-C whose exception was swallowed: nothing is published
            if target.path.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{target.path.name}.", suffix=".old", dir=target.path.parent))
                os.replace(target.path, old / "previous")
                os.replace(tmp, target.path)
                shutil.rmtree(old, ignore_errors=True)  # only our earlier result, checked by recheck()
            else:
                os.replace(tmp, target.path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT/SIGTERM wait (blocked, then delivered) until the block is done."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path next to ``path`` to write (by any means: a library that takes a file
    name, a database); it replaces ``path`` only if the block succeeds, else it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it 0600; give it a normal file's mode
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; it replaces ``path`` only if the block succeeds."""
    with atomic_path(path) as tmp:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
