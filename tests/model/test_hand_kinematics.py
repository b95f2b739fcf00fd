"""RigidHand: palm placements on the reduced arm model and sensor centres by a rigid transform
agree with the full 21-DOF model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ompl_infograsp.model.hand_kinematics import RigidHand
from ompl_infograsp.model.robot import load_robot


def test_rigid_hand_matches_full_model():
    robot = load_robot()
    hand = RigidHand(robot)
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (40, 6))
    pos, rot = hand.palm_batch(qs)
    centres = hand.sensor_centres(pos, rot)
    for i, q in enumerate(qs):
        full = robot.full_q(q, robot.q_hand_open)
        m = robot.frame_placement(full, robot.palm_frame)
        assert np.allclose(pos[i], m.translation, atol=1e-12)
        assert np.allclose(rot[i], m.rotation, atol=1e-12)
        assert np.allclose(centres[i], robot.sensor_positions(full), atol=1e-12)
    p1, r1 = hand.palm(qs[0])
    assert np.allclose(p1, pos[0]) and np.allclose(r1, rot[0])
    # every sensor sphere lies within reach_radius of the palm frame
    assert np.all(np.linalg.norm(centres - pos[:, None, :], axis=-1) + hand.sensor_radii <= hand.reach_radius + 1e-12)


def test_palm_jacobian_matches_finite_differences():
    hand = RigidHand(load_robot())
    for q in np.random.default_rng(1).uniform(-np.pi, np.pi, (5, 6)):
        jac = hand.palm_jacobian(q)
        p0, r0 = hand.palm(q)
        fd = np.zeros((6, 6))
        for j in range(6):
            dq = q.copy()
            dq[j] += 1e-7
            p, r = hand.palm(dq)
            fd[:3, j] = (p - p0) / 1e-7
            fd[3:, j] = pin.log3(r @ r0.T) / 1e-7  # world-frame angular velocity
        assert np.allclose(jac, fd, atol=1e-5), np.abs(jac - fd).max()


def test_rigid_hand_of_a_few_planned_joints_of_a_big_urdf(tmp_path):
    """The Baxter's right arm (``arm.joints``: 7 of its 19 joints; head and left arm held): the
    reduced arm chain keeps the planned joints only (it kept the left arm and head, and packing
    the chain failed with a KeyError), and its palm placements equal the full model's."""
    from ompl_infograsp.model.resources import example_robot_data_share
    share = example_robot_data_share() / "example-robot-data" / "robots"
    right = [f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    spec = tmp_path / "baxter.yaml"
    spec.write_text(f"arm: {{urdf: {share / 'baxter_description/urdf/baxter.urdf'}, joints: [{', '.join(right)}]}}\n"
                    "hand: {joints: [r_gripper_l_finger_joint, r_gripper_r_finger_joint]}\n"
                    "hand_open: {r_gripper_l_finger_joint: 0.02, r_gripper_r_finger_joint: -0.02}\n"
                    "palm_frame: right_gripper\nstart_arm: [0, 0, 0, 0, 0, 0, 0]\n"
                    "sensors: [{name: tip, frame: r_gripper_l_finger_tip, radius: 0.01}]\n")
    robot = load_robot(spec)
    assert robot.model.nq == 19 and len(robot.arm_idx_q) == 7
    hand = RigidHand(robot)
    assert hand.arm_model.nq == 7 and list(hand.arm_model.names[1:]) == right
    qs = np.random.default_rng(2).uniform(robot.arm_lower, robot.arm_upper, (20, 7))
    pos, rot = hand.palm_batch(qs)
    for i, q in enumerate(qs):
        m = robot.frame_placement(robot.full_q(q), robot.palm_frame)
        assert np.allclose(pos[i], m.translation, atol=1e-12) and np.allclose(rot[i], m.rotation, atol=1e-12)
    jac = hand.palm_jacobian(qs[0])
    assert jac.shape == (6, 7)
