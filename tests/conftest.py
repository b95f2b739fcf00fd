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


def pytest_collection_modifyitems(config, items) -> None:
    """The modules with ``slow`` tests first, most slow tests first (a stable sort: the order
    within each module and among the others is kept), so that under ``-n auto --dist loadscope``
    (pyproject) the minutes-long modules (the Fig. 1 scenario sweep) start at once instead of
    after everything else, which would leave one core idle at the end."""
    slow: dict[str, int] = {}
    for item in items:
        if item.get_closest_marker("slow") is not None:
            slow[item.module.__name__] = slow.get(item.module.__name__, 0) + 1
    items.sort(key=lambda item: -slow.get(item.module.__name__, 0))
