"""Interactive, self-contained 3D view of a run (plotly, plotly.js inlined: opens offline).

:func:`render_html` writes one HTML file with the table, the most likely object p^1 (white-ish),
the particles p^2..p^k (translucent blue), the fingertip traces (white lines, palm dashed), world
axes at the object, and the arm and hand collision primitives from ``result["geometry"]``
animated along the path: a play/pause button and a slider over the waypoints. Opening the file
with ``#frame=N`` (a frame index, or ``last``) shows that frame at load.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .figure import (
    AXIS_COLORS,
    OBJECT_FACE,
    PALM_COLOR,
    PARTICLE_COLOR,
    TABLE_COLOR,
    TRACE_COLOR,
    ViewData,
    _traces,
    atomic_write,
    view_bounds,
    quat_to_matrix,
    read_view_data,
)

ARM_COLOR = "#9aa5b1"
HAND_COLOR = "#d9c7a7"
SCENE_BACKGROUND = "#2e3440"
HAND_WORDS = ("palm", "hand", "finger", "thumb", "index", "middle", "ring", "little", "pinky",
              "tip", "phalan", "knuckle")

# Posting ``#frame=N`` (or ``#frame=last``) in the URL jumps to that frame once the plot is up.
_POST_SCRIPT = """
(function () {
  var gd = document.getElementById('{plot_id}');
  var m = /frame=(\\w+)/.exec(window.location.hash || '');
  if (!m || !gd || !gd._transitionData) { return; }
  var frames = gd._transitionData._frames || [];
  if (!frames.length) { return; }
  var i = m[1] === 'last' ? frames.length - 1 : Math.min(parseInt(m[1], 10) || 0, frames.length - 1);
  Plotly.animate(gd, [frames[i].name], {mode: 'immediate', frame: {duration: 0, redraw: true},
                                        transition: {duration: 0}});
})();
"""


# --------------------------------------------------------------------------------------------
# Meshes (local frame; capsule/cylinder axis = local z, centred at the pose)
# --------------------------------------------------------------------------------------------


def _escape(text: str) -> str:
    """``text`` safe inside HTML."""
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _revolve(profile: np.ndarray, n_theta: int) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about z of a ``(M, 2)`` (rho, z) profile: vertices, triangles."""
    theta = np.linspace(0.0, 2.0 * math.pi, n_theta, endpoint=False)
    rho, z = profile[:, 0], profile[:, 1]
    verts = np.stack([
        rho[:, None] * np.cos(theta)[None, :],
        rho[:, None] * np.sin(theta)[None, :],
        np.repeat(z[:, None], n_theta, axis=1),
    ], axis=-1).reshape(-1, 3)
    m = len(profile)
    tris = []
    for a in range(m - 1):
        for t in range(n_theta):
            p0 = a * n_theta + t
            p1 = a * n_theta + (t + 1) % n_theta
            q0, q1 = p0 + n_theta, p1 + n_theta
            if rho[a] > 0:
                tris.append((p0, p1, q1))
            if rho[a + 1] > 0:
                tris.append((p0, q1, q0))
    return verts, np.array(tris, dtype=np.int64)


def primitive_mesh(prim: Mapping[str, Any], n_theta: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Local-frame mesh ``(vertices (N, 3), triangles (T, 3))`` of one geometry primitive.

    ``type`` is ``box`` (``size``: full extents), ``sphere`` (``radius``), ``cylinder`` or
    ``capsule`` (``radius``, ``length``: the cylindrical part, coal's convention), axis local z.
    """
    kind = prim.get("type")
    if kind == "box":
        sx, sy, sz = (float(v) / 2.0 for v in prim["size"])
        verts = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
        tris = np.array([
            (0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
            (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3),
        ])
        return verts, tris
    r = float(prim["radius"])
    if kind == "sphere":
        ang = np.linspace(-math.pi / 2.0, math.pi / 2.0, 7)
        return _revolve(np.column_stack([r * np.cos(ang), r * np.sin(ang)]), n_theta)
    half = float(prim.get("length", 0.0)) / 2.0
    if kind == "cylinder":
        prof = np.array([[0.0, -half], [r, -half], [r, half], [0.0, half]])
        return _revolve(prof, n_theta)
    if kind == "capsule":
        ang = np.linspace(0.0, math.pi / 2.0, 4)
        bottom = np.column_stack([r * np.sin(ang), -half - r * np.cos(ang)])
        top = np.column_stack([r * np.cos(ang), half + r * np.sin(ang)])
        return _revolve(np.concatenate([bottom, top]), n_theta)
    raise ValueError(f"result.geometry: unknown primitive type {kind!r} ({prim.get('name')})")


def _posed(verts: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """``verts`` (N, 3) placed at each of ``poses`` (W, 7): ``(W, N, 3)``."""
    rot = quat_to_matrix(poses[:, 3:7])
    return np.einsum("wij,nj->wni", rot, verts) + poses[:, None, :3]


class _Group:
    """Primitives merged into one mesh whose vertices move per waypoint."""

    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []  # (W, N_i, 3)
        self.tris: list[np.ndarray] = []
        self.n = 0

    def add(self, local_verts: np.ndarray, tris: np.ndarray, poses: np.ndarray) -> None:
        self.verts.append(_posed(local_verts, poses))
        self.tris.append(tris + self.n)
        self.n += len(local_verts)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(W, N, 3)`` vertices and ``(T, 3)`` triangles of the whole group."""
        return np.concatenate(self.verts, axis=1), np.concatenate(self.tris)


def _robot_groups(data: ViewData, n_theta: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Arm and hand meshes over the waypoints from ``data.geometry`` (may be empty)."""
    groups = {"arm": _Group(), "hand": _Group()}
    w = data.n_waypoints
    for prim in data.geometry:
        poses = np.asarray(prim.get("poses", ()), dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 7 or len(poses) == 0:
            raise ValueError(f"result.geometry[{prim.get('name')}].poses: expected (W, 7)")
        if len(poses) == 1:
            poses = np.repeat(poses, w, axis=0)
        if len(poses) != w:
            raise ValueError(f"result.geometry[{prim.get('name')}].poses: {len(poses)} poses, "
                             f"{w} waypoints")
        verts, tris = primitive_mesh(prim, n_theta)
        label = f"{prim.get('name', '')} {prim.get('link', '')}".lower()
        key = "hand" if any(word in label for word in HAND_WORDS) else "arm"
        groups[key].add(verts, tris, poses)
    return {k: g.arrays() for k, g in groups.items() if g.n}


def _merge_static(meshes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate fixed meshes into one vertex/triangle set."""
    verts, tris, n = [], [], 0
    for v, t in meshes:
        verts.append(v)
        tris.append(t + n)
        n += len(v)
    return np.concatenate(verts), np.concatenate(tris)


def _mesh3d(verts: np.ndarray, tris: np.ndarray, **kw: Any) -> Any:
    """A plotly Mesh3d with compact (float32 / int32, base64-encoded) arrays."""
    import plotly.graph_objects as go

    v = np.asarray(verts, dtype=np.float32)
    t = np.asarray(tris, dtype=np.int32)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=t[:, 0], j=t[:, 1], k=t[:, 2], **kw)


def _view_bounds(data: ViewData, groups: Mapping[str, tuple[np.ndarray, np.ndarray]],
                 margin: float = 0.08) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the region shown: traces, particles and the robot over the whole path."""
    return view_bounds(data, margin, [verts for verts, _ in groups.values()], table_drop=0.05)


def frame_indices(n_waypoints: int, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` waypoint indices, evenly spread, first and last included."""
    if n_waypoints <= max_frames:
        return np.arange(n_waypoints)
    return np.unique(np.linspace(0, n_waypoints - 1, max_frames).round().astype(int))


def render_html(result: Mapping[str, Any], path: Path, *, max_frames: int = 60,
                n_theta: int = 12) -> Path:
    """Write a self-contained interactive 3D view of the run in ``result`` to ``path``.

    plotly.js is inlined once (no network needed to open it). Static: table, most likely
    cylinder, particle cylinders (one merged translucent mesh), fingertip traces (named after
    their sensors, e.g. ``index_tip``; the palm's dashed), world axes. Animated over at most
    ``max_frames`` waypoints: the arm and hand primitives and the current sensor positions,
    with play/pause and a slider. ``n_theta`` sets the tessellation of round primitives.
    The file is written atomically. Returns ``path``.
    """
    import plotly.graph_objects as go

    data = read_view_data(result)
    traces: list[Any] = []

    # ---- static scene ----------------------------------------------------------------------
    groups = _robot_groups(data, n_theta)
    lo, hi = _view_bounds(data, groups)
    if data.table_size is not None and data.table_position is not None:
        # The table clipped to the region of interest, so the object is not a speck on it.
        tlo = np.maximum(data.table_position - data.table_size / 2.0, lo)
        thi = np.minimum(data.table_position + data.table_size / 2.0, hi)
        if np.all(thi > tlo):
            tv, tt = primitive_mesh({"type": "box", "size": thi - tlo})
            traces.append(_mesh3d(tv + (tlo + thi) / 2.0, tt, name="table", color=TABLE_COLOR,
                                  opacity=1.0, flatshading=True, hoverinfo="name",
                                  showlegend=True))
    obj = {"type": "cylinder", "radius": data.radius, "length": data.height}
    cv, ct = primitive_mesh(obj, 32) if data.object_mesh is None else data.object_mesh
    p1 = data.particles[0]
    traces.append(_mesh3d(_posed(cv, p1[None])[0], ct, name="most likely pose", color=OBJECT_FACE,
                          opacity=1.0, flatshading=False, hoverinfo="name", showlegend=True,
                          lighting={"ambient": 0.55, "diffuse": 0.7, "specular": 0.15}))
    if len(data.particles) > 1:
        pv, pt = primitive_mesh(obj, 16) if data.object_mesh is None else data.object_mesh
        posed = _posed(pv, data.particles[1:])
        merged = _merge_static([(posed[i], pt) for i in range(len(posed))])
        traces.append(_mesh3d(*merged, name=f"particles (k={len(data.particles)})",
                              color=PARTICLE_COLOR, opacity=0.18, hoverinfo="name",
                              showlegend=True))
    axis_len = max(0.15, data.height)
    for k, (colour, label) in enumerate(zip(AXIS_COLORS, "xyz")):
        end = p1[:3].copy()
        end[k] += axis_len
        seg = np.stack([p1[:3], end]).astype(np.float32)
        traces.append(go.Scatter3d(x=seg[:, 0], y=seg[:, 1], z=seg[:, 2], mode="lines+text",
                                   text=["", label], textfont={"color": colour, "size": 14},
                                   line={"color": colour, "width": 6}, name=f"{label} axis",
                                   hoverinfo="name", showlegend=False))
    for name, pts in _traces(data):
        tip = name.endswith("_tip")
        p = pts.astype(np.float32)
        traces.append(go.Scatter3d(
            x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=name, hoverinfo="name",
            line={"color": TRACE_COLOR if tip else PALM_COLOR, "width": 4 if tip else 3,
                  "dash": "solid" if tip else "dash"}))

    # ---- animated robot --------------------------------------------------------------------
    frames_at = frame_indices(data.n_waypoints, max_frames)
    animated: list[int] = []
    group_verts: dict[int, np.ndarray] = {}
    for key, colour in (("arm", ARM_COLOR), ("hand", HAND_COLOR)):
        if key not in groups:
            continue
        verts, tris = groups[key]
        animated.append(len(traces))
        group_verts[len(traces)] = verts
        traces.append(_mesh3d(verts[0], tris, name=key, color=colour, opacity=1.0,
                              flatshading=True, hoverinfo="name", showlegend=True,
                              lighting={"ambient": 0.45, "diffuse": 0.8, "specular": 0.2}))
    sensors_idx = len(traces)
    animated.append(sensors_idx)
    s0 = data.sensor_positions[0].astype(np.float32)
    traces.append(go.Scatter3d(x=s0[:, 0], y=s0[:, 1], z=s0[:, 2], mode="markers",
                               marker={"size": 4, "color": TRACE_COLOR,
                                       "line": {"color": "#000000", "width": 1}},
                               text=list(data.sensor_names), hoverinfo="text",
                               name="sensors"))

    frames = []
    for w in frames_at:
        fdata: list[Any] = []
        for idx in animated:
            if idx == sensors_idx:
                s = data.sensor_positions[w].astype(np.float32)
                fdata.append(go.Scatter3d(x=s[:, 0], y=s[:, 1], z=s[:, 2]))
            else:
                v = group_verts[idx][w].astype(np.float32)
                fdata.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2]))
        frames.append(go.Frame(data=fdata, traces=animated, name=str(int(w))))

    anim = {"frame": {"duration": 80, "redraw": True}, "transition": {"duration": 0},
            "fromcurrent": True, "mode": "immediate"}
    steps = [{"method": "animate", "label": str(int(w)),
              "args": [[str(int(w))], {"frame": {"duration": 0, "redraw": True},
                                       "transition": {"duration": 0}, "mode": "immediate"}]}
             for w in frames_at]
    fig = go.Figure(data=traces, frames=frames)
    fig.update_layout(
        title={"text": data.title, "font": {"color": "#eceff4"}},
        paper_bgcolor=SCENE_BACKGROUND,
        font={"color": "#d8dee9"},
        legend={"bgcolor": "rgba(0,0,0,0)", "x": 0.0, "y": 0.95},
        margin={"l": 0, "r": 0, "t": 50, "b": 0},
        scene={
            "aspectmode": "data",
            "xaxis": {"title": {"text": "x [m]"}, "range": [float(lo[0]), float(hi[0])], "backgroundcolor": "#3b4252",
                      "gridcolor": "#4c566a", "color": "#d8dee9"},
            "yaxis": {"title": {"text": "y [m]"}, "range": [float(lo[1]), float(hi[1])], "backgroundcolor": "#3b4252",
                      "gridcolor": "#4c566a", "color": "#d8dee9"},
            "zaxis": {"title": {"text": "z [m]"}, "range": [float(lo[2]), float(hi[2])], "backgroundcolor": "#3b4252",
                      "gridcolor": "#4c566a", "color": "#d8dee9"},
            "camera": {"eye": {"x": 0.9, "y": -1.5, "z": 0.75},
                       "center": {"x": 0.0, "y": 0.0, "z": -0.1}},
        },
        updatemenus=[{
            "type": "buttons", "direction": "left", "x": 0.02, "y": 0.06, "xanchor": "left",
            "yanchor": "top", "pad": {"r": 10, "t": 10}, "showactive": False,
            "buttons": [
                {"label": "play", "method": "animate", "args": [None, anim]},
                {"label": "pause", "method": "animate",
                 "args": [[None], {"frame": {"duration": 0, "redraw": False},
                                   "transition": {"duration": 0}, "mode": "immediate"}]},
            ],
        }],
        sliders=[{
            "active": 0, "x": 0.16, "y": 0.06, "len": 0.8, "xanchor": "left", "yanchor": "top",
            "currentvalue": {"prefix": "waypoint ", "font": {"color": "#eceff4", "size": 13}},
            "pad": {"t": 10}, "steps": steps,
            "font": {"size": 10 if len(steps) <= 30 else 7, "color": "#d8dee9"},
        }],
    )

    html = fig.to_html(include_plotlyjs=True, full_html=True, auto_play=False,
                       include_mathjax=False, post_script=_POST_SCRIPT, default_width="100%",
                       default_height="100vh", config={"displaylogo": False, "responsive": True})
    style = (f"<style>html, body {{ margin: 0; height: 100%; background: {SCENE_BACKGROUND}; }}"
             "</style>")
    html = html.replace("<head>", "<head>"
                        f"<title>{_escape(data.title)}</title>{style}", 1)

    def _write(tmp: Path) -> None:
        tmp.write_text(html, encoding="utf-8")

    return atomic_write(Path(path), _write)
