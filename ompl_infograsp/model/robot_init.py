"""``ompl-infograsp robot init``: a robot description from URDFs alone.

Writes, into a new folder, ``<name>.yaml`` (the description :class:`~ompl_infograsp.model.robot.RobotModel`
reads), ``<name>_collision.yaml`` (fitted primitives) and ``<name>.srdf`` (disabled pairs):

* **Fitted primitives** (:func:`fit_link_geometry`). Each collision mesh of the URDF is enclosed by
  a capsule or a box, whichever has the smaller volume: a capsule about the vertices' principal
  axis, a box aligned with the principal axes or with the link frame. Every vertex lies inside the
  shape (plus ``margin``), and the shape is convex, so it holds the whole mesh: a check against the
  primitives never reports free where the mesh check reports a collision (tested on random
  configurations). Primitives the URDF gives (boxes, spheres, cylinders) are kept as they are.
* **Disabled self-collision pairs** (:func:`disabled_pairs`), as MoveIt's setup assistant finds
  them: *Adjacent* (two links rigid to each other or joined by one joint), *Default* (colliding at
  the start configuration with the hand open; for two arm links only if they also collide in at
  least half of the samples, a designed-in overlap: an arm whose zero pose is folded, as the
  Unitree Z1's, would otherwise never check its elbow against its wrist; if only their fitted
  primitives collide there and their meshes never do on the samples, they are *Never*: the
  Panda's link3 and link5 in its ready pose), *Always* (colliding in every sampled
  configuration) and *Never* (colliding in none of ``samples`` random configurations within the
  joint limits; joints neither planned nor in the hand held where the planner holds them). Sampled with the geometry the description plans with (the fitted primitives, or
  the meshes with ``--no-fit``): a pair never seen in collision with the enclosing primitives is
  never in collision with the meshes either on those samples. As in MoveIt, *Never* is a
  statistical verdict: more samples make it safer.
"""

from __future__ import annotations

import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import coal
import numpy as np
import pinocchio as pin
import yaml

from .. import validate
from ..errors import ConfigError, ModelError
from .resources import example_robot_data_share
from .robot import frame_index
from .scene import coal_transform

__all__ = ["fit_vertices", "fit_link_geometry", "disabled_pairs", "InitOptions", "init_robot", "create_robot",
           "name_problem", "MAX_NAME"]


# ------------------------------------------------------------------------------ primitive fitting
def _capsule_fit(v: np.ndarray, axes: np.ndarray) -> tuple[float, dict[str, Any]]:
    """Smallest-radius capsule about the principal axis (axes[:, 0]) enclosing vertices v (N, 3)."""
    a = axes[:, 0]
    t = v @ a
    perp = v - np.outer(t, a)
    # centre the axis in the perpendicular plane: middle of the perpendicular bounding box
    b1, b2 = axes[:, 1], axes[:, 2]
    p1, p2 = perp @ b1, perp @ b2
    c_perp = b1 * (p1.max() + p1.min()) / 2 + b2 * (p2.max() + p2.min()) / 2
    rho = np.linalg.norm(perp - c_perp, axis=1)
    r = float(rho.max())
    s = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
    lo, hi = float(np.max(t - s)), float(np.min(t + s))  # segment [lo', hi'] needs lo' <= t+s, hi' >= t-s
    seg_lo, seg_hi = (hi, lo) if hi <= lo else ((lo + hi) / 2, (lo + hi) / 2)
    # seg_lo = min(t + s), seg_hi = max(t - s): every vertex within r of the segment
    seg_lo, seg_hi = min(seg_lo, seg_hi), max(seg_lo, seg_hi)
    length = seg_hi - seg_lo
    centre = c_perp + a * (seg_lo + seg_hi) / 2
    # rotation whose z is the axis
    rot = np.column_stack([b1, np.cross(a, b1), a])
    volume = math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3
    return volume, {"shape": "capsule", "radius": r, "length": length, "centre": centre, "rotation": rot}


def _box_fit(v: np.ndarray, axes: np.ndarray) -> tuple[float, dict[str, Any]]:
    """The box aligned with ``axes`` (columns) enclosing vertices v."""
    p = v @ axes
    lo, hi = p.min(axis=0), p.max(axis=0)
    size = hi - lo
    centre = axes @ ((lo + hi) / 2)
    rot = axes if np.linalg.det(axes) > 0 else axes * np.array([1.0, 1.0, -1.0])
    return float(np.prod(size)), {"shape": "box", "size": size, "centre": centre, "rotation": rot}


def fit_vertices(vertices: np.ndarray, margin: float = 5e-4) -> dict[str, Any]:
    """The capsule or box of smaller volume that encloses ``vertices`` (N, 3) grown by ``margin``
    [m]: ``{shape, radius/length | size, centre, rotation}`` in the vertices' frame."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if len(v) == 0:
        raise ModelError("fit_vertices: a mesh with no vertices")
    c = v.mean(axis=0)
    _, _, vt = np.linalg.svd(v - c, full_matrices=False)
    axes = vt.T
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    cands = [_capsule_fit(v, axes), _box_fit(v, axes), _box_fit(v, np.eye(3))]
    # the capsule about each link-frame axis too (CAD links are often built along one)
    for k in range(3):
        e = np.roll(np.eye(3), -k, axis=1)
        cands.append(_capsule_fit(v, e))
    _, best = min(cands, key=lambda c_: c_[0])
    if best["shape"] == "capsule":
        best["radius"] += margin
    else:
        best["size"] = best["size"] + 2 * margin
    return best


def _entry(link: str, fit: dict[str, Any], placement: pin.SE3) -> dict[str, Any]:
    """An overlay entry (robot.py format) for a fit expressed in the geometry's frame."""
    m = placement * pin.SE3(np.asarray(fit["rotation"], float), np.asarray(fit["centre"], float))
    out: dict[str, Any] = {"link": link, "shape": fit["shape"]}
    if fit["shape"] == "capsule":
        out.update(radius=round(float(fit["radius"]), 6), length=round(float(fit["length"]), 6))
    elif fit["shape"] == "box":
        out["size"] = [round(float(x), 6) for x in fit["size"]]
    elif fit["shape"] == "sphere":
        out["radius"] = round(float(fit["radius"]), 6)
    elif fit["shape"] == "cylinder":
        out.update(radius=round(float(fit["radius"]), 6), length=round(float(fit["length"]), 6))
    out["xyz"] = [round(float(x), 7) for x in m.translation]
    out["rpy"] = [round(float(x), 7) for x in pin.rpy.matrixToRpy(m.rotation)]
    return out


def _mesh_entry(link: str, g: Any, in_link: pin.SE3) -> dict[str, Any]:
    """An overlay entry that keeps a URDF collision mesh as it is (``shape: mesh``)."""
    return {"link": link, "shape": "mesh", "file": _package_uri(Path(g.meshPath)),
            "scale": [float(x) for x in g.meshScale],
            "xyz": [round(float(x), 7) for x in in_link.translation],
            "rpy": [round(float(x), 7) for x in pin.rpy.matrixToRpy(in_link.rotation)]}


def fit_link_geometry(model: pin.Model, geom_model: pin.GeometryModel, margin: float = 5e-4,
                      keep_mesh: "re.Pattern[str] | None" = None,
                      drop: "re.Pattern[str] | None" = None) -> list[dict[str, Any]]:
    """Overlay entries for every collision geometry: meshes fitted, primitives copied; the meshes
    of links whose name ``keep_mesh`` matches in full are kept as meshes (a concave part the
    object must fit into, e.g. a gripper's L-shaped jaw, whose enclosing box would fill the gap);
    the geometry of links whose name ``drop`` matches in full is left out (a safety volume the
    URDF puts around a whole hand, as the Tiago's ``hand_safety_box``)."""
    out = []
    eye = {"centre": np.zeros(3), "rotation": np.eye(3)}
    for g in geom_model.geometryObjects:
        frame = model.frames[g.parentFrame]
        if drop is not None and drop.fullmatch(frame.name):
            continue
        in_link = frame.placement.inverse() * g.placement     # the geometry in its link frame
        shape = g.geometry
        if keep_mesh is not None and hasattr(shape, "vertices") and keep_mesh.fullmatch(frame.name):
            out.append(_mesh_entry(frame.name, g, in_link))
            continue
        if isinstance(shape, coal.Box):
            fit = {**eye, "shape": "box", "size": 2 * np.asarray(shape.halfSide)}
        elif isinstance(shape, coal.Sphere):
            fit = {**eye, "shape": "sphere", "radius": float(shape.radius)}
        elif isinstance(shape, coal.Capsule):
            fit = {**eye, "shape": "capsule", "radius": float(shape.radius), "length": 2 * float(shape.halfLength)}
        elif isinstance(shape, coal.Cylinder):
            fit = {**eye, "shape": "cylinder", "radius": float(shape.radius), "length": 2 * float(shape.halfLength)}
        elif hasattr(shape, "vertices"):
            verts = np.asarray(shape.vertices(), dtype=float)
            fit = fit_vertices(verts, margin)
        else:
            raise ModelError(f"{g.name}: cannot fit a primitive to {type(shape).__name__}")
        out.append(_entry(frame.name, fit, in_link))
    return out


# ------------------------------------------------------------------------------ disabled pairs
def _link_pairs(model: pin.Model, gm: pin.GeometryModel) -> dict[tuple[str, str], list[int]]:
    """Collision pair indices of ``gm`` grouped by (link, link), names sorted."""
    out: dict[tuple[str, str], list[int]] = {}
    for k, cp in enumerate(gm.collisionPairs):
        a = model.frames[gm.geometryObjects[cp.first].parentFrame].name
        b = model.frames[gm.geometryObjects[cp.second].parentFrame].name
        out.setdefault(tuple(sorted((a, b))), []).append(k)
    return out


def _adjacent(model: pin.Model, link_a: str, link_b: str) -> bool:
    """Rigid to each other, or joined by one joint."""
    ja = int(model.frames[frame_index(model, link_a)].parentJoint)
    jb = int(model.frames[frame_index(model, link_b)].parentJoint)
    return ja == jb or int(model.parents[jb]) == ja or int(model.parents[ja]) == jb


#: two arm links colliding at the start are a designed-in overlap (disabled, *Default*) only if
#: they collide in at least this share of the random configurations too
DEFAULT_ARM_FRACTION = 0.5


def disabled_pairs(model: pin.Model, geom_model: pin.GeometryModel, q_default: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray, samples: int,
                   rng: np.random.Generator, arm_links: frozenset[str] | None = None,
                   start_collisions: list[tuple[str, str, str]] | None = None,
                   moving: np.ndarray | None = None,
                   meshes: pin.GeometryModel | None = None) -> list[tuple[str, str, str]]:
    """(link1, link2, reason) for every link pair to disable (module docstring); ``geom_model``
    holds every self pair to consider. Random configurations are uniform in [lower, upper].

    ``moving``: indices into q of the joints that move (the planned arm joints and the hand's);
    the others are held at ``q_default`` in every sample, as the planner holds them (the rest of
    a big URDF: the Baxter's left arm, a Tiago's torso and other arm). None: every joint moves.

    ``arm_links``: the links the hand joints do not move. A pair of two of them colliding at
    ``q_default`` is disabled only if it collides in at least ``DEFAULT_ARM_FRACTION`` of the
    samples; otherwise it stays checked and is appended to ``start_collisions`` as (link1, link2,
    note) (the start is then in self-collision). None: every pair colliding at ``q_default`` is
    *Default* (MoveIt).

    ``meshes``: the URDF's own collision geometry (on ``model``), when ``geom_model`` holds
    enclosing primitives. Such a start pair is checked with the meshes too, at ``q_default`` and
    on the same samples: if the meshes never collide, the overlap is the fit's alone and the pair
    is *Never*, as MoveIt's assistant (which samples the meshes) finds it (the Panda's link3 and
    link5 in its ready pose); otherwise the note says where the meshes collide."""
    groups = _link_pairs(model, geom_model)
    data, gd = model.createData(), pin.GeometryData(geom_model)
    out: list[tuple[str, str, str]] = []
    remaining: dict[tuple[str, str], list[int]] = {}
    for pair, ks in groups.items():
        if _adjacent(model, *pair):
            out.append((*pair, "Adjacent"))
        else:
            remaining[pair] = ks
    pin.computeCollisions(model, data, geom_model, gd, q_default, False)
    hit = lambda ks: any(gd.collisionResults[k].isCollision() for k in ks)  # noqa: E731
    at_start: list[tuple[str, str]] = []
    for pair in [p for p, ks in remaining.items() if hit(ks)]:
        if arm_links is not None and pair[0] in arm_links and pair[1] in arm_links:
            at_start.append(pair)               # decided by the samples below
            continue
        out.append((*pair, "Default"))
        del remaining[pair]
    counts = {p: 0 for p in remaining}
    mesh_check = _MeshPairs(model, meshes, at_start) if meshes is not None and at_start else None
    held = None
    if moving is not None:
        held = np.ones(len(q_default), dtype=bool)
        held[np.asarray(moving, dtype=int)] = False
    for _ in range(samples):
        q = rng.uniform(lower, upper)
        if held is not None:
            q[held] = q_default[held]
        pin.computeCollisions(model, data, geom_model, gd, q, False)
        for p, ks in remaining.items():
            if hit(ks):
                counts[p] += 1
        if mesh_check is not None:
            mesh_check.count(q)
    if mesh_check is not None:
        mesh_check.at_start(q_default)
    for p in at_start:
        if counts.pop(p) >= DEFAULT_ARM_FRACTION * samples:
            out.append((*p, "Default"))
        elif (mesh_check is not None and mesh_check.pairs[p] and not mesh_check.start[p]
              and mesh_check.hits[p] == 0):
            out.append((*p, "Never"))          # the primitives' overlap, not the links'
        elif start_collisions is not None:
            note = ""
            if mesh_check is not None and mesh_check.pairs[p]:
                share = f"{100.0 * mesh_check.hits[p] / samples:.2g}% of random configurations"
                note = ("their meshes collide there too" if mesh_check.start[p] else
                        f"their fitted primitives overlap there, their meshes do not (but collide in {share})")
            start_collisions.append((*p, note))
    for p, c in counts.items():
        if c == 0:
            out.append((*p, "Never"))
        elif c == samples:
            out.append((*p, "Always"))
    return out


class _MeshPairs:
    """Collision of link pairs with the URDF's mesh geometry ``meshes`` (coal), counted over
    configurations: :func:`disabled_pairs`'s second look at the pairs whose fitted primitives
    collide at the start."""

    def __init__(self, model: pin.Model, meshes: pin.GeometryModel, pairs: list[tuple[str, str]]) -> None:
        self.model, self.meshes = model, meshes
        self.data, self.gd = model.createData(), pin.GeometryData(meshes)
        by_link: dict[str, list[int]] = {}
        for i, g in enumerate(meshes.geometryObjects):
            by_link.setdefault(model.frames[g.parentFrame].name, []).append(i)
        self.pairs = {p: [(a, b) for a in by_link.get(p[0], []) for b in by_link.get(p[1], [])] for p in pairs}
        self.hits = {p: 0 for p in pairs}
        self.start = {p: False for p in pairs}
        self.request = coal.CollisionRequest()

    def _colliding(self, q: np.ndarray) -> dict[tuple[str, str], bool]:
        pin.updateGeometryPlacements(self.model, self.data, self.meshes, self.gd, q)
        out = {}
        for p, geoms in self.pairs.items():
            out[p] = False
            for a, b in geoms:
                ga, gb = self.meshes.geometryObjects[a], self.meshes.geometryObjects[b]
                ma, mb = self.gd.oMg[a], self.gd.oMg[b]
                result = coal.CollisionResult()
                if coal.collide(ga.geometry, coal_transform(ma),
                                gb.geometry, coal_transform(mb),
                                self.request, result):
                    out[p] = True
                    break
        return out

    def count(self, q: np.ndarray) -> None:
        for p, hit in self._colliding(q).items():
            self.hits[p] += hit

    def at_start(self, q: np.ndarray) -> None:
        self.start = self._colliding(q)


def srdf_text(name: str, pairs: Sequence[tuple[str, str, str]], samples: int) -> str:
    lines = ['<?xml version="1.0"?>',
             f"<!-- Disabled collision pairs of {name}, written by `ompl-infograsp robot init` "
             f"({samples} random configurations; reasons as in MoveIt's setup assistant). -->",
             f'<robot name="{name}">']
    for a, b, why in pairs:
        lines.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ the command
#: The longest description name (its files are ``<name>.yaml``, ``<name>_collision.yaml``, ...).
MAX_NAME = 100


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a description (its files), or None."""
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        return f"must be letters, digits, _ . -, got {name!r}"
    if name.startswith("."):                 # '.' wrote '..yaml', a hidden file
        return f"must not start with '.', got {name!r}"
    if len(name) > MAX_NAME:                 # a 300-character name: OSError 'File name too long'
        return f"must be at most {MAX_NAME} characters, got {len(name)}"
    return None


@dataclass(frozen=True)
class InitOptions:
    """What ``robot init`` needs (CLI flags of the same names)."""

    name: str
    arm_urdf: str
    palm_frame: str
    sensors: tuple[tuple[str, float], ...]            # (frame regex, radius)
    hand_urdf: str | None = None
    mount_frame: str | None = None
    mount_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    arm_srdf: str | None = None
    hand_joints: tuple[str, ...] = ()
    arm_joints: tuple[str, ...] = ()
    frames: tuple[dict, ...] = ()                     # {name, parent, xyz, rpy}
    hand_open: tuple[tuple[str, float], ...] = ()
    hand_closed: tuple[tuple[str, float], ...] = ()
    held: tuple[tuple[str, float], ...] = ()          # joints neither planned nor in the hand
    start: tuple[float, ...] | None = None
    samples: int = 10000
    fit: bool = True
    margin: float = 5e-4
    seed: int = 0
    grasp_criterion: str = "hand"                     # "gripper": the two-jaw criterion (grasp/quality.py)
    mesh_links: str | None = None                     # regex: links whose collision meshes are kept (not fitted)
    drop_links: str | None = None                     # regex: links whose collision geometry is left out

    def __post_init__(self) -> None:
        problem = name_problem(self.name)
        if problem:
            raise ConfigError("--name", problem)
        if (self.hand_urdf is None) != (self.mount_frame is None):
            raise ConfigError("--mount-frame", "--hand-urdf and --mount-frame go together")
        if not self.sensors:
            raise ConfigError("--sensors", "need at least one 'regex:radius'")
        if self.samples < 100:
            raise ConfigError("--samples", f"must be >= 100, got {self.samples}")
        validate.integer("--samples", self.samples, lo=100)     # the documented limit
        validate.integer("--seed", self.seed, lo=0, hi=2**32 - 1)   # -1 was numpy's ValueError traceback


def _link_pattern(flag: str, pattern: str | None, links: set[str], what: str,
                  listed: str) -> "re.Pattern[str] | None":
    """``pattern`` (a link regex, full match) compiled, which must match one of ``links`` (the
    links with ``what``, listed as "links with ``listed``"); None for None. Else ConfigError
    naming ``flag``."""
    if pattern is None:
        return None
    try:
        rx = re.compile(pattern)
    except re.error as exc:
        raise ConfigError(flag, f"bad regex {pattern!r}: {exc}") from None
    if not any(rx.fullmatch(n) for n in links):
        raise ConfigError(flag, f"no link with {what} matches {pattern!r} "
                          f"(links with {listed}: {', '.join(sorted(links))})")
    return rx


def _package_uri(path: Path) -> str:
    """``package://example-robot-data/...`` for a file inside example-robot-data, else absolute."""
    p = path.resolve()
    try:
        return "package://" + str(p.relative_to(example_robot_data_share().resolve()))
    except ValueError:
        return str(p)


def _uri(path: str, flag: str) -> str:
    """:func:`_package_uri` of the file given to ``flag`` (which must exist)."""
    if not Path(path).is_file():
        raise ConfigError(flag, f"no such file: {path}")
    return _package_uri(Path(path))


def _spec(o: InitOptions) -> dict[str, Any]:
    spec: dict[str, Any] = {"name": o.name, "arm": {"urdf": _uri(o.arm_urdf, "--arm-urdf")}}
    if o.arm_srdf:
        spec["arm"]["srdf"] = _uri(o.arm_srdf, "--arm-srdf")
    if o.arm_joints:
        spec["arm"]["joints"] = list(o.arm_joints)
    if o.hand_urdf:
        spec["hand"] = {"urdf": _uri(o.hand_urdf, "--hand-urdf")}
        spec["mount"] = {"frame": o.mount_frame, "xyz": list(o.mount_xyz), "rpy": list(o.mount_rpy)}
    if o.hand_joints:
        spec.setdefault("hand", {})["joints"] = list(o.hand_joints)
    if o.frames:
        spec["frames"] = [dict(f) for f in o.frames]
    spec["hand_open"] = {j: float(v) for j, v in o.hand_open}
    if o.hand_closed:
        spec["hand_closed"] = {j: float(v) for j, v in o.hand_closed}
    if o.held:
        spec["held"] = {j: float(v) for j, v in o.held}
    spec["palm_frame"] = o.palm_frame
    if o.grasp_criterion != "hand":
        spec["grasp"] = {"criterion": o.grasp_criterion}
    return spec


def init_robot(o: InitOptions, out_dir: Path) -> dict[str, Any]:
    """Write the description, fitted primitives and SRDF of ``o`` into ``out_dir`` (exists,
    empty). Returns a summary (counts) for the command's one-line report."""
    from .robot import RobotModel

    spec = _spec(o)
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / f"{o.name}.yaml"
        # a provisional description: kinematics, frames and the URDF geometry, no sensors yet
        first = dict(spec, start_arm=[0.0], sensors=[])
        robot = _load(probe, first, lenient_start=True)
        model = robot.model
        urdf_meshed = {model.frames[g.parentFrame].name for g in robot.collision_model.geometryObjects
                       if hasattr(g.geometry, "vertices")}
        if len(robot.hand_joint_names) == 0:
            fixed = [f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT
                     and re.search("finger|grip|jaw", f.name, re.I)]
            why = f" (its finger joints are fixed in the URDF: {', '.join(fixed)})" if fixed else ""
            raise ConfigError("--hand-joints", f"the robot has no hand joints{why}: a grasp needs a movable "
                                               "finger joint (name it with --hand-joints, or mount a hand with --hand-urdf)")
        n_arm = len(robot.arm_idx_q)
        start = np.clip(np.zeros(n_arm), robot.arm_lower, robot.arm_upper) if o.start is None else np.asarray(o.start, float)
        if start.shape != (n_arm,):
            raise ConfigError("--start", f"needs {n_arm} values (arm joints {', '.join(robot.arm_joint_names)})")
        for jn, v, lo, hi in zip(robot.arm_joint_names, start, robot.arm_lower, robot.arm_upper):
            if not lo <= v <= hi:
                raise ConfigError("--start", f"{jn} = {v:g} is outside its limits [{lo:g}, {hi:g}]")
        sensors = []
        for pattern, radius in o.sensors:
            rx = re.compile(pattern)
            hits = [f.name for f in model.frames if rx.fullmatch(f.name)]
            if not hits:
                raise ConfigError("--sensors", f"no frame matches {pattern!r}")
            sensors += [{"name": h, "frame": h, "radius": float(radius)} for h in hits if h not in {s["name"] for s in sensors}]
        spec["start_arm"] = [round(float(x), 6) for x in start]
        spec["sensors"] = sensors
        pads = [s_["name"] for s_ in sensors if s_["name"].endswith("_pad")]
        if o.grasp_criterion == "gripper" and len(pads) != 2:
            # the gripper criterion's jaws are the two ``*_pad`` sensors (grasp/quality.py); without
            # them the description was written and every plan then failed naming grasp.jaws
            raise ConfigError("--grasp-criterion", f"gripper needs exactly two sensors named '*_pad' (its jaws), "
                              f"got {pads or 'none'} among {[s_['name'] for s_ in sensors]}; name the jaw pads "
                              "e.g. --frame left_pad=LINK:x,y,z --sensors '.*_pad:0.008'")
        if o.mesh_links is not None and not o.fit:
            raise ConfigError("--mesh-links", "goes with fitted primitives; --no-fit keeps every mesh already")
        if o.drop_links is not None and not o.fit:
            raise ConfigError("--drop-links", "goes with fitted primitives (the overlay it leaves them out of); "
                                              "--no-fit plans with every URDF geometry")
        if o.fit:
            with_geometry = {model.frames[g.parentFrame].name for g in robot.collision_model.geometryObjects}
            drop = _link_pattern("--drop-links", o.drop_links, with_geometry, "collision geometry", "geometry")
            keep = _link_pattern("--mesh-links", o.mesh_links, urdf_meshed, "a collision mesh", "meshes")
            entries = fit_link_geometry(model, robot.collision_model, o.margin, keep, drop)
            (out_dir / f"{o.name}_collision.yaml").write_text(
                f"# Fitted by `ompl-infograsp robot init`: one primitive per URDF collision geometry, "
                f"enclosing every mesh vertex (+{o.margin * 1e3:.1f} mm); URDF primitives kept as given.\n"
                + yaml.safe_dump({"description": f"{o.name} collision primitives", "geometries": entries},
                                 default_flow_style=None, sort_keys=False, width=200))
            spec["collision"] = f"{o.name}_collision.yaml"
        probe2 = out_dir / f"{o.name}.yaml"
        urdf_geometry = robot.collision_model         # the provisional model's: the URDF's own
        robot = _load(probe2, spec)                     # with the fitted geometry, every self pair
        q_default = robot.q_start.copy()
        lower = np.maximum(robot.lower, -np.pi)
        upper = np.minimum(robot.upper, np.pi)
        at_start: list[tuple[str, str, str]] = []
        pairs = disabled_pairs(robot.model, robot.collision_model, q_default, lower, upper,
                               o.samples, np.random.default_rng(o.seed),
                               frozenset(robot.arm_links), at_start,
                               np.concatenate([robot.arm_idx_q, robot.hand_idx_q]),
                               meshes=urdf_geometry if o.fit else None)
        if at_start:
            listed = ", ".join(f"{a}-{b}" + (f": {note}" if note else "") for a, b, note in at_start)
            fit_only = sorted({x for a, b, note in at_start if "do not" in note for x in (a, b)})
            hint = (f"; --mesh-links '{'|'.join(re.escape(x) for x in fit_only)}' checks those links' meshes"
                    if fit_only else "")
            if o.start is not None:
                raise ConfigError("--start", f"the arm is in self-collision there ({listed}; these pairs "
                                  f"collide in fewer than half of random configurations, so they stay checked){hint}")
            raise ConfigError("--start", f"needed: the arm's zero pose is in self-collision ({listed}; "
                              "these pairs collide in fewer than half of random configurations, so they stay "
                              f"checked); give a collision-free start{hint}")
    srdf_file = out_dir / f"{o.name}.srdf"
    srdf_file.write_text(srdf_text(o.name, pairs, o.samples))
    spec["srdf"] = srdf_file.name
    (out_dir / f"{o.name}.yaml").write_text(
        f"# Robot description written by `ompl-infograsp robot init` ({o.name}).\n"
        + yaml.safe_dump(spec, default_flow_style=None, sort_keys=False, width=200))
    final = RobotModel((out_dir / f"{o.name}.yaml").resolve())   # loads, or the command fails
    reasons: dict[str, int] = {}
    for _, _, why in pairs:
        reasons[why] = reasons.get(why, 0) + 1
    return {"dof": final.nq, "arm_dof": len(final.arm_idx_q), "geometries": final.collision_model.ngeoms,
            "self_pairs": len(final.collision_model.collisionPairs), "disabled": reasons,
            "sensors": len(final.sensors),
            "no_collision": _hand_links_without_collision(final, [Path(o.arm_urdf)] + ([Path(o.hand_urdf)] if o.hand_urdf else [])),
            "buried": _buried_sensors(final) if o.fit else [],
            "buried_in_meshes": _buried_sensors(final, meshes=True),
            "meshed_links": sorted(urdf_meshed)}


#: a sensor sphere this far [m] or more inside a fitted primitive of its own link is reported
BURIED_TOL = 2e-3


def _closing_directions(robot: RobotModel) -> dict[int, np.ndarray]:
    """{sensor index: unit world direction its centre moves in as the hand goes from open to
    closed} at the start (the frame Jacobian times ``q_hand_closed - q_hand_open``); sensors the
    hand does not move (a palm sensor) are left out."""
    m = robot.model
    data = m.createData()
    q = robot.q_start
    dq = np.zeros(m.nv)
    for iq, lo, hi in zip(robot.hand_idx_q, robot.q_hand_open, robot.q_hand_closed):
        j = next(k for k in range(1, m.njoints) if int(m.joints[k].idx_q) == int(iq))
        dq[int(m.joints[j].idx_v)] = hi - lo
    pin.computeJointJacobians(m, data, q)
    pin.framesForwardKinematics(m, data, q)
    out = {}
    for k, s in enumerate(robot.sensors):
        J = pin.getFrameJacobian(m, data, s.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        v = J @ dq
        if np.linalg.norm(v) > 1e-9:
            out[k] = v / np.linalg.norm(v)
    return out


def _buried_sensors(robot: RobotModel, tol: float = BURIED_TOL,
                    meshes: bool = False) -> list[tuple[str, str, float]]:
    """(sensor, link, depth [m]) for each sensor whose sphere lies at least ``tol`` inside a
    fitted primitive (``meshes``: a collision mesh) on its own link, open hand at the start. The depth is how far
    the primitive reaches beyond the sphere where the sensor faces the object: along the
    direction the sensor moves as the hand closes (:func:`_closing_directions`), the distance
    from its centre to the primitive's boundary minus the radius; for a sensor the hand does not
    move, the distance to the nearest face minus the radius. A pad flush with the mesh's face: 0.
    The primitive, which encloses the whole mesh, then meets the object before the pad, which may
    never touch it (the PR2's and Tiago Pro's fingertip boxes, tilted to the mesh's principal
    axes, stand 10-14 mm proud of the pad). The nearest face alone missed the xArm's tilted
    finger boxes: 11.7 mm proud of the pads towards the object, their centres 9.5 mm from the
    boxes' back faces (1.5 mm: not reported), and the jaws never touched.

    A mesh (``meshes``), which may be concave (a jaw kept by ``--mesh-links``): inside is where
    the generalised winding number of its triangles is over 1/2 in magnitude, the reach along the closing direction is where
    a march in :data:`MESH_MARCH` steps first leaves it, the nearest face coal's distance. The
    Unitree Z1's pads as the tests place them lie inside its jaw meshes; in MuJoCo the jaws then
    took the load and the pads felt no grasp."""
    m, gm = robot.model, robot.collision_model
    data, gd = m.createData(), pin.GeometryData(gm)
    pin.framesForwardKinematics(m, data, robot.q_start)
    pin.updateGeometryPlacements(m, data, gm, gd)
    point, req = coal.Sphere(1e-9), coal.DistanceRequest()
    req.enable_signed_distance = True
    directions = _closing_directions(robot)

    def signed(p: np.ndarray, geometry: Any, M: pin.SE3) -> float:
        return float(coal.distance(point, coal.Transform3s(np.eye(3), np.ascontiguousarray(p)), geometry,
                                   coal_transform(M), req, coal.DistanceResult()))

    out = []
    for k, s in enumerate(robot.sensors):
        c = np.ascontiguousarray(data.oMf[s.frame_id].translation)
        joint = int(m.frames[s.frame_id].parentJoint)
        worst = None
        for i, g in enumerate(gm.geometryObjects):
            if int(g.parentJoint) != joint or hasattr(g.geometry, "vertices") != meshes:
                continue
            M = gd.oMg[i]
            if meshes:
                mesh_reach = _mesh_reach(c, directions.get(k), g.geometry, M)
                if mesh_reach is None:
                    continue                      # the centre is outside
                reach = mesh_reach
            else:
                d = signed(c, g.geometry, M)
                if d >= 0:
                    continue                      # the centre is outside: nothing stands proud of it
                reach = -d                        # nearest face
                if k in directions:               # the boundary along the closing direction (convex)
                    u, lo, hi = directions[k], 0.0, 2.0 * -d
                    while signed(c + hi * u, g.geometry, M) < 0 and hi < 10.0:
                        lo, hi = hi, 2.0 * hi
                    for _ in range(40):
                        mid = 0.5 * (lo + hi)
                        lo, hi = (mid, hi) if signed(c + mid * u, g.geometry, M) < 0 else (lo, mid)
                    reach = hi
            depth = reach - s.radius
            if depth >= tol and (worst is None or depth > worst[2]):
                worst = (s.name, robot.geometry_link[i], depth)
        if worst is not None:
            out.append(worst)
    return out


#: [m] the step of the march along a sensor's closing direction through a collision mesh
MESH_MARCH = 2.5e-4


def _mesh_reach(c: np.ndarray, u: np.ndarray | None, bvh: Any, M: pin.SE3) -> float | None:
    """How far a collision mesh (coal BVH placed at ``M``) reaches beyond the point ``c`` that lies
    inside it: along ``u`` to where it first leaves it, or (``u`` None) to its nearest face; None if
    ``c`` is outside (:func:`_buried_sensors`)."""
    from ..geometry.mesh_sdf import winding_number
    from ..geometry.surface_distances import bvh_arrays, coal_unsigned_distances

    verts, faces = bvh_arrays(bvh)
    tris = verts[faces] @ np.asarray(M.rotation).T + np.asarray(M.translation)       # world frame
    inside = lambda p: np.abs(winding_number(p, tris)) > 0.5   # noqa: E731  (a URDF mesh may face inwards)
    if not inside(np.asarray(c, float)[None])[0]:
        return None
    if u is None:
        local = np.asarray(M.rotation).T @ (np.asarray(c, float) - np.asarray(M.translation))
        return float(coal_unsigned_distances(bvh, local[None])[0])
    extent = float(np.linalg.norm(np.ptp(tris.reshape(-1, 3), axis=0)))
    steps = np.arange(1, int(extent / MESH_MARCH) + 2) * MESH_MARCH
    for start in range(0, len(steps), 32):          # 8 mm at a time: a pad is usually out within one
        ts = steps[start:start + 32]
        outside = ~inside(np.asarray(c, float) + ts[:, None] * u)
        if outside.any():
            return float(ts[int(np.argmax(outside))])
    return extent


def _hand_links_without_collision(robot: RobotModel, urdfs: list[Path]) -> list[str]:
    """Hand links (moved by a hand joint, or the URDF link a hand joint hangs from: a gripper's
    fixed jaw) with a ``<visual>`` but no ``<collision>`` (the SO-100's jaws): nothing there for
    the planner's checks nor for MuJoCo; only their sensor spheres touch. Other links fixed to
    the wrist (the Baxter's hand camera and range finder) are not fingers and not listed."""
    import xml.etree.ElementTree as ET

    m = robot.model
    hand = {int(m.getJointId(n)) for n in robot.hand_joint_names}
    out = []
    for urdf in urdfs:
        root = ET.fromstring(Path(urdf).read_text())
        jaw_roots = {str(j.find("parent").get("link")) for j in root.iter("joint")
                     if j.get("name") in robot.hand_joint_names and j.find("parent") is not None}
        for link in root.iter("link"):
            name = str(link.get("name"))
            if (link.find("visual") is not None and link.find("collision") is None
                    and m.existFrame(name, pin.FrameType.BODY)
                    and (name in jaw_roots
                         or int(m.frames[m.getFrameId(name, pin.FrameType.BODY)].parentJoint) in hand)):
                out.append(name)
    return out


def _load(path: Path, spec: dict[str, Any], lenient_start: bool = False):
    from .robot import RobotModel

    if lenient_start:
        # the arm's DOF is not known before the model is built: load once to learn it
        path.write_text(yaml.safe_dump({**spec, "start_arm": [0.0]}, sort_keys=False))
        try:
            RobotModel(path)
        except ModelError as exc:
            m = re.search(r"start_arm needs (\d+) values", str(exc))
            if not m:
                raise
            n = int(m.group(1))
            spec = {**spec, "start_arm": [0.0] * n}
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    if lenient_start:
        # joint limits may exclude 0: any in-limit value will do for a kinematic probe
        robot = RobotModel(path)
        return robot
    return RobotModel(path)


# ------------------------------------------------------------------------------ the typed entry point
#: The ``robot init`` flag behind each description key a :class:`ModelError` can name.
_FLAGS = {"arm.urdf": "--arm-urdf", "hand.urdf": "--hand-urdf", "arm.srdf": "--arm-srdf",
          "mount.frame": "--mount-frame", "arm.joints": "--arm-joints", "hand.joints": "--hand-joints",
          "hand_open": "--hand-open", "hand_closed": "--hand-closed", "held": "--hold", "start_arm": "--start",
          "palm_frame": "--palm-frame", "sensors": "--sensors", "frames": "--frame"}


def _flag(o: InitOptions, exc: ModelError) -> str:
    """The flag a description error comes from (a frame made by ``--palm-frame NAME=...`` is that
    flag's); ``--arm-urdf`` for the URDFs themselves."""
    if exc.key == "frames" and exc.item == o.palm_frame:
        return "--palm-frame"
    if exc.key == "arm.joints" and not o.arm_joints:
        return "--hand-joints"         # the arm joints were the URDF's other joints
    return _FLAGS.get(exc.key or "", "--arm-urdf")


def create_robot(options: InitOptions, out: str | Path) -> tuple[Path, dict[str, Any]]:
    """``robot init`` without the command line: claim ``out`` (new or empty, else ConfigError
    naming ``--out``), write the description into a staging folder and publish it whole
    (nothing is left behind on a failure). Returns the description's path and the summary of
    :func:`init_robot`."""
    from ..storage.folders import claim, publish, staging

    target = claim(str(out), "robot-init", "--out")
    with staging(target) as tmp:
        try:
            summary = init_robot(options, tmp)
        except ModelError as exc:
            problem = exc.problem if exc.key else str(exc)
            if exc.key and problem.startswith(f"{exc.key}: "):
                problem = problem[len(exc.key) + 2:]
            raise ConfigError(_flag(options, exc), problem) from None
        publish(tmp, target)
    return Path(out) / f"{options.name}.yaml", summary
