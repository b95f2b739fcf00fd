"""Signed distances from the tactile sensor spheres to the object at each pose particle.

These distances feed the observation model of Sec. II.A (``h(x, p^i)``, evaluated at every
waypoint of an edge, for every sensor and every particle ``p^i``). The fast path is an exact
closed form in the object frame, batched with numpy over waypoints x sensors x particles
(``W x S x K``); :func:`sensor_object_distances_coal` is a slow reference through
``coal.distance`` that the fast path is tested against.

Conventions (docs/architecture.md):

* ``centers`` (W, S, 3): world positions of the sensor-sphere centres, ``radii`` (S,) their radii;
* ``rotations`` (K, 3, 3), ``translations`` (K, 3): object poses, a world point of the object is
  ``R_k @ local + t_k``;
* ``shape``: a ``scene.Cylinder(radius, height)`` (axis = local z, centred at the local origin).
  A ``scene.Box(size)`` (full extents, centred), a sphere (``radius`` only), a
  ``shapes.Capsule(radius, height)`` (closed forms) and a ``shapes.Mesh`` (its signed-distance
  grid, ``mesh_sdf.MeshSDF``: trilinear, error documented there) are also handled; dispatch is on
  the shape class's ``kind`` attribute, so this module does not import ``model``.
* result (W, S, K): signed distance [m] from the sensor-sphere *surface* to the object surface,
  negative inside (minus the penetration depth). For a sphere against a convex body the exact
  signed distance is ``sd_object(centre) - r_sphere``, both when separated and when penetrating.

Measured (docs/notes): coal 3.0.3's sphere-to-cylinder signed distance is exact when separated but
ignores the end caps when penetrating, so the penetrating reference is the analytic formula here,
tested on hand cases, not coal.
"""

from __future__ import annotations

import math
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ShapeKind",
    "shape_kind",
    "bounding_radius",
    "to_object_frame",
    "point_cylinder_signed_distance",
    "point_box_signed_distance",
    "point_sphere_signed_distance",
    "point_capsule_signed_distance",
    "sensor_object_distances",
    "sensor_object_distances_coal",
    "DistanceStep",
    "ParticleFrames",
]

ShapeKind = Literal["cylinder", "box", "sphere", "capsule", "mesh"]


_SHAPE_KINDS: tuple[str, ...] = ("cylinder", "box", "sphere", "capsule", "mesh")


def shape_kind(shape: Any) -> ShapeKind:
    """The shape's ``kind`` class attribute (``model.scene``/``model.shapes`` set it), checked.

    ``cylinder`` (``.radius``, ``.height``), ``box`` (``.size``, full extents), ``sphere``
    (``.radius``), ``capsule`` (``.radius`` > 0, ``.height`` >= 0) or ``mesh`` (its
    signed-distance grid, ``.sdf()``). Raises ``TypeError`` for a shape without a known ``kind``
    and ``ValueError`` for non-positive or non-finite dimensions.
    """
    kind = getattr(shape, "kind", None)
    if kind not in _SHAPE_KINDS:
        raise TypeError(
            f"unsupported object shape {type(shape).__name__!r} (kind {kind!r}): expected a shape "
            f"whose class attribute kind is one of {', '.join(_SHAPE_KINDS)}"
        )
    if kind == "mesh":
        return "mesh"             # a closed triangle mesh: its signed-distance grid (mesh_sdf.py)
    if kind == "capsule":
        r = float(shape.radius)
        if not (np.isfinite(r) and r > 0.0 and float(shape.height) >= 0.0):
            raise ValueError(f"capsule dimensions must be finite, radius > 0, got {shape!r}")
        return "capsule"
    if kind == "cylinder":
        dims: tuple[float, ...] = (float(shape.radius), float(shape.height))
    elif kind == "box":
        dims = tuple(float(v) for v in np.asarray(shape.size, dtype=float).reshape(-1))
        if len(dims) != 3:
            raise ValueError(f"box size must have 3 entries, got {len(dims)}")
    else:
        dims = (float(shape.radius),)
    if not all(np.isfinite(v) and v > 0.0 for v in dims):
        raise ValueError(f"{kind} dimensions must be finite and > 0, got {dims}")
    return kind


def bounding_radius(shape: Any) -> float:
    """Radius of the smallest sphere about the shape's local origin that contains it.

    Cylinder: ``sqrt(r^2 + (h/2)^2)``; box: half its diagonal; sphere: its radius.
    Used by the objective's broad phase.
    """
    kind = shape_kind(shape)
    if kind == "cylinder":
        return float(np.hypot(float(shape.radius), 0.5 * float(shape.height)))
    if kind == "box":
        return float(0.5 * np.linalg.norm(np.asarray(shape.size, dtype=float)))
    if kind == "capsule":
        return float(shape.radius + 0.5 * shape.height)
    if kind == "mesh":
        return float(shape.bounding_radius)
    return float(shape.radius)


def particle_sphere(translations: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """A sphere holding every particle origin: centre (the middle of their bounding box) and
    radius. The first level of the objective's broad phase."""
    t = np.asarray(translations, dtype=float)
    lo, hi = t.min(axis=0), t.max(axis=0)
    centre = 0.5 * (lo + hi)
    return centre, float(np.sqrt(np.max(np.sum((t - centre) ** 2, axis=1))))


def to_object_frame(points: NDArray[np.float64], rotations: NDArray[np.float64],
                    translations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Express world points in each object frame: ``local = R_k^T (p - t_k)``.

    ``points`` (P, 3), ``rotations`` (K, 3, 3), ``translations`` (K, 3) -> (P, K, 3).
    One BLAS product ``points @ A`` with ``A[j, 3k+i] = R_k[j, i]``, minus ``R_k^T t_k``.
    """
    k = rotations.shape[0]
    a = rotations.transpose(1, 0, 2).reshape(3, 3 * k)            # (3, 3K)
    b = np.einsum("kji,kj->ki", rotations, translations).reshape(3 * k)
    local = points @ a
    local -= b
    return local.reshape(points.shape[0], k, 3)


def _object_frame_components(points: NDArray[np.float64], rotations: NDArray[np.float64],
                             translations: NDArray[np.float64]
                             ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                        NDArray[np.float64]]:
    """Like :func:`to_object_frame` but as three contiguous (P, K) arrays ``x, y, z``.

    Three small GEMMs instead of one (P, K, 3) array: keeps the temporaries small and
    contiguous (about 3x faster than the interleaved layout at K = 256).
    """
    b = np.einsum("kji,kj->ik", rotations, translations)            # (3, K): R_k^T t_k
    a = rotations.transpose(1, 2, 0)                                 # (3 j, 3 i, K)
    out = []
    for i in range(3):
        comp = points @ a[:, i, :]
        comp -= b[i]
        out.append(comp)
    return out[0], out[1], out[2]


def _cylinder_sd_inplace(x: NDArray[np.float64], y: NDArray[np.float64],
                         z: NDArray[np.float64], radius: float,
                         height: float) -> NDArray[np.float64]:
    """:func:`point_cylinder_signed_distance` on separate coordinates, overwriting them."""
    x *= x
    y *= y
    x += y
    np.sqrt(x, out=x)
    x -= radius                                   # dr
    np.abs(z, out=z)
    z -= 0.5 * height                             # dz
    inside = np.maximum(x, z)
    np.minimum(inside, 0.0, out=inside)           # max(dr, dz) if inside, else 0
    np.maximum(x, 0.0, out=x)
    np.maximum(z, 0.0, out=z)
    x *= x
    z *= z
    x += z
    np.sqrt(x, out=x)
    x += inside
    return x


def point_cylinder_signed_distance(local: NDArray[np.float64], radius: float,
                                   height: float) -> NDArray[np.float64]:
    """Exact signed distance from points (..., 3) in the cylinder frame to a finite cylinder.

    With ``dr = sqrt(x^2 + y^2) - radius`` and ``dz = |z| - height/2``: outside,
    ``sqrt(max(dr,0)^2 + max(dz,0)^2)``; inside, ``max(dr, dz)`` (<= 0), written as one
    expression ``sqrt(max(dr,0)^2 + max(dz,0)^2) + min(max(dr, dz), 0)``.
    """
    local = np.asarray(local, dtype=float)
    return _cylinder_sd_inplace(local[..., 0].copy(), local[..., 1].copy(), local[..., 2].copy(),
                                radius, height)


def point_box_signed_distance(local: NDArray[np.float64],
                              size: ArrayLike) -> NDArray[np.float64]:
    """Exact signed distance from points (..., 3) in the box frame to a centred box (full extents
    ``size``): ``|max(q,0)| + min(max_i q_i, 0)`` with ``q = |p| - size/2``."""
    q = np.abs(local) - 0.5 * np.asarray(size, dtype=float)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return outside + np.minimum(q.max(axis=-1), 0.0)


def point_sphere_signed_distance(local: NDArray[np.float64],
                                 radius: float) -> NDArray[np.float64]:
    """Exact signed distance from points (..., 3) to a sphere of ``radius`` at the origin."""
    return np.linalg.norm(local, axis=-1) - radius


def point_capsule_signed_distance(local: NDArray[np.float64], radius: float,
                                  height: float) -> NDArray[np.float64]:
    """Exact signed distance from points (..., 3) to a capsule (segment z in [-height/2,
    height/2], radius ``radius``): ``sqrt(x^2 + y^2 + max(|z| - height/2, 0)^2) - radius``."""
    p = np.asarray(local, dtype=float)
    dz = np.maximum(np.abs(p[..., 2]) - 0.5 * height, 0.0)
    return np.sqrt(p[..., 0] ** 2 + p[..., 1] ** 2 + dz * dz) - radius


def _check_inputs(centers: ArrayLike, radii: ArrayLike, rotations: ArrayLike,
                  translations: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    c = np.asarray(centers, dtype=float)
    r = np.asarray(radii, dtype=float)
    rot = np.asarray(rotations, dtype=float)
    tr = np.asarray(translations, dtype=float)
    if c.ndim != 3 or c.shape[2] != 3:
        raise ValueError(f"centers must have shape (W, S, 3), got {c.shape}")
    if r.shape != (c.shape[1],):
        raise ValueError(f"radii must have shape (S,) = ({c.shape[1]},), got {r.shape}")
    if rot.ndim != 3 or rot.shape[1:] != (3, 3):
        raise ValueError(f"rotations must have shape (K, 3, 3), got {rot.shape}")
    if tr.shape != (rot.shape[0], 3):
        raise ValueError(f"translations must have shape (K, 3) = ({rot.shape[0]}, 3), "
                         f"got {tr.shape}")
    return c, r, rot, tr


def sensor_object_distances(centers: ArrayLike, radii: ArrayLike, rotations: ArrayLike,
                            translations: ArrayLike, shape: Any) -> NDArray[np.float64]:
    """Signed distances (W, S, K) from each sensor sphere to the object at each particle pose.

    The distances ``d`` that the observation model ``h(x, p^i)`` (Sec. II.A) is evaluated on,
    for every waypoint ``x`` of an edge, every sensor and every particle ``p^i``. Exact closed
    form in the object frame (see :func:`point_cylinder_signed_distance`), minus the sensor
    radius; negative values are penetration depths. Fully vectorised (one GEMM plus
    element-wise work over ``W*S*K``).

    Args:
        centers: (W, S, 3) world sensor-sphere centres.
        radii: (S,) sensor-sphere radii [m].
        rotations: (K, 3, 3) object orientations (world from object).
        translations: (K, 3) object positions (world).
        shape: ``Cylinder(radius, height)`` (axis local z, centred); also ``Box(size)``,
            ``Sphere(radius)``.
    """
    c, r, rot, tr = _check_inputs(centers, radii, rotations, translations)
    w, s, _ = c.shape
    k = rot.shape[0]
    kind = shape_kind(shape)
    pts = c.reshape(w * s, 3)
    if kind == "cylinder":
        x, y, z = _object_frame_components(pts, rot, tr)            # each (W*S, K)
        d = _cylinder_sd_inplace(x, y, z, float(shape.radius), float(shape.height))
    elif kind == "mesh":
        x, y, z = _object_frame_components(pts, rot, tr)
        d = shape.sdf().distance_xyz(x, y, z)
    elif kind == "capsule":
        d = point_capsule_signed_distance(to_object_frame(pts, rot, tr), float(shape.radius),
                                          float(shape.height))
    elif kind == "box":
        d = point_box_signed_distance(to_object_frame(pts, rot, tr), shape.size)
    else:
        d = point_sphere_signed_distance(to_object_frame(pts, rot, tr), float(shape.radius))
    d = d.reshape(w, s, k)
    d -= r[None, :, None]
    return d


class DistanceStep(Protocol):
    """The distance step of the objective's compiled path (:mod:`ompl_infograsp.kernels`):
    signed distances from sensor spheres to the object at each of ``k`` particle poses.

    Any object representation plugs in here (a mesh through coal, a signed distance field):
    ``h``, ``Phi`` and ``J`` (:func:`kernels.information_factors`) only read the result.
    """

    k: int

    def distances(self, pts: NDArray[np.float64], prad: NDArray[np.float64], n: int,
                  out: NDArray[np.float64]) -> None:
        """``out[r, i]`` for rows ``r < n``: signed distance from the sphere (``pts[r]``,
        ``prad[r]``) to the object at pose i (negative: penetration)."""
        ...


class ParticleFrames:
    """The particles' object frames prepared once for many queries: the :class:`DistanceStep`
    of the closed-form shapes (cylinder, box, sphere), compiled.

    :func:`sensor_object_distances` rebuilds the frame transform on every call; an objective
    that asks for thousands of edges against the same particles keeps it here instead:
    ``a[i, j, k] = R_k[j, i]`` and ``b[i, k] = (R_k^T t_k)_i``, so ``sum_j p_j a[i, j, k] - b[i, k]``
    is the object-frame coordinate i of point p for particle k.

    ``cutoff`` [m]: a caller that reads distances only up to some range (the objective: ``h``
    is 0 beyond ``d_max``, Sec. II.A) may pass it; a mesh then skips its grid for pairs whose
    bounding-box distance already exceeds it and returns that lower bound (> ``cutoff``).
    Every value <= ``cutoff`` is unchanged. The closed forms ignore it (they cost no more than
    the bound). Default: exact everywhere.
    """

    def __init__(self, rotations: ArrayLike, translations: ArrayLike, shape: Any,
                 cutoff: float = math.inf) -> None:
        from .. import kernels  # compiled on first use; numpy-only users of this module skip it

        rot = np.asarray(rotations, dtype=float)
        tr = np.asarray(translations, dtype=float)
        self.k = int(rot.shape[0])
        self.shape = shape
        self.cutoff = float(cutoff)
        self.kind = shape_kind(shape)
        self.a = np.ascontiguousarray(rot.transpose(2, 1, 0))                      # (3 i, 3 j, K)
        self.b = np.ascontiguousarray(np.einsum("kji,kj->ik", rot, tr))            # (3, K)
        self._dims: tuple[Any, ...]
        if self.kind == "cylinder":
            self._kernel = kernels.cylinder_distances
            self._dims = (float(shape.radius), float(shape.height))
        elif self.kind == "box":
            self._kernel = kernels.box_distances
            self._dims = tuple(0.5 * float(v) for v in np.asarray(shape.size, dtype=float))
        elif self.kind == "sphere":
            self._kernel = kernels.sphere_distances
            self._dims = (float(shape.radius),)
        elif self.kind == "capsule":
            self._kernel = kernels.capsule_distances
            self._dims = (float(shape.radius), float(shape.height))
        else:  # a mesh: its signed-distance grid (geometry/mesh_sdf.py), trilinear, compiled
            sdf = shape.sdf()
            self._kernel = kernels.grid_distances
            n0, n1, n2 = (int(v) for v in sdf.n)
            lo, hi = (np.asarray(v, dtype=float) for v in shape.aabb)
            self._dims = (sdf.values, n0, n1, n2, np.asarray(sdf.lo, dtype=float), float(sdf.h),
                          0.5 * (lo + hi), 0.5 * (hi - lo), self.cutoff)

    def distances(self, pts: NDArray[np.float64], prad: NDArray[np.float64], n: int,
                  out: NDArray[np.float64]) -> None:
        """:meth:`DistanceStep.distances`: the closed forms of this module (and a mesh's grid),
        compiled."""
        self._kernel(pts, prad, n, self.a, self.b, *self._dims, out)

    def point_distances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distances (P, K) from points (P, 3) to the object at every particle pose."""
        pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        out = np.empty((len(pts), self.k))
        self.distances(pts, np.zeros(len(pts)), len(pts), out)
        return out


def _coal_geometry(shape: Any) -> Any:
    import coal

    kind = shape_kind(shape)
    if kind in ("mesh", "capsule"):
        return shape.to_coal()
    if kind == "cylinder":
        return coal.Cylinder(float(shape.radius), float(shape.height))  # (radius, full length)
    if kind == "box":
        sx, sy, sz = (float(v) for v in np.asarray(shape.size, dtype=float))
        return coal.Box(sx, sy, sz)                                       # full extents
    return coal.Sphere(float(shape.radius))


def sensor_object_distances_coal(centers: ArrayLike, radii: ArrayLike, rotations: ArrayLike,
                                 translations: ArrayLike, shape: Any) -> NDArray[np.float64]:
    """Reference for :func:`sensor_object_distances`: a Python loop of ``coal.distance``
    (``coal.Sphere`` against the object geometry, signed distance enabled). Slow.

    Exact when separated. Not a valid reference for penetrating sphere/cylinder pairs near an
    end cap: coal 3.0.3 ignores the caps there (measured, off by up to 38 mm).

    Meshes: coal's BVH distance is unsigned (a sphere inside a closed mesh gets its distance to
    the surface), so the reference is coal's distance from the sphere *centre* to the mesh
    surface, signed by the generalised winding number of the centre (``mesh_sdf.winding_number``,
    independent of the grid's ray test), minus the sphere radius: exact for a sphere against the
    mesh solid, separated or penetrating.
    """
    import coal

    c, r, rot, tr = _check_inputs(centers, radii, rotations, translations)
    w, s, _ = c.shape
    k = rot.shape[0]
    if shape_kind(shape) == "mesh":
        from .mesh_sdf import coal_unsigned_distances, winding_number
        local = to_object_frame(c.reshape(-1, 3), rot, tr).reshape(-1, 3)       # (W*S*K, 3)
        mag = coal_unsigned_distances(shape.to_coal(), local)
        sign = np.where(winding_number(local, shape.triangles) > 0.5, -1.0, 1.0)
        return (sign * mag).reshape(w, s, k) - r[None, :, None]
    obj = _coal_geometry(shape)
    spheres = [coal.Sphere(float(ri)) for ri in r]
    obj_tf = [coal.Transform3s(np.ascontiguousarray(rot[j]), np.ascontiguousarray(tr[j]))
              for j in range(k)]
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    out = np.empty((w, s, k))
    eye = np.eye(3)
    for wi in range(w):
        for si in range(s):
            sph_tf = coal.Transform3s(eye, np.ascontiguousarray(c[wi, si]))
            for j in range(k):
                res = coal.DistanceResult()
                out[wi, si, j] = coal.distance(spheres[si], sph_tf, obj, obj_tf[j], req, res)
    return out
