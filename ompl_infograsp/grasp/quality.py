"""A geometric (kinematic) grasp criterion, judged on the TRUE object pose.

The paper (Sec. I, III) plans a reach to a "pre-shaped side grasp" of a cylinder at the most
likely pose ``p^1`` and closes the fingers by inverse kinematics at the end; whether the grasp
succeeds depends on where the object *really* is. This module is the success test of a trial:
after the fingers are closed, the tactile sensor spheres are checked against the true cylinder.

Criterion (all thresholds are :class:`GraspCriterion` options):

1. **Contacts.** A sensor *touches* the cylinder if its signed distance ``d`` (sensor-sphere
   surface to cylinder surface, :func:`~ompl_infograsp.geometry.distances.sensor_object_distances`) is
   ``<= contact_tol`` (default 5 mm: the tolerance of a kinematic closing, about half a
   fingertip radius). A touch is a *lateral* contact if the sensor centre lies within the
   cylinder's height, ``|z_local| <= height/2 - cap_margin``; otherwise it is on an end cap or
   the rim, which a side grasp must not rely on (a cap contact gives no squeezing force about
   the axis, a rim contact is unstable).
2. **Thumb + fingers.** The thumb tip and at least ``min_fingers`` (default 2) other fingertips
   have lateral contacts.
3. **No deep penetration.** No sensor (fingertips, palm, phalanges: every sensor passed in) is
   deeper than ``penetration_tol`` inside the cylinder. This is a *kinematic* check: there is no
   contact dynamics, the object never moves. A small penetration stands for what a kinematic
   closing cannot resolve -- the IK closing tolerance and the compression of a soft fingertip
   pad -- and is allowed up to the same band as the contact test (default 5 mm = ``contact_tol``,
   so a sensor counted as touching at ``d = -contact_tol`` is not also rejected). Deeper
   than that, a real hand would have pushed or tipped the object before reaching this posture,
   so the kinematic verdict would be meaningless: the grasp fails.
Any other shape (box, capsule, mesh): the same criterion with the contact geometry from coal:
the nearest surface point of each sensor and the outward normal there
(:func:`ompl_infograsp.model.shapes.nearest_surface`); a touch is *lateral* if that normal is at least
60 deg from the object's vertical axis (a side face; a top or bottom face or a rim is not), and
opposition (4.) compares the normals' horizontal directions instead of the radial ones.

4. **Opposition.** Seen along the cylinder axis, the thumb contact and the mean direction of
   the finger contacts are on opposite sides: the angle about the axis between the thumb's
   radial direction and the (normalised) mean of the fingers' radial unit vectors is
   ``>= min_opposition`` (default 120 deg; 180 deg is perfect opposition). On a circle, the
   chord between two contacts ``theta`` apart makes ``(180 deg - theta) / 2`` with each inward
   normal: at 120 deg that is 30 deg, inside the friction cone for ``mu >= tan 30 deg ~ 0.58``
   (skin on a rigid object), so the thumb can squeeze against the fingers without slipping.
   If the finger directions cancel (no mean direction) opposition is undefined and the test
   fails.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.distances import sensor_object_distances
from .. import validate
from ..errors import ConfigError

__all__ = ["GraspCriterion", "GraspVerdict", "judge_grasp"]


@dataclass(frozen=True)
class GraspCriterion:
    """Thresholds of the grasp criterion (config section ``grasp_quality``); see the module doc.

    Attributes:
        contact_tol: [m] >= 0, a sensor with signed distance ``<= contact_tol`` touches.
        penetration_tol: [m] >= 0, deepest allowed penetration of any sensor.
        min_fingers: int >= 1, fingertips other than the thumb that must touch laterally.
        min_opposition: [rad] in [0, pi], smallest thumb-vs-fingers angle about the axis.
        cap_margin: [m] >= 0, a lateral contact's centre must be this far inside the height
            band ``|z| <= height/2`` (0: anywhere on the lateral surface).
        thumb_sensor: name of the thumb-tip sensor.
        finger_sensors: names of the other fingertip sensors; None: every sensor whose name
            ends with ``"_tip"`` except the thumb.
    """

    contact_tol: float = 0.005
    penetration_tol: float = 0.005
    min_fingers: int = 2
    min_opposition: float = math.radians(120.0)
    cap_margin: float = 0.0
    thumb_sensor: str = "thumb_tip"
    finger_sensors: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        num = validate.number
        object.__setattr__(self, "contact_tol", num("grasp_quality.contact_tol", self.contact_tol, lo=0.0))
        object.__setattr__(self, "penetration_tol",
                           num("grasp_quality.penetration_tol", self.penetration_tol, lo=0.0))
        object.__setattr__(self, "min_fingers",
                           validate.integer("grasp_quality.min_fingers", self.min_fingers, lo=1))
        object.__setattr__(self, "min_opposition",
                           num("grasp_quality.min_opposition", self.min_opposition, lo=0.0, hi=math.pi))
        object.__setattr__(self, "cap_margin", num("grasp_quality.cap_margin", self.cap_margin, lo=0.0))
        validate.string("grasp_quality.thumb_sensor", self.thumb_sensor)
        if self.finger_sensors is not None:
            if not isinstance(self.finger_sensors, (list, tuple)) or not self.finger_sensors or \
                    not all(isinstance(n, str) and n for n in self.finger_sensors):
                raise ConfigError("grasp_quality.finger_sensors",
                                  f"must be a non-empty list of sensor names (null: every *_tip sensor "
                                  f"but the thumb's), got {self.finger_sensors!r}")
            names = tuple(self.finger_sensors)
            if self.thumb_sensor in names:
                raise ConfigError("grasp_quality.finger_sensors",
                                  f"must not contain the thumb sensor {self.thumb_sensor!r}")
            object.__setattr__(self, "finger_sensors", names)


@dataclass(frozen=True)
class GraspVerdict:
    """The grasp criterion's result.

    Attributes:
        success: every condition of the criterion holds.
        reason: ``"ok"`` or the failed conditions, ``"; "``-separated.
        touching: names of all sensors with ``d <= contact_tol`` (lateral or not).
        lateral_contacts: the touching sensors within the cylinder's height band.
        cap_contacts: the touching sensors outside it (end caps / rim).
        max_penetration: [m] >= 0, depth of the deepest sensor (0 if none penetrates).
        deepest_sensor: its name (None if none penetrates).
        opposition_angle: [rad] in [0, pi] between the thumb and the mean finger direction
            about the axis; NaN when undefined (thumb or fingers not in lateral contact, or the
            finger directions cancel).
    """

    success: bool
    reason: str
    touching: tuple[str, ...]
    lateral_contacts: tuple[str, ...]
    cap_contacts: tuple[str, ...]
    max_penetration: float
    deepest_sensor: str | None
    opposition_angle: float

    @classmethod
    def of(cls, failures: list[str], touching: tuple[str, ...], lateral: tuple[str, ...], cap: tuple[str, ...],
           max_penetration: float, deepest: str | None, angle: float) -> "GraspVerdict":
        """The verdict of a criterion that found ``failures`` (success when there are none)."""
        return cls(not failures, "ok" if not failures else "; ".join(failures), touching, lateral, cap,
                   max_penetration, deepest, angle)


def _sensor_inputs(sensor_positions: ArrayLike, sensor_names: Sequence[str], sensor_radii: ArrayLike,
                   true_rotation: ArrayLike, true_translation: ArrayLike
                   ) -> tuple[np.ndarray, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """A criterion's inputs as arrays, checked: positions (S, 3), S names and radii, the true pose."""
    pos = np.asarray(sensor_positions, dtype=float)
    names = tuple(str(n) for n in sensor_names)
    radii = np.asarray(sensor_radii, dtype=float)
    rot = np.asarray(true_rotation, dtype=float)
    tr = np.asarray(true_translation, dtype=float).reshape(-1)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"sensor_positions must have shape (S, 3), got {pos.shape}")
    s = pos.shape[0]
    if len(names) != s or radii.shape != (s,):
        raise ValueError(f"sensor_names and sensor_radii must have {s} entries, got "
                         f"{len(names)} and {radii.shape}")
    if rot.shape != (3, 3) or tr.shape != (3,):
        raise ValueError("true_rotation must be (3, 3) and true_translation (3,)")
    return pos, names, radii, rot, tr


def judge_grasp(sensor_positions: ArrayLike, sensor_names: Sequence[str],
                sensor_radii: ArrayLike, true_rotation: ArrayLike, true_translation: ArrayLike,
                cylinder: Any, options: GraspCriterion | None = None) -> GraspVerdict:
    """Judge a closed-hand posture against the TRUE cylinder pose (criterion: module doc).

    Args:
        sensor_positions: (S, 3) world sensor-sphere centres (``RobotModel.sensor_positions``).
        sensor_names: (S,) their names (``TactileSensor.name``).
        sensor_radii: (S,) sensor-sphere radii [m].
        true_rotation: (3, 3) world-from-object rotation of the true object.
        true_translation: (3,) true object position.
        cylinder: ``scene.Cylinder(radius, height)``, axis local z, centred.
        options: thresholds; default :class:`GraspCriterion`.

    Raises:
        ValueError: on inconsistent shapes or a cylinder-less shape.
        ConfigError: if the thumb or a configured finger sensor is not among ``sensor_names``.
    """
    opts = GraspCriterion() if options is None else options
    pos, names, radii, rot, tr = _sensor_inputs(sensor_positions, sensor_names, sensor_radii,
                                                true_rotation, true_translation)
    is_cylinder = getattr(cylinder, "kind", None) == "cylinder"
    if not is_cylinder and not hasattr(cylinder, "to_coal"):
        raise ValueError(f"judge_grasp needs an object shape (Cylinder, Box, Mesh, ...), got {cylinder!r}")

    thumb = opts.thumb_sensor
    if thumb not in names:
        raise ConfigError("grasp_quality.thumb_sensor",
                          f"no sensor named {thumb!r}; sensors: {list(names)}")
    if opts.finger_sensors is None:
        fingers = tuple(n for n in names if n.endswith("_tip") and n != thumb)
    else:
        missing = [n for n in opts.finger_sensors if n not in names]
        if missing:
            raise ConfigError("grasp_quality.finger_sensors",
                              f"no sensors named {missing}; sensors: {list(names)}")
        fingers = opts.finger_sensors

    d = sensor_object_distances(pos[None], radii, rot[None], tr[None], cylinder)[0, :, 0]
    local = (pos - tr) @ rot                      # R^T (p - t), row-wise
    touch = d <= opts.contact_tol
    if is_cylinder:
        half_h = 0.5 * float(cylinder.height)
        lateral_band = np.abs(local[:, 2]) <= half_h - opts.cap_margin
        radial_src = local[:, :2]
    else:
        # Any shape: contact points and outward normals from coal (shapes.nearest_surface);
        # "lateral" = the normal is at least 60 deg from the shape's grasp axis (shapes.grasp_axis:
        # a capsule's own axis, the world vertical for a box, a sphere or a mesh; a side face,
        # not a top/bottom face or a rim); opposition as below on the normals' components
        # normal to that axis -- for a cylinder's lateral surface these are the radial
        # directions, the same test.
        from ..model.shapes import grasp_axis, nearest_surface
        _, normals, _ = nearest_surface(cylinder, rot, tr, pos)
        axis = grasp_axis(cylinder, rot)         # a capsule's own axis; else the world vertical
        along = normals @ axis
        lateral_band = np.abs(along) <= 0.5
        radial_src = normals - along[:, None] * axis     # world, in the plane normal to the axis
    lateral = touch & lateral_band

    touching = tuple(n for n, t in zip(names, touch) if t)
    lateral_names = tuple(n for n, t in zip(names, lateral) if t)
    cap_names = tuple(n for n, t, b in zip(names, touch, lateral_band) if t and not b)
    i_deep = int(np.argmin(d))
    max_pen = float(max(0.0, -d[i_deep]))
    deepest = names[i_deep] if max_pen > 0.0 else None

    idx = {n: i for i, n in enumerate(names)}
    thumb_ok = bool(lateral[idx[thumb]])
    finger_contacts = [n for n in fingers if lateral[idx[n]]]

    radial = radial_src / np.maximum(np.linalg.norm(radial_src, axis=1), 1e-12)[:, None]
    angle = float("nan")
    if thumb_ok and finger_contacts:
        mean_f = radial[[idx[n] for n in finger_contacts]].mean(axis=0)
        norm_f = float(np.linalg.norm(mean_f))
        if norm_f > 1e-9:
            c = float(np.dot(radial[idx[thumb]], mean_f / norm_f))
            angle = float(np.arccos(np.clip(c, -1.0, 1.0)))

    failures: list[str] = []
    if max_pen > opts.penetration_tol:
        failures.append(f"penetration {max_pen * 1e3:.1f} mm by {deepest} > "
                        f"{opts.penetration_tol * 1e3:.1f} mm")
    if not thumb_ok:
        where = " (on the cap/rim)" if thumb in cap_names else ""
        failures.append(f"thumb {thumb} not in lateral contact{where}")
    if len(finger_contacts) < opts.min_fingers:
        on_cap = [n for n in fingers if n in cap_names]
        extra = f" ({', '.join(on_cap)} on the cap/rim)" if on_cap else ""
        failures.append(f"{len(finger_contacts)} finger(s) in lateral contact < "
                        f"{opts.min_fingers}{extra}")
    if thumb_ok and finger_contacts:
        if not angle >= opts.min_opposition:   # NaN fails too
            shown, limit = ("undefined", f"{math.degrees(opts.min_opposition):.0f} deg") \
                if math.isnan(angle) else _degrees_apart(angle, opts.min_opposition)
            failures.append(f"no opposition: thumb-fingers angle {shown} < {limit}")
    return GraspVerdict.of(failures, touching, lateral_names, cap_names, max_pen, deepest, angle)


def _degrees_apart(value: float, limit: float) -> tuple[str, str]:
    """``value`` and ``limit`` [rad] as "<x> deg", with as many decimals (0 to 3) as it takes to
    show them different: a squeeze line 30.4 deg off read "30 deg ... > 30 deg"."""
    a, b = math.degrees(value), math.degrees(limit)
    for digits in range(4):
        shown, bound = f"{a:.{digits}f}", f"{b:.{digits}f}"
        if shown != bound:
            break
    return f"{shown} deg", f"{bound} deg"


# ------------------------------------------------------------------------------ two-jaw gripper
# A parallel gripper has no thumb: its grasp is two pads squeezing the object from opposite
# sides. Criterion (thresholds: :class:`GripperCriterion`, config section ``grasp_quality`` keys
# ``contact_tol`` and ``penetration_tol`` shared with the hand criterion):
#
# 1. **Both jaws in contact.** Each jaw-pad sensor's signed distance is ``<= contact_tol``, on a
#    lateral face (outward normal at least 60 deg from the object's vertical axis, as above: an
#    end cap gives no squeeze about the axis).
# 2. **Antipodal.** With c_L, c_R the nearest surface points and n_L, n_R the outward normals,
#    the squeeze line c_R - c_L must lie inside each contact's friction cone: the angle between
#    the inward normal -n_L and (c_R - c_L), and between -n_R and (c_L - c_R), is at most
#    ``max_cone_angle`` (default 30 deg, the friction cone of mu = tan 30 deg ~ 0.58, the same
#    bound the hand criterion's 120 deg opposition stands for). Two pads on one side of the
#    object, or pads meeting a cylinder off its diameter, fail.
# 3. **No deep penetration**: neither pad sphere is deeper than ``penetration_tol`` inside the
#    object, and no other sensor's *centre* is (a palm sensor between the jaws is a detection
#    sphere reaching past the hand's solid: the Panda's palm sphere sits 8 mm in front of the hand
#    body; at 15 mm radius it overlapped the object by 8 mm at the grasp, so every guarded
#    reach-in stopped 8 mm short; at 7 mm, the grasp stand-off, it meets the surface there).


@dataclass(frozen=True)
class GripperCriterion:
    """Thresholds of the two-jaw criterion (see the comment above).

    Attributes:
        jaw_sensors: the two jaw-pad sensor names; None: the robot description's
            ``grasp.jaws`` or, failing that, the two sensors whose names end with ``_pad``.
        max_cone_angle: [rad] in [0, pi/2], friction-cone half angle for the squeeze line.
        contact_tol, penetration_tol: [m] as :class:`GraspCriterion`'s.
    """

    jaw_sensors: tuple[str, str] | None = None
    max_cone_angle: float = math.radians(30.0)
    contact_tol: float = 0.005
    penetration_tol: float = 0.005

    def jaws(self, sensor_names: Sequence[str]) -> tuple[str, ...]:
        """The jaw-pad sensors among ``sensor_names``: ``jaw_sensors``, else those named ``*_pad``."""
        return self.jaw_sensors or tuple(n for n in sensor_names if n.endswith("_pad"))


def gripper_criterion(robot: Any, hand_criterion: GraspCriterion | None = None) -> GripperCriterion | None:
    """The two-jaw criterion for ``robot`` if its description selects it (``grasp: {criterion:
    gripper, jaws: [left, right]}``), else None (the thumb-and-fingers criterion applies).
    Tolerances are taken from ``hand_criterion`` (the config's ``grasp_quality``)."""
    spec = (getattr(robot, "spec", None) or {}).get("grasp") or {}
    if not isinstance(spec, dict):
        raise ConfigError("grasp", f"robot description key grasp must be a mapping, got {spec!r}")
    kind = spec.get("criterion", "hand")
    if kind not in ("hand", "gripper"):
        raise ConfigError("grasp.criterion", f"must be 'hand' or 'gripper', got {kind!r}")
    if kind == "hand":
        return None
    hc = hand_criterion or GraspCriterion()
    jaws = spec.get("jaws")
    if jaws is not None:
        if isinstance(jaws, str) or len(jaws) != 2 or not all(isinstance(j, str) for j in jaws):
            raise ConfigError("grasp.jaws", f"must be two sensor names, got {jaws!r}")
        jaws = (str(jaws[0]), str(jaws[1]))
    cone = spec.get("max_cone_angle_deg", 30.0)
    return GripperCriterion(jaws, math.radians(validate.number("grasp.max_cone_angle_deg", cone, lo=0.0, hi=90.0)),
                            hc.contact_tol, hc.penetration_tol)


def judge_gripper_grasp(sensor_positions: ArrayLike, sensor_names: Sequence[str],
                        sensor_radii: ArrayLike, true_rotation: ArrayLike,
                        true_translation: ArrayLike, shape: Any,
                        options: GripperCriterion | None = None) -> GraspVerdict:
    """Judge a closed two-jaw gripper against the TRUE object pose (criterion: the comment above
    :class:`GripperCriterion`). The verdict's ``opposition_angle`` is the angle between the two
    outward contact normals (pi: exactly opposed; NaN unless both jaws touch laterally)."""
    from ..model.shapes import grasp_axis, nearest_surface

    opts = GripperCriterion() if options is None else options
    pos, names, radii, rot, tr = _sensor_inputs(sensor_positions, sensor_names, sensor_radii,
                                                true_rotation, true_translation)
    jaws = opts.jaws(names)
    if len(jaws) != 2 or any(j not in names for j in jaws):
        raise ConfigError("grasp.jaws", f"need exactly two jaw-pad sensors, got {list(jaws)}; "
                          f"sensors: {list(names)}")

    d = sensor_object_distances(pos[None], radii, rot[None], tr[None], shape)[0, :, 0]
    touch = d <= opts.contact_tol
    idx = {n: i for i, n in enumerate(names)}
    ji = [idx[j] for j in jaws]
    near, normals, _ = nearest_surface(shape, rot, tr, pos[ji])
    axis = grasp_axis(shape, rot)                # a cylinder's own axis; else the world vertical
    lateral_j = np.abs(normals @ axis) <= 0.5
    lateral_names = tuple(j for j, k, lat in zip(jaws, ji, lateral_j) if touch[k] and lat)
    cap_names = tuple(j for j, k, lat in zip(jaws, ji, lateral_j) if touch[k] and not lat)
    touching = tuple(n for n, t in zip(names, touch) if t)
    is_jaw = np.isin(np.arange(len(names)), ji)
    depth = np.where(is_jaw, -d, -(d + radii))     # pads: the sphere; other sensors: the centre
    i_deep = int(np.argmax(depth))
    max_pen = float(max(0.0, depth[i_deep]))
    deepest = names[i_deep] if max_pen > 0.0 else None

    failures: list[str] = []
    if max_pen > opts.penetration_tol:
        failures.append(f"penetration {max_pen * 1e3:.1f} mm by {deepest} > "
                        f"{opts.penetration_tol * 1e3:.1f} mm")
    for j in jaws:
        if j not in lateral_names:
            where = " (on the cap/rim)" if j in cap_names else ""
            failures.append(f"jaw {j} not in lateral contact{where}")
    angle = float("nan")
    if len(lateral_names) == 2:
        angle = float(np.arccos(np.clip(float(normals[0] @ normals[1]), -1.0, 1.0)))
        line = near[1] - near[0]
        n_line = float(np.linalg.norm(line))
        if n_line < 1e-6:
            failures.append("the jaws touch the object at one point")
        else:
            u = line / n_line
            cones = (float(np.arccos(np.clip(-normals[0] @ u, -1.0, 1.0))),
                     float(np.arccos(np.clip(normals[1] @ u, -1.0, 1.0))))
            if max(cones) > opts.max_cone_angle:
                shown, limit = _degrees_apart(max(cones), opts.max_cone_angle)
                failures.append(f"not antipodal: squeeze line {shown} from a contact normal > {limit}")
    return GraspVerdict.of(failures, touching, lateral_names, cap_names, max_pen, deepest, angle)


def judge_robot_grasp(robot: Any, sensor_positions: ArrayLike, true_rotation: ArrayLike,
                      true_translation: ArrayLike, shape: Any,
                      options: GraspCriterion | None = None) -> GraspVerdict:
    """:func:`judge_gripper_grasp` if ``robot``'s description selects the gripper criterion
    (:func:`gripper_criterion`), else :func:`judge_grasp`; sensors are the robot's."""
    gripper = gripper_criterion(robot, options)
    if gripper is not None:
        return judge_gripper_grasp(sensor_positions, robot.sensor_names, robot.sensor_radii,
                                   true_rotation, true_translation, shape, gripper)
    return judge_grasp(sensor_positions, robot.sensor_names, robot.sensor_radii,
                       true_rotation, true_translation, shape, options)


__all__ += ["GripperCriterion", "gripper_criterion", "judge_gripper_grasp", "judge_robot_grasp"]


def tactile_grasp_check(robot: Any, touched: ArrayLike, options: GraspCriterion | None = None) -> bool:
    """What the robot itself can check before it lifts: do the right sensors feel the object?

    The robot does not know the true pose; it knows which tactile sensors read a contact.
    ``touched`` (S,) in ``robot.sensors`` order. Gripper criterion (:func:`gripper_criterion`):
    both jaw pads touch. Hand criterion: the thumb sensor and at least ``min_fingers`` of the
    other fingertip sensors (``finger_sensors``, default every ``*_tip`` sensor but the thumb)
    touch. A closing that fails it is re-opened instead of lifted (a lift of a one-sided grasp
    tips the object over)."""
    names = list(robot.sensor_names)
    t = np.asarray(touched, dtype=bool)
    if t.shape != (len(names),):
        raise ValueError(f"touched must have shape ({len(names)},), got {t.shape}")
    on = {n for n, x in zip(names, t) if x}
    gripper = gripper_criterion(robot, options)
    if gripper is not None:
        jaws = gripper.jaws(names)
        return len(jaws) == 2 and all(j in on for j in jaws)
    opts = GraspCriterion() if options is None else options
    fingers = opts.finger_sensors or tuple(n for n in names if n.endswith("_tip") and n != opts.thumb_sensor)
    return opts.thumb_sensor in on and sum(f in on for f in fingers) >= opts.min_fingers


__all__ += ["tactile_grasp_check"]
