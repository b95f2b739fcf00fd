"""Object shapes beyond the cylinder: a capsule and a triangle mesh (OBJ/STL), and the config's
``scene.object`` section turned into a shape.

Shapes (all in the object frame; the config's ``position``/``rpy`` place that frame in the world):

* ``cylinder`` {radius, height}, ``box`` {size}, ``sphere`` {radius}: :mod:`ompl_infograsp.model.scene`;
* ``capsule`` {radius, height}: :class:`Capsule`, axis local z, centred; ``height`` is the length
  of the cylindrical part (coal's convention), the total height is ``height + 2 radius``;
* ``mesh`` {file, scale, origin, sdf_resolution, sdf_margin, sha256}: :class:`Mesh`, read by
  coal's ``MeshLoader`` (assimp: OBJ, STL, ...), scaled (a number or 3 numbers), then placed by
  ``origin`` {xyz, rpy} (the mesh file's frame in the object frame); ``sha256``, if given, must
  be the file's (result.json's ``config`` records it). The mesh must be a closed surface: every
  edge is used as often in one direction as in the other, i.e. by exactly two triangles, or by
  4, 6, ... where closed parts touch along it (:func:`mesh_edges_ok`, checked here with numpy
  after merging coincident vertices and dropping degenerate triangles and repeats of a
  triangle), so inside/outside is defined (the signed
  distance of :mod:`ompl_infograsp.geometry.mesh_sdf`).

``file`` is a path relative to the config file's folder, an absolute path, or ``package://...``
(example-robot-data's share folder, as for robots). Every problem is a ``ConfigError`` naming
``scene.object.file`` (missing, unreadable, not a mesh, empty, not watertight), but a size
outside [``MIN_OBJECT_SIZE``, ``MAX_OBJECT_SIZE``] after scale names ``scene.object.scale``
and a signed-distance grid beyond ``mesh_sdf.MAX_NODES`` names ``scene.object.sdf_resolution``.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import coal
import numpy as np
import pinocchio as pin

from .. import validate
from ..errors import ConfigError, ModelError
from .resources import captured_stderr
from ..geometry.mesh_sdf import MAX_NODES, finest_fitting, grid_layout
from ..geometry.surface_distances import bvh_arrays

__all__ = ["Capsule", "Mesh", "load_mesh", "mesh_edges_ok", "object_shape", "OBJECT_SHAPES",
           "object_record", "grasp_axis"]

OBJECT_SHAPES = ("cylinder", "box", "sphere", "capsule", "mesh")
FILE_KEY = "scene.object.file"
#: An object's size [m] (a mesh's largest extent after ``scale``, a primitive's dimensions): a
#: hand grasps nothing outside it, and a mesh beyond it is almost always in other units (a
#: millimetre file read as metres fills the workspace and puts the robot "in collision").
MIN_OBJECT_SIZE = 0.005
MAX_OBJECT_SIZE = 2.0


def _dims(size: np.ndarray) -> str:
    unit, f = ("m", 1.0) if size.max() >= 0.1 else ("mm", 1e3)
    return " x ".join(f"{v * f:.4g}" for v in size) + f" {unit}"


@dataclass(frozen=True)
class Capsule:
    """A capsule: the points within ``radius`` of the segment z in [-height/2, height/2] (local z
    axis, centred). ``height`` is the cylindrical part's length (coal's ``Capsule(radius, lz)``)."""

    kind: ClassVar[str] = "capsule"

    radius: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", validate.number("radius", self.radius, lo=0.0, lo_open=True))
        object.__setattr__(self, "height", validate.number("height", self.height, lo=0.0))

    def to_coal(self) -> coal.Capsule:
        return coal.Capsule(self.radius, self.height)


def _merge_vertices(tris: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) from triangle corners (F, 3, 3), coincident corners
    (within ``tol`` after rounding to a ``tol`` grid) merged into one vertex."""
    corners = tris.reshape(-1, 3)
    keys = np.round(corners / tol).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return corners[first], inverse.reshape(-1, 3)


def _drop_repeated_triangles(faces: np.ndarray) -> np.ndarray:
    """``faces`` without the repeats of a triangle (the same vertices in the same cyclic order:
    some exporters, e.g. MeshLab's, write a surface twice), first occurrences in file order. A
    closed surface never holds such a repeat, so nothing else changes."""
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return f
    canon = np.take_along_axis(f, (np.argmin(f, axis=1)[:, None] + np.arange(3)) % 3, axis=1)
    _, first = np.unique(canon, axis=0, return_index=True)
    return f[np.sort(first)]


def _drop_degenerate_triangles(faces: np.ndarray) -> np.ndarray:
    """``faces`` without its degenerate triangles (two corners merged into one vertex: a sliver
    of an STL export, or corners within the merge tolerance). Such a triangle bounds no area, and
    its two remaining edges cancel (a -> b and b -> a), so a closed surface stays closed."""
    f = np.asarray(faces, dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3:
        return f
    return f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]


def mesh_edges_ok(faces: np.ndarray) -> tuple[bool, str]:
    """Whether a triangle mesh is a closed oriented surface for inside/outside purposes: no
    degenerate triangle, and every undirected edge used as often in one direction as in the
    other. A simple (2-manifold) surface has each edge in exactly two triangles, one per
    direction; closed parts that touch along an edge (the convex hulls of a V-HACD or CoACD
    decomposition, a body pinched at an edge) have it in 4, 6, ... triangles, half each way.
    Either way the surface bounds a region and every ray's winding number (the sign of
    :mod:`ompl_infograsp.geometry.mesh_sdf`) is defined. Returns (ok, problem)."""
    f = np.asarray(faces, dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        return False, "has no triangles"
    if np.any((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])):
        return False, "has degenerate triangles (repeated vertices)"
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    undirected, inverse = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse, minlength=len(undirected))
    if np.any(counts % 2):
        n_open = int(np.sum(counts == 1))
        n_odd = int(np.sum((counts % 2 == 1) & (counts > 1)))
        return False, (f"is not watertight: {n_open} edge(s) in one triangle only, {n_odd} in an odd "
                       f"number (3, 5, ...) of triangles (a closed surface has every edge in 2 "
                       f"triangles, or 4, 6, ... where closed parts touch)")
    forward = np.bincount(inverse, weights=(directed[:, 0] < directed[:, 1]), minlength=len(undirected))
    if np.any(2 * forward != counts):
        return False, "is not consistently oriented (an edge used twice in the same direction)"
    return True, ""


def _orient_components(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``faces`` with every closed part facing outwards. Each connected part (triangles sharing
    vertices) that lies inside no other part is turned outwards if its triangles face inwards (a
    mirrored part of a CAD assembly is exported inside out; the whole file's volume can still be
    positive). A part inside another one (every sampled vertex of it: winding number of that
    part's surface > 1/2) keeps its orientation relative to the outermost part holding it: a
    cavity written inwards stays a cavity, a solid inside a solid stays their union."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from ..geometry.mesh_sdf import winding_number

    f = np.asarray(faces, dtype=np.int64)
    nv = len(vertices)
    adj = coo_matrix((np.ones(2 * len(f)), (np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])), shape=(nv, nv))
    _, label = connected_components(adj, directed=False)
    comp = label[f[:, 0]]
    parts = np.unique(comp)
    t = vertices[f]
    six_vol = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2]))
    if len(parts) == 1:
        return f if six_vol.sum() >= 0 else f[:, [0, 2, 1]]
    vol = np.array([six_vol[comp == c].sum() for c in parts])
    vidx = [np.unique(f[comp == c]) for c in parts]
    lo = np.array([vertices[v].min(axis=0) for v in vidx])
    hi = np.array([vertices[v].max(axis=0) for v in vidx])
    outermost = np.arange(len(parts))          # per part: the largest part holding it (itself if none)
    for i in range(len(parts)):
        held = np.nonzero(np.all(lo <= lo[i], axis=1) & np.all(hi >= hi[i], axis=1))[0]
        sample = vertices[vidx[i][np.linspace(0, len(vidx[i]) - 1, min(32, len(vidx[i]))).astype(int)]]
        for j in held[np.argsort(-np.abs(vol[held]))]:
            if j == i:
                continue
            w = winding_number(sample, t[comp == parts[j]])
            if np.all(np.abs(w) > 0.5):
                outermost[i] = j
                break
    flip = vol[outermost] < 0
    out = f.copy()
    rows = flip[np.searchsorted(parts, comp)]
    out[rows] = out[rows][:, [0, 2, 1]]
    return out


@dataclass(frozen=True, eq=False)
class Mesh:
    """A closed triangle mesh in the object frame (scale and origin applied).

    Attributes:
        file: the resolved path that was read; ``uri``: as written in the config.
        scale: (3,) scale applied to the file's coordinates; ``origin_xyz``/``origin_rpy``: the
            file frame in the object frame.
        sha256: hash of the file's bytes (with scale, origin and the SDF grid options, the key of
            the signed-distance cache).
        vertices (V, 3), faces (F, 3): the merged, outward-oriented triangle mesh.
        sdf_resolution / sdf_margin: grid spacing [m] and padding [m] of its signed-distance grid.
    """

    kind: ClassVar[str] = "mesh"

    file: str
    uri: str
    scale: tuple[float, float, float]
    origin_xyz: tuple[float, float, float]
    origin_rpy: tuple[float, float, float]
    sha256: str
    vertices: np.ndarray
    faces: np.ndarray
    sdf_resolution: float = 0.0025
    sdf_margin: float = 0.06
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the BVH and the grid (rebuilt / read from the disk cache on use), so a
        config with a mesh goes to worker processes."""
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def triangles(self) -> np.ndarray:
        """(F, 3, 3) triangle corners."""
        return self.vertices[self.faces]

    def to_coal(self) -> coal.BVHModelOBBRSS:
        """coal's BVH of the triangles (one per Mesh, reused)."""
        if "bvh" not in self._cache:
            m = coal.BVHModelOBBRSS()
            m.beginModel(len(self.faces), len(self.vertices))
            m.addVertices(np.ascontiguousarray(self.vertices))
            m.addTriangles(np.ascontiguousarray(self.faces, dtype=np.int64))
            m.endModel()
            self._cache["bvh"] = m
        return self._cache["bvh"]

    def sdf(self) -> Any:
        """The signed-distance grid (:class:`ompl_infograsp.geometry.mesh_sdf.MeshSDF`), built once (and
        cached on disk by the file's hash, scale, origin and grid options)."""
        if "sdf" not in self._cache:
            from ..geometry.mesh_sdf import MeshSDF
            self._cache["sdf"] = MeshSDF.for_mesh(self)
        return self._cache["sdf"]

    @property
    def volume(self) -> float:
        t = self.triangles
        return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)

    @property
    def centroid(self) -> np.ndarray:
        """Volume centroid (divergence theorem over the closed surface)."""
        t = self.triangles
        v = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) / 6.0
        return (v[:, None] * t.sum(axis=1) / 4.0).sum(axis=0) / v.sum()

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @property
    def bounding_radius(self) -> float:
        """Radius about the object-frame origin of a sphere holding every vertex."""
        return float(np.sqrt(np.max(np.sum(self.vertices ** 2, axis=1))))

    def geometry_hash(self) -> str:
        """SHA-256 of the triangles as read (vertices and oriented faces): with the file's hash in
        the cache keys, so a grid or convex parts cached from the same file read differently (an
        older loader that left a part inside out) are never reused."""
        if "geometry_hash" not in self._cache:
            h = hashlib.sha256(np.ascontiguousarray(self.vertices, dtype=np.float64).tobytes())
            h.update(np.ascontiguousarray(self.faces, dtype=np.int64).tobytes())
            self._cache["geometry_hash"] = h.hexdigest()
        return self._cache["geometry_hash"]

    def cache_key(self) -> str:
        """Hash of what determines the SDF grid."""
        blob = repr((self.sha256, self.geometry_hash(), self.scale, self.origin_xyz, self.origin_rpy,
                     self.sdf_resolution, self.sdf_margin, 1)).encode()
        return hashlib.sha256(blob).hexdigest()[:24]


def _resolve(uri: str, base_dir: Path | None) -> Path:
    """The existing mesh file ``uri`` names (``package://`` or a path relative to ``base_dir``)."""
    if uri.startswith("package://"):
        from .resources import example_robot_data_share
        try:
            base_dir, uri = example_robot_data_share(), uri[len("package://"):]
        except ModelError as exc:
            raise ConfigError(FILE_KEY, str(exc)) from None
    return validate.path(FILE_KEY, uri, base_dir=base_dir)


def _scale_text(sc: np.ndarray) -> str:
    return f"{sc[0]:g}" if np.all(sc == sc[0]) else "[" + ", ".join(f"{v:g}" for v in sc) + "]"


def load_mesh(uri: str | os.PathLike[str], scale: float | tuple[float, float, float] = 1.0,
              origin_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0),
              origin_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
              base_dir: Path | None = None, sdf_resolution: float = 0.0025,
              sdf_margin: float = 0.06, sha256: str | None = None) -> Mesh:
    """Read, scale, place and check a mesh file (module doc). ``ConfigError(scene.object.file)``
    on any problem; a part of the mesh whose triangles face inwards is turned outwards
    (:func:`_orient_components`). ``sha256``: the file's bytes must have this hash (a config
    recorded in result.json names the mesh it read)."""
    uri = validate.string(FILE_KEY, os.fspath(uri) if isinstance(uri, os.PathLike) else uri)   # a Path too
    path = _resolve(uri, base_dir)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(FILE_KEY, f"cannot read {path}: {exc.strerror}") from None
    if not data.strip():
        raise ConfigError(FILE_KEY, f"mesh file is empty: {path}")
    digest = hashlib.sha256(data).hexdigest()
    if sha256 is not None and sha256.lower() != digest:
        raise ConfigError("scene.object.sha256", f"{path} has changed since this config was recorded: "
                          f"its sha256 is {digest}, not {sha256}")
    sc = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy()
    try:
        with captured_stderr() as native:       # Eigen's warnings on NaN vertices: shown if the mesh is good
            bvh = coal.MeshLoader().load(str(path), sc)
    except (ValueError, RuntimeError) as exc:
        reason = str(exc).split("message:")[-1].strip().splitlines()
        why = reason[1] if len(reason) > 1 else (reason[0] if reason else "unreadable")
        raise ConfigError(FILE_KEY, f"not a readable mesh (OBJ/STL): {path}: {why}") from None
    n = int(bvh.num_tris)
    if n == 0:
        raise ConfigError(FILE_KEY, f"mesh has no triangles: {path}")
    verts, idx = bvh_arrays(bvh)
    tris = verts[idx]
    ext = float(np.max(np.ptp(verts, axis=0)))
    if not np.all(np.isfinite(tris)) or ext <= 0.0:
        raise ConfigError(FILE_KEY, f"mesh has non-finite or zero-extent vertices: {path}")
    size = np.ptp(verts, axis=0)
    if ext > MAX_OBJECT_SIZE:
        raise ConfigError("scene.object.scale", f"the mesh is {_dims(size)} (its file's units x scale "
                          f"{_scale_text(sc)}), larger than any graspable object ({MAX_OBJECT_SIZE:g} m); "
                          f"a file in millimetres needs scale: 0.001: {path}")
    if ext < MIN_OBJECT_SIZE:
        raise ConfigError("scene.object.scale", f"the mesh is {_dims(size)} (its file's units x scale "
                          f"{_scale_text(sc)}), smaller than any graspable object ({MIN_OBJECT_SIZE * 1e3:g} "
                          f"mm); scale is the factor from the file's units to metres: {path}")
    if native[0]:
        sys.stderr.write(native[0])
    vertices, faces = _merge_vertices(tris, tol=max(1e-9, 1e-7 * ext))
    faces = _drop_repeated_triangles(_drop_degenerate_triangles(faces))
    ok, problem = mesh_edges_ok(faces)
    if not ok:
        raise ConfigError(FILE_KEY, f"mesh {problem}: {path}")
    R = pin.rpy.rpyToMatrix(*np.asarray(origin_rpy, dtype=float))
    vertices = vertices @ R.T + np.asarray(origin_xyz, dtype=float)
    faces = _orient_components(vertices, faces)
    t = vertices[faces]
    vol = float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)
    if vol < 1e-12:
        raise ConfigError(FILE_KEY, f"mesh encloses no volume: {path}")
    _, nodes = grid_layout(vertices.min(axis=0), vertices.max(axis=0), sdf_resolution, sdf_margin)
    if int(np.prod(nodes)) > MAX_NODES:
        fit = finest_fitting(vertices.min(axis=0), vertices.max(axis=0), sdf_margin)
        raise ConfigError("scene.object.sdf_resolution",
                          f"the signed-distance grid of this {_dims(np.ptp(vertices, axis=0))} mesh at "
                          f"{sdf_resolution:g} m (with sdf_margin {sdf_margin:g} m) would have "
                          f"{int(np.prod(nodes)):,} nodes, more than {MAX_NODES:,}; use {fit:g} m or coarser")
    return Mesh(str(path), uri, tuple(float(v) for v in sc), tuple(float(v) for v in origin_xyz),
                tuple(float(v) for v in origin_rpy), digest,
                vertices, faces, float(sdf_resolution), float(sdf_margin))


_SHAPE_KEYS = {
    "cylinder": ("radius", "height"),
    "box": ("size",),
    "sphere": ("radius",),
    "capsule": ("radius", "height"),
    "mesh": ("file", "scale", "origin", "sdf_resolution", "sdf_margin", "sha256"),
}
#: keys every shape accepts
COMMON_KEYS = ("shape", "position", "rpy")


def object_shape(raw: dict[str, Any], base_dir: Path | None = None) -> Any:
    """The shape of a ``scene.object`` mapping (keys beyond ``COMMON_KEYS``: per shape, module
    doc). Missing dimensions take the defaults (cylinder r 0.04, h 0.2; box 0.08 x 0.08 x 0.2;
    sphere r 0.04; capsule r 0.04, h 0.12); a mesh needs ``file``."""
    from .scene import Box, Cylinder, Sphere

    kind = validate.choice("scene.object.shape", raw.get("shape", "cylinder"), OBJECT_SHAPES)
    extra = [k for k in raw if k not in COMMON_KEYS and k not in _SHAPE_KEYS[kind]]
    if extra:
        raise ConfigError(f"scene.object.{extra[0]}",
                          f"not a key of shape {kind}; valid: {', '.join(COMMON_KEYS + _SHAPE_KEYS[kind])}")

    def num(name: str, default: float, lo_open: bool = True) -> float:
        hi = MAX_OBJECT_SIZE / 2 if name == "radius" else MAX_OBJECT_SIZE     # [m]: a value in mm is refused
        return validate.number(f"scene.object.{name}", raw.get(name, default), lo=0.0, lo_open=lo_open, hi=hi)

    if kind == "cylinder":
        return Cylinder(num("radius", 0.04), num("height", 0.2))
    if kind == "box":
        return Box(validate.vector("scene.object.size", raw.get("size", [0.08, 0.08, 0.2]), 3, lo=1e-6,
                                   hi=MAX_OBJECT_SIZE))
    if kind == "sphere":
        return Sphere(num("radius", 0.04))
    if kind == "capsule":
        return Capsule(num("radius", 0.04), num("height", 0.12, lo_open=False))
    if "file" not in raw:
        raise ConfigError(FILE_KEY, "shape mesh needs a file (OBJ or STL path)")
    s = raw.get("scale", 1.0)
    if isinstance(s, (list, tuple)):
        scale = validate.vector("scene.object.scale", s, 3, lo=0.0, lo_open=True)
    else:
        scale = (validate.number("scene.object.scale", s, lo=0.0, lo_open=True),) * 3
    if min(scale) <= 0.0:
        raise ConfigError("scene.object.scale", f"must be > 0, got {s!r}")
    origin = {} if raw.get("origin") is None else raw["origin"]      # 0, false, [] are no mapping
    if not isinstance(origin, dict):
        raise ConfigError("scene.object.origin", f"must be a mapping {{xyz, rpy}}, got {origin!r}")
    bad = [k for k in origin if k not in ("xyz", "rpy")]
    if bad:
        raise ConfigError(f"scene.object.origin.{bad[0]}", "unknown key; valid: xyz, rpy")
    xyz = validate.vector("scene.object.origin.xyz", origin.get("xyz", [0.0, 0.0, 0.0]), 3)
    rpy = validate.vector("scene.object.origin.rpy", origin.get("rpy", [0.0, 0.0, 0.0]), 3)
    res = validate.number("scene.object.sdf_resolution", raw.get("sdf_resolution", 0.0025),
                          lo=0.0005, hi=0.05)
    margin = validate.number("scene.object.sdf_margin", raw.get("sdf_margin", 0.06), lo=0.0, hi=1.0)
    sha = raw.get("sha256")
    if sha is not None and not (isinstance(sha, str) and len(sha) == 64
                                and all(c in "0123456789abcdefABCDEF" for c in sha)):
        raise ConfigError("scene.object.sha256", f"must be the file's SHA-256 (64 hex digits), got {sha!r}")
    return load_mesh(validate.string(FILE_KEY, raw["file"]), scale, xyz, rpy, base_dir, res, margin, sha)


def object_record(shape: Any) -> dict[str, Any]:
    """The shape as JSON-ready data for result.json's ``object`` (``shape`` + dimensions; a mesh
    adds its file, sha256, scale, origin, grid options and the triangles for the figure and the
    HTML view). Without ``uri``, ``vertices`` and ``faces`` it is a valid ``scene.object``."""
    name = getattr(shape, "kind", None)
    if name == "cylinder":
        return {"shape": "cylinder", "radius": float(shape.radius), "height": float(shape.height)}
    if name == "capsule":
        return {"shape": "capsule", "radius": float(shape.radius), "height": float(shape.height)}
    if name == "box":
        return {"shape": "box", "size": [float(v) for v in shape.size]}
    if name == "sphere":
        return {"shape": "sphere", "radius": float(shape.radius)}
    if name == "mesh":
        return {"shape": "mesh", "file": shape.file, "uri": shape.uri, "sha256": shape.sha256,
                "scale": list(shape.scale),
                "origin": {"xyz": list(shape.origin_xyz), "rpy": list(shape.origin_rpy)},
                "sdf_resolution": shape.sdf_resolution, "sdf_margin": shape.sdf_margin,
                "vertices": np.round(shape.vertices, 6).tolist(),
                "faces": shape.faces.tolist()}
    raise TypeError(f"unknown object shape {type(shape).__name__}")


def shape_height(shape: Any) -> float:
    """Vertical extent [m] of the shape in its frame (for the figure's axis and the grasp)."""
    name = getattr(shape, "kind", None)
    if name == "cylinder":
        return float(shape.height)
    if name == "capsule":
        return float(shape.height + 2 * shape.radius)
    if name == "box":
        return float(shape.size[2])
    if name == "sphere":
        return float(2 * shape.radius)
    lo, hi = shape.aabb
    return float(hi[2] - lo[2])



def nearest_surface(shape: Any, rotation: np.ndarray, translation: np.ndarray,
                    points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For world points (N, 3) and the object at (rotation, translation): the nearest points of
    the object's surface (coal's nearest points, world), the outward unit surface normals there
    (world), and the signed distances of the points (negative inside).

    coal supplies the nearest point (a zero-radius sphere against the object's coal geometry:
    the BVH for a mesh, the primitive otherwise); the normal is the direction from it to the
    point, flipped for a point inside (the sign: the mesh's signed-distance grid, a primitive's
    closed form). A point (almost) on the surface takes the gradient of the signed distance.
    """
    from ..geometry.distances import sensor_object_distances

    R = np.asarray(rotation, dtype=float)
    t = np.asarray(translation, dtype=float).reshape(3)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    geom = shape.to_coal()
    obj_tf = coal.Transform3s(np.ascontiguousarray(R), np.ascontiguousarray(t))
    sph = coal.Sphere(0.0)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    sd = sensor_object_distances(p[None], np.zeros(len(p)), R[None], t[None], shape)[0, :, 0]
    near = np.empty_like(p)
    normals = np.empty_like(p)
    for i, q in enumerate(p):
        res = coal.DistanceResult()
        coal.distance(sph, coal.Transform3s(np.eye(3), q), geom, obj_tf, req, res)
        near[i] = res.getNearestPoint2()
        v = q - near[i]
        n = float(np.linalg.norm(v))
        if n > 1e-6:
            normals[i] = (v / n) * (1.0 if sd[i] >= 0 else -1.0)
        else:                                  # on the surface: gradient of the signed distance
            e = 1e-4
            g = np.array([sensor_object_distances((q + e * np.eye(3)[j])[None, None], np.zeros(1), R[None], t[None], shape)[0, 0, 0]
                          - sensor_object_distances((q - e * np.eye(3)[j])[None, None], np.zeros(1), R[None], t[None], shape)[0, 0, 0]
                          for j in range(3)])
            normals[i] = g / max(float(np.linalg.norm(g)), 1e-12)
    return near, normals, sd


def support(shape: Any, rotation: np.ndarray, translation: np.ndarray, direction: np.ndarray) -> Any:
    """The support function ``max_{x in shape} x . d`` [m] of the shape at the pose (rotation,
    translation) along the world direction ``d`` (unit; or (M, 3) of them, giving (M,)): the
    closed forms of the primitives at any orientation, a mesh's farthest vertex."""
    R = np.asarray(rotation, dtype=float)
    d = np.asarray(direction, dtype=float)
    dirs = d.reshape(-1, 3)
    c = dirs @ np.asarray(translation, dtype=float).reshape(3)
    local = dirs @ R                                   # the directions in the shape's frame
    kind = getattr(shape, "kind", None)
    az = np.abs(local[:, 2])
    if kind == "cylinder":
        out = c + 0.5 * float(shape.height) * az + float(shape.radius) * np.sqrt(np.maximum(0.0, 1.0 - az * az))
    elif kind == "capsule":
        out = c + 0.5 * float(shape.height) * az + float(shape.radius)
    elif kind == "sphere":
        out = c + float(shape.radius)
    elif kind == "box":
        out = c + 0.5 * (np.abs(local) @ np.asarray(shape.size, dtype=float))
    else:
        out = c + np.max(np.asarray(shape.vertices, dtype=float) @ local.T, axis=0)
    return float(out[0]) if d.ndim == 1 else out


def top_height(shape: Any, rotation: np.ndarray, translation: np.ndarray) -> float:
    """World height [m] of the shape's highest point at the pose: :func:`support` along +z."""
    return support(shape, rotation, translation, np.array([0.0, 0.0, 1.0]))


def narrowest_horizontal(shape: Any, rotation: np.ndarray, translation: np.ndarray,
                         samples: int = 180) -> tuple[np.ndarray, float]:
    """The horizontal unit direction across which the shape at the pose is narrowest, and that
    width [m] (``support(d) + support(-d)``): the minimum over ``samples`` directions in
    [0, pi) and the horizontal projections of the shape's own axes (where a box's footprint, or
    any prism's standing upright, is narrowest exactly)."""
    R = np.asarray(rotation, dtype=float)
    axes = [math.atan2(R[1, i], R[0, i]) for i in range(3) if math.hypot(R[0, i], R[1, i]) > 1e-9]
    yaws = np.concatenate([np.linspace(0.0, math.pi, samples, endpoint=False), axes])
    dirs = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
    widths = support(shape, R, translation, dirs) + support(shape, R, translation, -dirs)
    i = int(np.argmin(widths))
    return dirs[i], float(widths[i])


def grasp_axis(shape: Any, rotation: np.ndarray) -> np.ndarray:
    """The world unit axis a grasp is taken about at an object pose of world rotation
    ``rotation``: the side grasp's palm y lies along it, and a contact is lateral (a side, not a
    cap) if its normal is at least 60 deg from it (``grasp/quality.py``).

    A cylinder or a capsule has an axis of its own (its frame's z, where its caps are), wherever
    it points: a cylinder lying on the table is grasped about its length. A box, a sphere or a
    mesh has none: the axis is the world vertical. Before, it was the object frame's z for every
    shape, so the verdict on the same closed hand around the same object depended on how the frame
    was written: a y-up mesh (pybullet's duck) stood up with ``scene.object.rpy`` [pi/2, 0, 0]
    had its side contacts judged as caps and the palm on its top as lateral, while the same duck
    stood up with ``scene.object.origin.rpy`` passed; a box of size (a, b, c) rolled by 90 deg
    failed where the box (a, c, b) passed."""
    R = np.asarray(rotation, dtype=float)
    if getattr(shape, "kind", None) in ("cylinder", "capsule"):
        return R[:, 2] / np.linalg.norm(R[:, 2])
    return np.array([0.0, 0.0, 1.0])


def grasp_centre(shape: Any) -> np.ndarray:
    """The point (object frame) whose vertical axis a side grasp approaches: the volume centroid
    of a mesh, the origin of a primitive (their centroid)."""
    if isinstance(shape, Mesh):
        return shape.centroid
    return np.zeros(3)
