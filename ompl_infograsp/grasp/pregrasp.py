"""Pre-grasp goal by inverse kinematics, and closing the fingers by IK at the end of the reach.

The paper's goal state is "a pre-shaped side grasp" of the cylinder at its most likely pose p^1,
reached with the hand open; "an inverse kinematic planner at the end of the reach-and-grasp
trajectory" then closes the fingers (Sec. I). This module provides both halves:

* :func:`pregrasp_pose` -- the ``palm_center`` target of a side grasp (geometry below);
* :func:`solve_ik` -- damped least-squares closed-loop IK (CLIK) of the 6 arm joints to that target;
* :func:`find_pregrasp` -- candidate approach yaws x finger directions, IK, collision filtering
  with the open hand, ranking by joint distance from the start plus a joint-limit margin term;
* :func:`close_fingers` -- per finger, flex from open towards closed until contact (bisection),
  then keep flexing the joints distal to the contacting link until the fingertip touches.

Hand geometry used (robots/fivefinger_hand): ``palm_center`` lies *on* the palm's contact face
(the palm box is 30 mm thick, the frame sits at +15 mm on its normal side), z = palm normal toward
where the fingers close, x = along the fingers, y = across the palm. The finger capsules (r <= 9.5
mm) sit behind that face, so the palm face is what the cylinder's lateral surface meets first and
the standoff is measured from ``palm_center`` itself: the palm centre is at ``radius + standoff``
from the cylinder axis. (The palm *tactile sensor* is a 20 mm sphere centred on that face; it is
not collision geometry, and at the default 20 mm standoff its surface just reaches the object.)
The thumb is opposed: its CMC joint is low on the palm's index side (hand_base +y, palm-frame -y)
and, open, the straight thumb lies abducted along the palm's width, i.e. along the cylinder axis
and out of the way of the reach (``flip=False`` puts the palm-frame y *down* the axis, so the open
thumb points up, away from the table). Closing swings it (CMC first, see :func:`close_fingers`)
across the palm's inner side at the wrist end, and MCP/IP flexion curls it onto the lateral
surface on the side opposite the finger tips (about 175 deg apart about the axis on the default
scene), which is what :func:`ompl_infograsp.grasp.quality.judge_grasp` asks for.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from ..model.collision import CollisionChecker
from ..geometry.distances import sensor_object_distances
from .. import validate
from ..errors import ConfigError
from ..model.robot import RobotModel
from ..model.scene import Cylinder, Scene
from ..model.shapes import grasp_centre

__all__ = [
    "GraspOptions",
    "GraspCandidate",
    "FingerClosure",
    "pregrasp_pose",
    "nominal_approach_yaw",
    "solve_ik",
    "ik_solutions",
    "find_pregrasp",
    "close_fingers",
]


# ---------------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class GraspOptions:
    """Options of the pre-grasp search and the finger closing (YAML section ``grasp``).

    Attributes:
        standoff: gap [m] between the palm's contact face and the cylinder's lateral surface at
            the pre-grasp (>= 0).
        approach_yaw: world yaw [rad] of the approach direction (palm normal); None: the
            horizontal direction from the robot base to the object.
        candidates: number of (approach yaw, finger direction) variants tried (>= 1): yaws
            nominal, +step, -step, +2 step, ... each with both finger directions.
        yaw_step: spacing [rad] of the candidate approach yaws (> 0).
        ik_pos_tol / ik_rot_tol: IK convergence tolerances [m] / [rad] (> 0).
        ik_max_iter: CLIK iterations per seed (>= 1).
        ik_damping: damped least-squares damping (> 0).
        ik_seeds: seeds per IK target: the start configuration + (ik_seeds - 1) random (>= 1).
        limit_margin: joint-limit margin [rad] below which the ranking adds a penalty (>= 0).
        limit_weight: weight of that penalty in the ranking score (>= 0).
        contact_tolerance: a fingertip within this distance [m] of the object counts as
            touching, and the closing bisection stops this close to contact (> 0).
        max_penetration: largest penetration [m] any hand link may have after closing (>= 0).
        close_steps: coarse steps of the closing scan before bisection (>= 4).
        grasp_standoff: gap [m] at which the fingers close (0 <= grasp_standoff <= standoff):
            after the planned reach ends at the pre-grasp, the palm moves straight in along its
            normal to this gap (:func:`reach_in`). None: close at the pre-grasp itself.
    """

    @property
    def reach_in_distance(self) -> float:
        """How far [m] the palm moves in from the pre-grasp before the fingers close."""
        return 0.0 if self.grasp_standoff is None else self.standoff - self.grasp_standoff

    standoff: float = 0.02
    approach_yaw: float | None = None
    candidates: int = 8
    yaw_step: float = math.radians(20.0)
    ik_pos_tol: float = 1e-4
    ik_rot_tol: float = 1e-3
    ik_max_iter: int = 300
    ik_damping: float = 1e-6
    ik_seeds: int = 8
    limit_margin: float = 0.3
    limit_weight: float = 1.0
    contact_tolerance: float = 5e-4
    max_penetration: float = 1e-3
    close_steps: int = 40
    grasp_standoff: float | None = None

    def __post_init__(self) -> None:
        num, integer = validate.number, validate.integer
        s = num("grasp.standoff", self.standoff, lo=0.0)
        object.__setattr__(self, "standoff", s)
        if self.grasp_standoff is not None:
            g = num("grasp.grasp_standoff", self.grasp_standoff, lo=0.0)
            if g > s:
                raise ConfigError("grasp.grasp_standoff", f"must be in [0, standoff = {s}], got {g}")
            object.__setattr__(self, "grasp_standoff", g)
        if self.approach_yaw is not None:
            object.__setattr__(self, "approach_yaw", num("grasp.approach_yaw", self.approach_yaw))
        for name, lo in (("candidates", 1), ("ik_max_iter", 1), ("ik_seeds", 1), ("close_steps", 4)):
            object.__setattr__(self, name, integer(f"grasp.{name}", getattr(self, name), lo=lo))
        for name in ("yaw_step", "ik_pos_tol", "ik_rot_tol", "ik_damping", "contact_tolerance"):
            object.__setattr__(self, name, num(f"grasp.{name}", getattr(self, name), lo=0.0, lo_open=True))
        for name in ("limit_margin", "limit_weight", "max_penetration"):
            object.__setattr__(self, name, num(f"grasp.{name}", getattr(self, name), lo=0.0))


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """One pre-grasp goal: arm joints reaching a side-grasp palm pose with the hand open."""

    q_arm: np.ndarray            # (n_arm,)
    target: pin.SE3              # requested palm_center placement
    approach_yaw: float          # [rad]
    flip: bool
    pos_error: float             # [m] reached vs requested palm position
    rot_error: float             # [rad]
    collision_free: bool         # checker.is_valid on the full q with the open hand
    joint_distance: float        # ||q_arm - q_start_arm|| [rad]
    score: float                 # ranking key (lower is better)


@dataclass(frozen=True, eq=False)
class FingerClosure:
    """Result of closing the fingers on the object.

    ``fingers`` names the fingers (thumb, index, ...); ``contact[i]`` is True if finger i's tip
    touches the object (tip sensor within ``contact_tolerance``), ``link_contact[i]`` if any of
    its links does; ``tip_distances[i]`` is the fingertip sensor's signed distance [m] (closed
    form, distances.py); ``contact_link[i]`` names the link finger i stopped on (or "").
    ``max_penetration`` [m] >= 0 is the deepest penetration of any hand link (coal);
    ``searches[i]`` counts finger i's 1-D searches (2+ when its distal joints kept flexing).
    """

    q: np.ndarray                       # (nq,) full configuration
    fingers: tuple[str, ...]
    contact: tuple[bool, ...]
    link_contact: tuple[bool, ...]
    contact_link: tuple[str, ...]
    tip_distances: np.ndarray           # (F,)
    max_penetration: float
    searches: tuple[int, ...] = ()      # 1-D closing searches per finger (> 1: distal re-flexing)

    @property
    def n_tip_contacts(self) -> int:
        return int(sum(self.contact))


# ---------------------------------------------------------------------------------------- poses
def nominal_approach_yaw(robot: RobotModel, object_position: np.ndarray) -> float:
    """Yaw [rad] of the horizontal direction from the robot base (first arm joint) to the object."""
    base = robot.model.jointPlacements[int(robot.model.getJointId(robot.arm_joint_names[0]))]
    d = np.asarray(object_position, float)[:2] - base.translation[:2]
    if np.linalg.norm(d) < 1e-9:
        return 0.0
    return float(math.atan2(d[1], d[0]))


def pregrasp_pose(scene_object_pose: pin.SE3, cylinder: Cylinder, approach_yaw: float,
                  standoff: float, flip: bool = False) -> pin.SE3:
    """The ``palm_center`` target of a side grasp of ``cylinder`` (any object shape) at
    ``scene_object_pose``.

    Any shape other than a cylinder: the palm centre is on the horizontal line through the
    object's centroid (:func:`~ompl_infograsp.model.shapes.grasp_centre`) along the approach, at the
    point where coal's distance to the object's real surface first drops to ``standoff`` coming
    in from outside; orientation as for the cylinder (object z as its axis).

    The palm normal (z) points at the cylinder axis along the approach direction (world yaw
    ``approach_yaw``, made perpendicular to the cylinder axis); the palm centre is at the
    cylinder's mid-height (its local origin), ``radius + standoff`` from the axis; the palm's y
    is along the cylinder axis (``-axis``, or ``+axis`` with ``flip``), so the fingers (x = y x z)
    are perpendicular to both the approach and the axis and close around the axis. ``flip``
    rotates the hand by pi about the palm normal (fingers the other way round the cylinder, the
    thumb at the other end).
    """
    R_obj = np.asarray(scene_object_pose.rotation)
    c = np.asarray(scene_object_pose.translation, float)
    axis = R_obj[:, 2] / np.linalg.norm(R_obj[:, 2])
    a = np.array([math.cos(approach_yaw), math.sin(approach_yaw), 0.0])
    z = a - axis * float(a @ axis)
    if np.linalg.norm(z) < 1e-6:          # axis horizontal along the approach: use the object x
        z = R_obj[:, 0] - axis * float(R_obj[:, 0] @ axis)
    z /= np.linalg.norm(z)
    y = axis if flip else -axis
    x = np.cross(y, z)
    R = np.column_stack([x, y, z])
    if isinstance(cylinder, Cylinder):
        p = c - z * (float(cylinder.radius) + float(standoff))
    else:   # any shape: through its centroid's vertical axis, stand-off to the real surface
        centre = c + R_obj @ grasp_centre(cylinder)
        p = centre - z * _standoff_offset(cylinder, scene_object_pose, centre, z, float(standoff))
    return pin.SE3(R, p)


def _point_distance(geom: "coal.CollisionGeometry", obj_tf: "coal.Transform3s",
                    point: np.ndarray) -> float:
    """coal's distance [m] from a point to the object (unsigned for a mesh's BVH)."""
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    return float(coal.distance(coal.Sphere(0.0), coal.Transform3s(np.eye(3), np.asarray(point, float)),
                               geom, obj_tf, req, res))


def _standoff_offset(shape: object, pose: pin.SE3, centre: np.ndarray, z: np.ndarray,
                     standoff: float, step: float = 0.002) -> float:
    """How far back from ``centre`` along ``-z`` the palm centre must be for its distance to the
    object's real surface (coal) to be ``standoff``: march in from outside the bounding sphere in
    ``step`` increments until the distance drops to ``standoff``, then bisect (0.01 mm)."""
    from ..geometry.distances import bounding_radius
    geom = shape.to_coal()
    tf = coal.Transform3s(np.ascontiguousarray(pose.rotation), np.ascontiguousarray(pose.translation))
    reach = float(np.linalg.norm(centre - np.asarray(pose.translation))) + bounding_radius(shape)
    t_out = reach + standoff + 0.01
    t = t_out
    while t > 0.0:
        t_in = t - step
        if _point_distance(geom, tf, centre - z * t_in) <= standoff:
            lo, hi = t_in, t                     # d(lo) <= standoff < d(hi)
            while hi - lo > 1e-5:
                mid = 0.5 * (lo + hi)
                if _point_distance(geom, tf, centre - z * mid) <= standoff:
                    lo = mid
                else:
                    hi = mid
            return hi
        t = t_in
    return standoff                              # the axis itself is that far: no surface ahead





# ---------------------------------------------------------------------------------------- IK
def _wrap(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Equivalent angles (mod 2 pi) in [-pi, pi] where the limits allow it."""
    w = (q + np.pi) % (2 * np.pi) - np.pi
    ok = (w >= lo) & (w <= hi)
    return np.where(ok, w, q)


def _clik(robot: RobotModel, data: pin.Data, q: np.ndarray, target: pin.SE3, qa: np.ndarray,
          opt: GraspOptions) -> tuple[np.ndarray, float, float, bool]:
    """One damped least-squares CLIK run from ``qa``; q (21,) is a scratch full configuration."""
    model, fid, idx = robot.model, robot.palm_frame_id, robot.arm_idx_q
    lo, hi = robot.arm_lower, robot.arm_upper
    eye6 = np.eye(6)
    qa = np.clip(np.asarray(qa, float).copy(), lo, hi)
    for _ in range(opt.ik_max_iter):
        q[idx] = qa
        pin.forwardKinematics(model, data, q)
        oMf = pin.updateFramePlacement(model, data, fid)
        fMd = oMf.actInv(target)
        err = pin.log6(fMd).vector
        if np.linalg.norm(err[:3]) < 0.5 * opt.ik_pos_tol and np.linalg.norm(err[3:]) < 0.5 * opt.ik_rot_tol:
            break
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, idx]
        J = pin.Jlog6(fMd.inverse()) @ J
        dq = J.T @ np.linalg.solve(J @ J.T + opt.ik_damping * eye6, err)
        n = float(np.linalg.norm(dq))
        if n > 0.5:
            dq *= 0.5 / n
        qa = np.clip(qa + dq, lo, hi)
    qa = _wrap(qa, lo, hi)
    q[idx] = qa
    pin.forwardKinematics(model, data, q)
    M = pin.updateFramePlacement(model, data, fid)
    pe = float(np.linalg.norm(M.translation - target.translation))
    re = float(np.linalg.norm(pin.log3(M.rotation.T @ target.rotation)))
    return qa, pe, re, bool(pe < opt.ik_pos_tol and re < opt.ik_rot_tol)


def _seeds(robot: RobotModel, q_seed_arm: np.ndarray, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    lo, hi = robot.arm_lower, robot.arm_upper
    out = [np.clip(np.asarray(q_seed_arm, float), lo, hi)]
    for _ in range(max(0, n - 1)):
        out.append(rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi)))
    return out


def ik_solutions(robot: RobotModel, target: pin.SE3, q_seed_arm: np.ndarray,
                 options: GraspOptions | None = None, rng: np.random.Generator | None = None,
                 q_hand: np.ndarray | None = None, n_seeds: int | None = None,
                 ) -> list[tuple[np.ndarray, float, float]]:
    """Every distinct converged IK solution (q_arm, pos_err, rot_err) from the start seed and
    ``n_seeds - 1`` random seeds (see :func:`solve_ik`); duplicates (< 1e-3 rad) dropped."""
    opt = options or GraspOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    n = opt.ik_seeds if n_seeds is None else int(n_seeds)
    data = robot.model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)), q_hand)
    sols: list[tuple[np.ndarray, float, float]] = []
    for seed in _seeds(robot, q_seed_arm, n, rng):
        qa, pe, re, conv = _clik(robot, data, q, target, seed, opt)
        if conv and all(np.max(np.abs(qa - s[0])) > 1e-3 for s in sols):
            sols.append((qa, pe, re))
    return sols


def solve_ik(robot: RobotModel, target: pin.SE3, q_seed_arm: np.ndarray,
             options: GraspOptions | None = None, rng: np.random.Generator | None = None,
             q_hand: np.ndarray | None = None, n_seeds: int | None = None,
             ) -> tuple[np.ndarray, float, float, bool]:
    """Damped least-squares CLIK of the 6 arm joints for the palm frame to reach ``target``.

    Error ``e = log6(oMf^-1 * target)`` (local frame); step ``dq = J^T (J J^T + lambda I)^-1 e``
    with ``J = Jlog6(.) @ J_local`` (``pin.computeFrameJacobian`` in the LOCAL frame, arm
    columns), clipped to the arm's joint limits, capped at 0.5 rad per iteration. Converged
    angles are wrapped into [-pi, pi] where the limits allow (same pose). Seeds: ``q_seed_arm``
    first, then ``n_seeds - 1`` (default ``options.ik_seeds - 1``) uniform random seeds in
    [-pi, pi] from ``rng`` (a ``np.random.Generator``; default ``default_rng(0)``). Returns the
    first converged solution, else the one with the smallest error.

    Returns:
        (q_arm (6,), position error [m], rotation error [rad], converged)
    """
    opt = options or GraspOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    n = opt.ik_seeds if n_seeds is None else int(n_seeds)
    data = robot.model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)), q_hand)
    best: tuple[float, np.ndarray, float, float] | None = None
    for seed in _seeds(robot, q_seed_arm, n, rng):
        qa, pe, re, conv = _clik(robot, data, q, target, seed, opt)
        if conv:
            return qa, pe, re, True
        if best is None or pe + 0.1 * re < best[0]:
            best = (pe + 0.1 * re, qa, pe, re)
    assert best is not None
    return best[1], best[2], best[3], False


# ---------------------------------------------------------------------------------------- pre-grasp
def reach_in(robot: RobotModel, q_arm: np.ndarray, distance: float,
             options: GraspOptions | None = None, step: float = 0.005) -> np.ndarray:
    """Arm waypoints (N, 6) moving the palm ``distance`` [m] straight along its normal (towards
    the object) from ``q_arm`` (not included), by IK continuation: each waypoint's IK starts from
    the previous one and is unwrapped next to it, so the motion is continuous. Empty if
    ``distance`` is 0. The guarded final approach before the fingers close."""
    if distance <= 0:
        return np.zeros((0, len(robot.arm_idx_q)))
    start = robot.frame_placement(robot.full_q(q_arm), robot.palm_frame)
    normal = start.rotation[:, 2]
    n = max(1, int(math.ceil(distance / step)))
    out, q = [], np.asarray(q_arm, dtype=float)
    for s in np.linspace(0.0, distance, n + 1)[1:]:
        target = pin.SE3(start.rotation, start.translation + s * normal)
        qi, _, _, _ = solve_ik(robot, target, q, options, n_seeds=1)
        q = q + (qi - q + np.pi) % (2 * np.pi) - np.pi
        out.append(q)
    return np.array(out)


def _limit_penalty(q_arm: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float) -> float:
    """sum over joints of (max(0, margin - distance to the nearer limit) / margin)^2."""
    if margin <= 0:
        return 0.0
    d = np.minimum(q_arm - lo, hi - q_arm)
    return float(np.sum((np.maximum(0.0, margin - d) / margin) ** 2))


def _candidate_variants(nominal: float, step: float, n: int) -> list[tuple[float, bool]]:
    out: list[tuple[float, bool]] = []
    k = 0
    while len(out) < n:
        offsets = [0.0] if k == 0 else [k * step, -k * step]
        for off in offsets:
            for flip in (False, True):
                if len(out) < n:
                    out.append((nominal + off, flip))
        k += 1
    return out


def find_pregrasp(robot: RobotModel, scene: Scene, checker: CollisionChecker,
                  options: GraspOptions, rng: np.random.Generator,
                  q_start_arm: np.ndarray | None = None) -> list[GraspCandidate]:
    """Collision-free pre-grasp configurations for a side grasp of the object, best first.

    Variants: ``options.candidates`` (approach yaw, flip) pairs around the nominal yaw (the
    option, or base -> object); for each, :func:`pregrasp_pose` then :func:`solve_ik` (start +
    random seeds). Kept: converged and ``checker.is_valid`` on the full q with the open hand
    (the object is in the checker, so the open hand must not touch it). Ranked by
    ``||q - q_start|| + limit_weight * limit_penalty``.

    Raises:
        ConfigError("scene.object", ...) if no variant gives a collision-free pre-grasp.
    """
    q_start_arm = (robot.q_start[robot.arm_idx_q] if q_start_arm is None
                   else np.asarray(q_start_arm, float))
    obj = scene.object_shape
    nominal = (options.approach_yaw if options.approach_yaw is not None
               else nominal_approach_yaw(robot, scene.object_pose.translation))
    out: list[GraspCandidate] = []
    best_err = math.inf
    for yaw, flip in _candidate_variants(nominal, options.yaw_step, options.candidates):
        target = pregrasp_pose(scene.object_pose, obj, yaw, options.standoff, flip)
        sols = ik_solutions(robot, target, q_start_arm, options, rng)
        if not sols:
            _, pe, _, _ = solve_ik(robot, target, q_start_arm, options, rng, n_seeds=1)
            best_err = min(best_err, pe)
            continue
        best_err = 0.0
        best: GraspCandidate | None = None
        for qa, pe, re in sols:          # the best collision-free IK branch of this variant
            if not checker.is_valid(robot.full_q(qa)):
                continue
            jd = float(np.linalg.norm(qa - q_start_arm))
            score = jd + options.limit_weight * _limit_penalty(qa, robot.arm_lower, robot.arm_upper,
                                                               options.limit_margin)
            if best is None or score < best.score:
                best = GraspCandidate(qa, target, float(yaw), bool(flip), pe, re, True, jd, score)
        if best is not None:
            out.append(best)
    if not out:
        p = np.round(np.asarray(scene.object_pose.translation), 3).tolist()
        raise ConfigError("scene.object", f"no collision-free pre-grasp found for the object at "
                          f"{p} ({options.candidates} approach variants; best IK position error "
                          f"{best_err:.3f} m): object out of reach")
    out.sort(key=lambda c: c.score)
    return out


# ---------------------------------------------------------------------------------------- closing
class _FingerGeometry:
    """Coal distances from the hand's collision capsules to one object (cylinder)."""

    def __init__(self, robot: RobotModel, object_pose: pin.SE3, cylinder: Cylinder) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.gm = robot.collision_model
        self.gd = pin.GeometryData(self.gm)
        self.obj = cylinder.to_coal() if hasattr(cylinder, "to_coal") else coal.Cylinder(
            float(cylinder.radius), float(cylinder.height))
        self.obj_tf = coal.Transform3s(np.ascontiguousarray(object_pose.rotation),
                                       np.ascontiguousarray(object_pose.translation))
        self.req = coal.DistanceRequest()
        self.req.enable_signed_distance = True
        hand = set(robot.hand_links)
        self.hand_geoms = [i for i, l in enumerate(robot.geometry_link) if l in hand]
        self.pairs = [(int(cp.first), int(cp.second)) for cp in self.gm.collisionPairs]

    def update(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gd)

    def object_distance(self, g: int) -> float:
        M = self.gd.oMg[g]
        tf = coal.Transform3s(np.ascontiguousarray(M.rotation), np.ascontiguousarray(M.translation))
        res = coal.DistanceResult()
        return float(coal.distance(self.gm.geometryObjects[g].geometry, tf, self.obj, self.obj_tf,
                                   self.req, res))

    def pair_distance(self, a: int, b: int) -> float:
        Ma, Mb = self.gd.oMg[a], self.gd.oMg[b]
        res = coal.DistanceResult()
        return float(coal.distance(
            self.gm.geometryObjects[a].geometry,
            coal.Transform3s(np.ascontiguousarray(Ma.rotation), np.ascontiguousarray(Ma.translation)),
            self.gm.geometryObjects[b].geometry,
            coal.Transform3s(np.ascontiguousarray(Mb.rotation), np.ascontiguousarray(Mb.translation)),
            self.req, res))


def _finger_groups(robot: RobotModel) -> list[tuple[str, list[int], list[int], int]]:
    """Per finger: (name, q indices of its joints proximal -> distal, geometry indices, tip
    sensor index). A finger is a serial chain of hand joints starting at a hand joint whose parent
    is not a hand joint (the five-finger hand's ``<finger>_joint<k>``, the Allegro's four chains,
    each jaw of a parallel gripper). Its name is the ``<finger>`` of ``<finger>_joint<k>`` when
    the chain's joints share it, else the chain's first joint's name; its tip sensor is the one
    called ``<name>_tip``, else the sensor attached to the chain's distal joint (-1: none)."""
    model = robot.model
    hand_ids = [int(model.getJointId(jn)) for jn in robot.hand_joint_names]
    hand_set = set(hand_ids)
    chains: dict[int, list[int]] = {}
    for j in hand_ids:
        root = j
        while int(model.parents[root]) in hand_set:
            root = int(model.parents[root])
        chains.setdefault(root, []).append(j)
    out: list[tuple[str, list[int], list[int], int]] = []
    chains_first: list[int] = []
    for root, jids in chains.items():
        jids.sort()  # a serial finger: ids increase from the palm outwards
        names = [str(model.names[j]) for j in jids]
        prefixes = {n.split("_joint")[0] for n in names if "_joint" in n}
        f = prefixes.pop() if len(prefixes) == 1 and all("_joint" in n for n in names) else names[0]
        if any(f == o[0] for o in out):   # two chains with one prefix (a gripper's jaws)
            f = names[0]
            out[-1] = (str(model.names[chains_first[-1]]),) + out[-1][1:] if out[-1][0] != str(model.names[chains_first[-1]]) else out[-1]
        chains_first.append(jids[0])
        qidx = [int(model.joints[j].idx_q) for j in jids]
        geoms = [i for i, g in enumerate(robot.collision_model.geometryObjects)
                 if int(g.parentJoint) in jids]
        tip = [k for k, s in enumerate(robot.sensors) if s.name == f"{f}_tip"]
        if not tip:
            tip = [k for k, s in enumerate(robot.sensors)
                   if int(model.frames[s.frame_id].parentJoint) == jids[-1]]
        out.append((f, qidx, geoms, tip[0] if tip else -1))
    return out


def _has_opposition_joint(robot: RobotModel, qidx: list[int]) -> bool:
    """True if the finger's first joint turns about an axis not parallel to its second joint's
    (an opposition joint, the thumb's CMC) rather than flexing in the finger's plane."""
    if len(qidx) < 2:
        return False
    model = robot.model
    data = model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)))
    pin.computeJointJacobians(model, data, q)
    axes = []
    for iq in qidx[:2]:
        j = next(k for k in range(1, model.njoints) if int(model.joints[k].idx_q) == iq)
        w = pin.getJointJacobian(model, data, j, pin.WORLD)[3:, int(model.joints[j].idx_v)]
        axes.append(w / np.linalg.norm(w))
    return float(np.linalg.norm(np.cross(axes[0], axes[1]))) > 0.1


def close_fingers(robot: RobotModel, scene_object_pose: pin.SE3, cylinder: Cylinder,
                  q_arm: np.ndarray, options: GraspOptions | None = None,
                  q_hand_closed: np.ndarray | None = None) -> FingerClosure:
    """Close every finger on the cylinder at ``scene_object_pose`` (arm fixed at ``q_arm``).

    Algorithm, per finger (thumb and fingers in the hand's joint order; fingers already closed
    stay where they stopped and block the later ones through the hand's self-collision pairs):

    1. Active joints = all of the finger's joints. Move them along the synergy
       ``q = q_from + s (q_closed - q_from)``, ``s in [0, 1]`` (``q_closed``: the upper joint
       limits, i.e. fully flexed, unless ``q_hand_closed`` is given). A finger whose first joint
       is an *opposition* joint (its axis not parallel to the second joint's: the thumb's CMC)
       first moves that joint alone, swinging the extended thumb across the palm until it
       touches (or reaches its limit), then continues with its flexion joints as in 3.
    2. Let ``d(s)`` = min of the coal signed distances of the finger's capsules to the object, of
       the closed-form distance of its tip sensor sphere to the object, and of the coal distances
       to the other hand geometry it may collide with. A coarse scan (``close_steps`` steps)
       finds the first step with ``d <= 0``; bisection on that bracket then finds the last
       ``s`` with ``0 <= d(s) < contact_tolerance`` (no penetration by construction).
    3. If the link that stopped the finger is its distal link (or the tip sensor), the tip
       touches: done. Otherwise lock the joints up to and including that link's joint and
       repeat 1-2 with the joints distal to it only (the "second 1-D search"), so the finger
       wraps until its tip touches or its joints reach their limits.
    4. If the distal link touches with its side but the tip sensor is still farther than
       ``contact_tolerance``, flex the distal joint alone once more, with link distances offset by
       ``0.9 * max_penetration``, until the tip touches (links then sink < 1 mm).

    Returns a :class:`FingerClosure`; ``max_penetration`` is checked with coal over every hand
    capsule (and the palm): 0 after steps 1-3, < 0.9 ``max_penetration`` after step 4 (unless
    the pre-grasp itself already penetrates).
    """
    opt = options or GraspOptions()
    geo = _FingerGeometry(robot, scene_object_pose, cylinder)
    q = robot.full_q(np.asarray(q_arm, float))
    if q_hand_closed is None:           # the description's closed posture (default: upper limits)
        q_hand_closed = getattr(robot, "q_hand_closed", None)
    q_closed = (np.array(robot.upper) if q_hand_closed is None
                else robot.full_q(np.asarray(q_arm, float), q_hand_closed))
    rot = np.asarray(scene_object_pose.rotation)[None]
    tr = np.asarray(scene_object_pose.translation)[None]
    radii = robot.sensor_radii
    groups = _finger_groups(robot)
    pair_map: dict[int, list[int]] = {}
    for a, b in geo.pairs:
        pair_map.setdefault(a, []).append(b)
        pair_map.setdefault(b, []).append(a)
    hand_set = set(geo.hand_geoms)
    sensor_fids = [s.frame_id for s in robot.sensors]

    def tip_distance(k: int) -> float:
        if k < 0:
            return math.inf
        pos = geo.data.oMf[sensor_fids[k]].translation
        return float(sensor_object_distances(pos[None, None], radii[k:k + 1], rot, tr, cylinder)[0, 0, 0])

    fingers, contact, link_contact, contact_link, tips, searches = [], [], [], [], [], []
    for f, qidx, geoms, tip in groups:
        qidx_a = np.array(qidx)
        # geometry -> position of its joint in the finger chain
        chain_pos = {g: qidx.index(int(robot.model.joints[int(geo.gm.geometryObjects[g].parentJoint)].idx_q))
                     for g in geoms}
        others = {g: [o for o in pair_map.get(g, []) if o in hand_set and o not in geoms] for g in geoms}
        distal = max(chain_pos.values()) if chain_pos else len(qidx) - 1
        oppose_first = _has_opposition_joint(robot, qidx)

        def evaluate(qq: np.ndarray, first: int = 0, allow: float = 0.0) -> tuple[float, int, bool, str]:
            """(min distance, chain position of the closest link, closest is the object?, what)
            over the links moved by the joints at chain positions >= ``first``; link-object
            distances are offset by the penetration allowance ``allow`` (tip sensor: none)."""
            q_full = q.copy()
            q_full[qidx_a] = qq
            geo.update(q_full)
            pin.updateFramePlacements(geo.model, geo.data)
            best, pos, on_obj, what = math.inf, -1, True, ""
            for g in geoms:
                if chain_pos[g] < first:          # locked link: it does not move any more
                    continue
                d = geo.object_distance(g) + allow
                if d < best:
                    best, pos, on_obj, what = d, chain_pos[g], True, robot.geometry_link[g]
                for o in others[g]:
                    d = geo.pair_distance(g, o)
                    if d < best:
                        best, pos, on_obj, what = d, chain_pos[g], False, robot.geometry_link[o]
            dt = tip_distance(tip)
            if dt < best:
                best, pos, on_obj, what = dt, distal, True, robot.sensors[tip].name
            return best, pos, on_obj, what

        start = 0
        touched_link = ""
        any_contact = False
        n_search = 0
        allow = 0.0
        while start < len(qidx):
            stop = start + 1 if oppose_first else len(qidx)
            active = qidx_a[start:stop]
            q_from = q[qidx_a].copy()
            target = q_from.copy()
            target[start:stop] = q_closed[active]
            if np.allclose(target, q_from):
                if oppose_first:                  # opposition joint already closed: flex
                    oppose_first, start = False, start + 1
                    continue
                break

            n_search += 1

            def at(s: float) -> np.ndarray:
                return q_from + s * (target - q_from)

            s_lo, hit = 0.0, None
            d0 = evaluate(at(0.0), start, allow)[0]
            if d0 <= 0:
                hit = 0.0
            else:
                for i in range(1, opt.close_steps + 1):
                    s = i / opt.close_steps
                    d = evaluate(at(s), start, allow)[0]
                    if d <= 0:
                        hit = s
                        break
                    s_lo = s
            if hit is None:                       # reached the closed posture without contact
                q[qidx_a] = at(1.0)
                if oppose_first:                  # opposed without contact: now flex
                    oppose_first, start = False, start + 1
                    continue
                break
            oppose_first = False
            s_hi = hit
            if s_hi > 0:
                for _ in range(60):
                    d_lo = evaluate(at(s_lo), start, allow)[0]
                    if d_lo < opt.contact_tolerance:
                        break
                    mid = 0.5 * (s_lo + s_hi)
                    d = evaluate(at(mid), start, allow)[0]
                    if d <= 0:
                        s_hi = mid
                    else:
                        s_lo = mid
            q[qidx_a] = at(s_lo)
            _, pos, on_obj, what = evaluate(at(s_lo), start, allow)
            any_contact = any_contact or on_obj
            touched_link = what if on_obj else f"blocked by {what}"
            if pos >= distal:
                # The distal link touches with its side but the tip sensor does not: keep
                # flexing the distal joint alone, letting links sink up to 90 % of
                # max_penetration, until the tip touches (third 1-D search, once).
                q_full = q.copy()
                geo.update(q_full)
                pin.updateFramePlacements(geo.model, geo.data)
                if (on_obj and allow == 0.0 and opt.max_penetration > 0
                        and tip_distance(tip) >= opt.contact_tolerance):
                    allow = 0.9 * opt.max_penetration
                    start = distal
                    continue
                break
            start = max(start, pos) + 1          # strictly increasing: terminates
        q_full = q.copy()
        geo.update(q_full)
        pin.updateFramePlacements(geo.model, geo.data)
        dt = tip_distance(tip)
        fingers.append(f)
        tips.append(dt)
        contact.append(bool(dt < opt.contact_tolerance + 1e-9))
        link_contact.append(bool(any_contact))
        contact_link.append(touched_link)
        searches.append(n_search)

    geo.update(q)
    pen = 0.0
    for g in geo.hand_geoms:
        pen = max(pen, -geo.object_distance(g))
    return FingerClosure(q.copy(), tuple(fingers), tuple(contact), tuple(link_contact),
                         tuple(contact_link), np.array(tips), float(max(0.0, pen)),
                         tuple(searches))
