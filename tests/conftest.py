"""Tests mirror the package (tests/<sub-package>/test_<module>.py). Shared test code lives in
tests/helpers/ (the numpy reference objective, sweep probe jobs, a one-shot solve script, trial records); it and
every test folder are importable by name, so a test can reuse another's helpers."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
for folder in [_HERE / "helpers", *sorted(p for p in _HERE.iterdir() if p.is_dir() and not p.name.startswith((".", "_")))]:
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
