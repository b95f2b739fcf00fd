"""InformationGainObjective (Eq. 2) on the real robot: symmetry, admissibility, reductions, sweeps."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.geometry.distances import sensor_object_distances
from ompl_infograsp.planning.objective import InformationGainObjective, ObjectiveWeights, make_objective
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.run.pipeline import problem_definition
from ompl_infograsp.planning.planner import PlannerSpec, solve
from ompl_infograsp.planning.problem import PlanningProblem
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import default_scene
from ompl_infograsp.planning.space import make_space_information


@pytest.fixture(scope="module")
def world():
    robot = load_robot()
    scene = default_scene()
    checker = CollisionChecker(robot, scene)
    si = make_space_information(robot, checker, resolution=0.002).si
    return robot, scene, si


def ik_palm(robot, target: pin.SE3, q0: np.ndarray) -> np.ndarray:
    """Damped least squares to a palm placement (independent of the package's grasp IK)."""
    data = robot.model.createData()
    q = robot.full_q(q0, robot.q_hand_open)
    for _ in range(200):
        pin.forwardKinematics(robot.model, data, q)
        m = pin.updateFramePlacement(robot.model, data, robot.palm_frame_id)
        err = pin.log6(m.actInv(target)).vector
        if np.linalg.norm(err) < 1e-9:
            break
        jac = pin.computeFrameJacobian(robot.model, data, q, robot.palm_frame_id)[:, robot.arm_idx_q]
        q[robot.arm_idx_q] += jac.T @ np.linalg.solve(jac @ jac.T + 1e-8 * np.eye(6), err)
    return q[robot.arm_idx_q].copy()


def problem(world, std, q_root, q_goal, k=32):
    robot, scene, _ = world
    belief = PoseBelief.sample(scene.object_pose, BeliefOptions(k=k, std=std), np.random.default_rng(4))
    return PlanningProblem(robot, scene, belief, ObservationModel(), q_root, q_goal, robot.q_hand_open)


def approach_along(world, axis: int, q_seed: np.ndarray) -> np.ndarray:
    """Arm waypoints moving the hand 12 cm along world ``axis`` towards the object, ending with the
    palm 3 cm from its surface; the palm leads (palm normal = direction of motion, fingers down,
    fingertips at the object's mid-height), so the two approaches differ only in direction."""
    robot, scene, _ = world
    c = scene.object_pose.translation
    r = scene.object_shape.radius
    z = np.eye(3)[axis]
    x = np.array([0.0, 0.0, -1.0])
    rot = np.column_stack([x, np.cross(z, x), z])
    qs, q = [], q_seed
    for s in np.linspace(0.12, 0.0, 13):
        p = c - (r + 0.03 + s) * z
        p[2] = c[2] + 0.12
        q = ik_palm(robot, pin.SE3(rot, p), q)
        qs.append(q)
    return np.array(qs)


def test_edge_weight_symmetric_and_heuristic_admissible(world):
    robot, scene, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    rng = np.random.default_rng(0)
    prob = problem(world, (0.04, 0.0025, 0.0), q0, q0 + 0.3)
    obj = InformationGainObjective(si, prob)
    assert obj.heuristic(q0, q0) == 0.0
    for _ in range(40):
        a = q0 + rng.normal(scale=0.4, size=6)
        b = a + rng.normal(scale=0.2, size=6)
        c = b + rng.normal(scale=0.2, size=6)
        assert obj.edge_cost(a, b) == pytest.approx(obj.edge_cost(b, a), rel=1e-12)
        h = obj.heuristic(a, c)
        assert 0.0 < h <= obj.edge_cost(a, c) + 1e-12
        assert h <= obj.edge_cost(a, b) + obj.edge_cost(b, c) + 1e-12  # two-edge path


def test_no_uncertainty_reduces_to_nominal(world):
    robot, _, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    prob = problem(world, (0.0, 0.0, 0.0), q0, q0 + 0.2)
    info, nominal = InformationGainObjective(si, prob), InformationGainObjective(si, prob, information=False)
    rng = np.random.default_rng(1)
    for _ in range(10):
        a = q0 + rng.normal(scale=0.3, size=6)
        b = a + rng.normal(scale=0.1, size=6)
        t = info.edge_terms(a, b)
        assert t.J == 1.0
        # J = 1 -> J_eff = 1; d_Q = d: the information objective equals the nominal c2
        assert t.cost == pytest.approx(nominal.edge_cost(a, b), rel=1e-9)


def test_far_edges_have_j_one_without_distance_work(world):
    robot, _, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    prob = problem(world, (0.04, 0.0025, 0.0), q0, q0)
    obj = InformationGainObjective(si, prob)
    far = q0.copy()
    far[0] = np.pi  # the hand behind the robot, far from every particle
    t = obj.edge_terms(far, far + 0.05)
    assert t.J == 1.0 and obj.broad_phase_skips == 1


def test_sweep_along_uncertain_axis_is_cheaper(world):
    robot, _, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    along_x = approach_along(world, 0, q0)
    along_y = approach_along(world, 1, q0)
    costs = {}
    for name, std in (("x", (0.04, 0.0025, 0.0)), ("y", (0.0025, 0.04, 0.0))):
        prob = problem(world, std, q0, along_x[-1])
        obj = InformationGainObjective(si, prob, ObjectiveWeights(beta=0.0, gamma=0.0))
        cx = sum(obj.edge_terms(a, b).J_eff * obj.edge_terms(a, b).d_bound for a, b in zip(along_x[:-1], along_x[1:]))
        cy = sum(obj.edge_terms(a, b).J_eff * obj.edge_terms(a, b).d_bound for a, b in zip(along_y[:-1], along_y[1:]))
        # compare per unit of hand travel: the two sweeps have (nearly) equal length
        lx = sum(obj.edge_terms(a, b).d_bound for a, b in zip(along_x[:-1], along_x[1:]))
        ly = sum(obj.edge_terms(a, b).d_bound for a, b in zip(along_y[:-1], along_y[1:]))
        costs[name] = (cx / lx, cy / ly)
    assert costs["x"][0] < costs["x"][1], costs  # x uncertainty: sweeping along x is cheaper
    assert costs["y"][1] < costs["y"][0], costs  # y uncertainty: along x is not the cheaper one


def test_planner_calls_motion_cost_and_path_cost_is_sum_of_edges(world):
    robot, scene, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    q_goal = q0 + np.array([0.3, 0.1, -0.1, 0.0, 0.2, 0.0])
    prob = problem(world, (0.04, 0.0025, 0.0), q0, q_goal)
    obj = make_objective("information", si, prob)
    pdef = problem_definition(si, q0, q_goal, obj)
    res = solve(si, pdef, PlannerSpec(type="geometric::PRMstar", max_milestones=150), "information")
    assert res.status == "exact"
    assert obj.motion_cost_calls >= res.edges > 0
    edges = sum(obj.edge_cost(a, b) for a, b in zip(res.path[:-1], res.path[1:]))
    assert res.cost == pytest.approx(edges, rel=1e-9)


def test_bad_weights_name_the_key():
    with pytest.raises(ConfigError, match="objective.beta"):
        ObjectiveWeights(beta=-1.0)
    with pytest.raises(ConfigError, match="objective.j_floor"):
        ObjectiveWeights(j_floor=1.0)
    with pytest.raises(ConfigError, match="objective.delta"):
        ObjectiveWeights(delta=float("nan"))


def test_broad_phase_and_prepared_frames_do_not_change_J(world):
    """J of the objective's compiled hot path (row culling, ParticleFrames, kernels.information_factors)
    equals the reference: coal-tested sensor_object_distances -> ObservationModel.information_factor."""
    robot, _, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    rng = np.random.default_rng(5)
    target = ik_palm(robot, pin.SE3(pin.utils.rotate("y", np.pi), np.array([0.5, 0.1, 0.24])), q0)
    prob = problem(world, (0.04, 0.0025, 0.0), q0, target, k=48)
    fast = InformationGainObjective(si, prob)
    full = InformationGainObjective(si, prob, broad_phase=False)
    b = prob.belief
    js = []
    for _ in range(60):  # edges around the hand-over-object configuration: many are near
        a = target + rng.normal(scale=0.08, size=6)
        q_b = a + rng.normal(scale=0.08, size=6)
        t_fast, t_full = fast.edge_terms(a, q_b), full.edge_terms(a, q_b)
        pos, rot = fast.hand.palm_batch(fast.waypoints(a, q_b))
        d = sensor_object_distances(fast.hand.sensor_centres(pos, rot), fast.hand.sensor_radii,
                                    b.rotations, b.translations, prob.scene.object_shape)
        j_ref = prob.observation.information_factor(d)
        assert t_fast.J == pytest.approx(j_ref, rel=1e-9, abs=1e-300)
        assert t_full.J == pytest.approx(j_ref, rel=1e-9, abs=1e-300)
        assert t_fast.cost == pytest.approx(t_full.cost, rel=1e-12)
        js.append(j_ref)
    assert min(js) < 0.9 and fast.broad_phase_skips < 60  # the near case was exercised


def test_batched_J_of_many_edges_equals_edge_by_edge(world):
    """information_factors (re-plans on a cached roadmap) = J of edge_terms (the per-edge kernel)."""
    robot, _, si = world
    q0 = robot.q_start[robot.arm_idx_q]
    rng = np.random.default_rng(8)
    target = ik_palm(robot, pin.SE3(pin.utils.rotate("y", np.pi), np.array([0.5, 0.1, 0.24])), q0)
    obj = InformationGainObjective(si, problem(world, (0.04, 0.0025, 0.0), q0, target, k=24))
    pos_chunks, rot_chunks, offsets, per_edge = [], [], [0], []
    for _ in range(40):
        a = target + rng.normal(scale=0.08, size=6)
        b = a + rng.normal(scale=0.1, size=6)
        p, r = obj.hand.palm_batch(obj.waypoints(a, b))
        pos_chunks.append(p)
        rot_chunks.append(r)
        offsets.append(offsets[-1] + len(p))
        per_edge.append(obj.edge_terms(a, b).J)
    pos, rot = np.concatenate(pos_chunks), np.concatenate(rot_chunks)
    for max_rows in (100_000, 200, 1):  # one chunk, several, one edge per chunk
        got = obj.information_factors(pos, rot, np.array(offsets), max_rows=max_rows)
        assert np.allclose(got, per_edge, rtol=1e-9, atol=1e-300)
    assert min(per_edge) < 0.9 and max(per_edge) == 1.0  # informative and blind edges both present
