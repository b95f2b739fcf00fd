"""Tests of ompl_infograsp.viz: the Fig. 1-style PNG and the offline interactive HTML.

The result dicts are synthetic but shaped like a run's ``result.json``: a UR5-like chain of
capsules reaching a cylinder on a table, a five-finger hand (palm box + finger capsules), 32
particles spread along x, and either a straight approach or a sweep along x past the particles.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ompl_infograsp.viz import render_figure, render_html
from ompl_infograsp.viz.figure import TRACE_COLOR, read_view_data

TIP_NAMES = ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip")
OBJECT_POS = np.array([0.60, 0.0, 0.80])  # cylinder centre on a table whose top is at z = 0.70
TABLE = {"size": [1.0, 1.2, 0.70], "position": [0.60, 0.0, 0.35]}
BASE = np.array([0.0, 0.0, 0.70])


# --------------------------------------------------------------------------------------------
# Synthetic result helpers
# --------------------------------------------------------------------------------------------


def _quat_z_to(d: np.ndarray) -> list[float]:
    """Quaternion [qx, qy, qz, qw] rotating local z onto direction ``d``."""
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -0.999999:
        return [1.0, 0.0, 0.0, 0.0]
    axis = np.cross(z, d)
    s = math.sqrt((1.0 + c) * 2.0)
    return [axis[0] / s, axis[1] / s, axis[2] / s, s / 2.0]


def _segment(a: np.ndarray, b: np.ndarray) -> tuple[list[float], float]:
    """Pose (centre, z along a->b) and length of a capsule spanning ``a``..``b``."""
    return [*((a + b) / 2.0).tolist(), *_quat_z_to(b - a)], float(np.linalg.norm(b - a))


def _palm_path(kind: str, n: int) -> np.ndarray:
    """Palm positions: a straight reach, or a reach that sweeps along x past the particles."""
    start = np.array([0.25, -0.40, 1.10])
    goal = OBJECT_POS + np.array([0.0, -0.15, 0.02])
    if kind == "straight":
        s = np.linspace(0.0, 1.0, n)[:, None]
        return start + s * (goal - start)
    # Reach down to the near side of the particle cloud, sweep along x through it, come back.
    a = np.array([0.40, -0.16, 0.84])
    b = np.array([0.80, -0.155, 0.83])
    n1, n2 = n // 3, n // 3
    n3 = n - n1 - n2
    s1 = np.linspace(0.0, 1.0, n1, endpoint=False)[:, None]
    s2 = np.linspace(0.0, 1.0, n2, endpoint=False)[:, None]
    s3 = np.linspace(0.0, 1.0, n3)[:, None]
    seg1 = start + s1 * (a - start)
    seg2 = a + s2 * (b - a) + np.sin(np.pi * s2) * np.array([0.0, 0.02, 0.0])
    seg3 = b + s3 * (goal - b)
    return np.concatenate([seg1, seg2, seg3])


def make_result(kind: str = "sweep", n_waypoints: int = 40, k: int = 32,
                seed: int = 3) -> dict[str, Any]:
    """A synthetic result dict (see the module docstring) with ``k`` particles along x."""
    rng = np.random.default_rng(seed)
    palm = _palm_path(kind, n_waypoints)
    # Hand frame: fingers point +y (towards the object), palm normal +x, "up" +z.
    tip_offsets = np.array([
        [0.035, 0.06, -0.045],   # thumb
        [0.0, 0.10, 0.035],      # index
        [0.0, 0.11, 0.010],      # middle
        [0.0, 0.105, -0.015],    # ring
        [0.0, 0.09, -0.038],     # little
    ])
    tips = palm[:, None, :] + tip_offsets[None]
    sensors = [{"name": n, "radius": 0.01} for n in TIP_NAMES] + [{"name": "palm", "radius": 0.03}]
    sensor_positions = np.concatenate([tips, palm[:, None, :]], axis=1)

    pos = OBJECT_POS + rng.normal(0.0, 1.0, (k, 3)) * np.array([0.04, 0.005, 0.0])
    pos[0] = OBJECT_POS
    particles = [[*p, 0.0, 0.0, 0.0, 1.0] for p in pos]

    shoulder = BASE + np.array([0.0, 0.0, 0.09])
    geometry: list[dict[str, Any]] = [
        {"name": "base", "link": "base_link", "type": "cylinder", "radius": 0.075,
         "length": 0.09, "poses": [[*(BASE + [0, 0, 0.045]), 0, 0, 0, 1]] * n_waypoints},
    ]
    links: dict[str, list[Any]] = {n: [] for n in
                                   ("upper_arm", "forearm", "wrist", "palm", *TIP_NAMES)}
    lengths: dict[str, float] = {}
    for w in range(n_waypoints):
        wrist = palm[w] + np.array([0.0, -0.09, 0.0])
        mid = (shoulder + wrist) / 2.0
        reach = np.linalg.norm(wrist - shoulder)
        elbow = mid + np.array([0.0, 0.0, max(0.05, math.sqrt(max(0.0, 0.425**2 - (reach / 2) ** 2)))])
        for name, (a, b) in {"upper_arm": (shoulder, elbow), "forearm": (elbow, wrist),
                             "wrist": (wrist, palm[w] + np.array([0.0, -0.04, 0.0]))}.items():
            pose, length = _segment(a, b)
            links[name].append(pose)
            lengths[name] = max(lengths.get(name, 0.0), length)
        links["palm"].append([*palm[w], 0.0, 0.0, 0.0, 1.0])
        for i, tip in enumerate(TIP_NAMES):
            pose, length = _segment(palm[w] + tip_offsets[i] * np.array([1, 0.3, 1]),
                                    tips[w, i])
            links[tip].append(pose)
            lengths[tip] = length
    for name in ("upper_arm", "forearm", "wrist"):
        # a capsule's length is fixed; the synthetic elbow is good enough for a picture
        geometry.append({"name": name, "link": f"{name}_link", "type": "capsule",
                         "radius": 0.05 if name != "wrist" else 0.04,
                         "length": lengths[name], "poses": links[name]})
    geometry.append({"name": "palm", "link": "palm_link", "type": "box",
                     "size": [0.03, 0.09, 0.10], "poses": links["palm"]})
    for tip in TIP_NAMES:
        geometry.append({"name": tip.replace("_tip", "_finger"), "link": f"{tip}_link",
                         "type": "capsule", "radius": 0.009, "length": lengths[tip],
                         "poses": links[tip]})
    geometry.append({"name": "wrist_ball", "link": "wrist_link", "type": "sphere",
                     "radius": 0.045,
                     "poses": [[*(p + np.array([0.0, -0.09, 0.0])), 0, 0, 0, 1] for p in palm]})
    return {
        "object": {"shape": "cylinder", "radius": 0.04, "height": 0.20},
        "particles": particles,
        "sensors": sensors,
        "sensor_positions": sensor_positions.tolist(),
        "palm_positions": palm.tolist(),
        "scene": {"table": TABLE},
        "geometry": geometry,
        "config": {"name": f"synthetic {kind} along x"},
        "J_along_path": np.linspace(1.0, 0.4, n_waypoints - 1).tolist(),
    }


def _rgb(hex_colour: str) -> np.ndarray:
    """``#rrggbb`` as an int array (3,)."""
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])


def _load_rgb(path: Path) -> np.ndarray:
    """An image file as an ``(H, W, 3)`` int array."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def _near(img: np.ndarray, colour: str, tol: int = 12) -> np.ndarray:
    """Mask of pixels within ``tol`` (per channel) of ``colour``."""
    return np.all(np.abs(img - _rgb(colour)) <= tol, axis=-1)


def _bluish(img: np.ndarray) -> np.ndarray:
    """Mask of clearly blue pixels (the particle cylinders, blended or not)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > r + 60) & (b > g + 25)


# --------------------------------------------------------------------------------------------
# The PNG figure
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sweep() -> dict[str, Any]:
    return make_result("sweep")


def test_figure_is_a_png_of_sensible_size_and_not_blank(tmp_path: Path,
                                                        sweep: dict[str, Any]) -> None:
    out = render_figure(sweep, tmp_path / "figure.png")
    assert out == tmp_path / "figure.png"
    raw = out.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    img = _load_rgb(out)
    h, w, _ = img.shape
    assert 800 <= w <= 4000 and 400 <= h <= 3000, img.shape
    assert img.std() > 20.0, "figure looks blank"
    assert _bluish(img).sum() > 2000, "particle cylinders (blue) not visible"
    assert _near(img, "#f2f2ec", 6).sum() > 300, "most likely cylinder (white-ish) not visible"
    # Nothing but the result file is left in the folder (atomic write via a temporary file).
    assert [p.name for p in tmp_path.iterdir()] == ["figure.png"]


def test_figure_draws_the_fingertip_traces(tmp_path: Path, sweep: dict[str, Any]) -> None:
    with_traces = _near(_load_rgb(render_figure(sweep, tmp_path / "a.png")), TRACE_COLOR, 8)
    # The same run with the sensors renamed so that none is a fingertip: no white traces.
    no_tips = dict(sweep, sensors=[{"name": f"s{i}", "radius": 0.01}
                                   for i in range(len(sweep["sensors"]))],
                   palm_positions=None)
    without = _near(_load_rgb(render_figure(no_tips, tmp_path / "b.png")), TRACE_COLOR, 8)
    assert with_traces.sum() > 1500, with_traces.sum()
    assert with_traces.sum() > 3 * without.sum(), (with_traces.sum(), without.sum())


def test_top_view_keeps_both_axis_arrows_for_a_tall_object(tmp_path: Path, sweep: dict[str, Any]) -> None:
    """The top view's x/y arrows are cut to the view: with the 3D arrow's length (0.9 x height)
    a tall object's tips left the axes and matplotlib dropped the arrows."""
    tall = dict(sweep, object={"shape": "cylinder", "radius": 0.04, "height": 0.9})
    img = _load_rgb(render_figure(tall, tmp_path / "tall.png"))
    top = img[:, img.shape[1] // 2:]                        # the right-hand panel
    for colour in ("#e53935", "#43a047"):                   # x red, y green (figure.AXIS_COLORS)
        assert _near(top, colour, 10).sum() > 40, colour


def test_figure_overwrites_atomically_and_keeps_old_file_on_error(tmp_path: Path,
                                                                 sweep: dict[str, Any]) -> None:
    path = tmp_path / "sub" / "figure.png"
    render_figure(make_result("straight", n_waypoints=12), path)
    first = path.read_bytes()
    render_figure(sweep, path)
    second = path.read_bytes()
    assert first != second
    assert oct(path.stat().st_mode & 0o777) != oct(0o600)
    broken = dict(sweep, sensor_positions=[[[0.0, 0.0]]])
    with pytest.raises(ValueError, match="sensor_positions"):
        render_figure(broken, path)
    assert path.read_bytes() == second
    assert sorted(p.name for p in path.parent.iterdir()) == ["figure.png"]


def test_read_view_data_names_the_missing_key(sweep: dict[str, Any]) -> None:
    data = read_view_data(sweep)
    assert data.title == "synthetic sweep along x"
    assert data.sensor_positions.shape == (40, 6, 3)
    assert [data.sensor_names[i] for i in data.tip_indices] == list(TIP_NAMES)
    with pytest.raises(ValueError, match="particles"):
        read_view_data({k: v for k, v in sweep.items() if k != "particles"})
    with pytest.raises(ValueError, match="palm_positions"):
        read_view_data(dict(sweep, palm_positions=sweep["palm_positions"][:-1]))


def test_geometry_helpers() -> None:
    from ompl_infograsp.viz.figure import quat_to_matrix
    from ompl_infograsp.viz.html import frame_indices, primitive_mesh

    s = math.sqrt(0.5)
    r = quat_to_matrix(np.array([0.0, 0.0, s, s]))  # +90 deg about z
    assert np.allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert np.allclose(quat_to_matrix(np.array([0.0, 0.0, 0.0, 2.0])), np.eye(3))
    v, t = primitive_mesh({"type": "capsule", "radius": 0.05, "length": 0.3})
    assert np.isclose(v[:, 2].max(), 0.2) and np.isclose(v[:, 2].min(), -0.2)
    assert np.isclose(np.linalg.norm(v[:, :2], axis=1).max(), 0.05)
    assert t.min() >= 0 and t.max() < len(v)
    v, t = primitive_mesh({"type": "box", "size": [0.2, 0.4, 0.6]})
    assert np.allclose(v.max(0), [0.1, 0.2, 0.3]) and len(t) == 12
    v, _ = primitive_mesh({"type": "sphere", "radius": 0.1})
    assert np.allclose(np.linalg.norm(v, axis=1), 0.1)
    with pytest.raises(ValueError, match="unknown primitive"):
        primitive_mesh({"type": "cone", "radius": 0.1})
    idx = frame_indices(200, 50)
    assert idx[0] == 0 and idx[-1] == 199 and len(idx) <= 50
    assert list(frame_indices(5, 50)) == [0, 1, 2, 3, 4]


# --------------------------------------------------------------------------------------------
# The interactive HTML
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def html_file(tmp_path_factory: pytest.TempPathFactory, sweep: dict[str, Any]) -> Path:
    return render_html(sweep, tmp_path_factory.mktemp("html") / "view.html")


def test_html_is_offline_and_names_the_traces(html_file: Path) -> None:
    text = html_file.read_text(encoding="utf-8")
    assert text.lstrip().lower().startswith("<html") or text.lstrip().lower().startswith(
        "<!doctype")
    remote = re.findall(r"<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)\s*=\s*[\"']?"
                        r"(?:https?:)?//", text, flags=re.I)
    assert remote == [], remote
    assert re.search(r"@import\s+url\(\s*[\"']?https?:", text) is None
    assert text.count("plotly.js v") >= 1 and len(text) < 9_000_000, len(text)
    for name in (*TIP_NAMES, "palm", "most likely pose", "particles (k=32)", "table", "arm",
                 "hand"):
        assert f'"name":"{name}"' in text.replace(": ", ":"), name
    assert '"label":"play"' in text.replace(": ", ":")
    assert '"name":"39"' in text.replace(": ", ":"), "no animation frame for the last waypoint"
    assert [p.name for p in html_file.parent.iterdir()] == ["view.html"]


def test_html_without_geometry_still_renders(tmp_path: Path, sweep: dict[str, Any]) -> None:
    bare = {k: v for k, v in sweep.items() if k not in ("geometry", "scene", "J_along_path")}
    text = render_html(bare, tmp_path / "v.html", max_frames=10).read_text(encoding="utf-8")
    assert '"name":"index_tip"' in text.replace(": ", ":")
    assert '"name":"arm"' not in text.replace(": ", ":")


def _chromium() -> str | None:
    """Path of a Chromium/Chrome binary, or None."""
    for name in (os.environ.get("CHROMIUM", ""), "chromium", "chromium-browser",
                 "google-chrome", "google-chrome-stable"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def screenshot(html: Path, png: Path, *, fragment: str = "", size: tuple[int, int] = (1000, 800),
               budget_ms: int = 10000) -> Path:
    """Screenshot ``html`` with headless Chromium (software WebGL via SwiftShader)."""
    binary = _chromium()
    assert binary is not None
    cmd = [binary, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           "--hide-scrollbars", f"--user-data-dir={png.parent / ('chrome-' + png.stem)}",
           f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}",
           f"--screenshot={png}", html.resolve().as_uri() + fragment]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=90,
                          stdin=subprocess.DEVNULL)
    assert png.exists(), f"chromium wrote no screenshot (rc {proc.returncode}): {proc.stderr[-2000:]}"
    return png


@pytest.mark.skipif(_chromium() is None,
                    reason="no chromium binary on PATH (Debian: apt-get install -y chromium)")
def test_html_screenshot_shows_the_3d_scene(tmp_path: Path, html_file: Path) -> None:
    from ompl_infograsp.viz.html import SCENE_BACKGROUND
    from ompl_infograsp.viz.figure import TABLE_COLOR

    first = _load_rgb(screenshot(html_file, tmp_path / "first.png", fragment="#frame=0"))
    last = _load_rgb(screenshot(html_file, tmp_path / "last.png", fragment="#frame=last"))
    assert first.shape[:2] == (800, 1000), first.shape
    plot = first[60:580, 150:1000]  # right of the legend, above the play/slider controls
    background = _near(plot, SCENE_BACKGROUND, 4)
    # Without WebGL plotly shows a light-grey "WebGL is not supported" page instead.
    assert np.median(first.sum(-1)) < 3 * 110, "page is not the dark scene: did WebGL render?"
    assert 0.3 < (~background).mean() < 0.98, "the 3D scene is (nearly) empty"
    assert _near(plot, "#3b4252", 4).sum() > 5000, "the scene's axis panes are not drawn"
    colours = {tuple(c) for c in (plot[::2, ::2] // 16).reshape(-1, 3)}
    assert len(colours) >= 30, len(colours)
    assert _near(plot, TABLE_COLOR, 30).sum() > 5000, "table not drawn"
    assert _bluish(plot).sum() > 500, "particle cylinders not drawn"
    assert _near(plot, TRACE_COLOR, 20).sum() > 200, "fingertip traces not drawn"
    # Jumping to the last waypoint moves the robot: the scene changes.
    moved = np.any(np.abs(first[60:580, 150:1000] - last[60:580, 150:1000]) > 40, axis=-1)
    assert moved.mean() > 0.01, moved.mean()
