"""RobotModel: the arm + hand pinocchio model (any number of joints), collision geometry, SRDF-filtered
self-collision pairs, tactile sensors and the hand-open posture.

Everything robot-specific comes from a description YAML (``robots/<spec>.yaml``): the arm URDF,
optionally a separate hand URDF and its mount on an arm frame (else one URDF holds both and
``hand.joints`` names the hand's joints), per part either a collision overlay of coal primitives or
(no overlay) the URDF's own collision geometry (meshes through coal), extra ``frames`` (a palm
frame, sensor frames), the open (and closed) hand posture, the start configuration, the palm
frame, the tactile sensors and an SRDF of disabled collision pairs. ``ompl-infograsp robot init``
(:mod:`ompl_infograsp.model.robot_init`) writes such a description from URDFs alone.

Collision overlay YAML (``geometries:`` list), one entry per primitive, in the named link's frame::

    - {link: forearm_link, shape: capsule, radius: 0.042, length: 0.39, xyz: [..], rpy: [..]}

shapes: ``capsule`` {radius, length} and ``cylinder`` {radius, length} (axis = local z, centred),
``box`` {size: [x, y, z]}, ``sphere`` {radius}.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import yaml

from .. import validate
from ..errors import ConfigError, ModelError
from .resources import ROBOTS_DIR, captured_stderr, resolve
from .resources import example_robot_data_share as _share


@dataclass(frozen=True)
class TactileSensor:
    """A tactile sensor sphere attached to a pinocchio frame."""

    name: str          # e.g. "index_tip", "palm"
    frame: str         # pinocchio frame name the sensor sphere is attached to
    frame_id: int
    radius: float      # sensor sphere radius [m]


#: Which frame a name means when several share it (a URDF fixed joint named as its child link
#: gives a FIXED_JOINT and a BODY frame of that name): the link first.
_FRAME_ORDER = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT,
                pin.FrameType.JOINT, pin.FrameType.SENSOR)


def frame_index(model: pin.Model, name: str, kind: "pin.FrameType | None" = None) -> int | None:
    """The id of the frame called ``name`` (of type ``kind`` if given), None if there is none.
    Unlike ``model.getFrameId(name)``, a name shared by several frames is no error: the BODY frame
    (the link) is preferred, then an OP_FRAME, a FIXED_JOINT, a JOINT, a SENSOR frame."""
    for t in ((kind,) if kind is not None else _FRAME_ORDER):
        if model.existFrame(name, t):
            return int(model.getFrameId(name, t))
    return None


def read_text(path: Path) -> str:
    """A description file's text; unreadable or not UTF-8 (binary garbage) is a ModelError naming it."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{path}: not a text (UTF-8) file") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read it: {exc.strerror}") from None


def _xml_root(text: str, path: Path) -> Any:
    """The parsed XML of a URDF's ``text`` (read from ``path``); ModelError if it is not XML."""
    import xml.etree.ElementTree as ET

    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from None


def urdf_text(path: Path) -> str:
    """The URDF at ``path`` with every ``continuous`` joint made ``revolute`` within +-2 pi (as a
    UR arm's): pinocchio models a continuous joint by (cos, sin), two configuration values for
    one joint, where this package needs one angle per joint (the Kinova Jaco's joints 1, 4, 6)."""
    import xml.etree.ElementTree as ET

    text = read_text(path)
    if "continuous" not in text:
        return text
    root = _xml_root(text, path)
    for joint in root.iter("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-2 * np.pi))
            limit.set("upper", repr(2 * np.pi))
    return ET.tostring(root, encoding="unicode")


def _package_roots(urdf: Path) -> list[Path]:
    """Where ``package://NAME/...`` is looked for, in this order: example-robot-data's ``share``
    folder, the URDF's folder and each folder above it (a ROS package's URDF lies inside the
    package: ``NAME/urdf/robot.urdf``; pybullet's xArm lies beside ``xarm_description/``), then
    ``$ROS_PACKAGE_PATH``'s folders."""
    import os

    roots = []
    try:
        roots.append(_share())
    except ModelError:
        pass
    here = Path(urdf).resolve().parent
    roots += [here, *here.parents]
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry and Path(entry).is_dir():
            roots.append(Path(entry))
    return roots


def urdf_geometry_text(path: Path, key: str = "arm.urdf") -> str:
    """:func:`urdf_text` with each ``<collision>`` mesh's ``filename`` made an absolute path, for
    pinocchio's geometry parser, which is given the text (no file, so no folder to resolve
    against) and found only ``package://example-robot-data/...``. A relative filename
    (``meshes/link_0.stl``: pybullet's iiwa, Panda, WSG50) is relative to the URDF's folder, as
    URDF means it; ``package://NAME/rest`` is ``NAME/rest`` under the first of
    :func:`_package_roots` that has it (pybullet's xArm: ``package://xarm_description/...`` beside
    the URDF); ``file://`` is stripped. A collision mesh found nowhere is a ModelError naming the
    file, the mesh and where it was looked for (``key``: the description key of the URDF);
    visual meshes are not read and not checked."""
    import xml.etree.ElementTree as ET

    text = urdf_text(path)
    if "<mesh" not in text:
        return text
    root = _xml_root(text, path)
    roots: list[Path] | None = None
    for collision in root.iter("collision"):
        for mesh in collision.iter("mesh"):
            name = mesh.get("filename")
            if not name:
                continue
            if name.startswith("package://"):
                roots = _package_roots(path) if roots is None else roots
                rel = name[len("package://"):]
                found = next((r / rel for r in roots if (r / rel).is_file()), None)
                where = (f"no folder {rel.split('/')[0]!r} holding it beside the URDF, in a folder above it, "
                         "in example-robot-data or in $ROS_PACKAGE_PATH")
            else:
                rel = name[len("file://"):] if name.startswith("file://") else name
                p = Path(rel)
                found = p if p.is_absolute() else Path(path).resolve().parent / p
                found = found if found.is_file() else None
                where = f"looked at {Path(path).resolve().parent / p}" if not p.is_absolute() else "no such file"
            if found is None:
                problem = f"{path}: collision mesh {name!r} not found ({where})"
                raise ModelError(problem, key=key, problem=problem)
            mesh.set("filename", str(found.resolve()))
    return ET.tostring(root, encoding="unicode")


def _pinocchio(what: str, key: str, path: Path, call: Any, *args: Any, **kwargs: Any) -> Any:
    """``call(*args)``, a pinocchio parser; its ValueError / RuntimeError on a malformed file (a
    traceback before) becomes a ModelError naming the file and the description ``key`` it came
    from (``arm.urdf``, ``hand.urdf``, ``arm.srdf``, ``srdf``): ``what`` is ``URDF`` or ``SRDF``.
    urdfdom prints its own two-line report to the process's stderr (file descriptor 2) before
    pinocchio raises: that is caught and its first line goes into the message (one line); on
    success whatever it printed is passed on."""
    failure: Exception | None = None
    with captured_stderr() as native:
        try:
            result = call(*args, **kwargs)
        except (ValueError, RuntimeError) as exc:
            result, failure = None, exc
    printed = native[0]
    if failure is None:
        if printed:
            sys.stderr.write(printed)
        return result
    said = [line.strip() for line in printed.splitlines() if line.strip()]
    first = (said or str(failure).strip().splitlines() or [type(failure).__name__])[0]
    first = " ".join(re.sub(r"^Error:\s*", "", first).split())
    problem = f"{path}: not a valid {what} ({first})"
    raise ModelError(problem, key=key, problem=problem) from None


def urdf_mimics(paths: "list[Path]") -> dict[str, tuple[str, float, float]]:
    """``{joint: (leader, multiplier, offset)}`` of the URDFs' ``<mimic>`` joints (joint =
    multiplier * leader + offset), e.g. the Panda's second jaw, which follows the first."""
    out: dict[str, tuple[str, float, float]] = {}
    for path in paths:
        text = read_text(path)
        if "mimic" not in text:
            continue
        root = _xml_root(text, path)
        for joint in root.iter("joint"):
            m = joint.find("mimic")
            if m is not None and joint.get("name") and m.get("joint"):
                out[joint.get("name")] = (m.get("joint"), float(m.get("multiplier", 1.0)),
                                          float(m.get("offset", 0.0)))
    return out


def _rename_shadowing_joint_frames(model: pin.Model) -> None:
    """Rename each FIXED_JOINT frame that has the name of another frame (a URDF fixed joint named
    as its child link) to ``<name>_joint``: pinocchio's name lookups (``getFrameId``,
    ``buildReducedModel``) refuse a name that several frames share."""
    names = [f.name for f in model.frames]
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.FIXED_JOINT and names.count(f.name) > 1:
            new, k = f"{f.name}_joint", 1
            while new in names:
                new, k = f"{f.name}_joint{k}", k + 1
            frame = model.frames[i]
            frame.name = new
            model.frames[i] = frame
            names[i] = new


def _shape_from_spec(spec: dict[str, Any], where: str, base_dir: Path | None = None) -> coal.CollisionGeometry:
    """A coal primitive from one overlay entry, or a mesh (``shape: mesh``, ``file`` relative to
    the overlay's folder, absolute or ``package://``, ``scale`` 3 numbers): coal's BVH of it."""
    kind = spec.get("shape")
    if kind == "mesh":
        path = resolve(str(spec.get("file")), base_dir)
        scale = np.broadcast_to(np.asarray(spec.get("scale", 1.0), dtype=float), (3,)).copy()
        try:
            bvh = coal.MeshLoader().load(str(path), scale)
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"{where}: mesh entry {path}: not readable: {str(exc).splitlines()[0]}") from None
        if int(bvh.num_tris) == 0:
            raise ModelError(f"{where}: mesh entry {path}: no triangles")
        return bvh
    def dim(key: str) -> float:       # a size: finite and > 0 (a NaN radius was accepted)
        return validate.number(key, spec[key], lo=0.0, lo_open=True)

    try:
        if kind == "capsule":
            return coal.Capsule(dim("radius"), dim("length"))
        if kind == "cylinder":
            return coal.Cylinder(dim("radius"), dim("length"))
        if kind == "box":
            sx, sy, sz = validate.vector("size", spec["size"], 3, lo=0.0, lo_open=True)
            return coal.Box(sx, sy, sz)
        if kind == "sphere":
            return coal.Sphere(dim("radius"))
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(f"{where}: bad {kind} entry {spec}: {exc}") from None
    raise ModelError(f"{where}: unknown shape {kind!r} (capsule, cylinder, box, sphere, mesh)")


def _placement(xyz: Any, rpy: Any) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*(float(v) for v in (rpy or (0.0, 0.0, 0.0)))),
                   np.asarray(xyz if xyz is not None else (0.0, 0.0, 0.0), dtype=float))


def add_overlay_geometry(model: pin.Model, geom_model: pin.GeometryModel, overlay_path: Path) -> None:
    """Add the primitives of a collision overlay YAML to ``geom_model`` (named ``<link>_<i>``)."""
    try:
        data = yaml.safe_load(read_text(overlay_path)) or {}
    except yaml.YAMLError:
        raise ModelError(f"{overlay_path}: not valid YAML") from None
    if not isinstance(data, dict):
        raise ModelError(f"{overlay_path}: expected a mapping with a 'geometries' list")
    entries = data.get("geometries")
    if not isinstance(entries, list):
        raise ModelError(f"{overlay_path}: expected a 'geometries' list")
    count: dict[str, int] = {}
    for entry in entries:
        if not isinstance(entry, dict):
            raise ModelError(f"{overlay_path}: each geometries entry must be a mapping {{link, shape, ...}}, got {entry!r}")
        link = entry.get("link")
        fid = frame_index(model, str(link))
        if fid is None:
            raise ModelError(f"{overlay_path}: unknown link frame {link!r}")
        frame = model.frames[fid]
        shape = _shape_from_spec(entry, str(overlay_path), overlay_path.parent)
        i = count.get(link, 0)
        count[link] = i + 1
        placement = frame.placement * _placement(entry.get("xyz"), entry.get("rpy"))
        obj = pin.GeometryObject(f"{link}_{i}", frame.parentJoint, fid, placement, shape)
        geom_model.addGeometryObject(obj)


def _check_one_coordinate_joints(model: pin.Model, urdf: Path, fail: Callable[[str], Exception]) -> None:
    """Every joint of ``model`` (from ``urdf``) must be a revolute or prismatic one (one coordinate):
    the planner's space is a box of joint values. A ``floating`` or ``planar`` joint (a free-flying
    hand's root, a mobile base) raised deep inside pinocchio or OMPL; ``fail(problem)`` names it."""
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            kind = model.joints[j].shortname().removeprefix("JointModel")
            what = {"FreeFlyer": "floating", "Planar": "planar"}.get(kind, kind)
            raise fail(f"{urdf.name}: joint {model.names[j]!r} is {what} ({model.joints[j].nv} DOF); only "
                       f"revolute, continuous and prismatic joints are supported: make it fixed (a hand is "
                       f"mounted with mount.frame / --mount-frame, a base is where the URDF's root is)")


def _shared_frame_names(arm: pin.Model, hand: pin.Model) -> list[str]:
    """Frame names (links, joints, extra frames) the two models both have, ``universe`` aside:
    ``pinocchio.appendModel`` refuses them ("conflicting frame names", a traceback)."""
    arm_names = {f.name for f in arm.frames}
    return sorted({f.name for f in hand.frames if f.name in arm_names and f.name != "universe"})


class RobotModel:
    """Arm + hand pinocchio model with primitive collision geometry and tactile sensors.

    Attributes follow docs/architecture.md. ``geometry_link`` maps each collision geometry index to
    the link (frame) name it is attached to; ``arm_links``/``hand_links`` name the links that carry
    collision geometry.
    """

    def __init__(self, spec_path: Path, use_overlay: bool = True) -> None:
        """``use_overlay=False``: ignore the primitive overlays and use the URDFs' collision
        geometry (the reference a fitted overlay is checked against)."""
        self.spec_path = spec_path
        try:
            spec = yaml.safe_load(read_text(spec_path)) or {}
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise ModelError(f"{spec_path}: not valid YAML{where}") from None
        if not isinstance(spec, dict):
            raise ModelError(f"{spec_path}: a robot description must be a mapping (arm, hand, sensors, ...), "
                             f"got {type(spec).__name__}")
        self.spec: dict[str, Any] = spec
        self.name: str = str(spec.get("name", spec_path.stem))
        here = spec_path.parent

        def fail(key: str, problem: str, item: str | None = None) -> ModelError:
            return ModelError(f"{spec_path}: {problem}", key=key, problem=problem, item=item)

        def number(key: str, value: Any) -> float:
            """A finite number (``validate``'s rule), else a ModelError naming ``key``."""
            try:
                return validate.number(key, value)
            except ConfigError as e:
                raise fail(key.split(".")[0].split("[")[0], f"{e.key}: {e.problem}") from None

        def need(d: dict, key: str, where: str) -> Any:
            if not isinstance(d, dict) or key not in d:
                raise ModelError(f"{spec_path}: missing {where}{key}")
            return d[key]

        arm = need(spec, "arm", "")
        hand = spec.get("hand") or {}
        arm_urdf = resolve(need(arm, "urdf", "arm."), here)
        share = str(_share())
        arm_model = _pinocchio("URDF", "arm.urdf", arm_urdf, pin.buildModelFromXML, urdf_text(arm_urdf))
        _check_one_coordinate_joints(arm_model, arm_urdf, lambda problem: fail("arm.urdf", problem))
        self.arm_urdf = arm_urdf
        if hand.get("urdf"):
            # An arm URDF plus a hand URDF mounted on an arm frame (pinocchio.appendModel).
            mount = need(spec, "mount", "")
            hand_urdf = resolve(hand["urdf"], here)
            hand_model = _pinocchio("URDF", "hand.urdf", hand_urdf, pin.buildModelFromXML, urdf_text(hand_urdf))
            mount_frame = str(need(mount, "frame", "mount."))
            mount_id = frame_index(arm_model, mount_frame)
            if mount_id is None:
                raise fail("mount.frame", f"mount frame {mount_frame!r} not in {arm_urdf.name}")
            arm_joint_names = tuple(arm.get("joints") or arm_model.names[1:])
            hand_joint_names = tuple(hand.get("joints") or hand_model.names[1:])
            _check_one_coordinate_joints(hand_model, hand_urdf, lambda problem: fail("hand.urdf", problem))
            shared = _shared_frame_names(arm_model, hand_model)
            if shared:
                raise fail("hand.urdf", f"{hand_urdf.name} names links, joints or frames that {arm_urdf.name} "
                                        f"also has ({', '.join(shared[:6])}{', ...' if len(shared) > 6 else ''}); "
                                        f"a mounted hand's names must differ from the arm's: rename them in the "
                                        f"hand's URDF")
            self.model: pin.Model = pin.appendModel(
                arm_model, hand_model, mount_id,
                _placement(mount.get("xyz"), mount.get("rpy")))
            sources = [(arm_urdf, arm.get("collision")), (hand_urdf, hand.get("collision"))]
        else:
            # One URDF holds arm and hand: the joint groups split it (hand.joints; arm.joints
            # defaults to the other joints).
            hand_joint_names = tuple(hand.get("joints") or ())
            arm_joint_names = tuple(arm.get("joints") or
                                    [n for n in arm_model.names[1:] if n not in hand_joint_names])
            for group, names in (("hand.joints", hand_joint_names), ("arm.joints", arm_joint_names)):
                for jn in names:
                    if not arm_model.existJointName(jn):
                        raise fail(group, f"unknown joint {jn!r} (joints: {', '.join(arm_model.names[1:])})")
            self.model = arm_model
            sources = [(arm_urdf, arm.get("collision") or spec.get("collision"))]
            if hand_joint_names:
                first = self.model.getJointId(hand_joint_names[0])
                mount_frame = str(self.model.names[self.model.parents[first]])
            else:
                mount_frame = str(self.model.names[self.model.getJointId(arm_joint_names[-1])])
        if spec.get("collision"):   # one overlay for the whole robot (``robot init`` writes it)
            sources = [(arm_urdf, spec["collision"])]
        if not use_overlay:         # the URDFs' own collision geometry (meshes), for reference checks
            sources = [(arm_urdf, None)] + ([(resolve(hand["urdf"], here), None)] if hand.get("urdf") else [])
        for group, names in (("arm.joints", arm_joint_names), ("hand.joints", hand_joint_names)):
            for jn in names:
                if not self.model.existJointName(jn):
                    raise fail(group, f"unknown joint {jn!r}")
        for group, names in (("arm.joints", arm_joint_names), ("hand.joints", hand_joint_names)):
            twice = sorted({jn for jn in names if names.count(jn) > 1})
            if twice:
                raise fail(group, f"{group}: {', '.join(twice)} listed more than once")
        both = sorted(set(arm_joint_names) & set(hand_joint_names))
        if both:
            raise fail("hand.joints", f"{', '.join(both)}: both an arm and a hand joint")
        self.mount_frame: str = mount_frame
        #: URDF mimic joints among the model's joints: {joint: (leader, multiplier, offset)}. The
        #: planner and the kinematic closing move every joint on its own; the MuJoCo model couples
        #: them (sim/mjcf.py), as the real mechanism does.
        self.mimic: dict[str, tuple[str, float, float]] = {
            j: v for j, v in urdf_mimics([arm_urdf] + ([hand_urdf] if hand.get("urdf") else [])).items()
            if self.model.existJointName(j) and self.model.existJointName(v[0])}
        self.model.name = self.name
        _rename_shadowing_joint_frames(self.model)
        # Extra frames (a palm frame, sensor frames) on existing ones: {name, parent, xyz, rpy}.
        for fr in spec.get("frames") or []:
            parent = str(need(fr, "parent", "frames[]."))
            parent_id = frame_index(self.model, parent)
            if parent_id is None:
                raise fail("frames", f"frames: unknown parent frame {parent!r}", fr.get("name"))
            fname = str(need(fr, "name", "frames[]."))
            if self.model.existFrame(fname):
                raise fail("frames", f"frames: {fname!r} is already a frame of the model (pick another name)", fname)
            pf = self.model.frames[parent_id]
            self.model.addFrame(pin.Frame(fname, pf.parentJoint, parent_id,
                                          pf.placement * _placement(fr.get("xyz"), fr.get("rpy")),
                                          pin.FrameType.OP_FRAME))
        self.data: pin.Data = self.model.createData()
        self.arm_joint_names: tuple[str, ...] = arm_joint_names
        self.hand_joint_names: tuple[str, ...] = hand_joint_names
        self.arm_idx_q = np.array([self.model.joints[self.model.getJointId(n)].idx_q
                                   for n in arm_joint_names], dtype=int)
        self.hand_idx_q = np.array([self.model.joints[self.model.getJointId(n)].idx_q
                                    for n in hand_joint_names], dtype=int)
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        self.arm_lower = self.lower[self.arm_idx_q].copy()
        self.arm_upper = self.upper[self.arm_idx_q].copy()

        # Collision model: a primitive overlay per part, or else the URDF's own collision
        # geometry (meshes through coal, primitives as given).
        self.collision_model = pin.GeometryModel()
        self.collision_sources: tuple[str, ...] = tuple(
            "overlay" if overlay else "urdf" for _, overlay in sources)
        for urdf, overlay in sources:
            if overlay:
                add_overlay_geometry(self.model, self.collision_model, resolve(overlay, here))
            else:
                key = "hand.urdf" if urdf != arm_urdf else "arm.urdf"
                part = _pinocchio("URDF", key, urdf, pin.buildGeomFromUrdfString, self.model,
                                  urdf_geometry_text(urdf, key), pin.GeometryType.COLLISION, package_dirs=[share])
                for g in part.geometryObjects:
                    self.collision_model.addGeometryObject(g)
        self.geometry_link: tuple[str, ...] = tuple(
            self.model.frames[g.parentFrame].name for g in self.collision_model.geometryObjects)
        if hand.get("urdf"):
            arm_frames = {f.name for f in arm_model.frames}
            self.arm_links = tuple(dict.fromkeys(l for l in self.geometry_link if l in arm_frames))
        else:  # one URDF: hand links are those moved by a hand joint
            hand_jids = {int(self.model.getJointId(n)) for n in hand_joint_names}
            self.arm_links = tuple(dict.fromkeys(
                self.geometry_link[i] for i, g in enumerate(self.collision_model.geometryObjects)
                if int(g.parentJoint) not in hand_jids))
        self.hand_links = tuple(dict.fromkeys(l for l in self.geometry_link if l not in self.arm_links))
        self.collision_model.addAllCollisionPairs()
        srdfs = [("arm.srdf", resolve(arm["srdf"], here))] if arm.get("srdf") else []
        if spec.get("srdf"):
            srdfs.append(("srdf", resolve(spec["srdf"], here)))
        for srdf_key, srdf in srdfs:
            _pinocchio("SRDF", srdf_key, srdf, pin.removeCollisionPairs, self.model, self.collision_model, str(srdf))
        # Pairs between geometries on the same link never move relative to each other.
        same = [i for i, cp in enumerate(self.collision_model.collisionPairs)
                if self.geometry_link[cp.first] == self.geometry_link[cp.second]]
        for i in reversed(same):
            self.collision_model.removeCollisionPair(self.collision_model.collisionPairs[i])

        # Postures.
        q_open = np.zeros(len(hand_joint_names))
        hand_open = spec.get("hand_open", {}) or {}
        if isinstance(hand_open, dict):
            for jn, v in hand_open.items():
                if jn not in hand_joint_names:
                    raise fail("hand_open", f"hand_open: unknown hand joint {jn!r}")
                q_open[hand_joint_names.index(jn)] = number(f"hand_open.{jn}", v)
        else:
            if not isinstance(hand_open, list) or len(hand_open) != len(hand_joint_names):
                raise fail("hand_open", f"hand_open needs {len(hand_joint_names)} values")
            q_open = np.array([number(f"hand_open[{i}]", v) for i, v in enumerate(hand_open)])
        self.q_hand_open: np.ndarray = q_open
        #: the fully closed hand posture closing moves towards (``hand_closed``, by joint name;
        #: joints not named: their upper limit, i.e. fully flexed)
        q_closed = self.upper[self.hand_idx_q].copy()
        hand_closed = spec.get("hand_closed") or {}
        if not isinstance(hand_closed, dict):
            raise fail("hand_closed", "hand_closed: expected {joint: value, ...}")
        for jn, v in hand_closed.items():
            if jn not in hand_joint_names:
                raise fail("hand_closed", f"hand_closed: unknown hand joint {jn!r}")
            q_closed[hand_joint_names.index(jn)] = number(f"hand_closed.{jn}", v)
        self.q_hand_closed: np.ndarray = q_closed
        hand_lo, hand_hi = self.lower[self.hand_idx_q], self.upper[self.hand_idx_q]
        for key, posture in (("hand_open", q_open), ("hand_closed", q_closed)):
            for jn, v, lo_, hi_ in zip(hand_joint_names, posture, hand_lo, hand_hi):
                if not lo_ - 1e-9 <= v <= hi_ + 1e-9:
                    raise fail(key, f"{key}: {jn} = {v:g} is outside its limits [{lo_:g}, {hi_:g}]")
        # Joints neither planned nor in the hand (the rest of a big URDF: a second arm, a torso,
        # a head) are held: at ``held`` {joint: value}, the others at 0 (or the limit nearest it).
        self.held_joint_names: tuple[str, ...] = tuple(
            str(self.model.names[j]) for j in range(1, self.model.njoints)
            if self.model.names[j] not in arm_joint_names and self.model.names[j] not in hand_joint_names)
        self._q_held = np.clip(np.zeros(self.model.nq), self.lower, self.upper)
        held = spec.get("held") or {}
        if not isinstance(held, dict):
            raise fail("held", "held: expected {joint: value, ...}")
        for jn, v in held.items():
            if jn not in self.held_joint_names:
                why = ("a planned arm joint" if jn in arm_joint_names else "a hand joint" if jn in hand_joint_names
                       else "not a joint of the model")
                raise fail("held", f"held: {jn!r} is {why} (held joints: {', '.join(self.held_joint_names) or 'none'})")
            iq = int(self.model.joints[self.model.getJointId(jn)].idx_q)
            v = number(f"held.{jn}", v)
            if not self.lower[iq] - 1e-9 <= v <= self.upper[iq] + 1e-9:
                raise fail("held", f"held: {jn} = {v:g} is outside its limits [{self.lower[iq]:g}, {self.upper[iq]:g}]")
            self._q_held[iq] = v
        start_raw = need(spec, "start_arm", "")
        if not isinstance(start_raw, list) or len(start_raw) != len(arm_joint_names):
            raise fail("start_arm", f"start_arm needs {len(arm_joint_names)} values")
        start_arm = np.array([number(f"start_arm[{i}]", v) for i, v in enumerate(start_raw)])
        self.q_start: np.ndarray = self.full_q(start_arm)

        # Frames and sensors.
        self.palm_frame: str = str(need(spec, "palm_frame", ""))
        if frame_index(self.model, self.palm_frame) is None:
            raise fail("palm_frame", f"palm_frame: unknown frame {self.palm_frame!r}")
        self.palm_frame_id: int = self.frame_id(self.palm_frame)
        sensors = []
        listed = need(spec, "sensors", "")
        if not isinstance(listed, list):
            raise fail("sensors", "sensors: expected a list of {name, frame, radius}")
        for i, s in enumerate(listed):
            if not isinstance(s, dict) or not all(isinstance(s.get(k), str) and s.get(k) for k in ("name", "frame")):
                raise fail("sensors", f"sensors[{i}]: expected {{name, frame, radius}} (name and frame strings), got {s!r}")
            frame = s["frame"]
            if frame_index(self.model, frame) is None:
                raise fail("sensors", f"sensors: unknown frame {frame!r}")
            radius = number(f"sensors[{i}].radius", s.get("radius"))
            if radius <= 0:
                raise fail("sensors", f"sensors[{i}].radius: must be > 0, got {radius:g}")
            sensors.append(TactileSensor(s["name"], frame, self.frame_id(frame), radius))
        self.sensors: tuple[TactileSensor, ...] = tuple(sensors)
        self._sensor_frame_ids = np.array([s.frame_id for s in self.sensors], dtype=int)
        self._sensor_radii = np.array([s.radius for s in self.sensors], dtype=float)

    # ------------------------------------------------------------------ lookups
    @property
    def nq(self) -> int:
        """Number of configuration variables of the full model (21)."""
        return int(self.model.nq)

    def frame_id(self, frame: str) -> int:
        """The pinocchio frame id of ``frame``; ModelError naming it if unknown."""
        fid = frame_index(self.model, frame)
        if fid is None:
            raise ModelError(f"unknown frame {frame!r} in robot {self.name}")
        return fid

    def joint_q_index(self, joint: str) -> int:
        """Index in q of a 1-DOF joint; ModelError naming it if unknown."""
        if not self.model.existJointName(joint):
            raise ModelError(f"unknown joint {joint!r} in robot {self.name}")
        return int(self.model.joints[self.model.getJointId(joint)].idx_q)

    def sensor(self, name: str) -> TactileSensor:
        """The sensor called ``name``; ModelError naming it if unknown."""
        for s in self.sensors:
            if s.name == name:
                return s
        raise ModelError(f"unknown sensor {name!r} in robot {self.name} "
                         f"(sensors: {', '.join(s.name for s in self.sensors)})")

    def sensor_indices(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """Indices into ``sensors`` of the named sensors (ModelError naming an unknown one)."""
        order = [s.name for s in self.sensors]
        for n in names:
            self.sensor(n)
        return np.array([order.index(n) for n in names], dtype=int)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.sensors)

    @property
    def sensor_radii(self) -> np.ndarray:
        """(S,) sensor sphere radii [m]."""
        return self._sensor_radii.copy()

    # ------------------------------------------------------------------ configurations
    def full_q(self, q_arm: np.ndarray, q_hand: np.ndarray | None = None) -> np.ndarray:
        """The (21,) full configuration from 6 arm values and 15 hand values (default: open);
        any other joint at its ``held`` value."""
        q = self._q_held.copy()
        q[self.arm_idx_q] = np.asarray(q_arm, dtype=float)
        q[self.hand_idx_q] = self.q_hand_open if q_hand is None else np.asarray(q_hand, dtype=float)
        return q

    def within_limits(self, q: np.ndarray) -> bool:
        """True if every joint of q is inside the model limits (inclusive)."""
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))

    # ------------------------------------------------------------------ kinematics
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"q must have shape ({self.model.nq},), got {q.shape}")
        return q

    def frame_placement(self, q: np.ndarray, frame: str) -> pin.SE3:
        """World placement of ``frame`` at configuration q (21,)."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._check_q(q))
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, fid))

    def sensor_positions(self, q: np.ndarray) -> np.ndarray:
        """(S, 3) world positions of the sensor sphere centres at q (21,)."""
        pin.forwardKinematics(self.model, self.data, self._check_q(q))
        out = np.empty((len(self.sensors), 3))
        for k, fid in enumerate(self._sensor_frame_ids):
            out[k] = pin.updateFramePlacement(self.model, self.data, int(fid)).translation
        return out

    def sensor_positions_batch(self, qs: np.ndarray) -> np.ndarray:
        """(W, 21) configurations -> (W, S, 3) world sensor centres."""
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.model.nq:
            raise ValueError(f"qs must have shape (W, {self.model.nq}), got {qs.shape}")
        out = np.empty((qs.shape[0], len(self.sensors), 3))
        model, data = self.model, self.data
        fids = [int(f) for f in self._sensor_frame_ids]
        for w in range(qs.shape[0]):
            pin.forwardKinematics(model, data, qs[w])
            for k, fid in enumerate(fids):
                out[w, k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def __repr__(self) -> str:
        return (f"RobotModel({self.name!r}, nq={self.model.nq}, geometries="
                f"{self.collision_model.ngeoms}, self_pairs={len(self.collision_model.collisionPairs)}, "
                f"sensors={list(self.sensor_names)})")


def load_robot(spec: str | Path = "ur5_fivefinger", use_overlay: bool = True) -> RobotModel:
    """Load a robot description: a bundled name (``robots/<spec>.yaml``) or a path to a YAML."""
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") or p.is_absolute() or len(p.parts) > 1:
        path = p
    else:
        path = ROBOTS_DIR / f"{spec}.yaml"
        if not path.is_file():      # a description written by `robot init`: robots/<name>/<name>.yaml
            path = ROBOTS_DIR / str(spec) / f"{spec}.yaml"
    if not path.is_file():
        raise ModelError(f"robot description not found: {spec} (looked at {path})")
    return RobotModel(path.resolve(), use_overlay)
