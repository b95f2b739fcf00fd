"""The pre-grasp goal by inverse kinematics (and the straight reach-in before the fingers close).

The paper's goal state is "a pre-shaped side grasp" of the cylinder at its most likely pose p^1,
reached with the hand open; "an inverse kinematic planner at the end of the reach-and-grasp
trajectory" then closes the fingers (Sec. I). This package provides both halves (``grasp/ik.py``, ``grasp/closing.py``):

* :func:`pregrasp_pose` -- the ``palm_center`` target of a side grasp (geometry below), or of a
  top grasp (:func:`top_pregrasp_pose`, ``grasp.approach: top``);
* :func:`solve_ik` -- damped least-squares closed-loop IK (CLIK) of the 6 arm joints to that target;
* :func:`find_pregrasp` -- candidate approach yaws x finger directions, IK, collision filtering
  with the open hand, ranking by joint distance from the start plus a joint-limit margin term
  (and, given the grasp criterion, the first candidate whose closed grasp holds first);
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

import dataclasses
import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..model.collision import CollisionChecker
from ..errors import ConfigError
from ..model.robot import RobotModel
from ..model.scene import Cylinder, Scene, coal_transform
from ..model.shapes import grasp_axis, grasp_centre, narrowest_horizontal, support, top_height
from .ik import ik_solutions, nearest_equivalent, solve_ik
from .options import GraspOptions
from .closing import close_fingers
from .quality import GraspCriterion, judge_robot_grasp

__all__ = ["GraspCandidate", "pregrasp_pose", "top_pregrasp_pose", "top_closing_yaw", "nominal_approach_yaw",
           "reach_in", "find_pregrasp"]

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
    grasp_ok: bool | None = None  # the closed grasp's verdict (find_pregrasp's criterion); None: not closed




# ---------------------------------------------------------------------------------------- poses
def nominal_approach_yaw(robot: RobotModel, object_position: np.ndarray) -> float:
    """Yaw [rad] of the horizontal direction from the robot base (first arm joint) to the object."""
    base = robot.model.jointPlacements[int(robot.model.getJointId(robot.arm_joint_names[0]))]
    d = np.asarray(object_position, float)[:2] - base.translation[:2]
    if np.linalg.norm(d) < 1e-9:
        return 0.0
    return float(math.atan2(d[1], d[0]))


def pregrasp_pose(scene_object_pose: pin.SE3, cylinder: Cylinder, approach_yaw: float,
                  standoff: float, flip: bool = False, approach: str = "side") -> pin.SE3:
    """The ``palm_center`` target of a side grasp of ``cylinder`` (any object shape) at
    ``scene_object_pose``, or with ``approach="top"`` of a top grasp (:func:`top_pregrasp_pose`).

    Any shape other than a cylinder: the palm centre is on the horizontal line through the
    object's centroid (:func:`~ompl_infograsp.model.shapes.grasp_centre`) along the approach, at the
    point where coal's distance to the object's real surface first drops to ``standoff`` coming
    in from outside; orientation as for the cylinder, about the shape's grasp axis
    (:func:`~ompl_infograsp.model.shapes.grasp_axis`: a capsule's own axis; the world vertical for a
    box, a sphere or a mesh, however its frame is rotated).

    The palm normal (z) points at the cylinder axis along the approach direction (world yaw
    ``approach_yaw``, made perpendicular to the cylinder axis); the palm centre is at the
    cylinder's mid-height (its local origin), ``radius + standoff`` from the axis; the palm's y
    is along the cylinder axis (``-axis``, or ``+axis`` with ``flip``), so the fingers (x = y x z)
    are perpendicular to both the approach and the axis and close around the axis. ``flip``
    rotates the hand by pi about the palm normal (fingers the other way round the cylinder, the
    thumb at the other end).
    """
    if approach == "top":
        return top_pregrasp_pose(scene_object_pose, cylinder, approach_yaw, standoff, flip)
    R_obj = np.asarray(scene_object_pose.rotation)
    c = np.asarray(scene_object_pose.translation, float)
    axis = grasp_axis(cylinder, R_obj)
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


def top_pregrasp_pose(scene_object_pose: pin.SE3, shape: object, closing_yaw: float,
                      standoff: float, flip: bool = False) -> pin.SE3:
    """The ``palm_center`` target of a top grasp: the palm normal (z) points straight down (world
    -z), the palm centre is on the vertical line through the object's centroid
    (:func:`~ompl_infograsp.model.shapes.grasp_centre`; any shape, any object pose) where coal's
    distance to the real surface first drops to ``standoff`` coming down from above, but at
    least ``standoff`` above the object's highest point
    (:func:`~ompl_infograsp.model.shapes.top_height`: the open palm clears a rim or a flange off
    the centroid's vertical, and a mug's centroid, in its cavity, is never that close), and the
    palm's x (along the fingers, the direction they close across; a gripper's jaw axis) is the
    horizontal direction of world yaw ``closing_yaw``. ``flip`` turns the hand by pi about the
    normal. The grasp then spans the object along x: :func:`top_closing_yaw` picks its narrowest
    horizontal width."""
    R_obj = np.asarray(scene_object_pose.rotation)
    c = np.asarray(scene_object_pose.translation, float)
    z = np.array([0.0, 0.0, -1.0])
    x = np.array([math.cos(closing_yaw), math.sin(closing_yaw), 0.0])
    if flip:
        x = -x
    y = np.cross(z, x)
    centre = c + R_obj @ grasp_centre(shape)
    rise = max(_standoff_offset(shape, scene_object_pose, centre, z, float(standoff)),
               top_height(shape, R_obj, c) + float(standoff) - float(centre[2]))
    return pin.SE3(np.column_stack([x, y, z]), centre - z * rise)


def top_closing_yaw(robot: RobotModel, scene_object_pose: pin.SE3, shape: object) -> float:
    """World yaw [rad] of a top grasp's closing direction: across the object's narrowest
    horizontal width at its pose (:func:`~ompl_infograsp.model.shapes.narrowest_horizontal`: a
    box's or a mug's short side, across a bottle lying down), the sign facing away from the
    robot base. A shape as wide every way (a sphere, an upright cylinder, within 1 mm) closes
    along the base -> object direction."""
    base_yaw = nominal_approach_yaw(robot, scene_object_pose.translation)
    R, t = np.asarray(scene_object_pose.rotation), np.asarray(scene_object_pose.translation)
    d, narrow = narrowest_horizontal(shape, R, t)
    b = np.array([math.cos(base_yaw), math.sin(base_yaw), 0.0])
    wide = support(shape, R, t, b) + support(shape, R, t, -b)
    if wide - narrow < 1e-3:
        return base_yaw
    yaw = math.atan2(d[1], d[0])
    if math.cos(yaw - base_yaw) < 0.0:
        yaw += math.pi
    return float(math.atan2(math.sin(yaw), math.cos(yaw)))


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
    tf = coal_transform(pose)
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
                  q_start_arm: np.ndarray | None = None,
                  criterion: GraspCriterion | None = None) -> list[GraspCandidate]:
    """Collision-free pre-grasp configurations for a side (or, ``options.approach`` "top", a top)
    grasp of the object, best first.

    Variants: ``options.candidates`` (approach yaw, flip) pairs around the nominal yaw (the
    option; else base -> object for a side grasp, :func:`top_closing_yaw` for a top grasp); for
    each, :func:`pregrasp_pose` then :func:`solve_ik` (start + random seeds). Kept: converged and ``checker.is_valid`` on the full q with the open hand
    (the object is in the checker, so the open hand must not touch it). The IK's angles are in
    [-pi, pi] where the limits allow (the range the roadmap samples); on a joint whose start lies
    outside it (a +-2 pi joint a turn off), the goal's angle is the equivalent nearest the start
    (:func:`ik.nearest_equivalent`), so that the path need not unwind the turn.
    Ranked by ``||q - q_start|| + limit_weight * limit_penalty``.

    ``criterion`` (the run's ``grasp_quality``): the candidates are also closed, in ranking order,
    until one's grasp holds (:func:`reach_in` to ``grasp_standoff``, :func:`close_fingers` on the
    scene's object, :func:`~ompl_infograsp.grasp.quality.judge_robot_grasp`); that one moves to
    the front, the order of the others is kept (``grasp_ok`` records the verdicts; None: not
    closed). No candidate holding keeps the ranking. Without it, nothing is closed.

    Raises:
        ConfigError("scene.object", ...) if no variant gives a collision-free pre-grasp.
    """
    q_start_arm = (robot.q_start[robot.arm_idx_q] if q_start_arm is None
                   else np.asarray(q_start_arm, float))
    obj = scene.object_shape
    if options.approach_yaw is not None:
        nominal = options.approach_yaw
    elif options.approach == "top":
        nominal = top_closing_yaw(robot, scene.object_pose, obj)
    else:
        nominal = nominal_approach_yaw(robot, scene.object_pose.translation)
    out: list[GraspCandidate] = []
    best_err = math.inf
    rejected: list[tuple[float, bool, list[np.ndarray]]] = []   # variants whose every IK branch collides
    for yaw, flip in _candidate_variants(nominal, options.yaw_step, options.candidates):
        target = pregrasp_pose(scene.object_pose, obj, yaw, options.standoff, flip, options.approach)
        sols = ik_solutions(robot, target, q_start_arm, options, rng)
        beyond_pi = np.abs(q_start_arm) > math.pi     # a start a turn off: follow it (docstring)
        if not sols:
            _, pe, _, _ = solve_ik(robot, target, q_start_arm, options, rng, n_seeds=1)
            best_err = min(best_err, pe)
            continue
        best_err = 0.0
        best: GraspCandidate | None = None
        for qa, pe, re in sols:          # the best collision-free IK branch of this variant
            qa = np.where(beyond_pi, nearest_equivalent(qa, q_start_arm, robot.arm_lower, robot.arm_upper), qa)
            if not checker.is_valid(robot.full_q(qa)):
                continue
            jd = float(np.linalg.norm(qa - q_start_arm))
            score = jd + options.limit_weight * _limit_penalty(qa, robot.arm_lower, robot.arm_upper,
                                                               options.limit_margin)
            if best is None or score < best.score:
                best = GraspCandidate(qa, target, float(yaw), bool(flip), pe, re, True, jd, score)
        if best is not None:
            out.append(best)
        else:
            rejected.append((float(yaw), bool(flip), [np.asarray(s[0], float) for s in sols]))
    if not out:
        p = (np.round(np.asarray(scene.object_pose.translation), 3) + 0.0).tolist()   # + 0.0: no -0.0
        why = (_collision_summary(robot, checker, rejected, options) if best_err == 0.0 else
               f"best IK position error {best_err:.3f} m: object out of reach")
        raise ConfigError("scene.object", f"no collision-free pre-grasp found for the object at "
                          f"{p} ({options.candidates} {options.approach} approach variants; {why})"
                          f"{_offset_hint(scene)}")
    out.sort(key=lambda c: c.score)
    if criterion is not None:
        out = _grasping_first(robot, scene, options, criterion, out)
    return out


def _collision_summary(robot: RobotModel, checker: CollisionChecker,
                       rejected: list[tuple[float, bool, list[np.ndarray]]], options: GraspOptions) -> str:
    """Why every IK solution of every variant was refused: per variant, the pair of bodies that
    collides in most of its IK solutions (``CollisionChecker.colliding_bodies``), and what to try.
    The hint to grasp from the top where the hand itself meets the table or the object; where an
    arm link is in the way (or the hand with the arm), the arm cannot take that approach; where
    the robot meets itself (the UR3 + Allegro's forearm and wrist 2), its reach or its fitted
    primitives."""
    from collections import Counter
    hand, scene_bodies = set(robot.hand_links), {"table", "object"}
    parts, hand_on_scene, other, itself = [], False, False, False
    for yaw, flip, qs in rejected:
        count: Counter = Counter()
        for qa in qs:
            count.update(checker.colliding_bodies(robot.full_q(qa)))
        if not count:
            continue
        (a, b), n = count.most_common(1)[0]
        on_scene = (a in scene_bodies and b in hand) or (b in scene_bodies and a in hand)
        hand_on_scene, other = hand_on_scene or on_scene, other or not on_scene
        itself = itself or (a not in scene_bodies and b not in scene_bodies and a != "joint limits")
        what = "outside the joint limits" if a == "joint limits" else f"{a} with {b}"
        parts.append(f"yaw {yaw:.2f}{' flipped' if flip else ''}: {what} in {n} of {len(qs)}")
    hints = []
    if hand_on_scene and options.approach == "side":
        hints.append("a low or wide object may need grasp.approach: top")
    if itself:
        hints.append("the robot with itself: the object may be too near the base or too low for this arm, "
                     "or the fitted collision primitives too coarse there (robot init --mesh-links)")
    if other or not hints:
        hints.append("another grasp.approach_yaw" + (" (null: the default)" if options.approach_yaw is not None else "")
                     + ", more grasp.candidates, or the object elsewhere may be within reach")
    return f"every IK solution collides ({'; '.join(parts + hints)})"


def _offset_hint(scene: Scene) -> str:
    """For a mesh far from its own frame's origin (further than its size: a CAD file's origin
    off at the assembly's), where the grasp really aims and how ``scene.object.origin`` fixes it."""
    shape = scene.object_shape
    if getattr(shape, "kind", None) != "mesh":
        return ""
    c = np.asarray(grasp_centre(shape), float)
    lo, hi = shape.aabb
    if float(np.linalg.norm(c)) <= max(0.05, float(np.max(hi - lo))):
        return ""
    world = (np.round(scene.object_pose.act(c), 3) + 0.0).tolist()             # + 0.0: no -0.0
    fix = (np.round(np.asarray(shape.origin_xyz) - c, 3) + 0.0).tolist()
    return (f"; the mesh's centroid is {np.linalg.norm(c):.2f} m from its frame's origin, at {world} in "
            f"the world: scene.object.origin places the file's frame (origin: {{xyz: {fix}}} centres it)")


def _grasping_first(robot: RobotModel, scene: Scene, options: GraspOptions,
                    criterion: GraspCriterion, ranked: list[GraspCandidate]) -> list[GraspCandidate]:
    """``ranked`` with its first candidate whose closed grasp holds moved to the front
    (:func:`find_pregrasp`'s ``criterion``)."""
    R = scene.object_pose.rotation
    t = scene.object_pose.translation
    for i, c in enumerate(ranked):
        approach = reach_in(robot, c.q_arm, options.reach_in_distance, options)
        q_close = approach[-1] if len(approach) else c.q_arm
        closure = close_fingers(robot, scene.object_pose, scene.object_shape, q_close, options)
        ok = bool(judge_robot_grasp(robot, robot.sensor_positions(closure.q), R, t,
                                    scene.object_shape, criterion).success)
        ranked[i] = dataclasses.replace(c, grasp_ok=ok)
        if ok:
            return [ranked[i]] + ranked[:i] + ranked[i + 1:]
    return ranked
