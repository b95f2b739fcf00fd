"""OMPL's PRM / PRM* with the Python information objective: no hang, valid paths, anytime, repeatable."""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.planning.planner import PLANNER_TYPES, PlannerSpec, planner_parameters

ROOT = Path(__file__).resolve().parents[2]
X_CONFIG = ROOT / "configs" / "x_uncertainty.yaml"
SOLVE = Path(__file__).resolve().parents[1] / "helpers" / "solve_once.py"


def solve_in_subprocess(*args: str, timeout: float = 60.0) -> dict:
    """One query in a fresh process; a hang is a test failure (TimeoutExpired), not a stuck suite."""
    proc = subprocess.run(
        [sys.executable, str(SOLVE), str(X_CONFIG), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[0])


def check_path(r: dict) -> None:
    """A returned path is valid; "failed" (nothing connected to the root yet) returns none."""
    assert r["status"] in ("exact", "approximate", "failed"), r["status"]
    if r["status"] == "failed":
        assert r["path"] == [] and r["cost"] is None
        return
    path = np.array(r["path"])
    assert np.allclose(path[0], r["root"]), "path must start at the root"
    if r["status"] == "exact":
        assert np.allclose(path[-1], r["goal"]), "an exact path ends at the goal"
    assert r["fine_valid"], "path collides when re-checked at 0.005 rad"


@pytest.mark.parametrize("planner", ["PRM", "PRMstar"])
def test_watchdog_no_hang_30_solves(planner: str) -> None:
    budgets = np.geomspace(0.01, 1.0, 30)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(
            pool.map(
                lambda t: solve_in_subprocess("--planner", planner, "--time", f"{t:.4f}", "--no-milestones", "--seed", "7"),
                budgets,
            )
        )
    for r in results:
        check_path(r)
    # a longer budget never ends with fewer milestones (same seed, same sample sequence)
    milestones = [r["milestones"] for r in results]
    assert milestones[-1] >= milestones[0] and milestones[-1] > 100


def test_prmstar_cost_does_not_increase_with_budget() -> None:
    costs = [solve_in_subprocess("--planner", "PRMstar", "--milestones", str(m), "--seed", "3")["cost"] for m in (800, 1200, 2000)]
    assert all(c is not None for c in costs)
    assert costs[0] >= costs[1] - 1e-9 >= costs[2] - 2e-9, costs


def test_same_seed_same_waypoints_in_fresh_processes() -> None:
    a = solve_in_subprocess("--planner", "PRMstar", "--milestones", "1000", "--seed", "11")
    b = solve_in_subprocess("--planner", "PRMstar", "--milestones", "1000", "--seed", "11")
    assert a["status"] == "exact"
    assert a["path"] == b["path"]
    c = solve_in_subprocess("--planner", "PRMstar", "--milestones", "1000", "--seed", "12")
    assert c["path"] != a["path"]


def test_path_cost_equals_sum_of_objective_edge_costs() -> None:
    r = solve_in_subprocess("--planner", "PRMstar", "--milestones", "1000", "--seed", "5")
    assert r["cost"] == pytest.approx(r["edge_cost_sum"], rel=1e-9)


@pytest.mark.parametrize("planner", ["RRTstar", "InformedRRTstar", "BITstar", "FMT"])
def test_other_optimizing_planners_by_name(planner: str) -> None:
    r = solve_in_subprocess("--planner", planner, "--time", "1.5", "--no-milestones", "--seed", "2")
    assert r["milestones"] > 0
    if r["status"] != "failed":
        check_path(r)


def test_spec_rejects_unknown_planner_and_parameter() -> None:
    with pytest.raises(ConfigError, match="planner.type") as e:
        PlannerSpec(type="geometric::LazyPRM")
    assert "geometric::PRMstar" in str(e.value)
    with pytest.raises(ConfigError, match="planner.range") as e:
        PlannerSpec(type="geometric::PRMstar", params={"range": 0.3})
    assert "max_nearest_neighbors" in str(e.value)
    with pytest.raises(ConfigError, match="planner.time"):
        PlannerSpec(time=0)
    with pytest.raises(ConfigError, match="planner.max_milestones"):
        PlannerSpec(max_milestones=0)


def test_parameters_map_to_setters() -> None:
    assert planner_parameters("RRTstar")["range"] == "setRange"
    assert planner_parameters("PRM")["max_nearest_neighbors"] == "setMaxNearestNeighbors"
    assert planner_parameters("BITstar")["samples_per_batch"] == "setSamplesPerBatch"
    assert set(PLANNER_TYPES) >= {"PRM", "PRMstar", "RRTstar", "InformedRRTstar", "BITstar", "FMT"}


@pytest.mark.parametrize("margin,sampler", [(0.4, "belief"), (None, "belief"), (None, "uniform")])
def test_query_box_holds_a_start_beyond_pi(margin, sampler) -> None:
    """A UR5 wrist (limits +-2 pi) at -0.32 + 2 pi rad: the query's bounds hold the root and the
    goal (the box was cut at pi, and OMPL's PRM dropped the root: 'invalid bounds', no path)."""
    from ompl_infograsp.planning.space import arm_state
    from ompl_infograsp.run import pipeline
    from ompl_infograsp.run.config import load_yaml, parse_config

    raw = load_yaml(X_CONFIG)
    raw["planner"]["bounds_margin"] = margin
    raw["sampler"] = {"type": sampler}
    cfg = parse_config(raw)
    setup = pipeline.build_setup(cfg)
    q_root = np.array(cfg.robot.start)
    q_root[3] += 2 * np.pi
    assert setup.checker.is_valid_arm(q_root)
    q_goal = pipeline.pregrasp_goal(cfg, setup, q_root).q
    si = pipeline.query_space(cfg, setup, q_root, q_goal).si
    assert si.satisfiesBounds(arm_state(si, q_root)) and si.satisfiesBounds(arm_state(si, q_goal))
    lo, hi = pipeline.joint_box(setup.robot, q_root, q_goal, margin)
    assert np.all(lo <= np.minimum(q_root, q_goal)) and np.all(hi >= np.maximum(q_root, q_goal))


@pytest.mark.parametrize("name", ["RRT", "RRTstar", "InformedRRTstar", "SORRTstar", "RRTConnect"])
def test_tree_planner_range_defaults_to_max_edge(name: str) -> None:
    """The space rejects motions longer than planner.max_edge; a tree planner extending by OMPL's
    default range (1/5 of the extent) had most extensions rejected (RRT* on default.yaml:
    approximate after 10 s, 1.17 rad short of the goal). Its range is max_edge unless given."""
    from ompl import base as ob
    from ompl_infograsp.planning.planner import make_planner

    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    bounds.setLow(-6.0)
    bounds.setHigh(6.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    assert make_planner(si, PlannerSpec(type=f"geometric::{name}", max_edge=0.4)).getRange() == pytest.approx(0.4)
    given = PlannerSpec(type=f"geometric::{name}", max_edge=0.4, params={"range": 0.25})
    assert make_planner(si, given).getRange() == pytest.approx(0.25)
    free = make_planner(si, PlannerSpec(type=f"geometric::{name}", max_edge=None))
    free.setup()
    assert free.getRange() > 1.0                         # OMPL's own default on this 12-rad box
