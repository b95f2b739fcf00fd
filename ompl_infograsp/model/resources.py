"""Where robot descriptions and bundled configs live, and ``package://`` resolution."""

from __future__ import annotations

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
