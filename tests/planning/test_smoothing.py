"""Cost-aware smoothing (planning/smoothing.py): the cost under the planning objective never rises
(recomputed independently, edge by edge), new motions are collision-free at the fine step, the
path_length cost shortens a zig-zag by the hand-checkable amount, coverage is kept, repeatable."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.smoothing import SmoothingOptions, motion_is_valid, path_cost, smooth_for_objective, smooth_path
from ompl_infograsp.planning.space import interpolate
from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config, parse_config
from ompl_infograsp.seeding import Stream, generator

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def euclid(a, b):
    return float(np.linalg.norm(b - a))


ZIGZAG = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0]])   # 4 sqrt(2) = 5.657 long


def test_path_length_smoothing_straightens_a_zigzag():
    """Free space, cost = length: the zig-zag (0,0)-(1,1)-(2,0)-(3,1)-(4,0) becomes the straight
    segment to (4, 0): length 4 (from 4 sqrt 2 = 5.657), not shorter (the ends are fixed)."""
    r = smooth_path(ZIGZAG, euclid, lambda q: True, SmoothingOptions(iterations=200), generator(1, Stream.SMOOTHING))
    length = path_cost(r.path, euclid)
    assert r.cost_before == pytest.approx(4 * math.sqrt(2))
    assert 4.0 - 1e-12 <= length <= 4.0 + 1e-3
    assert r.cost_after == pytest.approx(length)
    assert np.array_equal(r.path[0], ZIGZAG[0]) and np.array_equal(r.path[-1], ZIGZAG[-1])


def test_an_obstacle_is_respected_at_the_fine_step():
    """A thin wall x in [2.005, 2.045], y < 0.9: checked at the planner's 0.05 rad the straight
    shortcut (0,0) -> (4,0) passes between the samples x = 2.00 and 2.05; at the smoothing step
    0.005 it is caught. Every motion of the result is valid at that step (checking is discrete:
    a corner clipped by less than one step can still pass), and the result is shorter."""
    def valid(q):
        return not (2.005 <= q[0] <= 2.045 and q[1] < 0.9)

    path = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 0.0]])
    assert motion_is_valid(path[0], path[-1], valid, 0.05) and not motion_is_valid(path[0], path[-1], valid, 0.005)
    r = smooth_path(path, euclid, valid, SmoothingOptions(iterations=300, collision_step=0.005), generator(2, Stream.SMOOTHING))
    for a, b in zip(r.path[:-1], r.path[1:]):
        assert all(valid(q) for q in interpolate(a, b, 0.005)), (a, b)
    assert r.rejected_collision > 0
    assert path_cost(r.path, euclid) < path_cost(path, euclid) - 0.3
    # the planner's coarser step, if it were finer than the option, is what is used
    coarse = smooth_path(path, euclid, valid, SmoothingOptions(iterations=300, collision_step=0.05),
                         generator(2, Stream.SMOOTHING), collision_step=0.005)
    assert all(motion_is_valid(a, b, valid, 0.005) for a, b in zip(coarse.path[:-1], coarse.path[1:]))


def test_cost_is_never_raised_with_an_adversarial_cost():
    """A cost that makes detours cheap (edges near y = 1 cost almost nothing): nothing may be
    accepted that raises the sum; recomputed from scratch, it never rose."""
    def cost(a, b):
        mid = 0.5 * (a + b)
        return euclid(a, b) * (0.05 + abs(mid[1] - 1.0))

    before = path_cost(ZIGZAG, cost)
    r = smooth_path(ZIGZAG, cost, lambda q: True, SmoothingOptions(iterations=300), generator(3, Stream.SMOOTHING))
    assert path_cost(r.path, cost) <= before + 1e-12
    assert r.cost_after == pytest.approx(path_cost(r.path, cost), rel=1e-12)


def test_repeatable_and_degenerate_paths():
    o = SmoothingOptions(iterations=100)
    a = smooth_path(ZIGZAG, euclid, lambda q: True, o, generator(5, Stream.SMOOTHING)).path
    b = smooth_path(ZIGZAG, euclid, lambda q: True, o, generator(5, Stream.SMOOTHING)).path
    assert np.array_equal(a, b)
    one = smooth_path(ZIGZAG[:1], euclid, lambda q: True, o, generator(5, Stream.SMOOTHING))
    assert one.path.shape == (1, 2) and one.cost_after == 0.0
    dup = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    r = smooth_path(dup, euclid, lambda q: True, o, generator(5, Stream.SMOOTHING))
    assert len(r.path) == 2 and r.cost_after == pytest.approx(1.0)


@pytest.mark.parametrize("key,value", [("iterations", -1), ("iterations", 2.0), ("midpoint_step", 0.0),
                                       ("midpoint_step", 1.5), ("collision_step", 0.0), ("enabled", 1),
                                       ("keep_coverage", "yes"), ("min_gain", -1.0)])
def test_options_name_the_key(key, value):
    with pytest.raises(ConfigError) as err:
        SmoothingOptions(**{key: value})
    assert err.value.key == f"smoothing.{key}"
    with pytest.raises(ConfigError) as err:
        parse_config({"smoothing": {key: value}})
    assert err.value.key == f"smoothing.{key}"


# ----------------------------------------------------------------- the real objectives and robot
@pytest.fixture(scope="module")
def scenario():
    """configs/x_uncertainty.yaml's set-up and query (no planning: OMPL's RNG is not needed), and
    a zig-zag root -> goal: the straight joint motion with the shoulder swung +-0.12 rad
    alternately at 8 interior waypoints (each valid)."""
    cfg = load_config(ROOT / "configs" / "x_uncertainty.yaml")
    setup = pipeline.build_setup(cfg)
    query, goal = pipeline.first_query(cfg, setup)
    root, tgt = query.problem.q_root, query.problem.q_goal
    pts = [root + (tgt - root) * i / 9 for i in range(10)]
    for i in range(1, 9):
        pts[i] = pts[i] + np.array([0.12 * (-1) ** i, 0.06 * (-1) ** (i + 1), 0, 0, 0, 0])
    path = np.array(pts)
    assert all(setup.checker.is_valid_arm(q) for q in path)
    return cfg, setup, query, path


def independent_cost(objective, path, max_edge):
    """The information objective's path cost from its own edge terms, each edge longer than
    max_edge cut into ceil(length / max_edge) equal roadmap edges."""
    total = 0.0
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, math.ceil(np.linalg.norm(b - a) / max_edge - 1e-12))
        pts = [a + (b - a) * i / n for i in range(n)] + [b]
        total += sum(objective.edge_terms(p, q).cost for p, q in zip(pts[:-1], pts[1:]))
    return total


@pytest.mark.parametrize("keep_coverage", [True, False])
def test_information_cost_never_rises_and_motions_are_free(scenario, keep_coverage):
    cfg, setup, query, path = scenario
    objective = make_objective("information", query.si, query.problem, cfg.weights)
    opts = SmoothingOptions(iterations=150, keep_coverage=keep_coverage)
    ev = pipeline.InformationGainObjective(query.si, query.problem, cfg.weights)
    r = smooth_for_objective(path, objective, query.si, setup.checker.is_valid_arm, opts, generator(1, Stream.SMOOTHING),
                             0.03, cfg.planner.max_edge, pipeline.touched_along(ev))
    before = independent_cost(objective, path, cfg.planner.max_edge)
    after = independent_cost(objective, r.path, cfg.planner.max_edge)
    assert r.cost_before == pytest.approx(before, rel=1e-9)
    assert r.cost_after == pytest.approx(after, rel=1e-9)
    assert after <= before + 1e-12
    assert r.shortcuts_accepted + r.midpoints_accepted > 0
    raw_edges = {(a.tobytes(), b.tobytes()) for a, b in zip(path[:-1], path[1:])}
    for a, b in zip(r.path[:-1], r.path[1:]):
        if (a.tobytes(), b.tobytes()) not in raw_edges:
            assert all(setup.checker.is_valid_arm(q) for q in interpolate(a, b, 0.005))
    if keep_coverage:
        cov0 = pipeline.evaluate_path(ev, path).touched[1:]
        cov1 = pipeline.evaluate_path(ev, r.path).touched[1:]
        assert np.all(cov1 | ~cov0)        # every particle the zig-zag touched is still touched


def test_path_length_objective_takes_every_free_shortcut(scenario):
    """OMPL's stock path_length objective: the cost is the joint distance, so the zig-zag comes
    down to (nearly) the straight root -> goal motion, which is collision-free here."""
    cfg, setup, query, path = scenario
    objective = make_objective("path_length", query.si, query.problem, cfg.weights)
    r = smooth_for_objective(path, objective, query.si, setup.checker.is_valid_arm,
                             SmoothingOptions(iterations=300, keep_coverage=False), generator(1, Stream.SMOOTHING), 0.03)
    straight = float(np.linalg.norm(path[-1] - path[0]))
    length = float(np.linalg.norm(np.diff(r.path, axis=0), axis=1).sum())
    raw = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    assert all(setup.checker.is_valid_arm(q) for q in interpolate(path[0], path[-1], 0.005))
    assert straight <= length <= straight * 1.02 < raw
    assert r.cost_after == pytest.approx(length, rel=1e-9)
