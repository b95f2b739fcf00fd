"""The closed loop of one objective with MuJoCo as the world (``trials --simulator mujoco``).

Same steps as the kinematic :class:`~.trials.ObjectiveTrial` (plan on the cached roadmap, reach,
observe, retreat, re-plan, close), but the robot moves and senses in MuJoCo
(:class:`~ompl_infograsp.sim.execute.MujocoExecutor`, a model generated from the project's own
robot and scene):

* **Execution**: the path to the pre-grasp plus the straight reach-in is densified, time-
  parameterised (:func:`timed`) and tracked by the position servos, guarded: the motion stops at
  the first tactile reading above ``simulation.touch_threshold`` or a robot-object force on a
  link without a sensor above ``simulation.contact_threshold``.
* **Observation**: the touched sensors are MuJoCo's readings; the sensor centres along the
  executed motion are MuJoCo's (measured, not commanded). A link contact is located by the
  robot geometries within ``LINK_CONTACT_GAP`` of the object at the stop
  (:func:`~ompl_infograsp.model.collision.robot_object_distances`) and observed with
  :func:`~ompl_infograsp.belief.filter.link_contact_likelihood`.
* **The object is a free body and may be pushed.** The world's object pose is read back after
  every motion: the grasp is judged, and the error is measured, on where the object really is.
  How the belief copes: the contact observation is taken at the step the guard fired (the
  reading's instant, before the stop's braking pushes further), the pose the filter estimates is
  the pose at that instant, and what the object moved from the start of the motion to the stop
  and to the end of the hold is recorded per contact (``pushes``). Pushes measured on the x
  scenario are a few millimetres (benchmarks/trials_x_mujoco/README.md), within the filter's
  contact tolerance (``filter.contact_std`` 5 mm) and its roughening; the filter does not model
  them otherwise.
* **Closing**: the fingers close under MuJoCo's force limits toward the kinematic closing on the
  world's object pose (:func:`~ompl_infograsp.grasp.closing.close_fingers`), then the hand lifts
  ``simulation.lift_height`` and holds ``simulation.hold_time``: success = lifted and not
  dropped. With ``simulation.tactile_check`` (default) it lifts only if the closed hand's
  sensors feel a grasp (thumb + ``grasp_quality.min_fingers`` fingertips, or both jaws); if not,
  the closing failed without a lift, which in 100 trials without the check had tipped the
  object over in a quarter of the trials (benchmarks/trials_x_mujoco/README.md). The kinematic criterion (:func:`~ompl_infograsp.grasp.quality.judge_robot_grasp`) is
  judged on the same closing (``closing_checks``: their agreement is part of the summary). A
  failed lift is an observation (the sensors touching when closed), the hand opens and the arm
  returns to the retreat configuration before re-planning.
* An object knocked over (tilted more than ``TIPPED`` rad) or off the table ends the trial:
  the belief is over upright poses on the table, so the touch or closing that knocked it over
  is not observed (no update, no pose error against the lying object).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from ..belief.filter import link_contact_likelihood, no_contact_likelihood, observation_likelihood
from ..geometry.distances import sensor_object_distances
from ..grasp.closing import close_fingers
from ..grasp.pregrasp import reach_in
from ..grasp.quality import judge_robot_grasp, tactile_grasp_check
from ..model.collision import CollisionChecker, robot_object_distances
from ..planning.space import dense_path
from ..planning.timing import TimingOptions, time_path, velocity_limits
from ..sim.execute import MujocoExecutor
from .trials import Execution, ObjectiveTrial

__all__ = ["PhysicsTrial", "LINK_CONTACT_GAP", "TIPPED", "timed"]

#: [m] a robot geometry this close to the object at a link-contact stop is taken to be the one
#: that touched (MuJoCo's contacts act within a small margin of the surface).
LINK_CONTACT_GAP = 0.003
#: [rad] the object's axis tilted more than this from its start: knocked over.
TIPPED = 0.5


def timed(robot, waypoints: np.ndarray, options: TimingOptions) -> tuple[np.ndarray, np.ndarray]:
    """(times (M,), arm positions (M, n_arm)) of the joint path under the robot's URDF velocity
    limits and the configured accelerations (TOPP-RA, :func:`~ompl_infograsp.planning.timing.time_path`)."""
    limits = velocity_limits(robot, options)
    traj = time_path(np.asarray(waypoints, float), limits.limits,
                     options.acceleration_limits(len(robot.arm_idx_q)), options, limits.fallbacks)
    if len(traj.t) < 2:   # a path of one configuration: hold it one sample period
        return np.array([0.0, options.dt]), np.vstack([traj.q, traj.q])
    return traj.t, traj.q


class PhysicsTrial(ObjectiveTrial):
    """:class:`~.trials.ObjectiveTrial` with MuJoCo executing and sensing (module docstring)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        robot = self.setup.robot
        self.sim_options = self.cfg.simulation
        self.world = MujocoExecutor(robot, self.setup.scene, self.true_pose, self.sim_options)
        self.world.reset(robot.full_q(self.q_root))
        self.start_pose = self.world.object_pose()
        self._sync_true_pose()
        self.pushes: list[dict[str, float]] = []
        self.closing_checks: list[dict[str, Any]] = []
        self.knocked_over = False
        self.pose_before_closing: pin.SE3 | None = None

    # ------------------------------------------------------------------ world state
    def _sync_true_pose(self) -> None:
        """The world's object pose becomes the TRUE pose (the grasp and the error are judged on it)."""
        pose = self.world.object_pose()
        self.true_pose = pose
        self.r_true, self.t_true = np.asarray(pose.rotation), np.asarray(pose.translation)
        self.true_checker = CollisionChecker(self.setup.robot, self.setup.scene.with_object_pose(pose))
        z0 = np.asarray(self.start_pose.rotation)[:, 2]
        tilt = float(np.arccos(np.clip(z0 @ self.r_true[:, 2], -1.0, 1.0)))
        self.knocked_over = tilt > TIPPED or self.t_true[2] < self.setup.scene.table_top_z - 0.01

    def _timing(self) -> TimingOptions:
        return replace(self.cfg.timing, velocity_scale=self.sim_options.reach_velocity_scale)

    # ------------------------------------------------------------------ the steps
    def execute(self, path: np.ndarray) -> Execution:
        """Time the reach (path + guarded reach-in) and track it in MuJoCo until a touch."""
        robot, hand, opts = self.setup.robot, self.setup.hand, self.options
        dense = dense_path(path, opts.exec_step)
        dense = np.vstack([dense, reach_in(robot, dense[-1], self.cfg.grasp.reach_in_distance, self.cfg.grasp)])
        times, q_ref = timed(robot, dense, self._timing())
        fr = self.world.follow(times, q_ref, guard=True)
        self._sync_true_pose()
        executed = fr.q_samples[:, robot.arm_idx_q]
        centres = fr.centres
        d_true = sensor_object_distances(centres, hand.sensor_radii, self.r_true[None], self.t_true[None],
                                         self.setup.scene.object_shape)[:, :, 0]
        self.joint_travel += float(np.abs(np.diff(executed, axis=0)).sum()) if len(executed) > 1 else 0.0
        self._last_follow = fr
        if not fr.stopped:
            return Execution(executed, centres, d_true, None, None)
        self.contacts += 1
        self.pushes.append({"at_stop": fr.push_at_stop, "after_hold": fr.push, "angle": fr.push_angle})
        c = len(executed) - 1
        palm_end = robot.frame_placement(robot.full_q(dense[-1]), robot.palm_frame).translation
        palm_c = robot.frame_placement(robot.full_q(executed[c]), robot.palm_frame).translation
        if float(np.linalg.norm(palm_c - palm_end)) <= opts.close_radius:
            return Execution(executed, centres, d_true, None, np.asarray(fr.touched, bool))
        return Execution(executed, centres, d_true, c, None)

    def observe_contact(self, ex: Execution) -> None:
        """The readings MuJoCo gave at the stop, and the free motion before it (none if the touch
        knocked the object over: the belief is over upright poses and the trial ends)."""
        if self.knocked_over:
            return
        fr = self._last_follow
        touched = np.asarray(fr.touched, bool)
        d_part = self._particle_distances(ex.centres, self.setup.hand.sensor_radii)
        obs, filt = self.cfg.observation, self.cfg.filter
        lik = observation_likelihood(d_part, touched, obs, filt)
        if touched.any():
            self.observations.append("sensor")
        else:
            links = self._touching_links(fr.q, fr.object_pose_stop)
            if links:
                b = self.belief
                lik = lik * link_contact_likelihood(
                    robot_object_distances(self.setup.robot, fr.q, links, b.rotations, b.translations,
                                           self.setup.scene.object_shape), filt)
                self.observations.append("link")
            else:
                lik = no_contact_likelihood(d_part[:-1], obs, filt)
                self.observations.append("free_path")
        self._update(lik)

    def close_and_judge(self, ex: Execution):
        """Close in MuJoCo (force-limited), lift and hold; also judge the kinematic criterion."""
        robot, shape = self.setup.robot, self.setup.scene.object_shape
        self.pose_before_closing = self.true_pose
        closure = close_fingers(robot, self.true_pose, shape, ex.dense[-1], self.cfg.grasp)
        verdict = judge_robot_grasp(robot, robot.sensor_positions(closure.q), self.r_true, self.t_true,
                                    shape, self.cfg.grasp_quality)
        check = self._feels_a_grasp if self.sim_options.tactile_check else None
        grasp = self.world.close_and_lift(closure.q[robot.hand_idx_q], self.cfg.grasp, lift_if=check)
        self._closed_touch = np.asarray(grasp.object_touch_closed, bool)
        self._closed_positions = robot.sensor_positions(grasp.q_closed)
        self.closing_checks.append({"kinematic": bool(verdict.success), "physics": bool(grasp.success),
                                    "physics_reason": grasp.reason, "kinematic_reason": verdict.reason,
                                    "object_rise": float(grasp.object_rise), "slip": float(grasp.slip),
                                    "held_by": list(grasp.held_by), "arm_holds": bool(grasp.arm_holds)})
        self.closings.append(bool(grasp.success))
        self.reasons.append(grasp.reason if grasp.success else f"{grasp.reason}; kinematic: {verdict.reason}")
        self._sync_true_pose()
        return grasp, self._closed_positions

    def observe_failed_closing(self, ex: Execution, s_pos: np.ndarray) -> None:
        """The path, and which sensors touched the object when the hand had closed (MuJoCo's
        readings before the lift); then the hand opens. Not if the closing knocked the object
        over: the trial ends, and an update (and its pose error) against a lying object would
        say nothing about the filter (its error was measured against the fallen object's centre,
        15-30 cm on the Panda's scenario, and entered the summary's mean)."""
        if not self.knocked_over:
            self._observe_closing(ex, s_pos, self._closed_touch)
        self.world.open_hand()

    def retarget(self, dense: np.ndarray, index: int, d_true: np.ndarray) -> bool:
        """Back off in MuJoCo to the retreat configuration, then aim at the new p^1's pre-grasp."""
        if self.knocked_over:
            return False
        ok = super().retarget(dense, index, d_true)
        robot = self.setup.robot
        here = self.world.q()[robot.arm_idx_q]
        back = np.vstack([here, self.q_root])
        times, q_ref = timed(robot, dense_path(back, self.options.exec_step), self._timing())
        if len(times) > 1:
            self.world.follow(times, q_ref, guard=False)
        self._sync_true_pose()
        return ok and not self.knocked_over

    def run(self) -> dict[str, Any]:
        rec = super().run()
        if self.knocked_over and rec["outcome"] != "success":
            rec["outcome"] = "knocked_over"
        return rec

    def record(self, outcome: str) -> dict[str, Any]:
        rec = super().record(outcome)
        rec["closing_checks"] = list(self.closing_checks)
        rec["pushes"] = list(self.pushes)
        before = self.pose_before_closing if self.pose_before_closing is not None else self.true_pose
        # what touches moved the object before its last closing (a lift moves it on purpose)
        rec["object_displacement"] = float(np.linalg.norm(np.asarray(before.translation)
                                                          - np.asarray(self.start_pose.translation)))
        return rec

    # ------------------------------------------------------------------ helpers
    def _retreat_steps(self, dense: np.ndarray, c: int) -> int:
        """The executed samples back to ``trials.retreat`` of joint travel from ``c`` (the samples
        are a timed trajectory's, much closer than ``exec_step``)."""
        step = np.abs(np.diff(dense[: c + 1], axis=0)).max(axis=1) if c > 0 else np.zeros(0)
        back = np.cumsum(step[::-1])            # travel from c back to c-1, c-2, ...
        return int(np.searchsorted(back, self.options.retreat - 1e-12)) + 1 if len(back) else 0

    def _feels_a_grasp(self, touched: np.ndarray) -> bool:
        return tactile_grasp_check(self.setup.robot, touched, self.cfg.grasp_quality)

    def _touching_links(self, q_full: np.ndarray, object_pose: pin.SE3) -> list[int]:
        """Robot geometries within LINK_CONTACT_GAP of the object at ``object_pose``."""
        robot = self.setup.robot
        ids = [i for i, g in enumerate(robot.collision_model.geometryObjects) if g.parentJoint != 0]
        r, t = np.asarray(object_pose.rotation)[None], np.asarray(object_pose.translation)[None]
        d = [robot_object_distances(robot, q_full, [i], r, t, self.setup.scene.object_shape)[0] for i in ids]
        return [i for i, di in zip(ids, d) if di <= LINK_CONTACT_GAP]
