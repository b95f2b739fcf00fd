"""The paper's three scenarios (Fig. 1) through the CLI, checked as numbers.

Claims checked (README, "The paper's Fig. 1 in numbers"), each against OMPL's stock
``path_length`` objective on the same scene, particles, roadmap sampler and seed, as means over
seeds (one seed is one roadmap and one particle set; single runs are noisy, and the sweep
direction varies from seed to seed, so (b)/(c) use 16 seeds):

(a) no uncertainty: the information objective (here exactly the nominal c2) reaches almost as
    directly: its joint-space path length is within 15% of ``path_length``'s.
(b), (c): the fraction of particles p^2..p^k that some sensor comes within d_max of along the
    path is at least 1.5x ``path_length``'s; and near the object (palm within 15 cm of the
    object's axis, horizontally) the palm's motion is more aligned with the uncertain axis than
    with the other (sum of |dx| vs sum of |dy|).
(b) vs (c), the objective's own doing: with the belief-blind ``goal`` sampler the roadmap is the
    same under x and under y uncertainty (``path_length`` plans the very same path), and the
    information objective's x share of the near-object motion, sum|dx| / (sum|dx| + sum|dy|),
    is larger under x uncertainty than under y uncertainty. These 40 more plans run with the
    README's experiments (``python -m pytest -m experiment``), not in the default suite.

The figure and the interactive view are drawn for seed 1 of each scenario and objective only
(they do not change the plan; drawing them on all 72 runs cost about a fifth of this module).
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ("no_uncertainty", "x_uncertainty", "y_uncertainty")
OBJECTIVES = ("information", "path_length")
SEEDS_A = (1, 2, 3, 4)
SEEDS_BC = tuple(range(1, 17))
SEEDS = {"no_uncertainty": SEEDS_A, "x_uncertainty": SEEDS_BC, "y_uncertainty": SEEDS_BC}
#: the belief-blind ablation: (scenario, objective, seed, "goal"); path_length on a few seeds only,
#: to show the roadmap (hence its path) does not depend on the belief
ABLATION = [(s, "information", seed) for s in ("x_uncertainty", "y_uncertainty") for seed in SEEDS_BC] + [
    (s, "path_length", seed) for s in ("x_uncertainty", "y_uncertainty") for seed in SEEDS_A
]


def near_object_motion(r: dict, radius: float = 0.15) -> tuple[float, float]:
    """Sum of |dx| and |dy| of the palm over reach steps with the palm near the object's axis."""
    palm = np.array(r["palm_positions"][: len(r["path"]["q"])])
    c = np.array(r["object"]["pose"][:3])
    near = np.linalg.norm(palm[:, :2] - c[:2], axis=1) < radius
    step = np.abs(np.diff(palm, axis=0))
    both = near[1:] & near[:-1]
    return float(step[both, 0].sum()), float(step[both, 1].sum())


def goal_sampler_config(base: Path, scenario: str) -> Path:
    """The scenario's config with the belief-blind ``goal`` sampler."""
    raw = yaml.safe_load((ROOT / "configs" / f"{scenario}.yaml").read_text())
    raw["sampler"] = {**raw.get("sampler", {}), "type": "goal"}
    raw["output"] = {**raw.get("output", {}), "figure": False, "html": False}
    path = base / f"{scenario}_goal.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def shipped_config(base: Path, scenario: str, drawn: bool) -> Path:
    """The scenario's config as shipped, without the smoothing that follows planning: these tests
    judge the planned path (``path.q`` and ``metrics`` are the raw path's either way). ``drawn``:
    with the shipped figure and view (seed 1 of each scenario), else without them (they do not
    change the plan)."""
    raw = yaml.safe_load((ROOT / "configs" / f"{scenario}.yaml").read_text())
    raw["smoothing"] = {"enabled": False}
    if not drawn:
        raw["output"] = {**raw.get("output", {}), "figure": False, "html": False}
    path = base / f"{scenario}_{'drawn' if drawn else 'plain'}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def run_plans(base: Path, configs: dict[tuple[str, str], Path], jobs: list[tuple[str, str, int, str]]) -> dict[tuple, dict]:
    """``plan`` for every (scenario, objective, seed, variant), a fresh process each (OMPL's RNG is
    seeded once per process), two at a time; result.json of each, by job."""

    def one(job: tuple[str, str, int, str]) -> tuple[tuple, dict]:
        scenario, objective, seed, variant = job
        out = base / f"{scenario}_{objective}_{seed}_{variant}"
        p = subprocess.run(
            [sys.executable, "-m", "ompl_infograsp", "plan", str(configs[(scenario, variant)]),
             "--objective", objective, "--seed", str(seed), "--out", str(out)],
            capture_output=True, text=True, timeout=600,
        )
        assert p.returncode == 0, p.stderr[-3000:]
        r = json.loads((out / "result.json").read_text())
        r["_figure"] = (out / "figure.png").stat().st_size if variant == "drawn" else None
        return job, r

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, jobs))


@pytest.fixture(scope="module")
def drawn_and_plain(tmp_path_factory) -> dict[tuple, dict]:
    """The shipped configs' runs (72 plans: (a) 4 seeds, (b)/(c) 16, two objectives)."""
    base = tmp_path_factory.mktemp("scenarios")
    configs = {(s, v): shipped_config(base, s, v == "drawn") for s in SCENARIOS for v in ("drawn", "plain")}
    jobs = [(s, o, seed, "drawn" if seed == 1 else "plain") for s in SCENARIOS for o in OBJECTIVES for seed in SEEDS[s]]
    return run_plans(base, configs, jobs)


@pytest.fixture(scope="module")
def results(drawn_and_plain) -> dict[tuple[str, str, int], dict]:
    """The shipped configs' runs, by (scenario, objective, seed)."""
    return {job[:3]: r for job, r in drawn_and_plain.items()}


@pytest.fixture(scope="module")
def ablation(tmp_path_factory) -> dict[tuple[str, str, int], dict]:
    """The belief-blind ``goal`` sampler's runs (40 plans), by (scenario, objective, seed)."""
    base = tmp_path_factory.mktemp("ablation")
    configs = {(s, "goal"): goal_sampler_config(base, s) for s in ("x_uncertainty", "y_uncertainty")}
    runs = run_plans(base, configs, [(s, o, seed, "goal") for s, o, seed in ABLATION])
    return {job[:3]: r for job, r in runs.items()}


def mean_over_seeds(results, scenario: str, objective: str, f) -> float:
    return float(np.mean([f(results[(scenario, objective, seed)]) for seed in SEEDS[scenario]]))


def coverage(r: dict) -> float:
    return r["metrics"]["particle_coverage"]


def joint_length(r: dict) -> float:
    return r["metrics"]["joint_path_length"]


def test_every_scenario_plans_exactly_and_draws_its_figure(drawn_and_plain):
    for job, r in drawn_and_plain.items():
        assert r["status"] == "exact", job
        if job[3] == "drawn":
            assert r["_figure"] > 10_000, job
    assert sum(job[3] == "drawn" for job in drawn_and_plain) == 2 * len(SCENARIOS)


def test_a_no_uncertainty_goes_almost_directly(results):
    info = mean_over_seeds(results, "no_uncertainty", "information", joint_length)
    base = mean_over_seeds(results, "no_uncertainty", "path_length", joint_length)
    assert info <= 1.15 * base, (info, base)
    # with no uncertainty J = 1 on every edge: the objective is the nominal c2
    for seed in SEEDS_A:
        assert all(j == 1.0 for j in results[("no_uncertainty", "information", seed)]["J_along_path"])


@pytest.mark.parametrize("scenario", ["x_uncertainty", "y_uncertainty"])
def test_bc_more_particles_in_touch_than_the_stock_objective(results, scenario):
    info = mean_over_seeds(results, scenario, "information", coverage)
    base = mean_over_seeds(results, scenario, "path_length", coverage)
    assert info >= 1.5 * base, (info, base)


@pytest.mark.parametrize("scenario,axis", [("x_uncertainty", 0), ("y_uncertainty", 1)])
def test_bc_palm_sweeps_along_the_uncertain_axis(results, scenario, axis):
    along = mean_over_seeds(results, scenario, "information", lambda r: near_object_motion(r)[axis])
    across = mean_over_seeds(results, scenario, "information", lambda r: near_object_motion(r)[1 - axis])
    assert along > across, (along, across)


def x_share(r: dict) -> float:
    dx, dy = near_object_motion(r)
    return dx / (dx + dy) if dx + dy > 0 else 0.5


@pytest.mark.experiment
def test_bc_the_objective_itself_steers_the_sweep(ablation):
    # the goal sampler's roadmap ignores the belief: path_length's path is the same in both
    for seed in SEEDS_A:
        qx = ablation[("x_uncertainty", "path_length", seed)]["path"]["q"]
        qy = ablation[("y_uncertainty", "path_length", seed)]["path"]["q"]
        assert qx == qy, seed
    under_x = np.mean([x_share(ablation[("x_uncertainty", "information", s)]) for s in SEEDS_BC])
    under_y = np.mean([x_share(ablation[("y_uncertainty", "information", s)]) for s in SEEDS_BC])
    assert under_x > under_y, (under_x, under_y)


def test_report(results, capsys):
    rows = []
    for scenario in SCENARIOS:
        for objective in OBJECTIVES:
            seeds = SEEDS[scenario]
            cov = [coverage(results[(scenario, objective, s)]) for s in seeds]
            jl = [joint_length(results[(scenario, objective, s)]) for s in seeds]
            mot = np.mean([near_object_motion(results[(scenario, objective, s)]) for s in seeds], axis=0)
            share = np.mean([x_share(results[(scenario, objective, s)]) for s in seeds])
            rows.append(f"{scenario:15s} {objective:12s} coverage {np.round(cov, 2).tolist()} mean {np.mean(cov):.2f}  "
                        f"joint length mean {np.mean(jl):.2f}  near-object |dx|,|dy| {np.round(mot, 3).tolist()}  x share {share:.2f}")
    with capsys.disabled():
        print("\n" + "\n".join(rows))
    for r in results.values():
        assert 0.0 <= coverage(r) <= 1.0


@pytest.mark.experiment
def test_report_ablation(ablation, capsys):
    rows = []
    for scenario in ("x_uncertainty", "y_uncertainty"):
        for objective, seeds in (("information", SEEDS_BC), ("path_length", SEEDS_A)):
            share = np.mean([x_share(ablation[(scenario, objective, s)]) for s in seeds])
            rows.append(f"goal sampler {scenario:15s} {objective:12s} x share {share:.2f} (seeds {seeds[0]}-{seeds[-1]})")
    with capsys.disabled():
        print("\n" + "\n".join(rows))
    assert len(ablation) == len(ABLATION)
