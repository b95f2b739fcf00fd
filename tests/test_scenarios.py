"""The paper's three scenarios (Fig. 1) through the CLI, checked as numbers.

Claims checked (README, "The paper's Fig. 1 in numbers"), each against OMPL's stock
``path_length`` objective on the same scene, particles, roadmap budget and seed, as means over
seeds 1, 2, 3 (one seed is one roadmap and one particle set: single runs are noisy):

(a) no uncertainty: the information objective (here exactly the nominal c2) reaches almost as
    directly: its joint-space path length is within 15% of ``path_length``'s.
(b), (c): the fraction of particles p^2..p^k that some sensor comes within d_max of along the
    path is at least 1.5x ``path_length``'s; and near the object (palm within 15 cm of the
    object's axis, horizontally) the palm's motion is more aligned with the uncertain axis than
    with the other (sum of |dx| vs sum of |dy|).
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
SEEDS = (1, 2, 3)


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

    def one(job: tuple[str, str, int]) -> tuple[tuple[str, str, int], dict]:
        scenario, objective, seed = job
        out = base / f"{scenario}_{objective}_{seed}"
        p = subprocess.run(
            [sys.executable, "-m", "ompl_infograsp", "plan", str(ROOT / "configs" / f"{scenario}.yaml"),
             "--objective", objective, "--seed", str(seed), "--out", str(out)],
            capture_output=True, text=True, timeout=600,
        )
        assert p.returncode == 0, p.stderr[-3000:]
        r = json.loads((out / "result.json").read_text())
        r["_figure"] = (out / "figure.png").stat().st_size
        return job, r

    jobs = [(s, o, seed) for s in SCENARIOS for o in OBJECTIVES for seed in SEEDS]
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, jobs))


def mean_over_seeds(results, scenario: str, objective: str, f) -> float:
    return float(np.mean([f(results[(scenario, objective, seed)]) for seed in SEEDS]))


def coverage(r: dict) -> float:
    return r["metrics"]["particle_coverage"]


def joint_length(r: dict) -> float:
    return r["metrics"]["joint_path_length"]


def test_every_scenario_plans_exactly_and_draws_its_figure(results):
    for job, r in results.items():
        assert r["status"] == "exact", job
        assert r["_figure"] > 10_000, job


def test_a_no_uncertainty_goes_almost_directly(results):
    info = mean_over_seeds(results, "no_uncertainty", "information", joint_length)
    base = mean_over_seeds(results, "no_uncertainty", "path_length", joint_length)
    assert info <= 1.15 * base, (info, base)
    # with no uncertainty J = 1 on every edge: the objective is the nominal c2
    for seed in SEEDS:
        assert all(j == 1.0 for j in results[("no_uncertainty", "information", seed)]["J_along_path"])


@pytest.mark.parametrize("scenario", ["x_uncertainty", "y_uncertainty"])
def test_bc_more_particles_in_touch_than_the_stock_objective(results, scenario):
    info = mean_over_seeds(results, scenario, "information", coverage)
    base = mean_over_seeds(results, scenario, "path_length", coverage)
    assert info >= 1.5 * base, (info, base)


@pytest.mark.parametrize(
    "scenario,axis",
    [
        pytest.param(
            "x_uncertainty",
            0,
            marks=pytest.mark.xfail(
                strict=True,
                reason="not reproduced: with the 45-degree pre-grasp every path's final approach "
                "moves more in y than in x (README, Fig. 1 in numbers)",
            ),
        ),
        ("y_uncertainty", 1),
    ],
)
def test_bc_palm_sweeps_along_the_uncertain_axis(results, scenario, axis):
    along = mean_over_seeds(results, scenario, "information", lambda r: near_object_motion(r)[axis])
    across = mean_over_seeds(results, scenario, "information", lambda r: near_object_motion(r)[1 - axis])
    assert along > across, (along, across)


def test_report(results, capsys):
    rows = []
    for scenario in SCENARIOS:
        for objective in OBJECTIVES:
            cov = [coverage(results[(scenario, objective, s)]) for s in SEEDS]
            jl = [joint_length(results[(scenario, objective, s)]) for s in SEEDS]
            mot = np.mean([near_object_motion(results[(scenario, objective, s)]) for s in SEEDS], axis=0)
            rows.append(f"{scenario:15s} {objective:12s} coverage {np.round(cov, 2).tolist()} mean {np.mean(cov):.2f}  "
                        f"joint length mean {np.mean(jl):.2f}  near-object |dx|,|dy| {np.round(mot, 3).tolist()}")
    with capsys.disabled():
        print("\n" + "\n".join(rows))
    for r in results.values():
        assert 0.0 <= coverage(r) <= 1.0
