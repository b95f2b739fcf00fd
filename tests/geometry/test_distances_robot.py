"""Sensor-to-particle signed distances on real robot configurations agree with coal."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.geometry.distances import sensor_object_distances, sensor_object_distances_coal
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import default_scene


def test_batched_distances_match_coal_on_robot_configurations():
    robot, scene = load_robot(), default_scene()
    rng = np.random.default_rng(11)
    belief = PoseBelief.sample(scene.object_pose, BeliefOptions(k=8, std=(0.05, 0.05, 0.0), yaw_std=0.5), rng)
    # configurations around the start, so that sensors come near the particles as well as far
    q0 = robot.q_start[robot.arm_idx_q]
    qs = np.array([robot.full_q(q0 + rng.normal(scale=0.6, size=6), robot.q_hand_open) for _ in range(300)])
    centres = robot.sensor_positions_batch(qs)  # (300, S, 3)
    radii = robot.sensor_radii
    fast = sensor_object_distances(centres, radii, belief.rotations, belief.translations, scene.object_shape)
    ref = sensor_object_distances_coal(centres, radii, belief.rotations, belief.translations, scene.object_shape)
    separated = ref > 1e-4
    assert separated.sum() >= 1000
    assert np.max(np.abs(fast[separated] - ref[separated])) < 1e-6
    assert fast.min() < 0.05  # some sensors do come near the object
    assert isinstance(scene.object_pose, pin.SE3)
