"""Append-only JSON-lines logs (``trials.jsonl``, ``runs.jsonl``) that survive being killed.

A record is one line written by one ``write`` (locked, flushed, fsynced). A process killed
mid-write can only leave a *torn last line*, without its newline: :func:`repair` cuts it off (and
says so) before anything is appended, so the next record starts on a line of its own. Any other
unreadable line is not ours to drop: :func:`read` refuses it with a ``ConfigError`` naming the line.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import Any

from ..errors import ConfigError


def repair(path: str | os.PathLike[str]) -> int:
    """Cut a torn last line off ``path``; returns the number of bytes cut (0: nothing torn)."""
    p = Path(path)
    if not p.is_file():
        return 0
    with open(p, "rb+") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        data = f.read()
        if not data or data.endswith(b"\n"):
            return 0
        keep = data.rfind(b"\n") + 1
        f.truncate(keep)
        f.flush()
        os.fsync(f.fileno())
        return len(data) - keep


def read(path: str | os.PathLike[str], key: str) -> list[dict[str, Any]]:
    """Every record of ``path`` in order ([] if absent); a line that is not a JSON object is an
    error naming ``key`` and the line (a torn last line must be :func:`repair` ed first)."""
    p = Path(path)
    if not p.is_file():
        return []
    out = []
    with open(p, "rb") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except ValueError:
                rec = None
            if not isinstance(rec, dict):
                raise ConfigError(key, f"{p} line {n} is not a JSON record; fix or remove it before resuming")
            out.append(rec)
    return out


def append(path: str | os.PathLike[str], record: dict[str, Any]) -> None:
    """Append one record as one line (locked, flushed, fsynced: safe from several processes)."""
    line = (json.dumps(record) + "\n").encode()
    with open(path, "ab") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        f.write(line)
        f.flush()
        os.fsync(f.fileno())
        fcntl.flock(f, fcntl.LOCK_UN)
