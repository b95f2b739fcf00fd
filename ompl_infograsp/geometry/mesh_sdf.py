"""A signed-distance grid of a closed triangle mesh, built once from coal, evaluated batched.

The observation model ``h(x, p^i)`` (Sec. II.A) and the objective J need the signed distance from
every sensor sphere at every waypoint to the object at every particle pose: thousands of
(sensor, particle) pairs per edge, far too many for a Python loop of ``coal.distance`` (about
3.4 us per call through ``coal.ComputeDistance``). So, once per object (in its own frame):

* **Grid.** A regular grid of spacing ``h`` (``Mesh.sdf_resolution``, default 2.5 mm) over the
  mesh's bounding box grown by ``Mesh.sdf_margin`` (default 6 cm) on every side.
* **Magnitude** at each node: coal's distance from the node (a zero-radius ``coal.Sphere``) to
  the mesh's BVH (``coal.ComputeDistance``), i.e. the exact distance to the nearest triangle;
  shared among worker processes when one would take over 3 s (:mod:`.surface_distances`: the
  mug's 1.45 M nodes 13.9 -> 7.9 s on 2 CPUs, the same values).
  coal's BVH distance is unsigned (measured: a point inside a closed BVH gets its positive
  distance to the surface), hence:
* **Sign** by ray casting, with numpy on the triangles: from each node, rays along +x, +y and +z
  (each axis shifted by a tiny irrational offset, so a ray never passes exactly through an edge or
  a vertex of a mesh whose vertices sit on round coordinates); each ray's winding number is the
  signed count of the triangles it crosses (+1 leaving through an outward face, -1 entering);
  a node is inside if it is positive for at least two of the three rays (a majority vote: one
  grazing ray cannot flip a sign). For a single closed surface this is the crossing parity; for
  closed parts that overlap (a handle sunk into a wall) it is their union. (Inside such an
  overlap the magnitude is the distance to the nearest triangle, buried ones included, so
  penetration depths there are underestimated; outside, buried triangles are never nearer than
  the true surface, so outside distances are exact.) Columns of nodes share a ray line, so the cost is
  O(columns x triangles) per axis, not O(nodes x triangles).
* **Evaluation**: trilinear interpolation of the node values, batched over any array of points
  (8 corner reads per point from the node array, z-neighbours adjacent).
  Outside the grid: the value at the nearest grid point plus the distance to the grid box (an
  upper bound of the true distance by the 1-Lipschitz property; every such point is at least
  ``sdf_margin`` from the object, beyond the observation model's ``d_max``).

Error (documented, tested in tests/geometry/test_mesh.py against direct ``coal.distance``): zero on
planar faces away from edges; at most about ``h^2 / (8 rho)`` near a surface of curvature radius
``rho``; largest within one cell of a convex edge or corner (up to about ``0.3 h``) and on the
interior's medial surface (up to about ``h / 2``, in the middle of a thin wall), where the distance
field has a kink. Measured at h = 2.5 mm on the
shipped objects (2,000+ random points within 5 cm of the surface): max error below 1 mm, mean
about 0.05 mm (see the test's output and README "Objects").

The grid is cached on disk under ``$OMPL_INFOGRASP_CACHE`` or ``$XDG_CACHE_HOME/ompl_infograsp``
(default ``~/.cache/ompl_infograsp``), one ``.npz`` per (file hash, scale, origin, grid options),
written atomically. A build is logged (``logging``, INFO; the command shows it on stderr): it
takes seconds for the shipped objects and up to a minute on a mesh of 100k triangles in one
process (divided by the usable CPUs, :mod:`.surface_distances`).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..storage.folders import atomic_file
from .surface_distances import coal_unsigned_distances, unsigned_distances

__all__ = ["MeshSDF", "MAX_NODES", "cache_dir", "finest_fitting", "grid_layout", "ray_inside",
           "coal_unsigned_distances"]

_log = logging.getLogger(__name__)

#: irrational offsets of the parity rays (in units of the grid spacing)
_JITTER = (0.000137 * np.sqrt(2.0), 0.000173 * np.sqrt(3.0), 0.000119 * np.sqrt(5.0))


def cache_dir() -> Path:
    """The user cache folder of the SDF grids (never inside the package or the user's folders)."""
    env = os.environ.get("OMPL_INFOGRASP_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ompl_infograsp"


def read_cache(path: Path) -> dict[str, NDArray[Any]] | None:
    """Every array of the cache file ``path`` (``.npz``), or ``None`` if it is absent or damaged:
    an empty or truncated file (copied, or left by a full disk) raised EOFError / BadZipFile, a
    traceback, on every later run. The SDF grids and the convex parts (``sim/convex_parts.py``)."""
    if not path.is_file():
        return None
    try:
        with np.load(path) as f:
            return {k: f[k] for k in f.files}
    except Exception:                 # whatever numpy / zipfile raise on a damaged file
        return None


def _read_cached(path: Path, h: float) -> tuple[NDArray[np.float64], float, NDArray[np.float64]] | None:
    """``(lo, h, values)`` of a cached grid, or ``None`` (a miss: rebuilt and replaced) if the
    file is absent, damaged (:func:`read_cache`) or not a whole grid of spacing ``h``."""
    f = read_cache(path)
    if f is None:
        return None
    try:
        lo, step, values = np.asarray(f["lo"], float), float(f["h"]), np.asarray(f["values"], float)
    except (KeyError, TypeError, ValueError):     # a field missing or of the wrong shape
        return None
    if lo.shape != (3,) or values.ndim != 3 or min(values.shape) < 2 or not np.isclose(step, h) \
            or not (np.isfinite(lo).all() and np.isfinite(values).all()):
        return None
    return lo, step, values


def winding_number(points: NDArray[np.float64], tris: NDArray[np.float64]) -> NDArray[np.float64]:
    """Generalised winding number of each point (N, 3) w.r.t. a closed outward mesh (F, 3, 3):
    the sum of the triangles' signed solid angles / 4 pi (Van Oosterom & Strackee), about 1
    inside and 0 outside. O(N F): the independent reference of the inside test (tests)."""
    p = np.asarray(points, dtype=float)
    out = np.empty(len(p))
    for s in range(0, len(p), 256):
        a = tris[None, :, 0] - p[s:s + 256, None]
        b = tris[None, :, 1] - p[s:s + 256, None]
        c = tris[None, :, 2] - p[s:s + 256, None]
        la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
        num = np.einsum("nfi,nfi->nf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("nfi,nfi->nf", a, b) * lc
               + np.einsum("nfi,nfi->nf", b, c) * la + np.einsum("nfi,nfi->nf", c, a) * lb)
        out[s:s + 256] = 2.0 * np.arctan2(num, den).sum(axis=1) / (4 * np.pi)
    return out


def _axis_crossings(tris: NDArray[np.float64], axis: int, a_vals: NDArray[np.float64],
                    b_vals: NDArray[np.float64], along: NDArray[np.float64],
                    jitter: tuple[float, float]) -> NDArray[np.bool_]:
    """Inside test by the winding number of rays along ``axis`` (towards +) from every node.

    The ray lines are the (a, b) pairs of the two other axes (``a_vals`` x ``b_vals``, shifted by
    ``jitter``); ``along`` are the nodes' coordinates on ``axis``. Returns (Na, Nb, Nalong) bool,
    True where the signed count of the crossings beyond the node (+1 leaving through an outward
    triangle, -1 entering) is positive: the winding number, which for one closed surface is the
    parity and for overlapping closed parts (a mug's handle sunk into its wall) their union.
    """
    ia, ib = [i for i in range(3) if i != axis]
    pa, pb, pc = tris[:, :, ia], tris[:, :, ib], tris[:, :, axis]      # (F, 3) each
    A, B = np.meshgrid(a_vals + jitter[0], b_vals + jitter[1], indexing="ij")
    A, B = A.ravel(), B.ravel()
    out = np.zeros((A.size, along.size), dtype=np.int32)
    handed = 1.0 if axis != 1 else -1.0          # (a, b, axis) right-handed for z and x, not y
    x0, y0 = pa[:, 0], pb[:, 0]
    e1a, e1b = pa[:, 1] - x0, pb[:, 1] - y0
    e2a, e2b = pa[:, 2] - x0, pb[:, 2] - y0
    det = e1a * e2b - e2a * e1b                                         # (F,)
    nz = np.abs(det) > 1e-18
    x0, y0, e1a, e1b, e2a, e2b, det = (v[nz] for v in (x0, y0, e1a, e1b, e2a, e2b, det))
    c0, c1, c2 = pc[nz, 0], pc[nz, 1] - pc[nz, 0], pc[nz, 2] - pc[nz, 0]
    lo_a, hi_a = pa[nz].min(1), pa[nz].max(1)
    lo_b, hi_b = pb[nz].min(1), pb[nz].max(1)
    chunk = max(1, 4_000_000 // max(1, len(det)))
    for s in range(0, A.size, chunk):
        a = A[s:s + chunk, None]
        b = B[s:s + chunk, None]
        cand = (a >= lo_a) & (a <= hi_a) & (b >= lo_b) & (b <= hi_b)   # (C, F) bbox prefilter
        ci, fi = np.nonzero(cand)
        if ci.size == 0:
            continue
        da, db = A[s + ci] - x0[fi], B[s + ci] - y0[fi]
        u = (da * e2b[fi] - e2a[fi] * db) / det[fi]
        v = (e1a[fi] * db - da * e1b[fi]) / det[fi]
        hit = (u >= 0) & (v >= 0) & (u + v <= 1)
        ci, fi, u, v = ci[hit], fi[hit], u[hit], v[hit]
        zc = c0[fi] + u * c1[fi] + v * c2[fi]                          # crossing coordinate
        sg = np.where(det[fi] * handed > 0, 1, -1)                     # leaving (+1) / entering
        # winding beyond each node: per column, signed crossings sorted along the ray
        order = np.lexsort((zc, ci))
        ci, zc, sg = ci[order], zc[order], sg[order]
        cols, starts, counts = np.unique(ci, return_index=True, return_counts=True)
        for c, st, n in zip(cols, starts, counts):
            cs = np.concatenate([[0], np.cumsum(sg[st:st + n])])
            out[s + c] = cs[-1] - cs[np.searchsorted(zc[st:st + n], along, side="right")]
    return (out > 0).reshape(a_vals.size, b_vals.size, along.size)


def ray_inside(tris: NDArray[np.float64], xs: NDArray[np.float64],
                      ys: NDArray[np.float64], zs: NDArray[np.float64],
                      h: float) -> NDArray[np.bool_]:
    """Inside test of every node of the grid ``xs x ys x zs`` (nx, ny, nz): majority vote of the
    rays' winding numbers along +x, +y, +z (module doc)."""
    j = [v * h for v in _JITTER]
    in_z = _axis_crossings(tris, 2, xs, ys, zs, (j[0], j[1]))                     # (nx, ny, nz)
    in_x = _axis_crossings(tris, 0, ys, zs, xs, (j[1], j[2])).transpose(2, 0, 1)  # (ny,nz,nx)->
    in_y = _axis_crossings(tris, 1, xs, zs, ys, (j[0], j[2])).transpose(0, 2, 1)  # (nx,nz,ny)->
    votes = in_z.astype(np.int8) + in_x + in_y
    return votes >= 2


#: The most nodes a grid may have (checked when the mesh is read, :func:`check_grid_size`): about
#: 80 bytes a node while it is built (1.6 GB) and 3.4 us of coal distance each (over a minute);
#: the shipped objects have 0.9 to 1.5 million.
MAX_NODES = 20_000_000


def grid_layout(vmin: NDArray[np.float64], vmax: NDArray[np.float64], h: float,
                margin: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The grid's first node and its node counts (3,) for a mesh of bounding box (vmin, vmax)."""
    lo = np.asarray(vmin, dtype=float) - margin
    hi = np.asarray(vmax, dtype=float) + margin
    return lo, np.ceil((hi - lo) / h).astype(np.int64) + 1


def finest_fitting(vmin: NDArray[np.float64], vmax: NDArray[np.float64], margin: float,
                     limit: int = MAX_NODES) -> float:
    """The finest spacing [m] (rounded up to 0.1 mm) whose grid has at most ``limit`` nodes."""
    h = 1e-4
    while int(np.prod(grid_layout(vmin, vmax, h, margin)[1])) > limit:
        h += 1e-4
    return round(h, 4)


class MeshSDF:
    """Signed distance [m] to a closed mesh (negative inside) from a coal-built grid (module doc).

    ``lo`` (3,) is the grid's first node, ``h`` its spacing, ``values`` (nx, ny, nz) the signed
    distances at the nodes (C order: a node's z-neighbour is adjacent in memory).
    """

    def __init__(self, lo: NDArray[np.float64], h: float, values: NDArray[np.float64]) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.h = float(h)
        self.inv_h = 1.0 / self.h
        self.values = np.ascontiguousarray(values, dtype=float)
        n = np.array(self.values.shape)
        self.n = n
        self.hi = self.lo + (n - 1) * self.h
        self._flat = self.values.ravel()
        self._s0 = int(n[1] * n[2])
        self._s1 = int(n[2])
        self._umax = (n - 1).astype(float)

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(cls, tris: NDArray[np.float64], bvh: Any, h: float, margin: float) -> "MeshSDF":
        """Build from triangles (F, 3, 3) and their coal BVH (module doc)."""
        lo, n = grid_layout(tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0), h, margin)
        xs, ys, zs = (lo[i] + h * np.arange(n[i]) for i in range(3))
        X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
        pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
        mag = unsigned_distances(tris, bvh, pts).reshape(tuple(n))
        inside = ray_inside(tris, xs, ys, zs, h)
        return cls(lo, h, np.where(inside, -mag, mag))

    @classmethod
    def for_mesh(cls, mesh: Any) -> "MeshSDF":
        """The grid of a :class:`~ompl_infograsp.model.shapes.Mesh`, from the disk cache if present."""
        path = cache_dir() / "sdf" / f"{mesh.cache_key()}.npz"
        cached = _read_cached(path, mesh.sdf_resolution)
        if cached is not None:
            return cls(*cached)
        _, n = grid_layout(mesh.vertices.min(axis=0), mesh.vertices.max(axis=0), mesh.sdf_resolution,
                           mesh.sdf_margin)
        _log.info("building the signed-distance grid of %s (%s triangles, %s nodes at %g m); once, "
                  "then read from %s", Path(mesh.file).name, f"{len(mesh.faces):,}", f"{int(np.prod(n)):,}",
                  mesh.sdf_resolution, path.parent)
        sdf = cls.build(mesh.triangles, mesh.to_coal(), mesh.sdf_resolution, mesh.sdf_margin)
        try:
            with atomic_file(path, "wb") as fh:
                np.savez(fh, lo=sdf.lo, h=np.float64(sdf.h), values=sdf.values)
        except OSError:
            pass                      # a read-only cache folder: keep the grid in memory only
        return sdf

    # ------------------------------------------------------------------ queries
    def distance_xyz(self, x: NDArray[np.float64], y: NDArray[np.float64],
                     z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distances at points given as three equal-shape coordinate arrays (object
        frame); returns their shape. Trilinear inside the grid, far field outside (module doc)."""
        shape = np.shape(x)
        u = (np.ravel(x) - self.lo[0]) * self.inv_h
        v = (np.ravel(y) - self.lo[1]) * self.inv_h
        w = (np.ravel(z) - self.lo[2]) * self.inv_h
        uc = np.clip(u, 0.0, self._umax[0])
        vc = np.clip(v, 0.0, self._umax[1])
        wc = np.clip(w, 0.0, self._umax[2])
        i = np.minimum(uc.astype(np.intp), int(self.n[0]) - 2)
        j = np.minimum(vc.astype(np.intp), int(self.n[1]) - 2)
        k = np.minimum(wc.astype(np.intp), int(self.n[2]) - 2)
        fx = uc - i
        fy = vc - j
        fz = wc - k
        i *= self._s0
        j *= self._s1
        i += j
        i += k                                               # flat index of corner (0, 0, 0)
        g, s0, s1 = self._flat, self._s0, self._s1
        a00 = g[i] + fz * (g[i + 1] - g[i])
        a01 = g[i + s1] + fz * (g[i + s1 + 1] - g[i + s1])
        a10 = g[i + s0] + fz * (g[i + s0 + 1] - g[i + s0])
        a11 = g[i + s0 + s1] + fz * (g[i + s0 + s1 + 1] - g[i + s0 + s1])
        b0 = a00 + fy * (a01 - a00)
        b1 = a10 + fy * (a11 - a10)
        d = b0 + fx * (b1 - b0)
        out_u = u - uc
        out_v = v - vc
        out_w = w - wc
        far = (out_u != 0) | (out_v != 0) | (out_w != 0)
        if far.any():
            d[far] += self.h * np.sqrt(out_u[far] ** 2 + out_v[far] ** 2 + out_w[far] ** 2)
        return d.reshape(shape)

    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distances at points (..., 3) in the object frame."""
        p = np.asarray(points, dtype=float)
        return self.distance_xyz(p[..., 0], p[..., 1], p[..., 2])

    def gradient(self, points: NDArray[np.float64], eps: float | None = None) -> NDArray[np.float64]:
        """Unit outward normals (..., 3): central differences of the field (step ``h/2``)."""
        p = np.asarray(points, dtype=float)
        e = 0.5 * self.h if eps is None else eps
        g = np.stack([self.distance(p + e * np.eye(3)[i]) - self.distance(p - e * np.eye(3)[i])
                      for i in range(3)], axis=-1)
        return g / np.maximum(np.linalg.norm(g, axis=-1, keepdims=True), 1e-12)
