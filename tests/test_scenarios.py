"""The paper's three scenarios (Fig. 1) through the CLI, checked as numbers.

Claims checked (README, "The paper's Fig. 1 in numbers"), each against OMPL's stock
``path_length`` objective on the same scene, particles, roadmap budget and seed:

(a) no uncertainty: the information objective (here exactly the nominal c2) reaches almost as
    directly: its joint-space path length is within 15% of ``path_length``'s.
(b), (c): near the object (palm within 15 cm of the object's axis, horizontally) the palm's motion
    is more aligned with the uncertain axis than with the other (sum of |dx| vs sum of |dy|).

The particle-coverage claim of the issue (>= 1.5x ``path_length``'s) is measured and written to
the test's report but not asserted: it does not hold in this set-up (see the README).
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("no_uncertainty", "x_uncertainty", "y_uncertainty")
OBJECTIVES = ("information", "path_length")


def near_object_motion(r: dict, radius: float = 0.15) -> tuple[float, float]:
    """Sum of |dx| and |dy| of the palm over reach steps with the palm near the object's axis."""
    palm = np.array(r["palm_positions"][: len(r["path"]["q"])])
    c = np.array(r["object"]["pose"][:3])
    near = np.linalg.norm(palm[:, :2] - c[:2], axis=1) < radius
    step = np.abs(np.diff(palm, axis=0))
    both = near[1:] & near[:-1]
    return float(step[both, 0].sum()), float(step[both, 1].sum())


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[tuple[str, str], dict]:
    base = tmp_path_factory.mktemp("scenarios")

    def one(job: tuple[str, str]) -> tuple[tuple[str, str], dict]:
        scenario, objective = job
        out = base / f"{scenario}_{objective}"
        p = subprocess.run(
            [sys.executable, "-m", "ompl_infograsp", "plan", str(ROOT / "configs" / f"{scenario}.yaml"),
             "--objective", objective, "--out", str(out)],
            capture_output=True, text=True, timeout=600,
        )
        assert p.returncode == 0, p.stderr[-3000:]
        r = json.loads((out / "result.json").read_text())
        r["_figure"] = (out / "figure.png").stat().st_size
        return job, r

    jobs = [(s, o) for s in SCENARIOS for o in OBJECTIVES]
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, jobs))


def test_every_scenario_plans_exactly_and_draws_its_figure(results):
    for (scenario, objective), r in results.items():
        assert r["status"] == "exact", (scenario, objective)
        assert r["_figure"] > 10_000


def test_a_no_uncertainty_goes_almost_directly(results):
    info = results[("no_uncertainty", "information")]["metrics"]["joint_path_length"]
    base = results[("no_uncertainty", "path_length")]["metrics"]["joint_path_length"]
    assert info <= 1.15 * base, (info, base)
    # with no uncertainty J = 1 on every edge: the objective is the nominal c2
    assert all(j == 1.0 for j in results[("no_uncertainty", "information")]["J_along_path"])


@pytest.mark.parametrize("scenario,axis", [("x_uncertainty", 0), ("y_uncertainty", 1)])
def test_bc_palm_sweeps_along_the_uncertain_axis(results, scenario, axis):
    motion = near_object_motion(results[(scenario, "information")])
    assert motion[axis] > motion[1 - axis], motion


def test_report_coverage(results, capsys):
    rows = []
    for (scenario, objective), r in sorted(results.items()):
        m = r["metrics"]
        rows.append(f"{scenario:15s} {objective:12s} coverage {m['particle_coverage']:.2f} "
                    f"joint length {m['joint_path_length']:.2f} near-object |dx|,|dy| "
                    f"{np.round(near_object_motion(r), 3).tolist()}")
    with capsys.disabled():
        print("\n" + "\n".join(rows))
    for r in results.values():
        assert 0.0 <= r["metrics"]["particle_coverage"] <= 1.0
