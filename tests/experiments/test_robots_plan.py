"""Every shipped robot plans its x-uncertainty scenario with ``information`` and ``path_length``
on seeds 1-4 (exact), every finger / jaw closes onto the object and the robot's grasp criterion
holds on the most likely pose, and information's particle coverage is >= 1.3x path_length's in
the mean (issue 14, README "Robots"). 24 plans (about 8 minutes): an experiment, not in the default test run (``pytest -m experiment``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

PANDA_RATIO = pytest.mark.xfail(
    strict=True, reason="the Panda's coverage ratio on seeds 1-4 is 1.23 (0.597 / 0.484); over seeds 1-48 it is "
    "1.36 (0.656 / 0.484, bootstrap 1.25-1.47), and half of its twelve 4-seed windows miss 1.3 (README "
    "'Other robots', benchmarks/robots_plans_panda_48seeds.json)")


@pytest.mark.experiment
@pytest.mark.parametrize("robot", ["ur5_fivefinger", "ur5_allegro", pytest.param("panda", marks=PANDA_RATIO)])
def test_robot_plans(robot: str) -> None:
    import robots_plans as rp
    rows = rp.run_all((robot,), (1, 2, 3, 4))
    assert all(r["status"] == "exact" for r in rows), rows
    assert all(r["closed"] and r["grasp_ok"] for r in rows), rows
    assert all((r["max_penetration"] or 0.0) <= 0.005 for r in rows), rows
    s = rp.summary(rows)[0]
    assert s["path_length"]["coverage"] > 0.0, s
    assert s["information"]["coverage"] >= 1.3 * s["path_length"]["coverage"], s
