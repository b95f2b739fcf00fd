"""The contact of a link without a tactile sensor (belief.filter.link_contact_likelihood,
model.collision.robot_object_distances / object_contact_geometries)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.belief.filter import FilterOptions, link_contact_likelihood
from ompl_infograsp.belief.particles import rot_z
from ompl_infograsp.model.collision import CollisionChecker, robot_object_distances
from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config


@pytest.fixture(scope="module")
def setup():
    return pipeline.build_setup(load_config("configs/default.yaml"))


def test_link_contact_likelihood_hand_values():
    opts = FilterOptions(contact_std=0.004)
    lik = link_contact_likelihood([0.0, 0.004, -0.008, 0.1], opts)
    assert lik == pytest.approx([1.0, math.exp(-0.5), math.exp(-2.0), math.exp(-312.5)])
    with pytest.raises(ValueError):
        link_contact_likelihood(np.zeros((2, 2)), opts)


def _arm_pose_near_object(setup):
    """The pre-grasp of the nominal pose: the hand is a few cm from the object."""
    query, _ = pipeline.first_query(load_config("configs/default.yaml"), setup)
    return query.problem.q_goal


def test_robot_object_distances_against_pinocchio(setup):
    """Against pinocchio's own distance pass over a geometry model holding the object at each pose."""
    robot, scene = setup.robot, setup.scene
    q_full = robot.full_q(_arm_pose_near_object(setup))
    ids = [i for i, g in enumerate(robot.collision_model.geometryObjects) if g.parentJoint != 0]
    rng = np.random.default_rng(3)
    t0 = np.asarray(scene.object_pose.translation)
    rots = rot_z(rng.uniform(-1, 1, 5)) @ np.asarray(scene.object_pose.rotation)
    trs = t0 + rng.normal(0.0, 0.03, (5, 3)) * [1, 1, 0]
    ours = robot_object_distances(robot, q_full, ids, rots, trs, scene.object_shape)
    for k in range(5):
        checker = CollisionChecker(robot, scene.with_object_pose(pin.SE3(rots[k], trs[k])))
        gd = pin.GeometryData(checker.geom_model)
        pin.computeDistances(checker.model, checker.data, checker.geom_model, gd, q_full)
        ref = min(r.min_distance for r, cp in zip(gd.distanceResults, checker.geom_model.collisionPairs)
                  if checker.object_id in (cp.first, cp.second) and min(cp.first, cp.second) in ids)
        assert ours[k] == pytest.approx(ref, abs=1e-6)


def test_distance_follows_a_translation(setup):
    """Moving the object away from the hand by s along the separating direction adds s."""
    robot, scene = setup.robot, setup.scene
    q_full = robot.full_q(_arm_pose_near_object(setup))
    ids = [i for i, g in enumerate(robot.collision_model.geometryObjects) if g.parentJoint != 0]
    r0, t0 = np.asarray(scene.object_pose.rotation), np.asarray(scene.object_pose.translation)
    d0 = robot_object_distances(robot, q_full, ids, r0[None], t0[None], scene.object_shape)[0]
    assert d0 > 0.0
    palm = robot.frame_placement(q_full, robot.palm_frame).translation
    away = (t0 - palm) * [1, 1, 0]
    away /= np.linalg.norm(away)
    d = robot_object_distances(robot, q_full, ids, np.stack([r0, r0]), np.stack([t0 + 0.02 * away, t0 + 0.05 * away]),
                               scene.object_shape)
    assert np.all(np.diff(np.concatenate([[d0], d])) > 0.0)
    assert d[1] - d0 == pytest.approx(0.05, abs=0.01)


def test_object_contact_geometries(setup):
    """Empty where the arm is free; the geometries that overlap the object where it touches."""
    robot, scene = setup.robot, setup.scene
    q_goal = _arm_pose_near_object(setup)
    q_full = robot.full_q(q_goal)
    assert CollisionChecker(robot, scene).object_contact_geometries(q_full) == []
    palm = robot.frame_placement(q_full, robot.palm_frame).translation
    t = np.asarray(scene.object_pose.translation).copy()
    t[:2] = palm[:2]                           # the object put through the palm
    touching = CollisionChecker(robot, scene.with_object_pose(pin.SE3(np.eye(3), t)))
    ids = touching.object_contact_geometries(q_full)
    assert ids
    d = robot_object_distances(robot, q_full, ids, np.eye(3)[None], t[None], scene.object_shape)
    assert d[0] <= 0.0


_TRIAL_28 = """
import json
from ompl_infograsp.experiments.trials import run_trial, trial_seed
from ompl_infograsp.run.config import load_config
cfg = load_config("configs/x_uncertainty.yaml")
print(json.dumps(run_trial(cfg, 28, trial_seed(cfg.seed, 28), ("information",))["results"]["information"]))
"""


@pytest.mark.slow
def test_link_contact_moves_the_belief_to_the_true_pose():
    """x scenario, trial 28: the first contact is the hand's body (no sensor). With the link
    observation the belief's p^1 lands within 1 cm of the true pose and the grasp succeeds;
    before it, the error stayed at 42 mm through four contacts of the same link. In a fresh
    process, as the trials run (OMPL's RNG is seeded once per process)."""
    out = subprocess.run([sys.executable, "-c", _TRIAL_28], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2], timeout=600)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["observations"][0] == "link"
    assert res["pose_error_initial"] > 0.03
    assert res["pose_errors"][0] < 0.01
    assert res["success"]
