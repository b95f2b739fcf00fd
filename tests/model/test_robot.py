"""RobotModel: the 21-DOF UR5 + five-finger hand, its frames, sensors and errors."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

from ompl_infograsp.errors import ModelError
from ompl_infograsp.model.resources import ROBOTS_DIR, resolve
from ompl_infograsp.model.robot import load_robot

TIPS = ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip")


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5_fivefinger")


def _random_q(robot, rng: np.random.Generator) -> np.ndarray:
    q_arm = rng.uniform(-np.pi, np.pi, 6)
    q_hand = rng.uniform(0.0, 1.6, 15)
    return robot.full_q(q_arm, q_hand)


def test_dimensions_and_sensors(robot):
    assert robot.model.nq == robot.model.nv == 21
    assert len(robot.arm_joint_names) == 6 and len(robot.hand_joint_names) == 15
    assert robot.arm_joint_names[0] == "shoulder_pan_joint"
    assert sorted(np.concatenate([robot.arm_idx_q, robot.hand_idx_q]).tolist()) == list(range(21))
    names = [s.name for s in robot.sensors]
    assert [n for n in names if n.endswith("_tip")] == list(TIPS)
    assert "palm" in names
    assert robot.sensor_radii.shape == (len(names),)
    assert robot.q_hand_open.shape == (15,) and robot.q_start.shape == (21,)
    assert robot.palm_frame == "palm_center"
    # collision geometry is primitives only
    for g in robot.collision_model.geometryObjects:
        assert isinstance(g.geometry, (coal.Capsule, coal.Box, coal.Sphere, coal.Cylinder)), g.name


def test_fingertip_matches_independent_pinocchio_model(robot):
    """Rebuild arm + hand with plain pinocchio calls and compare the fingertip placements."""
    spec = yaml.safe_load((ROBOTS_DIR / "ur5_fivefinger.yaml").read_text())
    arm = pin.buildModelFromUrdf(str(resolve(spec["arm"]["urdf"])))
    hand = pin.buildModelFromUrdf(str(ROBOTS_DIR / spec["hand"]["urdf"]))
    model = pin.appendModel(arm, hand, arm.getFrameId("tool0"), pin.SE3.Identity())
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = _random_q(robot, rng)
        pin.framesForwardKinematics(model, data, q)
        got = robot.sensor_positions(q)
        for k, tip in enumerate(TIPS):
            want = data.oMf[model.getFrameId(tip)].translation
            assert np.allclose(got[robot.sensor_indices([tip])[0]], want, atol=1e-12), tip
        palm = robot.frame_placement(q, "palm_center")
        assert palm.isApprox(data.oMf[model.getFrameId("palm_center")], 1e-12)


def test_batched_equals_single(robot):
    rng = np.random.default_rng(5)
    qs = np.stack([_random_q(robot, rng) for _ in range(7)])
    batch = robot.sensor_positions_batch(qs)
    assert batch.shape == (7, len(robot.sensors), 3)
    for w in range(7):
        assert np.array_equal(batch[w], robot.sensor_positions(qs[w]))
    # and different configurations give different positions (the batch is not one FK repeated)
    assert not np.allclose(batch[0], batch[1])


def test_hand_geometry_conventions(robot):
    """Fingers extend along tool0 +z; flexing curls them towards the palm normal (palm_center z);
    the thumb closes towards the index finger."""
    q = robot.q_start
    tool0 = robot.frame_placement(q, "tool0")
    palm = robot.frame_placement(q, "palm_center")
    tip = robot.frame_placement(q, "middle_tip").translation
    along = tool0.rotation.T @ (tip - tool0.translation)
    assert along[2] > 0.17 and abs(along[0]) < 1e-9          # straight middle finger along +z
    assert np.allclose(palm.rotation[:, 0], tool0.rotation[:, 2], atol=1e-9)  # palm x = fingers
    closed = robot.q_hand_open.copy() + 0.8
    qc = robot.full_q(q[robot.arm_idx_q], closed)
    tip_c = robot.frame_placement(qc, "middle_tip").translation
    assert (tip_c - palm.translation) @ palm.rotation[:, 2] > 0.05   # curled to the palm side
    d_open = np.linalg.norm(robot.frame_placement(q, "thumb_tip").translation
                            - robot.frame_placement(q, "index_tip").translation)
    d_closed = np.linalg.norm(robot.frame_placement(qc, "thumb_tip").translation
                              - robot.frame_placement(qc, "index_tip").translation)
    assert d_closed < d_open - 0.03
    # human-like sizes: palm 9 cm wide, middle finger ~11 cm
    assert 0.09 < np.linalg.norm(tip - palm.translation) < 0.2


def test_unknown_frame_sensor_joint(robot):
    with pytest.raises(ModelError, match="no_such_frame"):
        robot.frame_placement(robot.q_start, "no_such_frame")
    with pytest.raises(ModelError, match="no_such_sensor"):
        robot.sensor("no_such_sensor")
    with pytest.raises(ModelError, match="no_such_joint"):
        robot.joint_q_index("no_such_joint")
    with pytest.raises(ModelError, match="no_such_robot"):
        load_robot("no_such_robot")


def _write_variant(tmp_path: Path, edit) -> Path:
    spec = yaml.safe_load((ROBOTS_DIR / "ur5_fivefinger.yaml").read_text())
    for key in ("collision",):
        spec["arm"][key] = str(ROBOTS_DIR / spec["arm"][key])
        spec["hand"][key] = str(ROBOTS_DIR / spec["hand"][key])
    spec["hand"]["urdf"] = str(ROBOTS_DIR / spec["hand"]["urdf"])
    spec["srdf"] = str(ROBOTS_DIR / spec["srdf"])
    edit(spec)
    path = tmp_path / "variant.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_variant_yaml_loads(tmp_path):
    path = _write_variant(tmp_path, lambda s: None)
    assert load_robot(path).model.nq == 21


def test_missing_urdf_names_it(tmp_path):
    path = _write_variant(tmp_path, lambda s: s["hand"].__setitem__("urdf", "/nowhere/missing_hand.urdf"))
    with pytest.raises(ModelError, match="missing_hand.urdf"):
        load_robot(path)


def test_unknown_sensor_frame_in_yaml_names_it(tmp_path):
    def edit(s):
        s["sensors"][0]["frame"] = "thumb_nail"
    with pytest.raises(ModelError, match="thumb_nail"):
        load_robot(_write_variant(tmp_path, edit))


def test_unknown_palm_frame_and_joint_in_yaml(tmp_path):
    with pytest.raises(ModelError, match="palm_middle"):
        load_robot(_write_variant(tmp_path, lambda s: s.__setitem__("palm_frame", "palm_middle")))
    with pytest.raises(ModelError, match="pinky_joint9"):
        load_robot(_write_variant(tmp_path, lambda s: s["hand_open"].__setitem__("pinky_joint9", 0.1)))


def _baxter_spec(tmp_path, extra: str = "") -> Path:
    from ompl_infograsp.model.resources import example_robot_data_share
    share = example_robot_data_share() / "example-robot-data" / "robots"
    right = ", ".join(f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))
    spec = tmp_path / "baxter.yaml"
    spec.write_text(f"arm: {{urdf: {share / 'baxter_description/urdf/baxter.urdf'}, joints: [{right}]}}\n"
                    "hand: {joints: [r_gripper_l_finger_joint, r_gripper_r_finger_joint]}\n"
                    "palm_frame: right_gripper\nstart_arm: [0, 0, 0, 0, 0, 0, 0]\n"
                    "sensors: [{name: tip, frame: r_gripper_l_finger_tip, radius: 0.01}]\n" + extra)
    return spec


def test_held_joints_take_their_values_and_bad_ones_name_the_key(tmp_path):
    """``held``: the joints neither planned nor in the hand (the Baxter's head and left arm) sit
    at the given values in every full q (start, planning, checks), the others at 0; an arm or
    hand joint, an unknown joint or a value outside the limits is a ModelError naming ``held``."""
    robot = load_robot(_baxter_spec(tmp_path, "held: {left_s1: -1.0, left_e1: 1.5}\n"))
    assert len(robot.held_joint_names) == 10 and "head_pan" in robot.held_joint_names
    for q in (robot.q_start, robot.full_q(np.full(7, 0.3))):
        assert q[robot.joint_q_index("left_s1")] == -1.0 and q[robot.joint_q_index("left_e1")] == 1.5
        assert q[robot.joint_q_index("left_s0")] == 0.0
    # the held left elbow really moves the left hand
    (tmp_path / "free").mkdir()
    free = load_robot(_baxter_spec(tmp_path / "free"))
    a = robot.frame_placement(robot.q_start, "left_gripper").translation
    b = free.frame_placement(free.q_start, "left_gripper").translation
    assert np.linalg.norm(a - b) > 0.2
    for held, words in (("{right_s0: 0.1}", "a planned arm joint"), ("{r_gripper_l_finger_joint: 0.01}", "a hand joint"),
                        ("{nope: 0}", "not a joint of the model"), ("{left_e1: 5.0}", "outside its limits")):
        with pytest.raises(ModelError) as e:
            load_robot(_baxter_spec(tmp_path, f"held: {held}\n"))
        assert e.value.key == "held" and words in str(e.value), str(e.value)
