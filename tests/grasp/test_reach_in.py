"""The final approach: the palm moves straight in along its normal before the fingers close."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.grasp.pregrasp import find_pregrasp, reach_in
from ompl_infograsp.grasp.quality import judge_grasp
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import default_scene


def test_reach_in_moves_the_palm_along_its_normal_then_the_grasp_holds():
    robot, scene = load_robot(), default_scene()
    opts = GraspOptions(standoff=0.05, grasp_standoff=0.02, approach_yaw=np.radians(45), candidates=2)
    assert opts.reach_in_distance == pytest.approx(0.03)
    q0 = np.array([-1.0623, -2.1747, 2.4973, -0.3225, 1.2939, 0.0])
    cand = find_pregrasp(robot, scene, CollisionChecker(robot, scene), opts, np.random.default_rng(0), q0)[0]
    path = reach_in(robot, cand.q_arm, opts.reach_in_distance, opts)
    start = robot.frame_placement(robot.full_q(cand.q_arm), robot.palm_frame)
    end = robot.frame_placement(robot.full_q(path[-1]), robot.palm_frame)
    moved = end.translation - start.translation
    assert np.linalg.norm(moved - 0.03 * start.rotation[:, 2]) < 1e-3
    assert np.allclose(end.rotation, start.rotation, atol=1e-2)
    assert np.max(np.abs(np.diff(np.vstack([cand.q_arm, path]), axis=0))) < 0.1  # continuous
    closure = close_fingers(robot, scene.object_pose, scene.object_shape, path[-1], opts)
    verdict = judge_grasp(robot.sensor_positions(closure.q), robot.sensor_names, robot.sensor_radii,
                          scene.object_pose.rotation, scene.object_pose.translation, scene.object_shape)
    assert verdict.success, verdict.reason
    assert len(reach_in(robot, cand.q_arm, 0.0)) == 0


def test_grasp_standoff_must_not_exceed_standoff():
    with pytest.raises(ConfigError, match="grasp.grasp_standoff"):
        GraspOptions(standoff=0.02, grasp_standoff=0.03)
