"""Where robot descriptions and bundled configs live, ``package://`` resolution, and the native
libraries' console output while they read those files."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import ModelError

_PACKAGE = Path(__file__).resolve().parents[1]


def _bundled(name: str) -> Path:
    """A folder shipped with the package (wheel) or, in a checkout, at the repo top level."""
    inside = _PACKAGE / f"_{name}"
    return inside if inside.is_dir() else _PACKAGE.parent / name


ROBOTS_DIR: Path = _bundled("robots")
CONFIGS_DIR: Path = _bundled("configs")


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots`` (the cmeel prefix)."""
    import cmeel  # noqa: F401  (installed with example-robot-data)
    import site
    import sys

    candidates = [Path(p) / "cmeel.prefix" / "share" for p in site.getsitepackages() + sys.path]
    for c in candidates:
        if (c / "example-robot-data" / "robots").is_dir():
            return c
    raise ModelError("example-robot-data: its robots/ folder was not found in any site-packages")


def resolve(uri: str, relative_to: Path | None = None) -> Path:
    """Turn ``package://example-robot-data/...``, ``robots://...`` or a plain path into a file path.

    Plain relative paths are taken relative to ``relative_to`` (the file that names them), else to
    the bundled ``robots/`` folder. Raises :class:`ModelError` naming the path if it does not exist.
    """
    if uri.startswith("package://"):
        path = example_robot_data_share() / uri[len("package://"):]
    elif uri.startswith("robots://"):
        path = ROBOTS_DIR / uri[len("robots://"):]
    else:
        p = Path(uri)
        path = p if p.is_absolute() else (relative_to or ROBOTS_DIR) / p
    if not path.exists():
        raise ModelError(f"robot file not found: {uri} (looked at {path})")
    return path


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """What native code (urdfdom, Eigen inside coal) prints to file descriptor 2 in the block,
    appended to the yielded list when it ends; the caller shows it only if the file was good.
    A bad URDF or a mesh with NaN vertices printed several lines ahead of the command's one-line
    error ("Error: ... at line 103 in model.cpp", "eigen: too many iterations in Jacobi
    transform.")."""
    printed: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):       # no file descriptor 2 (a daemon, a replaced sys.stderr)
        printed.append("")
        yield printed
        return
    with tempfile.TemporaryFile(mode="w+b") as err:
        os.dup2(err.fileno(), 2)
        try:
            yield printed
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            err.seek(0)
            printed.append(err.read().decode("utf-8", "replace"))
