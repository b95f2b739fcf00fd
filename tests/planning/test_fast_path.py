"""The compiled edge cost (ompl_infograsp.kernels) against the shipped numpy implementation
(tests/reference_objective.py): thousands of random edges, near and far from the object,
k = 1, 2, 64, 256; the compiled FK against pinocchio; the distance step plugged in from outside;
the numba cache across processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp import kernels
from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.planning.objective import InformationGainObjective
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.planning.problem import PlanningProblem
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Box, Scene, Sphere, default_scene
from ompl_infograsp.planning.space import make_space_information

from reference_objective import NumpyParticleFrames, ReferenceObjective  # noqa: E402
from test_objective import ik_palm  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def world():
    robot = load_robot()
    scene = default_scene()
    si = make_space_information(robot, CollisionChecker(robot, scene), resolution=0.002).si
    return robot, scene, si


def make_problem(world, k: int, scene=None, seed: int = 4) -> PlanningProblem:
    robot, scene0, _ = world
    scene = scene or scene0
    q0 = robot.q_start[robot.arm_idx_q]
    belief = PoseBelief.sample(scene.object_pose, BeliefOptions(k=k, std=(0.04, 0.01, 0.0), yaw_std=0.3)
                               if k > 1 else BeliefOptions(k=k), np.random.default_rng(seed))
    goal = ik_palm(robot, pin.SE3(pin.utils.rotate("y", np.pi), np.array([0.5, 0.1, 0.24])), q0)
    return PlanningProblem(robot, scene, belief, ObservationModel(d_max=0.03), q0, goal, robot.q_hand_open)


def edges(world, prob: PlanningProblem, n_near: int, n_far: int, seed: int):
    """``n_near`` edges around hand-over-object configurations, ``n_far`` anywhere."""
    robot = world[0]
    rng = np.random.default_rng(seed)
    lo, hi = np.clip(robot.arm_lower, -np.pi, np.pi), np.clip(robot.arm_upper, -np.pi, np.pi)
    out = []
    for i in range(n_near):
        a = prob.q_goal + rng.normal(scale=0.1, size=6)
        out.append((a, a + rng.normal(scale=0.15, size=6)))
    for i in range(n_far):
        a = rng.uniform(lo, hi)
        d = rng.normal(size=6)
        out.append((a, a + rng.uniform(0.05, 0.6) * d / np.linalg.norm(d)))
    return out


def has_rotations(prob):
    return not np.allclose(prob.belief.rotations, prob.belief.rotations[:1])


@pytest.mark.parametrize("k", [1, 2, 64, 256])
def test_fast_edge_cost_equals_reference_on_random_edges(world, k):
    """1,300 edges per k (5,200 in all): cost, J and every term as the numpy reference."""
    _, _, si = world
    prob = make_problem(world, k)
    if k > 1:
        assert has_rotations(prob)  # particles rotated: the general object-frame transform
    obj = InformationGainObjective(si, prob)
    ref = ReferenceObjective(obj)
    js = []
    worst = 0.0
    for a, b in edges(world, prob, 700, 600, seed=k):
        f, r = obj.edge_terms(a, b), ref.edge_terms(a, b)
        assert f.waypoints == r.waypoints
        assert f.J == pytest.approx(r.J, rel=1e-9, abs=1e-12)
        assert f.d_bound == pytest.approx(r.d_bound, rel=1e-9)
        assert (f.d_Q_a, f.d_Q_b, f.d_cfg_a, f.d_cfg_b) == pytest.approx(
            (r.d_Q_a, r.d_Q_b, r.d_cfg_a, r.d_cfg_b), rel=1e-9, abs=1e-12)
        worst = max(worst, abs(f.cost - r.cost) / r.cost)
        js.append(r.J)
    assert worst < 1e-9
    js = np.array(js)
    if k == 1:
        assert np.all(js == 1.0)
    else:
        # the near family reaches the particles (J < 1), the far family mostly not
        assert np.mean(js[:700] < 1.0) > 0.2 and np.mean(js[700:] == 1.0) > 0.9
        assert js.min() < 0.5
        assert obj.broad_phase_skips > 300  # far edges cost no distance work


def test_heuristic_and_node_cost_equal_reference(world):
    _, _, si = world
    prob = make_problem(world, 64)
    obj = InformationGainObjective(si, prob)
    ref = ReferenceObjective(obj)
    for a, b in edges(world, prob, 200, 200, seed=11):
        assert obj.heuristic(a, b) == pytest.approx(ref.heuristic(a, b), rel=1e-9)
        assert obj.node_cost(a) == pytest.approx(ref.node_cost(a), rel=1e-9)
    assert obj.heuristic(prob.q_root, prob.q_root.copy()) == 0.0


def test_broad_phase_off_gives_the_same_costs(world):
    _, _, si = world
    prob = make_problem(world, 64)
    on, off = InformationGainObjective(si, prob), InformationGainObjective(si, prob, broad_phase=False)
    for a, b in edges(world, prob, 150, 150, seed=12):
        assert on.edge_cost(a, b) == pytest.approx(off.edge_cost(a, b), rel=1e-13)
    assert on.broad_phase_skips > 100 and off.broad_phase_skips == 0


def test_long_edges_grow_the_buffers(world):
    _, _, si = world
    prob = make_problem(world, 16)
    obj = InformationGainObjective(si, prob)
    ref = ReferenceObjective(obj)
    a = prob.q_goal - 1.5
    t = obj.edge_terms(a, prob.q_goal)  # 61 waypoints: more than the first buffers hold
    assert t.waypoints > 16
    assert t.cost == pytest.approx(ref.edge_terms(a, prob.q_goal).cost, rel=1e-9)


def test_compiled_fk_equals_pinocchio(world):
    robot = world[0]
    obj_hand = InformationGainObjective(world[2], make_problem(world, 2)).hand
    rng = np.random.default_rng(3)
    qs = rng.uniform(-2 * np.pi, 2 * np.pi, size=(300, 6))
    pos, rot = obj_hand.palm_batch(qs)
    for q, p, r in zip(qs, pos, rot):
        pp, rr = obj_hand.palm(q)  # pinocchio on the full 21-DOF model
        assert np.abs(p - pp).max() < 1e-12 and np.abs(r - rr).max() < 1e-12


def test_pluggable_distance_step_gives_the_same_costs(world):
    """Another object representation plugs in as the distance step: here the numpy closed form
    (reference) wrapped in the DistanceStep protocol, and a box object."""
    robot, scene, si = world
    box_scene = Scene(scene.table_shape, scene.table_pose, Box((0.06, 0.08, 0.2)), scene.object_pose)
    for sc in (None, box_scene):
        prob = make_problem(world, 64, scene=sc)

        class NumpyStep:
            k = len(prob.belief.translations)

            def __init__(self):
                self.frames = NumpyParticleFrames(prob.belief.rotations, prob.belief.translations,
                                                  prob.scene.object_shape)
                self.calls = 0

            def distances(self, pts, prad, n, out):
                self.calls += 1
                out[:n] = self.frames.point_distances(pts[:n]) - prad[:n, None]

        step = NumpyStep()
        plugged = InformationGainObjective(si, prob, distance_step=step)
        native = InformationGainObjective(si, prob)
        ref = ReferenceObjective(native)
        for a, b in edges(world, prob, 100, 50, seed=13):
            c = ref.edge_terms(a, b).cost
            assert plugged.edge_cost(a, b) == pytest.approx(c, rel=1e-9)
            assert native.edge_cost(a, b) == pytest.approx(c, rel=1e-9)
        assert step.calls > 20


def test_the_default_distance_step_handed_back_gives_the_same_costs(world):
    """``InformationGainObjective.default_distance_step`` is what the objective builds itself (the
    object at the particles, cut off at d_max): passed back as ``distance_step`` (as a benchmark
    that wraps it does), every edge costs the same."""
    robot, scene, si = world
    prob = make_problem(world, 32)
    step = InformationGainObjective.default_distance_step(prob)
    assert step.k == 32 and step.cutoff == prob.observation.d_max and step.shape is prob.scene.object_shape
    handed = InformationGainObjective(si, prob, distance_step=step)
    native = InformationGainObjective(si, prob)
    for a, b in edges(world, prob, 60, 30, seed=5):
        assert handed.edge_cost(a, b) == native.edge_cost(a, b)


def test_box_and_sphere_distance_kernels_equal_numpy():
    from ompl_infograsp.geometry.distances import ParticleFrames
    from ompl_infograsp.model.scene import Cylinder

    rng = np.random.default_rng(2)
    rot = np.array([pin.utils.rpyToMatrix(*rng.uniform(-3, 3, 3)) for _ in range(9)])
    tr = rng.normal(scale=0.05, size=(9, 3))
    pts = rng.normal(scale=0.12, size=(40, 3))
    for shape in (Box((0.06, 0.08, 0.2)), Sphere(0.05), Cylinder(0.04, 0.2)):
        got = ParticleFrames(rot, tr, shape).point_distances(pts)
        want = NumpyParticleFrames(rot, tr, shape).point_distances(pts)
        assert np.abs(got - want).max() < 1e-12
        assert (got < 0).any() and (got > 0).any()  # inside and outside both exercised


def test_cache_dir_falls_back_when_package_dir_is_not_writable(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("")
    got = kernels._cache_dir(not_a_dir)  # its __pycache__ cannot be made
    assert got == str(tmp_path / "cache" / "ompl_infograsp" / "numba")
    assert os.path.isdir(got)
    writable = tmp_path / "pkg"
    writable.mkdir()
    assert kernels._cache_dir(writable) is None  # numba's default, next to the sources


def test_compiled_kernels_load_from_cache_in_a_new_process(world):
    """This process compiled (or loaded) the kernels; a new one loads them, compiling nothing."""
    InformationGainObjective(world[2], make_problem(world, 8))
    code = (
        "from ompl_infograsp import kernels as k\n"
        "import numpy as np\n"
        "f = np.empty(1); d = np.zeros((1, 2)); s = np.zeros(1, dtype=np.int64)\n"
        "k.information_factors(d, s, 1, 1.0, 50.0, 0.05, 0.01, 1e-300, np.empty(0), f)\n"
        "print(sum(k.information_factors.stats.cache_hits.values()),"
        " sum(k.information_factors.stats.cache_misses.values()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={**os.environ})
    hits, misses = (int(v) for v in out.stdout.split())
    assert hits == 1 and misses == 0
