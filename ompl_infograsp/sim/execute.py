"""Closed-loop execution checked by physics: guarded reaches and grasp-and-lift in MuJoCo.

:class:`MujocoExecutor` compiles the MJCF of the robot and the scene (:mod:`.mjcf`) with the
object at its TRUE pose and runs:

* :meth:`~MujocoExecutor.reset` ``(q_full)``: the robot at ``q_full`` (hand as given, usually
  open), the object at the true pose, ``settle_time`` of physics with the robot held (the object
  comes to rest on the table).
* :meth:`~MujocoExecutor.follow` ``(times, q_arm)``: the arm's position servos track a timed
  joint trajectory (linearly interpolated between its samples at every physics step, with the
  trajectory's velocity fed forward through the servo's damping term), the hand held at its
  current targets. **Guarded**: it stops at the first physics step where a tactile reading
  (MuJoCo ``touch`` on the sensor's site) exceeds ``touch_threshold`` or a robot-object contact
  on a geometry without a sensor exceeds ``contact_threshold``; the arm is then held where it is
  (targets = the measured q) for ``settle_time``.
* :meth:`~MujocoExecutor.close_and_lift`: the hand closes under its force limits, the palm is
  lifted ``lift_height`` straight up (pinocchio damped least-squares IK, :mod:`..grasp.ik`) in
  ``lift_time`` and held for ``hold_time``; success = the object's centre rose at least
  ``min_lift`` and the hand still touches it.

**The object is a free rigid body**: a touch pushes it. Detection is not instantaneous: between
the first contact and the step the guard fires the contact force grows from 0 to the threshold,
and after the stop the arm's momentum and the servo's braking still press on it. With the default
0.5 N threshold a 0.3 kg object on a table with friction 1 is not slid (that needs ~2.9 N) nor,
at the tall cylinder's mid-height, tipped (~1.2 N); what it moved is reported, never hidden:
``object_pose_start`` (after the reset's settling), ``object_pose_stop`` (at the step the guard
fired) and ``object_pose_end`` (after the hold), and their displacements ``push_at_stop`` /
``push`` [m] and rotation ``push_angle`` [rad].

Sensor readings and contacts are reported per ``robot.sensors`` (the project's order). The
touch sensors respond to any contact on the pad (the table too, as a real pad would); which
of those touches are the object is reported separately (``object_touch``). Everything is
deterministic: the same inputs give the same outputs (MuJoCo is deterministic, no random draws).

Time parameterisation: :func:`linear_timing` times a joint waypoint path at a constant joint
speed (the largest joint's speed), a stand-in until a time-optimal parameterisation (toppra)
exists; :meth:`follow` takes ``(times, positions)`` so any timing plugs in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..grasp.ik import solve_ik
from ..grasp.options import GraspOptions
from ..model.robot import RobotModel
from ..model.scene import Scene
from .mjcf import OBJECT_GEOM, MjcfModel, build_mjcf, compile_model
from .options import SimOptions

__all__ = ["FollowResult", "GraspResult", "MujocoExecutor", "linear_timing", "lift_path", "require_mujoco"]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ModelError("the MuJoCo simulation needs the 'mujoco' package (pip install 'ompl_infograsp[sim]')") from exc
    return mujoco


def require_mujoco(key: str) -> None:
    """ConfigError naming ``key`` if the ``mujoco`` package cannot be imported (before any work)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        from ..errors import ConfigError
        raise ConfigError(key, "needs the 'mujoco' package (pip install 'ompl_infograsp[sim]')") from None


def linear_timing(path: np.ndarray, max_joint_speed: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times a joint waypoint path (N, n) at constant speed: each segment takes
    ``max|dq| / max_joint_speed`` (the fastest joint at the limit), the path is resampled every
    ``dt`` [s] by linear interpolation. Returns (times (M,), positions (M, n)), from the first
    waypoint at t = 0 to the last one exactly."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or len(p) == 0:
        raise ValueError(f"path must be (N, n) with N >= 1, got shape {p.shape}")
    if not (max_joint_speed > 0 and dt > 0):
        raise ValueError("max_joint_speed and dt must be > 0")
    seg = np.abs(np.diff(p, axis=0)).max(axis=1) / max_joint_speed if len(p) > 1 else np.zeros(0)
    knots = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(knots[-1])
    n = max(1, int(math.ceil(total / dt - 1e-9)))
    times = np.minimum(np.arange(n + 1) * dt, total) if total > 0 else np.zeros(1)
    keep = np.concatenate([[True], np.diff(times) > 0]) if len(times) > 1 else np.ones(1, bool)
    times = times[keep]
    if len(p) == 1 or total == 0:
        return np.zeros(1), p[-1:].copy()
    pos = np.column_stack([np.interp(times, knots, p[:, i]) for i in range(p.shape[1])])
    return times, pos


def lift_path(robot: RobotModel, q_full: np.ndarray, height: float, steps: int = 40,
              options: GraspOptions | None = None) -> np.ndarray:
    """Arm waypoints (steps, n_arm) raising the palm frame ``height`` [m] straight up (world z),
    orientation kept, by damped least-squares IK continuation from ``q_full`` (the hand's joints
    as in ``q_full``); the start is not included."""
    start = robot.frame_placement(q_full, robot.palm_frame)
    q = np.asarray(q_full, dtype=float)[robot.arm_idx_q].copy()
    q_hand = np.asarray(q_full, dtype=float)[robot.hand_idx_q]
    out = []
    for s in np.linspace(0.0, height, steps + 1)[1:]:
        target = pin.SE3(start.rotation, start.translation + np.array([0.0, 0.0, s]))
        qi, _, _, _ = solve_ik(robot, target, q, options, n_seeds=1, q_hand=q_hand)
        q = q + (qi - q + np.pi) % (2 * np.pi) - np.pi
        out.append(q.copy())
    return np.array(out)


def _se3(pos: np.ndarray, quat_wxyz: np.ndarray) -> pin.SE3:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.array(pos, dtype=float))


def _angle(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))


@dataclass(frozen=True, eq=False)
class FollowResult:
    """One (guarded) trajectory execution.

    stopped: the guard fired. index: the trajectory sample the motion had reached when it fired
    (the last one whose time had passed; None if not stopped); time [s] of the stop (or of the
    trajectory's end). touched (S,): sensors whose reading exceeded the threshold at the stop;
    touch_forces (S,) [N]: the readings then; object_touch (S,): sensors pressed by the object
    at the stop; link_contact: a robot geometry without a sensor pressed the object above
    ``contact_threshold``. sensor_positions (S, 3): world sensor centres at the stop (the end).
    q (nq,): the robot's measured configuration at the stop (pinocchio order); q_end after the
    hold. centres (M, S, 3) and q_samples (M, nq): sensor centres and q measured at each
    trajectory sample executed (up to the stop). object_pose_start / _stop / _end: the object
    before the motion, at the stop, after the hold; push_at_stop / push [m], push_angle [rad]:
    how far it moved by then. peak_force [N]: the largest robot-object contact normal force seen.
    max_tracking_error [rad or m]: largest |q_ref - q| of the arm during the motion.
    """

    stopped: bool
    index: int | None
    time: float
    touched: np.ndarray
    touch_forces: np.ndarray
    object_touch: np.ndarray
    link_contact: bool
    sensor_positions: np.ndarray
    q: np.ndarray
    q_end: np.ndarray
    centres: np.ndarray
    q_samples: np.ndarray
    object_pose_start: pin.SE3
    object_pose_stop: pin.SE3
    object_pose_end: pin.SE3
    peak_force: float
    max_tracking_error: float

    @property
    def push_at_stop(self) -> float:
        return float(np.linalg.norm(self.object_pose_stop.translation - self.object_pose_start.translation))

    @property
    def push(self) -> float:
        return float(np.linalg.norm(self.object_pose_end.translation - self.object_pose_start.translation))

    @property
    def push_angle(self) -> float:
        return _angle(self.object_pose_start, self.object_pose_end)

    @property
    def contact(self) -> bool:
        """Anything stopped the motion (a tactile reading or a link contact)."""
        return self.stopped


@dataclass(frozen=True, eq=False)
class GraspResult:
    """One close-and-lift.

    success: the object's centre rose >= ``min_lift`` and the hand still touches it at the end.
    reason: "success", "not_lifted" (it rose less), "dropped" (no contact at the end),
    "no_tactile_grasp" (the ``lift_if`` check of the closed hand's readings said no: not lifted).
    object_rise [m]: the object centre's z change from closed to the end of the hold; palm_rise
    [m]: the palm's. slip [m]: how far the object moved relative to the palm frame over the lift
    and hold; slip_angle [rad]. contacts_end: robot-object contacts at the end; object_touch_end
    (S,): sensors touching the object at the end; touch_forces_end (S,) [N]: their readings;
    object_touch_closed (S,): sensors touching the object when the hand had closed (before the
    lift: the tactile reading of a closing). held_by: the robot links (and ``sensor:<name>``
    pads) pressing on the object at the end; arm_holds: one of them is not on the hand (not a
    hand joint's link, nor the palm frame's): the object is wedged against the arm, e.g. a mug's
    rim between the fingers and the UR10's wrist, which lifts it without a grasp.
    q_closed (nq,): measured configuration when closed; q_end at the end. object_pose_closed /
    object_pose_end: the object when closed and at the end; peak_force [N].
    """

    success: bool
    reason: str
    object_rise: float
    palm_rise: float
    slip: float
    slip_angle: float
    contacts_end: int
    object_touch_end: np.ndarray
    touch_forces_end: np.ndarray
    q_closed: np.ndarray
    q_end: np.ndarray
    object_touch_closed: np.ndarray
    object_pose_closed: pin.SE3
    object_pose_end: pin.SE3
    peak_force: float
    seconds: dict[str, float] = field(default_factory=dict)
    held_by: tuple[str, ...] = ()
    arm_holds: bool = False


def _hand_links(robot: RobotModel) -> set[str]:
    """The hand's links: those a hand joint moves, and the links the hand joints hang from, the
    palm frame's link and the links fixed below any of them (a hand's base and its mounts). Not
    the arm link the hand is mounted on (the UR10's wrist 3, rigidly joined to the Allegro's
    palm), nor a fixed link above the jaws' (the Z1's link06). Wider than ``robot.hand_links``,
    which in one URDF counts a gripper's fixed base (the Panda's panda_hand, the Z1's
    gripperStator) with the arm, as the collision checks need, and lists only links with
    geometry."""
    m = robot.model
    frames = m.frames

    def body_of(f: int) -> int:             # up to the body frame f belongs to
        while frames[f].type != pin.FrameType.BODY and int(frames[f].parentFrame) != f:
            f = int(frames[f].parentFrame)
        return f

    hand_joints = {int(m.getJointId(n)) for n in robot.hand_joint_names}
    roots = {body_of(robot.palm_frame_id)}
    roots |= {body_of(int(frames[m.getFrameId(n, pin.FrameType.JOINT)].parentFrame)) for n in robot.hand_joint_names}

    def fixed_below_a_root(f: int) -> bool:
        while True:
            if f in roots:
                return True
            parent = int(frames[f].parentFrame)
            if parent == f or frames[parent].type == pin.FrameType.JOINT:
                return False                # a movable joint above, not a hand joint's
            f = parent

    return {str(fr.name) for f, fr in enumerate(frames) if fr.type == pin.FrameType.BODY
            and (int(fr.parentJoint) in hand_joints or fixed_below_a_root(f))}


class MujocoExecutor:
    """The robot and the scene in MuJoCo with the object at ``true_object_pose`` (module docstring).

    ``robot``: the project's RobotModel; ``scene``: its Scene (the table, the object's shape;
    the scene's own object pose is p^1 and is not used unless ``true_object_pose`` is None).
    """

    def __init__(self, robot: RobotModel, scene: Scene, true_object_pose: pin.SE3 | None = None,
                 options: SimOptions | None = None, self_collision: bool = True) -> None:
        mujoco = _mujoco()
        self.mujoco = mujoco
        self.robot, self.scene = robot, scene
        self.options = options or SimOptions()
        self.true_pose = scene.object_pose if true_object_pose is None else true_object_pose
        self.mjcf: MjcfModel = build_mjcf(robot, scene, self.true_pose, self.options, self_collision)
        self.model = compile_model(self.mjcf)
        self.data = mujoco.MjData(self.model)
        m, pm = self.model, robot.model
        name2id = mujoco.mj_name2id
        obj = mujoco.mjtObj
        # pinocchio q index -> MuJoCo qpos / dof / actuator
        self.qadr = np.zeros(pm.nq, dtype=int)
        self.dofadr = np.zeros(pm.nq, dtype=int)
        self.act = np.zeros(pm.nq, dtype=int)
        for i, (jn, an) in enumerate(zip(self.mjcf.joint_names, self.mjcf.actuators)):
            iq = pm.joints[i + 1].idx_q
            jid = name2id(m, obj.mjOBJ_JOINT, jn)
            self.qadr[iq] = m.jnt_qposadr[jid]
            self.dofadr[iq] = m.jnt_dofadr[jid]
            self.act[iq] = name2id(m, obj.mjOBJ_ACTUATOR, an)
        self.arm_act = self.act[robot.arm_idx_q]
        self.hand_act = self.act[robot.hand_idx_q]
        self.arm_dof = self.dofadr[robot.arm_idx_q]
        # the servo's damping over its stiffness (velocity feed-forward: ctrl = q_ref + kv/kp qdot_ref)
        self.kv_over_kp = -m.actuator_biasprm[:, 2] / m.actuator_gainprm[:, 0]
        self.site_ids = np.array([name2id(m, obj.mjOBJ_SITE, s) for s in self.mjcf.sensor_sites], dtype=int)
        tids = [name2id(m, obj.mjOBJ_SENSOR, t) for t in self.mjcf.touch_sensors]
        self.touch_adr = np.array([m.sensor_adr[t] for t in tids], dtype=int)
        self.sensor_geom_ids = np.array([name2id(m, obj.mjOBJ_GEOM, g) for g in self.mjcf.sensor_geoms], dtype=int)
        self.object_body = name2id(m, obj.mjOBJ_BODY, self.mjcf.object_body)
        self.object_geom = np.zeros(m.ngeom, dtype=bool)      # the object's geoms (a mesh: its convex parts)
        self.object_geom[[name2id(m, obj.mjOBJ_GEOM, g) for g in self.mjcf.object_geoms or (OBJECT_GEOM,)]] = True
        fj = name2id(m, obj.mjOBJ_JOINT, "object_free")
        self.object_qadr = int(m.jnt_qposadr[fj])
        self.object_dofadr = int(m.jnt_dofadr[fj])
        robot_geoms = [name2id(m, obj.mjOBJ_GEOM, name) for g in range(len(self.mjcf.geom_names))
                       for name in self.mjcf.geoms_of(g)] + list(self.sensor_geom_ids)
        self.robot_geom = np.zeros(m.ngeom, dtype=bool)
        self.robot_geom[robot_geoms] = True
        self.sensor_of_geom = np.full(m.ngeom, -1, dtype=int)
        self.sensor_of_geom[self.sensor_geom_ids] = np.arange(len(self.sensor_geom_ids))
        # what holds the object (GraspResult.held_by): each robot geom's link (a pad: its sensor),
        # and whether it is on the hand (_hand_links)
        hand_links = _hand_links(robot)
        self.holder_of_geom: dict[int, str] = {}
        self.hand_geom = np.zeros(m.ngeom, dtype=bool)
        for g in range(len(robot.collision_model.geometryObjects)):
            for name in self.mjcf.geoms_of(g):
                gid = name2id(m, obj.mjOBJ_GEOM, name)
                self.holder_of_geom[gid] = robot.geometry_link[g]
                self.hand_geom[gid] = robot.geometry_link[g] in hand_links
        for k, gid in enumerate(self.sensor_geom_ids):
            self.holder_of_geom[int(gid)] = f"sensor:{robot.sensors[k].name}"
            self.hand_geom[gid] = True
        self._force = np.zeros(6)
        self.q_reset: np.ndarray | None = None
        #: URDF mimic couplings as q indices: (follower, leader, multiplier, offset), follower =
        #: offset + multiplier * leader. Every actuator of a coupled set aims where the coupling
        #: puts its joint (:meth:`_set_ctrl`), so the servos never fight the joint equality.
        pm_names = {str(pm.names[j]): j for j in range(1, pm.njoints)}
        self.mimic_q: list[tuple[int, int, float, float]] = [
            (int(pm.joints[pm_names[f]].idx_q), int(pm.joints[pm_names[lead]].idx_q), float(mult), float(off))
            for f, (lead, mult, off) in sorted((getattr(robot, "mimic", {}) or {}).items())
            if f in pm_names and lead in pm_names and lead not in (getattr(robot, "mimic", {}) or {})]

    # ------------------------------------------------------------------ state
    def q(self) -> np.ndarray:
        """The robot's configuration (pinocchio order, (nq,))."""
        return self.data.qpos[self.qadr].copy()

    def object_pose(self) -> pin.SE3:
        a = self.object_qadr
        return _se3(self.data.qpos[a:a + 3], self.data.qpos[a + 3:a + 7])

    def sensor_positions(self) -> np.ndarray:
        """(S, 3) world centres of the sensor sites at the current q (``mj_step`` leaves
        ``site_xpos`` at the step's start: the kinematics are recomputed, the state untouched)."""
        self.mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.site_ids].copy()

    def touch_readings(self) -> np.ndarray:
        """(S,) tactile readings [N] (MuJoCo touch sensors), per ``robot.sensors``."""
        return self.data.sensordata[self.touch_adr].copy()

    def object_contacts(self) -> tuple[np.ndarray, float, float, int]:
        """Robot-object contacts now: per-sensor normal force from the object (S,), the largest
        normal force on a robot geometry without a sensor, the total normal force, the count."""
        per_sensor = np.zeros(len(self.site_ids))
        link, total, n = 0.0, 0.0, 0
        for other, f in self._robot_object_contacts():
            n += 1
            total += f
            k = self.sensor_of_geom[other]
            if k >= 0:
                per_sensor[k] += f
            else:
                link = max(link, f)
        return per_sensor, link, total, n

    def holders(self) -> tuple[tuple[str, ...], bool]:
        """The robot links (``sensor:<name>`` for a pad) pressing on the object now, and whether
        one of them is off the hand (:class:`GraspResult` ``held_by``, ``arm_holds``)."""
        pressing = [g for g, f in self._robot_object_contacts() if f > 0.0]
        return (tuple(sorted({self.holder_of_geom[g] for g in pressing})),
                bool(any(not self.hand_geom[g] for g in pressing)))

    def _robot_object_contacts(self):
        """(robot geom id, normal force [N]) of every robot-object contact now."""
        d, mujoco, og = self.data, self.mujoco, self.object_geom
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if not (og[g1] or og[g2]):
                continue
            other = g2 if og[g1] else g1
            if self.robot_geom[other]:
                mujoco.mj_contactForce(self.model, d, i, self._force)
                yield other, abs(float(self._force[0]))

    def _coupled(self, q_full: np.ndarray, velocity: bool = False) -> np.ndarray:
        """``q_full`` with each URDF mimic follower set from its leader (``offset + multiplier *
        leader``; a velocity: ``multiplier * leader``), a copy."""
        q = np.array(q_full, dtype=float)
        for f, lead, mult, off in self.mimic_q:
            q[f] = mult * q[lead] + (0.0 if velocity else off)
        return q

    def _set_ctrl(self, q_full: np.ndarray, qdot_full: np.ndarray | None = None) -> None:
        """Actuator targets from a pinocchio q (and a velocity fed forward). A mimic follower's
        target is its leader's through the coupling (:meth:`_coupled`), whatever ``q_full`` says
        for it: a follower servo aiming elsewhere fought the joint equality, which is soft, and
        broke the linkage (a Panda jaw 1 cm from its mimic position, the gripper stalled half
        closed, when the kinematic closing had moved the two jaws unequally)."""
        ctrl = self._coupled(q_full)[self._act_q_order()]
        if qdot_full is not None:
            ctrl = ctrl + self.kv_over_kp * self._coupled(qdot_full, velocity=True)[self._act_q_order()]
        self.data.ctrl[:] = ctrl

    def _act_q_order(self) -> np.ndarray:
        """For each actuator (MuJoCo order), the pinocchio q index it drives."""
        if not hasattr(self, "_aq"):
            aq = np.zeros(self.model.nu, dtype=int)
            aq[self.act] = np.arange(len(self.act))
            self._aq = aq
        return self._aq

    def _targets(self) -> np.ndarray:
        """The current position targets as a pinocchio q (velocity feed-forward removed: none held)."""
        q = np.zeros(self.robot.model.nq)
        q[np.arange(len(self.act))] = self.data.ctrl[self.act]
        return q

    def _step(self, n: int = 1) -> None:
        for _ in range(n):
            self.mujoco.mj_step(self.model, self.data)

    def _steps(self, seconds: float) -> int:
        return int(round(seconds / self.options.timestep))

    # ------------------------------------------------------------------ reset
    def reset(self, q_full: np.ndarray) -> None:
        """Robot at ``q_full`` (nq,) held there, object at the true pose; ``settle_time`` of physics."""
        q_full = np.asarray(q_full, dtype=float)
        if q_full.shape != (self.robot.model.nq,):
            raise ValueError(f"q_full must have shape ({self.robot.model.nq},), got {q_full.shape}")
        m, d, mujoco = self.model, self.data, self.mujoco
        mujoco.mj_resetData(m, d)
        d.qpos[self.qadr] = self._coupled(q_full)
        a = self.object_qadr
        d.qpos[a:a + 3] = self.true_pose.translation
        qq = pin.Quaternion(np.asarray(self.true_pose.rotation))
        d.qpos[a + 3:a + 7] = [qq.w, qq.x, qq.y, qq.z]
        self._set_ctrl(q_full)
        mujoco.mj_forward(m, d)
        self._step(self._steps(self.options.settle_time))
        self.q_reset = q_full.copy()

    # ------------------------------------------------------------------ follow
    def follow(self, times: np.ndarray, q_arm: np.ndarray, guard: bool = True) -> FollowResult:
        """Track the timed arm trajectory (times (M,) [s] increasing from 0, q_arm (M, n_arm)),
        the hand held at its current targets; guarded: stop at the first touch (module
        docstring). Start from the state the last reset / motion left (``times`` start at that
        state: ``q_arm[0]`` should be where the arm is). A retreat from a contact is a
        ``guard=False`` motion (the pad is still pressed when it starts)."""
        t = np.asarray(times, dtype=float).ravel()
        qa = np.asarray(q_arm, dtype=float)
        robot, opt, d = self.robot, self.options, self.data
        n_arm = len(robot.arm_idx_q)
        if qa.ndim != 2 or qa.shape != (len(t), n_arm) or len(t) == 0:
            raise ValueError(f"q_arm must be ({len(t)}, {n_arm}) for {len(t)} times, got {qa.shape}")
        if np.any(np.diff(t) <= 0):
            raise ValueError("times must be strictly increasing")
        t = t - t[0]
        dt = opt.timestep
        n_steps = int(math.ceil(t[-1] / dt - 1e-9))
        vel = np.gradient(qa, t, axis=0) if len(t) > 1 else np.zeros_like(qa)
        target = self._targets()
        qdot = np.zeros(robot.model.nq)
        start_pose = self.object_pose()
        centres, q_samples = [self.sensor_positions()], [self.q()]
        sample = 0
        stopped = False
        peak, err_max = 0.0, 0.0
        stop_readings = np.zeros(len(self.site_ids))
        stop_obj = np.zeros(len(self.site_ids))
        link_hit = False
        k = 0
        for k in range(1, n_steps + 1):
            tk = min(k * dt, t[-1])
            target[robot.arm_idx_q] = [np.interp(tk, t, qa[:, i]) for i in range(n_arm)]
            qdot[robot.arm_idx_q] = [np.interp(tk, t, vel[:, i]) for i in range(n_arm)]
            self._set_ctrl(target, qdot)
            self.mujoco.mj_step(self.model, d)
            err_max = max(err_max, float(np.abs(d.qpos[self.qadr[robot.arm_idx_q]] - target[robot.arm_idx_q]).max()))
            while sample + 1 < len(t) and t[sample + 1] <= tk + 1e-12:
                sample += 1
                centres.append(self.sensor_positions())
                q_samples.append(self.q())
            if not guard:
                continue
            readings = self.touch_readings()
            per_sensor, link, total, _ = self.object_contacts()
            peak = max(peak, total)
            if (readings > opt.touch_threshold).any() or link > opt.contact_threshold:
                stopped, stop_readings, stop_obj = True, readings, per_sensor
                link_hit = link > opt.contact_threshold
                break
        if not guard or not stopped:
            stop_readings = self.touch_readings()
            stop_obj = self.object_contacts()[0]
        t_stop = min(k * dt, t[-1]) if n_steps else 0.0
        q_stop, pos_stop, pose_stop = self.q(), self.sensor_positions(), self.object_pose()
        if stopped:
            hold = self.q()
            hold[robot.hand_idx_q] = target[robot.hand_idx_q]
            target = hold
        self._set_ctrl(target)
        for _ in range(self._steps(opt.settle_time)):
            self.mujoco.mj_step(self.model, d)
            peak = max(peak, self.object_contacts()[2])
        return FollowResult(
            stopped=stopped, index=sample if stopped else None, time=float(t_stop),
            touched=stop_readings > opt.touch_threshold, touch_forces=stop_readings,
            object_touch=stop_obj > 0.0, link_contact=bool(link_hit), sensor_positions=pos_stop, q=q_stop,
            q_end=self.q(), centres=np.array(centres), q_samples=np.array(q_samples),
            object_pose_start=start_pose, object_pose_stop=pose_stop, object_pose_end=self.object_pose(),
            peak_force=float(peak), max_tracking_error=float(err_max))

    def follow_path(self, path: np.ndarray, max_joint_speed: float, guard: bool = True,
                    dt: float = 0.01) -> FollowResult:
        """:meth:`follow` of an arm waypoint path (N, n_arm) timed by :func:`linear_timing`."""
        return self.follow(*linear_timing(path, max_joint_speed, dt), guard=guard)

    def open_hand(self) -> None:
        """Ramp the hand's targets back to the open posture over ``close_time`` (the arm held at
        its targets), then ``settle_time``: releases whatever the hand holds."""
        robot, opt = self.robot, self.options
        target = self._targets()
        start = target[robot.hand_idx_q].copy()
        goal = np.asarray(robot.q_hand_open, dtype=float)
        n = max(1, self._steps(opt.close_time))
        for k in range(1, n + 1):
            s = k / n
            target[robot.hand_idx_q] = start + s * s * (3 - 2 * s) * (goal - start)
            self._set_ctrl(target)
            self.mujoco.mj_step(self.model, self.data)
        self._step(self._steps(opt.settle_time))

    # ------------------------------------------------------------------ grasp
    def close_target(self, q_hand_contact: np.ndarray | None = None) -> np.ndarray:
        """Hand targets for closing: ``close_overshoot`` beyond the kinematic contact
        configuration ``q_hand_contact`` (e.g. :func:`~ompl_infograsp.grasp.closing.close_fingers`'
        ``q[hand_idx_q]``) towards the closed posture, within the joint limits; without it the
        closed posture ``robot.q_hand_closed`` itself."""
        robot = self.robot
        closed = np.asarray(robot.q_hand_closed, dtype=float)
        if q_hand_contact is None:
            return closed.copy()
        qc = np.asarray(q_hand_contact, dtype=float)
        open_ = np.asarray(robot.q_hand_open, dtype=float)
        direction = np.sign(closed - open_)
        lo, hi = robot.lower[robot.hand_idx_q], robot.upper[robot.hand_idx_q]
        out = np.clip(qc + self.options.close_overshoot * direction, lo, hi)
        # a mimic leader drives its followers (_set_ctrl): it aims as far as the furthest-closing
        # joint of its coupled set needs (the kinematic closing moves each jaw on its own)
        pos = {int(iq): i for i, iq in enumerate(robot.hand_idx_q)}
        for f, lead, mult, off in self.mimic_q:
            if f in pos and lead in pos and mult != 0.0:
                i, k = pos[f], pos[lead]
                need = (out[i] - off) / mult
                if direction[k] * (need - out[k]) > 0:
                    out[k] = min(max(need, lo[k]), hi[k])
        return out

    def _finger_joint_masks(self) -> list[np.ndarray]:
        """Per finger (:func:`~ompl_infograsp.grasp.closing._finger_groups`), a (n_hand,) mask of
        its joints; also fills ``self._geom_finger`` (MuJoCo geom -> finger, -1: none)."""
        from ..grasp.closing import _finger_groups, _moving_hand_joint
        robot, mujoco = self.robot, self.mujoco
        pos = {int(iq): i for i, iq in enumerate(robot.hand_idx_q)}
        self._geom_finger = np.full(self.model.ngeom, -1, dtype=int)
        masks = []
        for f, (_, qidx, geoms, _) in enumerate(_finger_groups(robot)):
            m = np.zeros(len(robot.hand_idx_q), dtype=bool)
            m[[pos[int(q)] for q in qidx]] = True
            masks.append(m)
            joints = {int(robot.model.joints[j].idx_q): j for j in range(1, robot.model.njoints)}
            jids = {joints[int(q)] for q in qidx}
            for g in geoms:
                for name in self.mjcf.geoms_of(g):      # a hand mesh split into convex parts: each
                    self._geom_finger[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)] = f
            for k, sensor in enumerate(robot.sensors):
                if _moving_hand_joint(robot, int(robot.model.frames[sensor.frame_id].parentJoint)) in jids:
                    self._geom_finger[self.sensor_geom_ids[k]] = f
        self._n_fingers = len(masks)
        self._sensor_finger = self._geom_finger[self.sensor_geom_ids]
        return masks

    def _coupled_units(self, fingers: list[np.ndarray]) -> list[tuple[list[int], list[int]]]:
        """The fingers (:meth:`_finger_joint_masks`) grouped into what stops together in the
        guarded closing: (member fingers, the fingers that must all have felt the object). A
        finger alone is its own unit; fingers whose joints are URDF mimics of one leader (the
        Panda's two jaws, the xArm's jaws and passive knuckles) are one mechanism: it stops only
        once every member carrying a sensor has felt the object. Before, the first jaw to touch
        froze while its coupled twin kept closing, the two servos fought across the joint
        equality and the gripper stalled half closed with one pad on the object."""
        robot = self.robot
        hand = [int(iq) for iq in robot.hand_idx_q]
        leader = {f: lead for f, lead, _, _ in self.mimic_q}
        keys = [{leader.get(hand[i], hand[i]) for i in np.flatnonzero(m)} for m in fingers]
        parent = list(range(len(fingers)))

        def root(a: int) -> int:
            while parent[a] != a:
                a = parent[a]
            return a
        for a in range(len(fingers)):
            for b in range(a):
                if keys[a] & keys[b]:
                    parent[root(a)] = root(b)
        groups: dict[int, list[int]] = {}
        for a in range(len(fingers)):
            groups.setdefault(root(a), []).append(a)
        sensed = set(int(f) for f in self._sensor_finger if f >= 0)
        return [(members, [f for f in members if f in sensed] or members) for members in groups.values()]

    def finger_contact_forces(self) -> np.ndarray:
        """(F,) total normal force [N] of the object on each finger's geoms and pads now
        (fingers as :meth:`_finger_joint_masks`, which must have run)."""
        out = np.zeros(self._n_fingers)
        for other, force in self._robot_object_contacts():
            f = self._geom_finger[other]
            if f >= 0:
                out[f] += force
        return out

    def _opposition_mask(self) -> np.ndarray:
        """(n_hand,) True for the hand joints that are a finger's opposition joint."""
        from ..grasp.closing import _finger_groups, _has_opposition_joint
        robot = self.robot
        pos = {int(iq): i for i, iq in enumerate(robot.hand_idx_q)}
        mask = np.zeros(len(robot.hand_idx_q), dtype=bool)
        for _, qidx, _, _ in _finger_groups(robot):
            if _has_opposition_joint(robot, qidx):
                mask[pos[int(qidx[0])]] = True
        return mask

    def close_and_lift(self, q_hand_contact: np.ndarray | None = None,
                       grasp_options: GraspOptions | None = None,
                       lift_if: Callable[[np.ndarray], bool] | None = None) -> GraspResult:
        """Close the hand (targets ramp over ``close_time`` to :meth:`close_target`, then
        ``settle_time``; with ``guarded_closing`` each finger stops where it first feels the
        object, and only then, if ``lift_if`` passes, all squeeze ``close_overshoot`` further),
        lift the palm ``lift_height`` straight up over ``lift_time`` (IK path,
        smooth timing), hold ``hold_time``; judge (GraspResult). Starts from the current state.

        ``lift_if(touched)``: a check of what the closed hand felt (S,) bool: a reading above
        ``touch_threshold``, or, with ``guarded_closing``, a sensor on a finger that stopped on
        the object) before lifting; if it says no, the hand is not lifted and the
        result's reason is ``"no_tactile_grasp"`` (the hand stays closed: :meth:`open_hand`).
        A sensor on no finger (a gripper's fixed jaw, which only the moving jaw can press the
        object onto) is read after the squeeze: if only such sensors are missing, the hand
        squeezes and ``lift_if`` judges the readings then (before, a one-jaw gripper such as the
        SO-100's never lifted: its moving jaw stopped at the first touch, the fixed pad felt
        nothing, and the squeeze waited for the check)."""
        import time as _time
        robot, opt, d = self.robot, self.options, self.data
        secs: dict[str, float] = {}
        t0 = _time.perf_counter()
        target = self._targets()
        h0 = target[robot.hand_idx_q].copy()
        h1 = self.close_target(q_hand_contact)
        n_close = max(1, self._steps(opt.close_time))
        peak = 0.0
        # Phase 1 (half of close_time): an opposition joint (the thumb's CMC) swings alone to its
        # target, as in the kinematic closing (grasp/closing.py step 1); phase 2: every joint.
        opp = self._opposition_mask()
        phases = [(opp, n_close // 2)] if opp.any() else []
        phases.append((np.ones(len(h0), dtype=bool), n_close - (n_close // 2 if opp.any() else 0)))
        guarded = opt.guarded_closing
        fingers = self._finger_joint_masks() if guarded else []
        units = self._coupled_units(fingers) if guarded else []
        stopped = np.zeros(len(fingers), dtype=bool)
        felt_once = np.zeros(len(fingers), dtype=bool)
        hand = robot.hand_idx_q
        for mask, n in phases:
            start = target[hand].copy()
            goal = np.where(mask, h1, start)
            for k in range(1, n + 1):
                s = k / n
                s = s * s * (3 - 2 * s)
                ramp = start + s * (goal - start)
                if guarded:   # a finger (a coupled set: once all its fingers feel) stops where it is
                    felt_once |= self.finger_contact_forces() > opt.touch_threshold
                    for members, needed in units:
                        if not stopped[members[0]] and felt_once[needed].all():
                            stopped[members] = True
                            for f in members:
                                fmask = fingers[f]
                                start[fmask] = goal[fmask] = self.data.qpos[self.qadr[hand[fmask]]]
                    for f, fmask in enumerate(fingers):
                        if stopped[f]:
                            ramp[fmask] = start[fmask]
                target[hand] = ramp
                self._set_ctrl(target)
                self.mujoco.mj_step(self.model, d)
        for _ in range(self._steps(opt.settle_time)):
            self.mujoco.mj_step(self.model, d)
        felt = self.touch_readings() > opt.touch_threshold
        if guarded:   # a finger that stopped on the object felt it, though holding still it reads ~0 now
            for f in np.flatnonzero(stopped):
                felt |= self._sensor_finger == f
        lift_ok = lift_if is None or lift_if(felt)
        # a sensor that no finger moves (a gripper's fixed jaw) feels the object only once the
        # moving fingers press it there: if only such sensors are missing, squeeze and look again
        fixed = self._sensor_finger < 0 if guarded else np.zeros(len(felt), dtype=bool)
        press = guarded and not lift_ok and fixed.any() and bool(lift_if(felt | fixed))
        if guarded and (lift_ok or press):
            # every finger has closed as far as it goes: now squeeze (close_overshoot beyond
            # where the stopped fingers are, within the joint limits and the torque limits)
            start = target[hand].copy()
            goal = self.close_target(self.q()[hand])
            n = max(1, self._steps(opt.close_time) // 2)
            for k in range(1, n + 1):
                s = k / n
                target[hand] = start + s * s * (3 - 2 * s) * (goal - start)
                self._set_ctrl(target)
                self.mujoco.mj_step(self.model, d)
            for _ in range(self._steps(opt.settle_time)):
                self.mujoco.mj_step(self.model, d)
            if press:
                felt = felt | (self.touch_readings() > opt.touch_threshold)
                lift_ok = bool(lift_if(felt))
        peak = max(peak, self.object_contacts()[2])
        secs["close"] = _time.perf_counter() - t0
        q_closed = self.q()
        touch_closed = self.object_contacts()[0] > 0.0
        pose_closed = self.object_pose()
        palm_closed = robot.frame_placement(q_closed, robot.palm_frame)
        if not lift_ok:
            per_sensor, _, _, n_contacts = self.object_contacts()
            return GraspResult(
                success=False, reason="no_tactile_grasp", object_rise=0.0, palm_rise=0.0, slip=0.0, slip_angle=0.0,
                contacts_end=int(n_contacts), object_touch_end=per_sensor > 0.0,
                touch_forces_end=self.touch_readings(), q_closed=q_closed, q_end=q_closed,
                object_touch_closed=touch_closed, object_pose_closed=pose_closed, object_pose_end=pose_closed,
                peak_force=float(peak), seconds=secs)
        # lift: IK from the arm's targets (where the servos are aiming, no jump), hand targets kept
        t1 = _time.perf_counter()
        path = lift_path(robot, target, opt.lift_height, options=grasp_options)
        secs["lift_ik"] = _time.perf_counter() - t1
        t2 = _time.perf_counter()
        waypoints = np.vstack([target[robot.arm_idx_q][None], path])
        n_lift = max(1, self._steps(opt.lift_time))
        s_grid = np.linspace(0.0, 1.0, len(waypoints))
        arm = robot.arm_idx_q
        prev = target[arm].copy()
        qdot = np.zeros(robot.model.nq)
        for k in range(1, n_lift + 1):
            u = k / n_lift
            s = u * u * (3 - 2 * u)               # smooth start and stop
            q_ref = np.array([np.interp(s, s_grid, waypoints[:, i]) for i in range(len(arm))])
            qdot[arm] = (q_ref - prev) / opt.timestep
            prev = q_ref
            target[arm] = q_ref
            self._set_ctrl(target, qdot)
            self.mujoco.mj_step(self.model, d)
        self._set_ctrl(target)
        for _ in range(self._steps(opt.hold_time)):
            self.mujoco.mj_step(self.model, d)
            peak = max(peak, self.object_contacts()[2])
        secs["lift_hold"] = _time.perf_counter() - t2
        q_end = self.q()
        pose_end = self.object_pose()
        palm_end = robot.frame_placement(q_end, robot.palm_frame)
        per_sensor, _, _, n_contacts = self.object_contacts()
        held_by, arm_holds = self.holders()
        rel0 = palm_closed.actInv(pose_closed)
        rel1 = palm_end.actInv(pose_end)
        rise = float(pose_end.translation[2] - pose_closed.translation[2])
        if n_contacts == 0:
            reason = "dropped"
        elif rise < opt.min_lift:
            reason = "not_lifted"
        else:
            reason = "success"
        return GraspResult(
            success=reason == "success", reason=reason, object_rise=rise,
            palm_rise=float(palm_end.translation[2] - palm_closed.translation[2]),
            slip=float(np.linalg.norm(rel1.translation - rel0.translation)), slip_angle=_angle(rel0, rel1),
            contacts_end=int(n_contacts), object_touch_end=per_sensor > 0.0, touch_forces_end=self.touch_readings(),
            q_closed=q_closed, q_end=q_end, object_touch_closed=touch_closed, object_pose_closed=pose_closed, object_pose_end=pose_end,
            peak_force=float(peak), seconds=secs, held_by=held_by, arm_holds=arm_holds)
