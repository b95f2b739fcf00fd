"""RigidHand: palm placements on the reduced arm model and sensor centres by a rigid transform
agree with the full 21-DOF model."""

from __future__ import annotations

import numpy as np

from ompl_infograsp.hand_kinematics import RigidHand
from ompl_infograsp.robot import load_robot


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
