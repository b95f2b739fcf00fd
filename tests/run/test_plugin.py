"""The plug-in API (run/plugin.py): the objective built from a bare pinocchio model, any shape."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from ompl import base as ob

from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.ik import solve_ik
from ompl_infograsp.grasp.pregrasp import pregrasp_pose
from ompl_infograsp.model.resources import example_robot_data_share
from ompl_infograsp.model.scene import Box
from ompl_infograsp.model.shapes import load_mesh
from ompl_infograsp.run.plugin import KinematicRobot, information_objective

ARM = [f"panda_joint{i}" for i in range(1, 8)]
OPEN = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
SENSORS = [("left", "panda_leftfinger", 0.012), ("right", "panda_rightfinger", 0.012), ("hand", "panda_hand", 0.02)]
SIZE = (0.05, 0.06, 0.16)


def box_obj(path: Path, size: tuple[float, float, float]) -> Path:
    """A closed 12-triangle box of full extents ``size``, centred, as an OBJ file."""
    hx, hy, hz = (0.5 * s for s in size)
    v = [(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}\nf {a + 1} {c + 1} {d + 1}" for a, b, c, d in quads]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def panda() -> pin.Model:
    share = str(example_robot_data_share())
    return pin.buildModelFromUrdf(f"{share}/example-robot-data/robots/panda_description/urdf/panda.urdf")


@pytest.fixture(scope="module")
def scenario(panda: pin.Model):
    """The Panda's pre-grasp of the box at p^1 and the pre-grasp of the box at a particle 6 cm
    along x: the edge between them sweeps the jaws through the particle cloud."""
    kin = KinematicRobot(panda, ARM, "panda_hand", SENSORS, OPEN)
    p1 = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.1]))
    belief = PoseBelief.sample(p1, BeliefOptions(k=24, std=(0.04, 0.0025, 0.0)), np.random.default_rng(3))
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    qs = []
    for dx in (0.0, 0.06):
        pose = pin.SE3(np.eye(3), p1.translation + np.array([dx, 0.0, 0.0]))
        # the Panda's hand frame: z along the approach (pregrasp_pose's palm normal convention)
        target = pregrasp_pose(pose, Box(SIZE), approach_yaw=0.0, standoff=0.03) * pin.SE3(
            pin.rpy.rpyToMatrix(0.0, 0.0, -math.pi / 2), np.zeros(3))
        q, err, _, ok = solve_ik(kin, target, q0, rng=np.random.default_rng(1))
        assert ok, err
        qs.append(q)
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(kin.arm_lower[i]))
        bounds.setHigh(i, float(kin.arm_upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()
    return si, belief, qs


def objective(si, panda, belief, q_goal, shape):
    # noise_std 1: J stays mid-range on the sweep (at 0.1 it is ~1e-10, the same for any shape)
    return information_objective(si, panda, palm_frame="panda_hand", sensors=SENSORS, belief=belief,
                                 observation=ObservationModel(lam=100.0, d_max=0.015, noise_std=1.0), q_goal=q_goal,
                                 arm_joints=ARM, q_hand=OPEN, object_shape=shape)


def test_a_mesh_object_costs_as_its_primitive(panda, scenario, tmp_path: Path) -> None:
    """The same box as a primitive (closed form) and as an OBJ mesh (coal -> SDF grid): the
    objective's J and cost on an edge through the particles agree; the edge does see particles.
    (Measured: J 0.1606 / 0.1612; the mesh moved by 2 mm gives 0.1554, by 5 mm 0.1407.)"""
    si, belief, (q_goal, q_side) = scenario
    mesh = load_mesh(str(box_obj(tmp_path / "box.obj", SIZE)), sdf_resolution=0.002)
    prim = objective(si, panda, belief, q_goal, Box(SIZE)).edge_terms(q_side, q_goal)
    grid = objective(si, panda, belief, q_goal, mesh).edge_terms(q_side, q_goal)
    assert 0.05 < prim.J < 0.9                             # the sweep is informative, not saturated
    assert grid.J == pytest.approx(prim.J, abs=0.002)
    assert grid.cost == pytest.approx(prim.cost, rel=1e-3)
    assert grid.d_bound == prim.d_bound                    # kinematics: shape-independent


def test_the_objective_runs_under_an_ompl_planner_with_a_mesh(panda, scenario, tmp_path: Path) -> None:
    """motionCost through OMPL's own Path.cost equals the sum of edge costs (mesh object)."""
    from ompl import geometric as og

    from ompl_infograsp.planning.space import arm_state

    si, belief, (q_goal, q_side) = scenario
    mesh = load_mesh(str(box_obj(tmp_path / "box.obj", SIZE)))
    obj = objective(si, panda, belief, q_goal, mesh)
    mid = 0.5 * (q_goal + q_side)
    path = og.PathGeometric(si)
    for q in (q_side, mid, q_goal):
        path.append(arm_state(si, q))
    total = obj.edge_cost(q_side, mid) + obj.edge_cost(mid, q_goal)
    assert path.cost(obj).value() == pytest.approx(total, rel=1e-12)


@pytest.mark.parametrize("kwargs, key", [
    ({"object_shape": "mug.obj"}, "object_shape"),
    ({"arm_joints": ARM[:6]}, "arm_joints"),
    ({"sensors": {}}, "sensors"),
    ({"palm_frame": "no_such_frame"}, "palm_frame"),
    ({"sensors": {"no_such_frame": 0.01}}, "sensors"),
    ({"q_hand": {"no_such_joint": 0.0}}, "q_hand"),
    # were AttributeErrors deep inside (belief.most_likely, observation.d_max, weights.position_floor)
    ({"belief": (np.eye(3)[None], np.zeros((1, 3)))}, "belief"),
    ({"observation": None}, "observation"),
    ({"weights": {"alpha": 1.0}}, "weights"),
    ({"q_goal": "home"}, "q_goal"),            # was numpy's "could not convert string to float"
    # found by a probe (UR10): q_root's ValueError for a short q_goal; numpy's unpacking errors
    ({"q_goal": [0.0] * 6}, "q_goal"),
    ({"q_goal": [0.0] * 6 + [math.nan]}, "q_goal"),
    ({"q_goal": None}, "q_goal"),
    ({"sensors": ["panda_leftfinger", "panda_rightfinger"]}, "sensors"),
    ({"sensors": [("panda_leftfinger", 0.01)]}, "sensors"),
    ({"sensors": {"panda_leftfinger": "x"}}, "sensors"),
    ({"arm_joints": [ARM[0]] * 7}, "arm_joints"),   # seven values onto one joint, silently
])
def test_bad_arguments_name_the_argument(panda, scenario, kwargs, key) -> None:
    si, belief, (q_goal, _) = scenario
    args = dict(palm_frame="panda_hand", sensors=SENSORS, belief=belief, observation=ObservationModel(),
                q_goal=q_goal, arm_joints=ARM, q_hand=OPEN, object_shape=Box(SIZE))
    args.update(kwargs)
    with pytest.raises(ConfigError) as err:
        information_objective(si, panda, **args)
    assert err.value.key == key


def test_a_state_space_of_other_values_is_refused(panda, scenario) -> None:
    """An SE(3) state space has 6 dimensions, as a 6-joint arm, and was accepted: the objective
    then failed inside the planner's first motionCost ('SE3State' object is not subscriptable)."""
    _, belief, (q_goal, _) = scenario
    space = ob.SE3StateSpace()
    bounds = ob.RealVectorBounds(3)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    with pytest.raises(ConfigError) as err:
        information_objective(ob.SpaceInformation(space), panda, palm_frame="panda_hand", sensors=SENSORS,
                              belief=belief, observation=ObservationModel(), q_goal=q_goal[:6],
                              arm_joints=ARM[:6], q_hand=OPEN, object_shape=Box(SIZE))
    assert err.value.key == "si" and "RealVectorStateSpace" in err.value.problem


def test_solve_roadmap_keeps_max_edge(panda, scenario) -> None:
    """``solve_roadmap(..., max_edge=...)`` on a user's si: PRM connects no motion longer than
    ``max_edge``. It was passed on only as the tree planners' range, so PRM joined root and goal
    by one edge of any length (3.4 rad on a UR10 with max_edge 0.4). The si's own motion
    validator is back afterwards."""
    from ompl_infograsp.planning.planner import path_to_array
    from ompl_infograsp.planning.space import arm_state
    from ompl_infograsp.run.plugin import solve_roadmap

    _, belief, (q_goal, q_side) = scenario
    d = float(np.linalg.norm(q_goal - q_side))
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):                       # a small box around both ends: the roadmap is dense
        bounds.setLow(i, float(min(q_goal[i], q_side[i]) - 0.05))
        bounds.setHigh(i, float(max(q_goal[i], q_side[i]) + 0.05))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()
    for max_edge in (0.4 * d, 2.0 * d):
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(arm_state(si, q_side), arm_state(si, q_goal))
        pdef.setOptimizationObjective(objective(si, panda, belief, q_goal, Box(SIZE)))
        res = solve_roadmap(si, pdef, "PRM", max_milestones=300, max_edge=max_edge)
        steps = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
        assert res.status == "exact" and steps.max() <= max_edge + 1e-9, (max_edge, steps)
        if max_edge < d:
            assert len(res.path) > 2
    assert si.checkMotion(arm_state(si, q_side), arm_state(si, q_goal))   # the user's validator again
    assert np.allclose(path_to_array(pdef.getSolutionPath(), 7), res.path)


def test_continuous_joint_is_refused_with_the_way_out() -> None:
    """A model built straight from a URDF with continuous joints (the Kinova Jaco's joints 1, 4,
    6: two configuration values each) is refused naming the joint and ``urdf_text``; the model
    built from ``urdf_text`` has one value per joint and is accepted."""
    from ompl_infograsp.model.robot import urdf_text

    path = example_robot_data_share() / "example-robot-data/robots/kinova_description/robots/kinova.urdf"
    raw = pin.buildModelFromUrdf(str(path))
    arm = [n for n in raw.names[1:] if n.startswith("j2s6s200_joint_")][:6]
    assert len(arm) == 6
    with pytest.raises(ConfigError) as err:
        KinematicRobot(raw, arm, "j2s6s200_end_effector", {"j2s6s200_end_effector": 0.01})
    assert err.value.key == "arm_joints" and "continuous" in str(err.value) and "urdf_text" in str(err.value)
    # by default the arm is the model's first joints: the continuous one is named, not skipped (a
    # finger joint took its place and the error said "5 arm joints were named")
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    bounds.setLow(-3.0)
    bounds.setHigh(3.0)
    space.setBounds(bounds)
    belief = PoseBelief(np.eye(3)[None], np.array([[0.5, 0.0, 0.1]]))
    with pytest.raises(ConfigError) as err:
        information_objective(ob.SpaceInformation(space), raw, palm_frame="j2s6s200_end_effector",
                              sensors={"j2s6s200_end_effector": 0.01}, belief=belief,
                              observation=ObservationModel(), q_goal=np.zeros(6), object_shape=Box(SIZE))
    assert err.value.key == "arm_joints" and "continuous" in str(err.value) and "urdf_text" in str(err.value)
    fixed = pin.buildModelFromXML(urdf_text(path))
    kin = KinematicRobot(fixed, arm, "j2s6s200_end_effector", {"j2s6s200_end_effector": 0.01})
    assert len(kin.arm_idx_q) == 6 and fixed.nq == fixed.nv


def test_the_objectives_numpy_costs_refuse_wrong_configurations(panda, scenario) -> None:
    """The compiled kernels do not check bounds: edge_cost on 6 of the Panda's 7 values read a
    7th from past the array and returned a plausible cost; now a ValueError names the argument."""
    si, belief, (q_goal, q_side) = scenario
    obj = objective(si, panda, belief, q_goal, Box(SIZE))
    assert obj.edge_cost(q_side, q_goal) > 0.0
    for bad in (q_side[:6], np.r_[q_side, 0.0], np.full(7, np.nan)):
        for call in (lambda: obj.edge_cost(bad, q_goal), lambda: obj.edge_terms(q_goal, bad),
                     lambda: obj.heuristic(bad, q_goal), lambda: obj.node_cost(bad)):
            with pytest.raises(ValueError, match="expected 7 arm joint values|must be finite"):
                call()


def test_solve_roadmap_runs_roadmaps_only_and_leaves_an_exact_solution_in_pdef(panda, scenario) -> None:
    """solve_roadmap('RRTstar') ran RRT* for all of its seconds; and after an exact PRM* query
    OMPL's pdef said 'approximate' (PRM's zero-time query files it so), which a user checking
    pdef.hasExactSolution() misread."""
    from ompl_infograsp.planning.space import arm_state
    from ompl_infograsp.run.plugin import path_information, solve_roadmap

    si, belief, (q_goal, q_side) = scenario
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(arm_state(si, q_side), arm_state(si, q_goal))
    obj = objective(si, panda, belief, q_goal, Box(SIZE))
    pdef.setOptimizationObjective(obj)
    with pytest.raises(ConfigError) as err:
        solve_roadmap(si, pdef, "RRTstar", max_milestones=10, seconds=1.0)
    assert err.value.key == "planner"
    res = solve_roadmap(si, pdef, "PRMstar", max_milestones=200, max_edge=1.0)
    assert res.status == "exact" and pdef.hasExactSolution() and pdef.getSolutionDifference() == 0.0
    info = path_information(obj, res.path)
    assert 0.0 < info["J_min"] <= info["J_mean"] <= 1.0
    for bad, key in ((res.path[:, :6], "path"), (res.path[0], "path"), (ob.PathLengthOptimizationObjective(si), "objective")):
        with pytest.raises(ConfigError) as err:
            path_information(bad, res.path) if key == "objective" else path_information(obj, bad)
        assert err.value.key == key


def test_a_mesh_path_may_be_a_pathlib_path(tmp_path: Path) -> None:
    mesh = load_mesh(box_obj(tmp_path / "box.obj", SIZE))          # a Path, not only a str
    assert mesh.faces.shape == (12, 3)
