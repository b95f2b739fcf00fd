"""Static figure of a run in the style of the paper's Fig. 1 (matplotlib, Agg backend).

Fig. 1 of the paper shows the fingertip trajectories as white lines, the most likely pose of the
manipulandum as a white cylinder and the particles p^2..p^k as blue cylinders. :func:`render_figure`
draws the same from a run's result dict: a 3D view and, side by side, a top-down x-y view in which
the sweep of the hand along the uncertain axis is visible.

This module also holds the small, dependency-free helpers shared with :mod:`.html`: reading the
result dict (:func:`read_view_data`), quaternions and cylinder meshes, and the atomic write.
"""

from __future__ import annotations

from collections.abc import Sequence

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..storage.folders import atomic_path

# Colours of Fig. 1 (white traces and most likely cylinder, blue particles) on a dark ground so
# that white reads. Public so that tests and other views can use the same palette.
BACKGROUND = "#2e3440"
PANE = "#3b4252"
TRACE_COLOR = "#ffffff"
PALM_COLOR = "#ffd166"
OBJECT_FACE = "#f2f2ec"
OBJECT_EDGE = "#1a1a1a"
PARTICLE_COLOR = "#3b82f6"
TABLE_COLOR = "#8d7b68"
AXIS_COLORS = ("#e53935", "#43a047", "#1e88e5")  # x red, y green, z blue


# --------------------------------------------------------------------------------------------
# Reading the result dict
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ViewData:
    """The parts of a result dict the views draw, as arrays.

    ``particles`` is ``(K, 7)`` ``[x, y, z, qx, qy, qz, qw]`` with row 0 the most likely pose;
    ``sensor_positions`` is ``(W, S, 3)``; ``palm_positions`` is ``(W, 3)`` (or ``None``).
    """

    title: str
    radius: float
    height: float
    particles: np.ndarray
    sensor_names: tuple[str, ...]
    sensor_radii: np.ndarray
    sensor_positions: np.ndarray
    palm_positions: np.ndarray | None
    table_size: np.ndarray | None
    table_position: np.ndarray | None
    geometry: tuple[Mapping[str, Any], ...]
    j_along_path: np.ndarray | None
    #: the object as a triangle mesh (vertices (V, 3), faces (F, 3), object frame) for any shape
    #: but the cylinder (a mesh object, a box, a sphere, a capsule); None: the cylinder
    object_mesh: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints W along the path."""
        return int(self.sensor_positions.shape[0])

    @property
    def tip_indices(self) -> list[int]:
        """Indices of the fingertip sensors (names ending in ``_tip``)."""
        return [i for i, n in enumerate(self.sensor_names) if n.endswith("_tip")]


def _array(value: Any, key: str, shape_tail: tuple[int, ...], ndim: int) -> np.ndarray:
    """``value`` as a float array of ``ndim`` dims whose trailing dims are ``shape_tail``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"result.{key}: not a numeric array ({exc})") from None
    if arr.ndim != ndim or tuple(arr.shape[ndim - len(shape_tail):]) != shape_tail:
        want = "(" + ", ".join(["N"] * (ndim - len(shape_tail)) + [str(s) for s in shape_tail]) + ")"
        raise ValueError(f"result.{key}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"result.{key}: contains non-finite values")
    return arr


def result_title(result: Mapping[str, Any]) -> str:
    """A title for the run: ``config.name`` (or ``scenario.name`` / a string ``scenario``)."""
    for key in ("config", "scenario"):
        section = result.get(key)
        if isinstance(section, Mapping):
            name = section.get("name") or section.get("title")
            if name:
                return str(name)
        elif isinstance(section, str) and section:
            return section
    return "reach-to-grasp"


def read_view_data(result: Mapping[str, Any]) -> ViewData:
    """Check and convert the parts of ``result`` the figure and HTML views need.

    Raises ``ValueError`` naming the offending key when a required part is missing or malformed.
    """
    for key in ("object", "particles", "sensors", "sensor_positions"):
        if key not in result:
            raise ValueError(f"result.{key}: missing")
    obj = result["object"]
    shape = obj.get("shape", "cylinder")
    object_mesh = None
    if shape == "cylinder":
        radius, height = float(obj["radius"]), float(obj["height"])
        if not (radius > 0 and height > 0):
            raise ValueError("result.object: radius and height must be > 0")
    else:
        object_mesh = _object_mesh(obj)
        v = object_mesh[0]
        radius = float(np.max(np.linalg.norm(v[:, :2], axis=1)))
        height = float(np.ptp(v[:, 2]))
    particles = _array(result["particles"], "particles", (7,), 2)
    if len(particles) == 0:
        raise ValueError("result.particles: empty")
    sensors = list(result["sensors"])
    names = tuple(str(s["name"]) for s in sensors)
    radii = np.array([float(s.get("radius", 0.01)) for s in sensors])
    sp = _array(result["sensor_positions"], "sensor_positions", (len(names), 3), 3)
    if sp.shape[0] == 0:
        raise ValueError("result.sensor_positions: no waypoints")
    palm = result.get("palm_positions")
    palm_arr = None
    if palm is not None and len(palm) > 0:
        palm_arr = _array(palm, "palm_positions", (3,), 2)
        if palm_arr.shape[0] != sp.shape[0]:
            raise ValueError(
                f"result.palm_positions: {palm_arr.shape[0]} waypoints, "
                f"sensor_positions has {sp.shape[0]}"
            )
    table_size = table_pos = None
    table = (result.get("scene") or {}).get("table")
    if table:
        table_size = _array(table["size"], "scene.table.size", (3,), 1)
        table_pos = _array(table["position"], "scene.table.position", (3,), 1)
    geometry = tuple(result.get("geometry") or ())
    j = result.get("J_along_path")
    j_arr = np.asarray(j, dtype=float) if j is not None and len(j) > 0 else None
    return ViewData(
        title=result_title(result),
        radius=radius,
        height=height,
        particles=particles,
        sensor_names=names,
        sensor_radii=radii,
        sensor_positions=sp,
        palm_positions=palm_arr,
        table_size=table_size,
        table_position=table_pos,
        geometry=geometry,
        j_along_path=j_arr,
        object_mesh=object_mesh,
    )


def _object_mesh(obj: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The object of result.json as a triangle mesh in its frame (module ``shapes``'s record)."""
    shape = obj.get("shape")
    if shape == "mesh":
        v = _array(obj.get("vertices"), "object.vertices", (3,), 2)
        try:
            f = np.asarray(obj.get("faces"), dtype=np.int64)
        except (TypeError, ValueError):
            raise ValueError("result.object.faces: not an integer array") from None
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or f.min() < 0 or f.max() >= len(v):
            raise ValueError("result.object.faces: expected (F, 3) vertex indices")
        return v, f
    from .html import primitive_mesh  # (html imports this module: import here)
    if shape == "box":
        return primitive_mesh({"type": "box", "size": obj["size"]})
    if shape == "sphere":
        return primitive_mesh({"type": "sphere", "radius": obj["radius"]}, 24)
    if shape == "capsule":
        return primitive_mesh({"type": "capsule", "radius": obj["radius"], "length": obj["height"]}, 24)
    raise ValueError(f"result.object.shape: unknown shape {shape!r}")


# --------------------------------------------------------------------------------------------
# Geometry helpers (shared with the HTML view)
# --------------------------------------------------------------------------------------------


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from quaternions ``[qx, qy, qz, qw]`` (scalar last), ``(..., 3, 3)``.

    Quaternions are normalised first; a zero quaternion gives the identity.
    """
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(n > 0, q / np.where(n > 0, n, 1.0), np.array([0.0, 0.0, 0.0, 1.0]))
    x, y, z, w = np.moveaxis(q, -1, 0)
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Apply ``pose = [x, y, z, qx, qy, qz, qw]`` to local ``points`` ``(N, 3)``."""
    pose = np.asarray(pose, dtype=float)
    return points @ quat_to_matrix(pose[3:7]).T + pose[:3]


def cylinder_grid(radius: float, height: float, n_theta: int = 24) -> tuple[np.ndarray, ...]:
    """Local ``(2, n_theta+1)`` x, y, z grids of a cylinder's side (axis z, centred)."""
    theta = np.linspace(0.0, 2.0 * math.pi, n_theta + 1)
    zs = np.array([-height / 2.0, height / 2.0])
    th, zz = np.meshgrid(theta, zs)
    return radius * np.cos(th), radius * np.sin(th), zz


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then put it in place
    (:func:`ompl_infograsp.storage.folders.atomic_path`): readers never see a half-written file; on
    failure ``path`` is untouched."""
    with atomic_path(path, suffix=".tmp" + Path(path).suffix) as tmp:
        write(tmp)
    return Path(path)


# --------------------------------------------------------------------------------------------
# The figure
# --------------------------------------------------------------------------------------------


def view_bounds(data: ViewData, margin: float = 0.05, extra: Sequence[np.ndarray] = (),
                table_drop: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Lower/upper corners of the region worth showing: traces, particles and their extent, plus
    ``extra`` points (e.g. the robot's meshes); the table top (less ``table_drop``) stays in view."""
    pts = [data.sensor_positions.reshape(-1, 3), data.particles[:, :3], *[np.reshape(e, (-1, 3)) for e in extra]]
    if data.palm_positions is not None:
        pts.append(data.palm_positions)
    allp = np.concatenate(pts)
    ext = max(data.radius, data.height / 2.0)
    lo = np.minimum(allp.min(0), data.particles[:, :3].min(0) - ext) - margin
    hi = np.maximum(allp.max(0), data.particles[:, :3].max(0) + ext) + margin
    if data.table_size is not None and data.table_position is not None:
        top = data.table_position[2] + data.table_size[2] / 2.0
        lo[2] = min(lo[2], top - table_drop)
    return lo, hi


def _equal_limits(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Expand ``lo``..``hi`` to a cube around its centre (equal scaling on every axis)."""
    c = (lo + hi) / 2.0
    half = float(np.max(hi - lo)) / 2.0
    return c - half, c + half


def _draw_cylinder_3d(ax: Any, data: ViewData, pose: np.ndarray, *, face: str, alpha: float,
                      edge: str | None, n_theta: int, zorder: int = 1) -> None:
    """Side, caps and (optionally) dark rim edges of one cylinder in a 3D axes (any other
    shape: its triangle mesh, ``data.object_mesh``)."""
    if data.object_mesh is not None:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        v, f = data.object_mesh
        w = transform_points(v, pose)
        poly = Poly3DCollection(w[f], facecolor=face, alpha=alpha, linewidths=0.3 if edge else 0.0,
                                edgecolor=edge if edge else face, zorder=zorder)
        ax.add_collection3d(poly)
        return
    gx, gy, gz = cylinder_grid(data.radius, data.height, n_theta)
    local = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3)
    w = transform_points(local, pose).reshape(gx.shape + (3,))
    ax.plot_surface(w[..., 0], w[..., 1], w[..., 2], color=face, alpha=alpha, shade=True,
                    linewidth=0, antialiased=False, zorder=zorder)
    theta = np.linspace(0.0, 2.0 * math.pi, n_theta + 1)
    for zc in (-data.height / 2.0, data.height / 2.0):
        rr = np.array([0.0, data.radius])
        t, r = np.meshgrid(theta, rr)
        cap = np.stack([r * np.cos(t), r * np.sin(t), np.full_like(t, zc)], -1).reshape(-1, 3)
        cw = transform_points(cap, pose).reshape(t.shape + (3,))
        ax.plot_surface(cw[..., 0], cw[..., 1], cw[..., 2], color=face, alpha=alpha,
                        shade=True, linewidth=0, antialiased=False, zorder=zorder)
        if edge is not None:
            rim = transform_points(np.stack([data.radius * np.cos(theta),
                                             data.radius * np.sin(theta),
                                             np.full_like(theta, zc)], -1), pose)
            ax.plot(rim[:, 0], rim[:, 1], rim[:, 2], color=edge, lw=1.2, zorder=zorder + 1)
    if edge is not None:
        # Two silhouette generators, so the solid reads as a cylinder, not a blob.
        for t in (0.0, math.pi):
            seg = transform_points(np.array([[data.radius * math.cos(t), data.radius * math.sin(t),
                                              -data.height / 2.0],
                                             [data.radius * math.cos(t), data.radius * math.sin(t),
                                              data.height / 2.0]]), pose)
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=edge, lw=1.0, zorder=zorder + 1)


def _footprint(data: ViewData, pose: np.ndarray, n: int = 48) -> np.ndarray:
    """x-y outline (convex hull of both rims) of a cylinder seen from above, ``(M, 2)`` (any
    other shape: the convex hull of its mesh's vertices)."""
    if data.object_mesh is not None:
        return _convex_hull(transform_points(data.object_mesh[0], pose)[:, :2])
    theta = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ring = np.stack([data.radius * np.cos(theta), data.radius * np.sin(theta)], -1)
    pts = np.concatenate([
        np.column_stack([ring, np.full(n, -data.height / 2.0)]),
        np.column_stack([ring, np.full(n, data.height / 2.0)]),
    ])
    xy = transform_points(pts, pose)[:, :2]
    return _convex_hull(xy)


def _convex_hull(p: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of 2D points, counter-clockwise."""
    pts = sorted(map(tuple, np.round(p, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for q in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list[tuple] = []
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def _trace_style(name: str) -> dict[str, Any]:
    """Line style of one sensor trace: white solid for fingertips, dashed for the palm."""
    if name.endswith("_tip"):
        return {"color": TRACE_COLOR, "lw": 1.6, "ls": "-"}
    return {"color": PALM_COLOR, "lw": 1.4, "ls": "--"}


def _traces(data: ViewData) -> list[tuple[str, np.ndarray]]:
    """(name, (W, 3) positions) of the fingertip traces, then the palm trace if any."""
    out = [(data.sensor_names[i], data.sensor_positions[:, i, :]) for i in data.tip_indices]
    if data.palm_positions is not None:
        out.append(("palm", data.palm_positions))
    elif "palm" in data.sensor_names:
        out.append(("palm", data.sensor_positions[:, data.sensor_names.index("palm"), :]))
    return out


def render_figure(result: Mapping[str, Any], path: Path, *, dpi: int = 110,
                  max_particles: int | None = None) -> Path:
    """Draw the run in ``result`` as a PNG at ``path`` in the style of the paper's Fig. 1.

    Left: a 3D view with the fingertip traces (white lines, one per ``*_tip`` sensor), the palm
    trace (dashed), the most likely cylinder p^1 (white-ish solid, dark edges), the particles
    p^2..p^k (semi-transparent blue cylinders), the table top and world axes at the object
    (x red, y green, z blue). Right: the same seen from above (x-y), where the hand's sweep along
    the uncertain axis shows. Both views use equal axis scaling. ``max_particles`` caps the number
    of particle cylinders drawn (all by default). The file is written atomically. Returns ``path``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.patches import Polygon

    data = read_view_data(result)
    raw_traces: list[tuple[str, np.ndarray]] = []
    ex = result.get("execution") or {}
    if ex.get("smoothed") and ex.get("sensor_positions"):
        # the executed (smoothed) path bright, the planner's raw path faint behind it
        raw_traces = _traces(data)
        sp = _array(ex["sensor_positions"], "execution.sensor_positions", (len(data.sensor_names), 3), 3)
        palm = ex.get("palm_positions")
        data = replace(data, sensor_positions=sp,
                       palm_positions=_array(palm, "execution.palm_positions", (3,), 2) if palm else None)
    particles = data.particles
    others = particles[1:]
    if max_particles is not None and len(others) > max_particles:
        keep = np.linspace(0, len(others) - 1, max_particles).round().astype(int)
        others = others[keep]
    lo, hi = view_bounds(data, extra=[pts for _, pts in raw_traces])
    clo, chi = _equal_limits(lo, hi)
    traces = _traces(data)
    p1 = particles[0]
    axis_len = max(data.height * 0.9, 0.25 * float(np.max(hi - lo)))

    fig = Figure(figsize=(14.0, 6.4), dpi=dpi, facecolor=BACKGROUND)
    FigureCanvasAgg(fig)
    fig.suptitle(data.title, color="white", fontsize=15)

    # ---- 3D view ---------------------------------------------------------------------------
    grid = fig.add_gridspec(1, 2, width_ratios=(1.2, 1.0))
    ax = fig.add_subplot(grid[0, 0], projection="3d", facecolor=BACKGROUND)
    # Painter's order as in Fig. 1: table, particles, object, axes, then the traces on top.
    ax.computed_zorder = False
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color(matplotlib.colors.to_rgba(PANE, 1.0))
        axis.label.set_color("#d8dee9")
        axis.set_tick_params(colors="#d8dee9", labelsize=7)
        axis._axinfo["grid"]["color"] = (1, 1, 1, 0.12)
    if data.table_size is not None and data.table_position is not None:
        top = data.table_position[2] + data.table_size[2] / 2.0
        tlo = np.maximum(data.table_position[:2] - data.table_size[:2] / 2.0, clo[:2])
        thi = np.minimum(data.table_position[:2] + data.table_size[:2] / 2.0, chi[:2])
        if np.all(thi > tlo):
            tx, ty = np.meshgrid([tlo[0], thi[0]], [tlo[1], thi[1]])
            ax.plot_surface(tx, ty, np.full_like(tx, top), color=TABLE_COLOR, alpha=0.55,
                            shade=False, linewidth=0, zorder=0)
    for pose in others:
        _draw_cylinder_3d(ax, data, pose, face=PARTICLE_COLOR, alpha=0.12, edge=None, n_theta=16)
    _draw_cylinder_3d(ax, data, p1, face=OBJECT_FACE, alpha=0.95, edge=OBJECT_EDGE, n_theta=32,
                      zorder=3)
    origin = p1[:3]
    for k, colour in enumerate(AXIS_COLORS):
        d = np.zeros(3)
        d[k] = axis_len
        ax.quiver(*origin, *d, color=colour, lw=2.2, arrow_length_ratio=0.18, zorder=5)
    for name, pts in raw_traces:
        st = _trace_style(name)
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=st["color"], lw=0.8, ls=st["ls"], alpha=0.3, zorder=9)
    for name, pts in traces:
        st = _trace_style(name)
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=st["color"], lw=st["lw"], ls=st["ls"],
                label=name, zorder=10)
        ax.scatter(*pts[-1], color=st["color"], s=10, depthshade=False, zorder=11)
    ax.set_xlim(clo[0], chi[0])
    ax.set_ylim(clo[1], chi[1])
    ax.set_zlim(clo[2], chi[2])
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=1.12)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=24.0, azim=-58.0)
    ax.set_title("3D view", color="#d8dee9", fontsize=11)

    # ---- top-down x-y view -----------------------------------------------------------------
    ax2 = fig.add_subplot(grid[0, 1], facecolor=PANE)
    for pose in others:
        ax2.add_patch(Polygon(_footprint(data, pose), closed=True, facecolor=PARTICLE_COLOR,
                              edgecolor=PARTICLE_COLOR, alpha=0.22, lw=0.6, zorder=1))
    ax2.add_patch(Polygon(_footprint(data, p1), closed=True, facecolor=OBJECT_FACE,
                          edgecolor=OBJECT_EDGE, lw=1.4, zorder=3))
    half = float(np.max(hi[:2] - lo[:2])) / 2.0
    cxy = (lo[:2] + hi[:2]) / 2.0
    for k, colour in enumerate(AXIS_COLORS[:2]):
        # the axis arrow stays inside the view (a tall object's 3D arrow length would leave it,
        # and matplotlib drops an annotation whose tip is outside the axes)
        room = float(cxy[k] + half - origin[k])
        if room <= 0.0:
            continue
        d = np.zeros(2)
        d[k] = min(axis_len, 0.9 * room)
        ax2.annotate("", xy=(origin[0] + d[0], origin[1] + d[1]), xytext=(origin[0], origin[1]),
                     arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.8}, zorder=8)
    ax2.plot(*origin[:2], "o", color=AXIS_COLORS[2], ms=4, zorder=9)  # z points at the viewer
    for i, (name, pts) in enumerate(raw_traces):
        st = _trace_style(name)
        ax2.plot(pts[:, 0], pts[:, 1], color=st["color"], lw=0.8, ls=st["ls"], alpha=0.3, zorder=5,
                 label="planned (raw) path" if i == 0 else None)
    for name, pts in traces:
        st = _trace_style(name)
        ax2.plot(pts[:, 0], pts[:, 1], color=st["color"], lw=st["lw"], ls=st["ls"], label=name,
                 zorder=6)
        ax2.plot(pts[0, 0], pts[0, 1], "o", color=st["color"], ms=3, zorder=6)
    if len(particles) > 1:
        c = particles[:, :3]
        ax2.plot([], [], "s", color=PARTICLE_COLOR, alpha=0.5, label=f"particles (k={len(c)})")
    ax2.plot([], [], "s", color=OBJECT_FACE, mec=OBJECT_EDGE, label="most likely pose")
    ax2.set_xlim(cxy[0] - half, cxy[0] + half)
    ax2.set_ylim(cxy[1] - half, cxy[1] + half)
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_xlabel("x [m]", color="#d8dee9")
    ax2.set_ylabel("y [m]", color="#d8dee9")
    ax2.tick_params(colors="#d8dee9", labelsize=8)
    for spine in ax2.spines.values():
        spine.set_color("#d8dee9")
    ax2.grid(color="white", alpha=0.1)
    ax2.set_title("top view (x-y)", color="#d8dee9", fontsize=11)
    leg = ax2.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                     labelcolor="#eceff4")
    del leg
    fig.subplots_adjust(left=0.0, right=0.87, top=0.91, bottom=0.08, wspace=0.16)

    def _write(tmp: Path) -> None:
        fig.savefig(tmp, format="png", facecolor=fig.get_facecolor())

    return atomic_write(Path(path), _write)
