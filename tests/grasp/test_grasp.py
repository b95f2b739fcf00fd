"""Pre-grasp IK, standoff, finger closing and the unreachable-object error (grasp.py)."""

from __future__ import annotations

import math
import time

import coal
import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.geometry.distances import sensor_object_distances
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.ik import nearest_equivalent, solve_ik
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.grasp.pregrasp import find_pregrasp, nominal_approach_yaw, pregrasp_pose
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Scene, default_scene


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def scene():
    return default_scene()


@pytest.fixture(scope="module")
def checker(robot, scene):
    return CollisionChecker(robot, scene)


@pytest.fixture(scope="module")
def candidates(robot, scene, checker):
    return find_pregrasp(robot, scene, checker, GraspOptions(), np.random.default_rng(1),
                         robot.q_start[robot.arm_idx_q])


def _rot_err(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))


def _coal_tf(m: pin.SE3) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(m.rotation), np.ascontiguousarray(m.translation))


def _coal_hand_distances(robot, q, scene) -> dict[str, float]:
    """Independent check: coal distance of every hand collision geometry to the cylinder."""
    data = robot.model.createData()
    gd = pin.GeometryData(robot.collision_model)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gd, q)
    obj = coal.Cylinder(scene.object_shape.radius, scene.object_shape.height)
    out = {}
    for i, g in enumerate(robot.collision_model.geometryObjects):
        if robot.geometry_link[i] not in robot.hand_links:
            continue
        req = coal.DistanceRequest()
        req.enable_signed_distance = True
        res = coal.DistanceResult()
        out[g.name] = coal.distance(g.geometry, _coal_tf(gd.oMg[i]), obj, _coal_tf(scene.object_pose),
                                    req, res)
    return out


# ------------------------------------------------------------------------------------ options
@pytest.mark.parametrize("kw,key", [({"standoff": -0.01}, "grasp.standoff"),
                                    ({"candidates": 0}, "grasp.candidates"),
                                    ({"candidates": 2.5}, "grasp.candidates"),
                                    ({"approach_yaw": "north"}, "grasp.approach_yaw"),
                                    ({"ik_pos_tol": 0.0}, "grasp.ik_pos_tol")])
def test_options_validated(kw, key):
    with pytest.raises(ConfigError) as e:
        GraspOptions(**kw)
    assert e.value.key == key


# ------------------------------------------------------------------------------------ pose
@pytest.mark.parametrize("flip", [False, True])
def test_pregrasp_pose_geometry(scene, flip):
    cyl, pose = scene.object_shape, scene.object_pose
    yaw = 0.3
    T = pregrasp_pose(pose, cyl, yaw, 0.02, flip)
    R, p = T.rotation, T.translation
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
    z = R[:, 2]
    assert np.allclose(z, [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-12)   # horizontal approach
    assert abs(R[2, 0]) < 1e-12                                               # fingers horizontal
    assert np.allclose(R[:, 1], [0, 0, 1.0 if flip else -1.0], atol=1e-12)    # axis along palm y
    assert p[2] == pytest.approx(pose.translation[2])                          # mid-height
    radial = pose.translation - p
    assert np.linalg.norm(radial[:2]) == pytest.approx(cyl.radius + 0.02, abs=1e-12)
    assert np.allclose(radial / np.linalg.norm(radial), z, atol=1e-12)        # normal at the axis


# ------------------------------------------------------------------------------------ IK
def test_solve_ik_reaches_pose_and_is_deterministic(robot, scene):
    yaw = nominal_approach_yaw(robot, scene.object_pose.translation)
    target = pregrasp_pose(scene.object_pose, scene.object_shape, yaw, 0.02)
    q0 = robot.q_start[robot.arm_idx_q]
    state = np.random.get_state()
    t = time.perf_counter()
    qa, pe, re, ok = solve_ik(robot, target, q0, rng=np.random.default_rng(3))
    dt = time.perf_counter() - t
    assert ok and dt < 2.0
    assert np.array_equal(np.random.get_state()[1], state[1])        # global RNG untouched
    M = robot.frame_placement(robot.full_q(qa), robot.palm_frame)
    assert np.linalg.norm(M.translation - target.translation) < 1e-3 and pe < 1e-3
    assert _rot_err(M, target) < math.radians(1.0) and re < math.radians(1.0)
    assert np.all(qa >= robot.arm_lower) and np.all(qa <= robot.arm_upper)
    assert np.all(np.abs(qa) <= math.pi + 1e-9)
    qb, *_ = solve_ik(robot, target, q0, rng=np.random.default_rng(3))
    assert np.array_equal(qa, qb)


def test_goal_ik_collision_free_default_scene(robot, scene, checker, candidates):
    assert candidates
    scores = [c.score for c in candidates]
    assert scores == sorted(scores)
    for c in candidates:
        q = robot.full_q(c.q_arm)
        M = robot.frame_placement(q, robot.palm_frame)
        assert np.linalg.norm(M.translation - c.target.translation) < 1e-3
        assert _rot_err(M, c.target) < math.radians(1.0)
        assert c.collision_free and checker.is_valid(q)
        assert checker.colliding_pairs(q) == []
        assert c.joint_distance == pytest.approx(np.linalg.norm(c.q_arm - robot.q_start[robot.arm_idx_q]))


def test_nearest_equivalent_by_hand():
    lo, hi = np.array([-2 * np.pi, -np.pi, -2 * np.pi]), np.array([2 * np.pi, np.pi, 2 * np.pi])
    q = np.array([-3.0, 3.0, 0.5])
    ref = np.array([3.0, -3.0, 0.5 + 2 * np.pi])
    # joint 0: -3 + 2 pi = 3.28 is 0.28 from 3; joint 1: its limits allow only [-pi, pi];
    # joint 2: one full turn up (6.78 > 2 pi is out of the limits: stays 0.5)
    assert nearest_equivalent(q, ref, lo, hi) == pytest.approx([-3.0 + 2 * np.pi, 3.0, 0.5])
    assert nearest_equivalent(q, q, lo, hi) == pytest.approx(q)


def test_goal_is_the_equivalent_nearest_a_start_one_turn_off(robot, scene, checker, candidates):
    """A start with the wrist a full turn (2 pi) away: the goal's angles follow it (the same
    palm pose; the planner need not unwind the turn)."""
    start = robot.q_start[robot.arm_idx_q].copy()
    j = int(np.argmax(robot.arm_upper - robot.arm_lower))        # a +-2 pi joint
    assert robot.arm_upper[j] - robot.arm_lower[j] > 2 * np.pi + 1.0
    shift = 2 * np.pi if start[j] + 2 * np.pi <= robot.arm_upper[j] else -2 * np.pi
    start[j] += shift
    turned = find_pregrasp(robot, scene, checker, GraspOptions(), np.random.default_rng(1), start)
    a, b = candidates[0], turned[0]
    assert abs(b.q_arm[j] - start[j]) < np.pi
    assert np.allclose(np.delete(b.q_arm, j), np.delete(a.q_arm, j), atol=1e-3)
    assert b.q_arm[j] == pytest.approx(a.q_arm[j] + shift, abs=1e-3)
    same = lambda q: robot.frame_placement(robot.full_q(q), robot.palm_frame)  # noqa: E731
    assert np.allclose(same(b.q_arm).homogeneous, same(a.q_arm).homogeneous, atol=1e-6)


def test_pregrasp_standoff_and_no_contact(robot, scene, candidates):
    """The palm's contact face is ``standoff`` from the lateral surface (coal, palm box) and no
    part of the open hand touches the object."""
    for standoff, cands in ((0.02, candidates), (0.035, None)):
        if cands is None:
            cands = find_pregrasp(robot, scene, CollisionChecker(robot, scene),
                                  GraspOptions(standoff=standoff), np.random.default_rng(2))
        c = cands[0]
        d = _coal_hand_distances(robot, robot.full_q(c.q_arm), scene)
        assert d["palm_0"] == pytest.approx(standoff, abs=1e-3)
        assert min(d.values()) > 0.0
        palm = robot.frame_placement(robot.full_q(c.q_arm), robot.palm_frame)
        rel = scene.object_pose.translation - palm.translation
        assert np.linalg.norm(rel[:2]) == pytest.approx(scene.object_shape.radius + standoff, abs=1e-3)
        assert abs(palm.rotation[2, 2]) < 1e-3                                   # normal horizontal


# ------------------------------------------------------------------------------------ closing
def test_close_fingers_contacts_without_penetration(robot, scene, checker, candidates):
    c = candidates[0]
    t = time.perf_counter()
    fc = close_fingers(robot, scene.object_pose, scene.object_shape, c.q_arm, GraspOptions())
    dt = time.perf_counter() - t
    assert dt < 10.0
    assert fc.q.shape == (21,)
    assert np.array_equal(fc.q[robot.arm_idx_q], c.q_arm)
    assert np.all(fc.q >= robot.lower) and np.all(fc.q <= robot.upper)
    assert not np.allclose(fc.q[robot.hand_idx_q], robot.q_hand_open)
    # package distances: tip sensor spheres vs the cylinder
    tips = [k for k, s in enumerate(robot.sensors) if s.name.endswith("_tip")]
    centres = robot.sensor_positions(fc.q)[tips]
    d = sensor_object_distances(centres[None], robot.sensor_radii[tips],
                                scene.object_pose.rotation[None], scene.object_pose.translation[None],
                                scene.object_shape)[0, :, 0]
    assert np.sum(np.abs(d) < 2e-3) >= 3, d
    assert d.min() > -1e-3
    assert fc.n_tip_contacts >= 3 and fc.max_penetration <= 1e-3
    # independently with coal on the hand's collision capsules
    dc = _coal_hand_distances(robot, fc.q, scene)
    assert min(dc.values()) > -1e-3, dc
    distal = [dc[n] for n in dc if n.endswith("phalanx3_0")]
    assert sum(abs(x) < 2e-3 for x in distal) >= 3, dc
    # the closed hand collides with nothing but (touching) the object: not the table, not itself
    pairs = [p for p in checker.colliding_pairs(fc.q) if "object" not in p]
    assert pairs == []


def test_unreachable_object_raises(robot, scene):
    far = Scene(scene.table_shape, scene.table_pose, scene.object_shape,
                pin.SE3(np.eye(3), np.array([3.0, 0.0, 0.1])))
    with pytest.raises(ConfigError) as e:
        find_pregrasp(robot, far, CollisionChecker(robot, far), GraspOptions(candidates=4),
                      np.random.default_rng(0))
    assert e.value.key == "scene.object"
    assert "no collision-free pre-grasp" in str(e.value)


def test_a_self_colliding_pregrasp_names_the_pairs_not_the_scene(robot, scene):
    """An object 15 cm from the base: every IK solution folds the arm into itself. The message
    names the pairs that collided (links, counted over the rejected solutions) and says it is
    a self-collision, instead of blaming the open hand and the object or table."""
    near = Scene(scene.table_shape, scene.table_pose, scene.object_shape,
                 pin.SE3(np.eye(3), np.array([0.15, 0.0, 0.1])))
    with pytest.raises(ConfigError) as e:
        find_pregrasp(robot, near, CollisionChecker(robot, near), GraspOptions(candidates=4),
                      np.random.default_rng(0))
    msg = str(e.value)
    assert e.value.key == "scene.object" and "\n" not in msg
    pair = next(p for p in ("palm with shoulder_link in ", "shoulder_link with palm in ") if p in msg)  # link names
    n, of = (int(x) for x in msg.split(pair)[1].split(";")[0].split(")")[0].split(" of "))
    assert 1 <= n <= of
    assert "the robot with itself" in msg and "grasp.approach: top" not in msg


def test_close_fingers_wraps_distal_joints(robot, candidates):
    """A thin cylinder near the finger roots: the proximal links touch first, so the distal
    joints must keep flexing (second/third 1-D search) until the tips touch, within 1 mm."""
    c = candidates[0]
    palm = robot.frame_placement(robot.full_q(c.q_arm), robot.palm_frame)
    pose = pin.SE3(palm.rotation @ pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0),
                   palm.translation + palm.rotation @ np.array([0.065, 0.0, 0.035]))
    from ompl_infograsp.model.scene import Cylinder
    cyl = Cylinder(0.02, 0.2)
    fc = close_fingers(robot, pose, cyl, c.q_arm, GraspOptions())
    # the fingers' own re-flexing (the thumb always makes >= 2 searches: CMC swing, then flexion)
    assert max(n for f, n in zip(fc.fingers, fc.searches) if f != "thumb") >= 2
    assert np.sum(np.abs(fc.tip_distances) < 2e-3) >= 3, fc.tip_distances
    sc = Scene(default_scene().table_shape, default_scene().table_pose, cyl, pose)
    dc = _coal_hand_distances(robot, fc.q, sc)
    assert min(dc.values()) > -1e-3, dc
    assert fc.max_penetration <= 1e-3


def test_default_grasp_thumb_opposes_fingers(robot, scene, candidates):
    """Default scene: pre-grasp -> close_fingers -> the grasp criterion succeeds, the opposed thumb
    pressing on the lateral surface opposite the finger tips (>= 120 deg about the axis)."""
    from ompl_infograsp.grasp.quality import judge_grasp

    c = candidates[0]
    # the open thumb is out of the way at the pre-grasp (abducted along the cylinder, not in front)
    d_open = _coal_hand_distances(robot, robot.full_q(c.q_arm), scene)
    assert min(v for k, v in d_open.items() if k.startswith("thumb")) > 0.01, d_open
    fc = close_fingers(robot, scene.object_pose, scene.object_shape, c.q_arm, GraspOptions())
    names = [s.name for s in robot.sensors]
    pos = robot.sensor_positions(fc.q)
    v = judge_grasp(pos, names, robot.sensor_radii, scene.object_pose.rotation,
                    scene.object_pose.translation, scene.object_shape)
    assert v.success, v.reason
    assert "thumb_tip" in v.lateral_contacts and not v.cap_contacts
    assert v.opposition_angle >= math.radians(120.0), math.degrees(v.opposition_angle)
    # the thumb tip itself touches (within 2 mm), as do >= 3 finger tips, on the lateral surface
    tips = [k for k, s in enumerate(robot.sensors) if s.name.endswith("_tip")]
    d = sensor_object_distances(pos[tips][None], robot.sensor_radii[tips],
                                scene.object_pose.rotation[None], scene.object_pose.translation[None],
                                scene.object_shape)[0, :, 0]
    assert abs(d[names.index("thumb_tip")]) < 2e-3, d
    assert np.sum(np.abs(d) < 2e-3) >= 3 + 1, d                       # thumb + >= 3 fingers
    assert fc.contact[list(fc.fingers).index("thumb")]
    # opposite each of the index and middle contacts, not only their mean
    local = (pos - scene.object_pose.translation) @ scene.object_pose.rotation
    az = {n: math.atan2(local[i, 1], local[i, 0]) for i, n in enumerate(names)}
    for f in ("index_tip", "middle_tip"):
        gap = abs((az["thumb_tip"] - az[f] + math.pi) % (2 * math.pi) - math.pi)
        assert gap >= math.radians(120.0), (f, math.degrees(gap))
    # no penetration beyond 1 mm (coal on every hand capsule), no self-collision
    dc = _coal_hand_distances(robot, fc.q, scene)
    assert min(dc.values()) > -1e-3, dc
    assert fc.max_penetration <= 1e-3
    assert v.max_penetration <= 1e-3
    assert CollisionChecker(robot, scene).colliding_pairs(fc.q, hand_only=True) == []


def test_colliding_pregrasp_names_the_bodies(robot, scene):
    """Object at (0.35, 0.2) with the approach fixed at 45 deg (default.yaml's): the IK solutions
    exist but the arm folds into the table (or the hand into it). The error said only 'the open hand
    with the object or the table; ... may need grasp.approach: top' (an arm link was in the way); it names the
    colliding bodies per variant and points at the approach yaw."""
    near = Scene(scene.table_shape, scene.table_pose, scene.object_shape,
                 pin.SE3(np.eye(3), np.array([0.35, 0.2, 0.1])))
    with pytest.raises(ConfigError) as e:
        find_pregrasp(robot, near, CollisionChecker(robot, near),
                      GraspOptions(approach_yaw=0.7854, candidates=2, standoff=0.05),
                      np.random.default_rng(1), np.array([-1.0623, -2.1747, 2.4973, -0.3225, 1.2939, 0.0]))
    msg = str(e.value)
    assert e.value.key == "scene.object" and "every IK solution collides" in msg, msg
    assert "yaw 0.79:" in msg and "yaw 0.79 flipped:" in msg, msg
    assert any(f"{l} with" in msg or f"with {l}" in msg for l in robot.arm_links), msg   # an arm link
    assert "grasp.approach_yaw (null: the default)" in msg, msg


def test_colliding_bodies_names_links_and_scene(robot, scene):
    checker = CollisionChecker(robot, scene)
    q = robot.full_q(np.zeros(len(robot.arm_joint_names)))
    q_low = q.copy()
    q_low[robot.arm_idx_q[0]] = robot.arm_lower[0] - 0.1
    bodies = checker.colliding_bodies(q_low)
    assert bodies[0] == ("joint limits", "")
    names = set(robot.geometry_link) | {"table", "object", "joint limits", ""}
    assert all(a in names and b in names for a, b in bodies)
    assert checker.colliding_bodies(q) == sorted(set(checker.colliding_bodies(q)))


def test_a_mimic_coupled_fingertip_moves_only_with_its_chain(tmp_path):
    """The Tiago Pro's parallel gripper: each inner finger carries a fingertip joint that the URDF
    couples (mimic) at -1 x the finger joint, +1 x for the inner finger, so the pad stays parallel.
    Closing on a cylinder between the pads keeps fingertip = -inner finger on both sides; it
    used to flex the fingertip on its own to its -0.80 limit after the inner finger stopped,
    turning the pad 16 mm away from the object."""
    import itertools
    from ompl_infograsp.model.resources import example_robot_data_share
    from ompl_infograsp.model.scene import Cylinder
    share = example_robot_data_share() / "example-robot-data" / "robots"
    g = "gripper_right"
    hj = [f"{g}_finger_joint", f"{g}_inner_finger_left_joint", f"{g}_inner_finger_right_joint",
          f"{g}_outer_finger_right_joint", f"{g}_fingertip_left_joint", f"{g}_fingertip_right_joint"]
    closed = dict(zip(hj, [0.8028] * 4 + [-0.8028] * 2))
    links = [f"{g}_base_link"] + [f"{g}_{a}_{b}_link" for a in ("inner_finger", "outer_finger", "fingertip")
                                  for b in ("left", "right")]
    (tmp_path / "tp.srdf").write_text('<robot name="tp">' + "".join(
        f'<disable_collisions link1="{a}" link2="{b}" reason="Linkage"/>' for a, b in itertools.combinations(links, 2))
        + "</robot>")
    arm = ", ".join(f"arm_right_{i}_joint" for i in range(1, 8))
    spec = tmp_path / "tp.yaml"
    spec.write_text(f"arm: {{urdf: {share / 'tiago_pro_description/robots/tiago_pro.urdf'}, joints: [{arm}]}}\n"
                    f"hand: {{joints: [{', '.join(hj)}]}}\n"
                    f"hand_closed: {{{', '.join(f'{k}: {v}' for k, v in closed.items())}}}\n"
                    f"frames: [{{name: palm_center, parent: {g}_base_link, xyz: [0, 0, 0.113], rpy: [0, 0, -1.5707963]}},\n"
                    f"  {{name: left_pad, parent: {g}_fingertip_left_link, xyz: [-0.0055, 0.033, 0]}},\n"
                    f"  {{name: right_pad, parent: {g}_fingertip_right_link, xyz: [-0.0055, 0.033, 0]}}]\n"
                    "srdf: tp.srdf\npalm_frame: palm_center\nstart_arm: [0, 0, 0, 0, 0, 0, 0]\n"
                    "sensors: [{name: left_pad, frame: left_pad, radius: 0.006}, "
                    "{name: right_pad, frame: right_pad, radius: 0.006}]\n")
    tp = load_robot(spec)
    M = tp.frame_placement(tp.q_start, "palm_center")      # cylinder axis across the closing plane
    pose = pin.SE3(M.rotation @ pin.rpy.rpyToMatrix(-math.pi / 2, 0.0, 0.0), M.translation + 0.032 * M.rotation[:, 2])
    fc = close_fingers(tp, pose, Cylinder(0.025, 0.1), np.zeros(7))
    q = {n: fc.q[tp.joint_q_index(n)] for n in hj}
    for side in ("left", "right"):
        inner, tip = q[f"{g}_inner_finger_{side}_joint"], q[f"{g}_fingertip_{side}_joint"]
        assert 0.1 < inner < 0.8028 and tip == pytest.approx(-inner, abs=1e-12), q
    assert f"{g}_fingertip_left_link" in fc.contact_link and f"{g}_fingertip_right_link" in fc.contact_link
    assert np.all(fc.tip_distances[np.isfinite(fc.tip_distances)] < 0.005), fc.tip_distances
