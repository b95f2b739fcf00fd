"""MJCF generated from the project's own models: the pinocchio kinematic tree and coal collision
model of a :class:`~ompl_infograsp.model.robot.RobotModel`, its tactile sensors, and the
:class:`~ompl_infograsp.model.scene.Scene` (table, object, extra obstacles). There is no second,
hand-maintained robot description: whatever ``load_robot`` builds is what MuJoCo simulates.

The translation (:func:`build_mjcf`):

* **Bodies**: one MJCF body per pinocchio joint, nested as the joint tree, at
  ``model.jointPlacements[j]`` relative to its parent joint's body; the universe is the
  worldbody (the robot's base is fixed). A 1-DOF joint becomes a ``hinge`` (RX/RY/RZ, revolute
  unaligned: its axis) or a ``slide`` (PX/PY/PZ, prismatic unaligned) with ``range`` = the
  position limits (``limited``). Other joint types (free, spherical, unbounded) raise ModelError.
* **Inertia**: ``model.inertias[j]`` (mass, lever, rotational inertia about the centre of mass in
  the joint frame) -> ``inertial`` with ``fullinertia``; masses below 1 g and inertias below
  1e-7 kg m^2 are raised to those bounds (``compiler boundmass/boundinertia``,
  ``balanceinertia``).
* **Collision geometry**: every ``collision_model`` object is a geom of its parent joint's body at
  ``geometry.placement`` (relative to the joint): coal Box ``halfSide`` -> box half sizes,
  Cylinder / Capsule ``(radius, halfLength)`` -> ``size="r halfLength"`` (MuJoCo's half-height),
  Sphere; a BVH / convex mesh -> a ``mesh`` asset with its vertices and faces (MuJoCo collides a
  mesh as its convex hull). A mesh *object* is split into convex parts first
  (:mod:`.convex_parts`, CoACD; ``simulation.mesh_parts``), one geom each (``object_geom``,
  ``object_geom:1``, ...), the mass shared by volume, so that a mug's opening stays open. So is a
  robot mesh on the hand (a geom of a hand joint's body or of the palm frame's) whose hull stands
  more than :data:`HULL_GAP` off it (the Unitree Z1's L-shaped jaws, kept as meshes by
  ``robot init --mesh-links``: as one hull each, MuJoCo filled the notch the object goes into and
  every reach stopped 1.7 mm into the object's box before the pre-grasp that coal found 3.2 mm
  clear): ``geom:<name>:<g>``, ``geom:<name>:<g>:1``, ... (:attr:`MjcfModel.geom_parts`), and
  each self-collision pair becomes every pair of their parts.
* **Tactile sensors**: each sensor sphere is itself a collision geom (``sensor:<name>``, the
  sensor radius, on the body of its frame's parent joint) so that the physical hand has the pads
  the kinematic model assumes, plus a ``site`` of radius ``radius + TOUCH_MARGIN`` at the same
  centre carrying a MuJoCo ``touch`` sensor. ``touch`` sums the normal forces of the contacts of
  that body whose contact point lies inside the site, which is exactly "the sphere is pressed";
  the margin catches contacts of the neighbouring phalanx capsule at the tip (MuJoCo places a
  contact point midway between the surfaces).
* **Collision filtering**: robot geoms have ``contype=1, conaffinity=2`` and the scene's
  ``contype=conaffinity=3``, so robot-scene (table, object) and object-table contacts are
  generated and robot-robot contacts are not; the robot's self-collisions are the pairs the
  project itself checks (``collision_model.collisionPairs``: every pair minus the SRDF's disabled
  ones and same-link pairs) as explicit ``contact/pair`` elements (``self_collision=True``).
* **Actuation**: a ``position`` actuator per arm and hand joint (``kp``, ``kv``), force-limited:
  arm joints at the URDF's effort limits, hand joints at ``hand_torque_limit`` /
  ``hand_slide_force_limit`` (closing is force-limited). Joint ``armature`` (0.05 arm, 0.002
  revolute hand joints [kg m^2]; 0.1 kg for a prismatic hand joint, which makes the default jaw
  servo, ``kp_hand_slide`` 2000 N/m and ``kv_hand_slide`` 20 N s/m, damped at 0.7 of critical)
  keeps the stiff servos stable on light links at the 2 ms step. A jaw's armature is in kg, not
  kg m^2: with 0.002 kg a 15 g jaw (the Panda's) squeezing at its 30 N limit made MuJoCo's
  contact, whose stiffness scales with the effective mass, so soft that the pads sank 1 cm into
  the object and the lifted cylinder crept out of the jaws during the hold. With
  ``gravity_compensation`` every robot body has ``gravcomp=1``: the servos then only track the
  motion, the tracking error does not depend on the pose and the arm does not sag, which is
  what a real arm's gravity-compensated controller does.
* **Mimic joints**: a URDF ``<mimic>`` joint (``robot.mimic``: the Panda's second jaw follows the
  first) is coupled to its leader by a joint ``equality`` (``joint = offset + multiplier *
  leader``), as the real mechanism is. Without it two force-limited jaws squeezing at their
  limits leave the pair free to drift sideways together: a held cylinder was carried 1 cm
  towards one jaw, which ended at its open limit, during the hold. The equality is stiff
  (``solref`` at two time steps, ``solimp`` 0.95-0.99): with MuJoCo's default (0.02 s) the
  light links of pybullet's xArm linkage gave way under the servos' load, the fingers held a
  cylinder 0.03 rad off their mimic angle. Every joint of a coupled set keeps its actuator, but
  :mod:`.execute` aims a follower's where the coupling puts it (its servo never fights the
  equality).
* **Scene**: the table (and ``extra`` obstacles) static boxes of the worldbody; the object a free
  body (``freejoint``) at the given pose with ``object_mass`` (inertia from its shape), friction
  ``friction torsional_friction``, ``condim=4`` (torsional friction: a pinched object does not
  spin about the contact normal). Elliptic friction cones with ``impratio=10`` (less creep of
  held objects) and ``simulation.noslip_iterations`` (no creep of a held object), ``implicitfast`` integration, gravity on.

:func:`build_mjcf` returns an :class:`MjcfModel`: the XML and the names of the MuJoCo elements
for each pinocchio joint, geometry and sensor, so :mod:`.execute` maps q and readings both ways.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any
from xml.sax.saxutils import quoteattr

import coal
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..geometry.surface_distances import bvh_arrays, bvh_of, coal_unsigned_distances
from ..model.robot import RobotModel
from ..model.scene import Box, Cylinder, Scene, Sphere
from ..model.shapes import Capsule, Mesh
from .options import SimOptions
from .convex_parts import closed_volume, convex_parts, convex_parts_of, mesh_arrays_key

__all__ = ["MjcfModel", "build_mjcf", "compile_model", "TOUCH_MARGIN", "OBJECT_BODY", "TABLE_GEOM"]

#: [m] the touch site is this much larger than the sensor sphere
TOUCH_MARGIN = 0.002
OBJECT_BODY = "object"
OBJECT_GEOM = "object_geom"
TABLE_GEOM = "table"
MIN_MASS = 1e-3
MIN_INERTIA = 1e-7
ARM_ARMATURE = 0.05
HAND_ARMATURE = 0.002
HAND_SLIDE_ARMATURE = 0.1
ROBOT_BITS = 'contype="1" conaffinity="2"'
#: [m] A hand mesh whose convex hull stands farther than this off it (at the hull's face centres)
#: is split into convex parts for MuJoCo; the Z1's jaws: 20 mm, the Panda's links: <= 0.2 mm.
HULL_GAP = 0.002
SCENE_BITS = 'contype="3" conaffinity="3"'


@dataclass(frozen=True)
class MjcfModel:
    """A generated MJCF document and the names of its elements.

    xml: the MJCF text. ``joint_names[i]``: the MuJoCo joint of pinocchio joint ``i + 1`` (the
    pinocchio joint names); ``body_names[j]``: the body of pinocchio joint j (``worldbody`` for
    0); ``geom_names[g]``: the geom of collision object g; ``sensor_geoms`` / ``sensor_sites`` /
    ``touch_sensors``: per ``robot.sensors``; ``actuators``: per pinocchio joint (q order:
    ``actuators[i]`` drives q index ``robot.model.joints[i + 1].idx_q``); ``object_body``: the free
    object's body (None without a scene).
    """

    xml: str
    joint_names: tuple[str, ...]
    body_names: tuple[str, ...]
    geom_names: tuple[str, ...]
    sensor_geoms: tuple[str, ...]
    sensor_sites: tuple[str, ...]
    touch_sensors: tuple[str, ...]
    actuators: tuple[str, ...]
    object_body: str | None
    object_geoms: tuple[str, ...] = ()     # the object's geoms: one, or a mesh's convex parts
    #: ``geom_parts[g]``: every MuJoCo geom of collision object g (``geom_names[g]`` first; more
    #: for a hand mesh split into convex parts); empty: one geom each
    geom_parts: tuple[tuple[str, ...], ...] = ()

    def geoms_of(self, g: int) -> tuple[str, ...]:
        """The MuJoCo geoms of collision object ``g``."""
        return self.geom_parts[g] if self.geom_parts else (self.geom_names[g],)


def _v(x: Any) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.asarray(x, dtype=float).ravel())


def _quat(R: np.ndarray) -> str:
    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    return _v([q.w, q.x, q.y, q.z])


def _pose_attrs(M: pin.SE3) -> str:
    return f'pos="{_v(M.translation)}" quat="{_quat(M.rotation)}"'


def _joint_kind(jm: Any) -> tuple[str, np.ndarray]:
    """('hinge' | 'slide', axis) of a 1-DOF pinocchio joint model."""
    name = jm.shortname()
    axes = {"X": [1.0, 0.0, 0.0], "Y": [0.0, 1.0, 0.0], "Z": [0.0, 0.0, 1.0]}
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "hinge", np.array(axes[name[-1]])
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "slide", np.array(axes[name[-1]])
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(jm.extract().axis, dtype=float)
        return ("hinge" if name.startswith("JointModelRevolute") else "slide"), axis / np.linalg.norm(axis)
    raise ModelError(f"MJCF: joint type {name} is not supported (1-DOF revolute or prismatic only)")


def _mesh_arrays(geom: Any) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) vertices and (F, 3) faces of a coal BVH / convex geometry."""
    if hasattr(geom, "num_vertices") and hasattr(geom, "tri_indices"):
        return bvh_arrays(geom)
    if hasattr(geom, "points"):
        v = np.asarray(geom.points(), dtype=float)
        return v, np.zeros((0, 3), dtype=int)
    raise ModelError(f"MJCF: cannot read vertices of {type(geom).__name__}")


def _geom_xml(name: str, geom: Any, M: pin.SE3, attrs: str, assets: list[str],
              scale: np.ndarray | None = None) -> str:
    """One MJCF geom for a coal geometry placed at M in its body."""
    pose = _pose_attrs(M)
    n = quoteattr(name)
    if isinstance(geom, coal.Box):
        return f'<geom name={n} type="box" size="{_v(geom.halfSide)}" {pose} {attrs}/>'
    if isinstance(geom, coal.Cylinder):
        return f'<geom name={n} type="cylinder" size="{_v([geom.radius, geom.halfLength])}" {pose} {attrs}/>'
    if isinstance(geom, coal.Capsule):
        return f'<geom name={n} type="capsule" size="{_v([geom.radius, geom.halfLength])}" {pose} {attrs}/>'
    if isinstance(geom, coal.Sphere):
        return f'<geom name={n} type="sphere" size="{_v([geom.radius])}" {pose} {attrs}/>'
    v, f = _mesh_arrays(geom)
    if scale is not None:
        v = v * np.asarray(scale, dtype=float)
    return _mesh_geom(name, v, f, f"{pose} {attrs}", assets)


def _mesh_geom(name: str, v: np.ndarray, f: np.ndarray, attrs: str, assets: list[str]) -> str:
    """A ``mesh`` geom ``name`` and its asset ``mesh:<name>`` (appended to ``assets``): vertices
    ``v`` (V, 3), faces ``f`` (F, 3; none: MuJoCo takes the hull of the points)."""
    mesh = quoteattr(f"mesh:{name}")
    face = f' face="{_v(f)}"' if len(f) else ""
    assets.append(f'<mesh name={mesh} vertex="{_v(v)}"{face}/>')
    return f'<geom name={quoteattr(name)} type="mesh" mesh={mesh} {attrs}/>'


_HULL_GAPS: dict[str, float] = {}     # hull_gap by the key of its arrays (this process)
_HULL_GAPS_MAX = 256


def hull_gap(v: np.ndarray, f: np.ndarray) -> float:
    """[m] How far the convex hull of a mesh (vertices ``v``, faces ``f``) stands off the mesh: the
    largest distance from a hull face's centre to the mesh's triangles (coal). 0 for a convex mesh;
    0 if the hull is degenerate (flat: MuJoCo's hull of it is flat too).

    Kept per process by the arrays' bytes, so that an MJCF built again (one per trial) does not
    recompute the hull and the distances of every kept hand mesh (measured on the Z1 with its
    L-shaped jaws kept: 0.57 s per rebuild before, 0.09 s after)."""
    from scipy.spatial import ConvexHull, QhullError

    if len(f) == 0 or len(v) < 4:
        return 0.0
    v, f, key = mesh_arrays_key(v, f)
    if key in _HULL_GAPS:
        return _HULL_GAPS[key]
    try:
        hull = ConvexHull(v)
    except (QhullError, ValueError):
        gap = 0.0
    else:
        gap = float(coal_unsigned_distances(bvh_of(v[f]), v[hull.simplices].mean(axis=1)).max())
    if len(_HULL_GAPS) >= _HULL_GAPS_MAX:
        _HULL_GAPS.clear()
    _HULL_GAPS[key] = gap
    return gap


def _shape_geom(name: str, shape: Any, attrs: str, assets: list[str]) -> str:
    """An MJCF geom for a scene shape (centred on its frame, as the project's shapes are)."""
    n = quoteattr(name)
    if isinstance(shape, Cylinder):
        return f'<geom name={n} type="cylinder" size="{_v([shape.radius, shape.height / 2])}" {attrs}/>'
    if isinstance(shape, Capsule):
        return f'<geom name={n} type="capsule" size="{_v([shape.radius, shape.height / 2])}" {attrs}/>'
    if isinstance(shape, Box):
        return f'<geom name={n} type="box" size="{_v(np.asarray(shape.size) / 2)}" {attrs}/>'
    if isinstance(shape, Sphere):
        return f'<geom name={n} type="sphere" size="{_v([shape.radius])}" {attrs}/>'
    if isinstance(shape, Mesh):
        return _mesh_geom(name, shape.vertices, shape.faces, attrs, assets)
    if hasattr(shape, "to_coal"):
        return _geom_xml(name, shape.to_coal(), pin.SE3.Identity(), attrs, assets)
    raise ModelError(f"MJCF: unsupported shape {type(shape).__name__}")


def _inertial_xml(inertia: pin.Inertia) -> str:
    m = max(float(inertia.mass), MIN_MASS)
    I = np.asarray(inertia.inertia, dtype=float)
    if float(inertia.mass) < MIN_MASS or not np.all(np.isfinite(I)) or np.linalg.eigvalsh(I).min() < MIN_INERTIA:
        I = 0.5 * (I + I.T) if np.all(np.isfinite(I)) else np.zeros((3, 3))
        w, V = np.linalg.eigh(I)
        I = V @ np.diag(np.maximum(w, MIN_INERTIA)) @ V.T
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial pos="{_v(inertia.lever)}" mass="{m:.10g}" fullinertia="{_v(full)}"/>'


def build_mjcf(robot: RobotModel, scene: Scene | None = None, object_pose: pin.SE3 | None = None,
               options: SimOptions | None = None, self_collision: bool = True) -> MjcfModel:
    """The MJCF of ``robot`` (and, with ``scene``, its table and free object at ``object_pose``,
    default the scene's p^1); module docstring for the translation."""
    opt = options or SimOptions()
    model, gm = robot.model, robot.collision_model
    hand_jids = {int(model.getJointId(n)) for n in robot.hand_joint_names}
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)
    geoms_of: dict[int, list[int]] = {}
    for g, obj in enumerate(gm.geometryObjects):
        geoms_of.setdefault(int(obj.parentJoint), []).append(g)
    sensors_of: dict[int, list[int]] = {}
    for k, s in enumerate(robot.sensors):
        sensors_of.setdefault(int(model.frames[s.frame_id].parentJoint), []).append(k)

    assets: list[str] = []
    geom_names = tuple(f"geom:{obj.name}:{g}" for g, obj in enumerate(gm.geometryObjects))
    geom_parts: list[tuple[str, ...]] = [(n,) for n in geom_names]   # a split hand mesh: its parts
    palm_joint = int(model.frames[robot.palm_frame_id].parentJoint)
    sensor_geoms = tuple(f"sensor:{s.name}" for s in robot.sensors)
    sensor_sites = tuple(f"site:{s.name}" for s in robot.sensors)
    touch_sensors = tuple(f"touch:{s.name}" for s in robot.sensors)
    body_names = ["worldbody"] + [f"body:{model.names[j]}" for j in range(1, model.njoints)]
    gravcomp = ' gravcomp="1"' if opt.gravity_compensation else ""
    robot_geom_attrs = f'{ROBOT_BITS} friction="{_v([opt.friction, opt.torsional_friction, 1e-4])}" condim="4" group="1"'

    def body_content(j: int, indent: str) -> list[str]:
        out = []
        for g in geoms_of.get(j, []):
            obj = gm.geometryObjects[g]
            primitive = isinstance(obj.geometry, (coal.Box, coal.Cylinder, coal.Capsule, coal.Sphere))
            scale = np.asarray(obj.meshScale) if hasattr(obj, "meshScale") and not primitive else None
            if not primitive and opt.mesh_parts > 0 and (j in hand_jids or j == palm_joint):
                v, f = _mesh_arrays(obj.geometry)
                v = v * (1.0 if scale is None else scale)
                if hull_gap(v, f) > HULL_GAP:
                    parts = convex_parts_of(v, f, f"{obj.name} (robot mesh)", opt.mesh_parts, opt.mesh_concavity)
                    names = [geom_names[g]] + [f"{geom_names[g]}:{i}" for i in range(1, len(parts))]
                    geom_parts[g] = tuple(names)
                    out += [indent + _mesh_geom(n, pv, pf, f"{_pose_attrs(obj.placement)} {robot_geom_attrs}", assets)
                            for n, (pv, pf) in zip(names, parts)]
                else:
                    out.append(indent + _mesh_geom(geom_names[g], v, f, f"{_pose_attrs(obj.placement)} {robot_geom_attrs}",
                                                   assets))
                continue
            out.append(indent + _geom_xml(geom_names[g], obj.geometry, obj.placement, robot_geom_attrs, assets, scale))
        for k in sensors_of.get(j, []):
            s = robot.sensors[k]
            p = model.frames[s.frame_id].placement.translation
            out.append(indent + f'<geom name={quoteattr(sensor_geoms[k])} type="sphere" size="{s.radius:.10g}" '
                                f'pos="{_v(p)}" {robot_geom_attrs} rgba="1 0.3 0.3 0.6"/>')
            out.append(indent + f'<site name={quoteattr(sensor_sites[k])} type="sphere" '
                                f'size="{s.radius + TOUCH_MARGIN:.10g}" pos="{_v(p)}" rgba="1 0 0 0.3"/>')
        for c in children.get(j, []):
            out += body_xml(c, indent)
        return out

    def body_xml(j: int, indent: str) -> list[str]:
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1:
            raise ModelError(f"MJCF: joint {model.names[j]} has nq={jm.nq}, nv={jm.nv} (1-DOF joints only)")
        kind, axis = _joint_kind(jm)
        iq = jm.idx_q
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        armature = ARM_ARMATURE if j not in hand_jids else HAND_SLIDE_ARMATURE if kind == "slide" else HAND_ARMATURE
        inner = indent + "  "
        out = [indent + f'<body name={quoteattr(body_names[j])} {_pose_attrs(model.jointPlacements[j])}{gravcomp}>',
               inner + _inertial_xml(model.inertias[j]),
               inner + f'<joint name={quoteattr(model.names[j])} type="{kind}" axis="{_v(axis)}" '
                       f'limited="true" range="{lo:.10g} {hi:.10g}" armature="{armature:g}" damping="0"/>']
        out += body_content(j, inner)
        out.append(indent + "</body>")
        return out

    world = body_content(0, "    ")
    actuators, act_xml = [], []
    for j in range(1, model.njoints):
        jn = model.names[j]
        kind, _ = _joint_kind(model.joints[j])
        iq = model.joints[j].idx_q
        if j in hand_jids and kind == "slide":
            kp, kv, flim = opt.kp_hand_slide, opt.kv_hand_slide, opt.hand_slide_force_limit
        elif j in hand_jids:
            kp, kv, flim = opt.kp_hand, opt.kv_hand, opt.hand_torque_limit
        else:
            kp, kv = opt.kp_arm, opt.kv_arm
            eff = float(model.effortLimit[model.joints[j].idx_v])
            flim = eff if np.isfinite(eff) and eff > 0 else 1e3
        name = f"act:{jn}"
        actuators.append(name)
        act_xml.append(f'    <position name={quoteattr(name)} joint={quoteattr(jn)} kp="{kp:.10g}" kv="{kv:.10g}" '
                       f'forcelimited="true" forcerange="{-flim:.10g} {flim:.10g}" ctrllimited="false"/>')
        del iq

    # a URDF mimic joint (the Panda's second jaw) follows its leader: joint1 = offset + multiplier * joint2
    equality = [f'    <joint joint1={quoteattr(j)} joint2={quoteattr(lead)} polycoef="{off:.10g} {mult:.10g} 0 0 0" solref="{2 * opt.timestep:.10g} 1" solimp="0.95 0.99 0.001"/>'
                for j, (lead, mult, off) in sorted(getattr(robot, "mimic", {}).items())]
    pairs = []
    if self_collision:
        for cp in gm.collisionPairs:
            pairs += [f'    <pair geom1={quoteattr(a)} geom2={quoteattr(b)} condim="3"/>'
                      for a in geom_parts[int(cp.first)] for b in geom_parts[int(cp.second)]]

    scene_xml: list[str] = []
    object_body = None
    object_geoms: list[str] = []
    if scene is not None:
        pose = scene.object_pose if object_pose is None else object_pose
        fr = f'friction="{_v([opt.friction, opt.torsional_friction, 1e-4])}"'
        scene_xml.append("    " + _geom_xml(TABLE_GEOM, scene.table_shape.to_coal(), scene.table_pose,
                                            f'{SCENE_BITS} {fr} condim="3" rgba="0.6 0.5 0.4 1"', assets))
        for i, (shape, p) in enumerate(scene.extra):
            scene_xml.append("    " + _geom_xml(f"extra:{i}", shape.to_coal(), p, f'{SCENE_BITS} {fr}', assets))
        object_body = OBJECT_BODY
        bits = f'{SCENE_BITS} {fr} condim="4"'
        colour = 'rgba="0.2 0.5 0.9 1"'
        parts = (convex_parts(scene.object_shape, opt.mesh_parts, opt.mesh_concavity)
                 if isinstance(scene.object_shape, Mesh) and opt.mesh_parts > 0 else [])
        scene_xml += [f'    <body name="{OBJECT_BODY}" {_pose_attrs(pose)}>',
                      '      <freejoint name="object_free"/>']
        if len(parts) > 1:          # MuJoCo hulls each mesh geom: one geom per convex part
            volumes = np.array([closed_volume(v, f) for v, f in parts])
            for i, ((v, f), vol) in enumerate(zip(parts, volumes)):
                name = OBJECT_GEOM if i == 0 else f"{OBJECT_GEOM}:{i}"
                scene_xml.append("      " + _mesh_geom(
                    name, v, f, f'{bits} mass="{opt.object_mass * vol / volumes.sum():.10g}" {colour}', assets))
                object_geoms.append(name)
        else:
            scene_xml.append("      " + _shape_geom(OBJECT_GEOM, scene.object_shape,
                                                    f'{bits} mass="{opt.object_mass:.10g}" {colour}', assets))
            object_geoms.append(OBJECT_GEOM)
        scene_xml.append("    </body>")

    xml = "\n".join([
        f'<mujoco model={quoteattr(robot.name)}>',
        f'  <compiler angle="radian" autolimits="true" boundmass="{MIN_MASS:g}" boundinertia="{MIN_INERTIA:g}" '
        f'balanceinertia="true"/>',
        f'  <option timestep="{opt.timestep:.10g}" integrator="implicitfast" cone="elliptic" impratio="10" '
        f'noslip_iterations="{opt.noslip_iterations:d}" gravity="0 0 -9.81"/>',
        '  <size memory="64M"/>',
        "  <asset>", *("    " + a for a in assets), "  </asset>",
        "  <worldbody>",
        '    <light pos="0 0 3" dir="0 0 -1"/>',
        *world, *scene_xml,
        "  </worldbody>",
        "  <contact>", *pairs, "  </contact>",
        *(["  <equality>", *equality, "  </equality>"] if equality else []),
        "  <actuator>", *act_xml, "  </actuator>",
        "  <sensor>",
        *(f'    <touch name={quoteattr(t)} site={quoteattr(s)}/>' for t, s in zip(touch_sensors, sensor_sites)),
        "  </sensor>",
        "</mujoco>",
    ])
    return MjcfModel(xml, tuple(model.names[1:]), tuple(body_names), geom_names, sensor_geoms, sensor_sites,
                     touch_sensors, tuple(actuators), object_body, tuple(object_geoms), tuple(geom_parts))


def compile_model(mjcf: MjcfModel) -> Any:
    """``mujoco.MjModel`` of the generated XML (imports mujoco: the ``sim`` extra)."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ModelError("the MuJoCo simulation needs the 'mujoco' package (pip install 'ompl_infograsp[sim]')") from exc
    return mujoco.MjModel.from_xml_string(mjcf.xml)
