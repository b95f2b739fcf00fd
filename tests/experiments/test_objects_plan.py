"""Every shipped object plans with ``information`` and ``path_length`` on 4 seeds (exact), the
grasp closes with >= 3 fingertip contacts, and information's particle coverage is >= 1.3x
path_length's in the mean (issue 13, README "Objects"). 32 plans (about 15 minutes): an experiment, not in the default test run (``pytest -m experiment``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))


@pytest.mark.experiment
@pytest.mark.parametrize("obj", ["bottle", "mug", "box", "bracket"])
def test_object_plans(obj: str) -> None:
    import objects_plans as op
    rows = op.run_all((obj,), (1, 2, 3, 4))
    assert all(r["status"] == "exact" for r in rows), rows
    assert all(r["tip_contacts"] >= 3 for r in rows), rows
    s = op.summary(rows)[0]
    assert s["information"]["coverage"] >= 1.3 * s["path_length"]["coverage"], s
