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
