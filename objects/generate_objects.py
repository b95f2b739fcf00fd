#!/usr/bin/env python3
"""Generate the shipped household-like objects as small watertight OBJ files (numpy only).

    python objects/generate_objects.py            # writes objects/*.obj next to this script

Each object's frame: z up, origin at the centre of its bounding box (so the config's
``scene.object.position`` z is half its height above the table top). All sizes in metres.

* ``bottle.obj``   revolved profile: body r 35 mm, shoulder, neck r 13 mm; 24 cm tall.
* ``mug.obj``      revolved shell (outer r 40 mm, wall 5 mm, bottom 8 mm, 12 cm tall, open top)
                   and a handle: a tube (r 6 mm) swept along a half circle on +x whose end caps
                   are sunk 2 mm into the wall (two overlapping closed parts; the signed distance
                   takes their union by the winding number, mesh_sdf.py).
* ``box.obj``      a 7 x 5 x 18 cm box (12 triangles).
* ``bracket.obj``  an L-shaped bracket: a 4 x 4 cm post 18 cm tall on a foot 9 cm long (+x) and
                   3 cm high, extruded 4 cm along y.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def revolve(profile: list[tuple[float, float]], n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about z of a polyline (r, z) whose first and last points are on the
    axis (r = 0): a closed surface. Returns vertices (V, 3), faces (F, 3)."""
    verts: list[list[float]] = []
    rings: list[list[int]] = []
    th = 2 * math.pi * np.arange(n) / n
    for r, z in profile:
        if r == 0.0:
            rings.append([len(verts)] * n)
            verts.append([0.0, 0.0, z])
        else:
            rings.append(list(range(len(verts), len(verts) + n)))
            verts.extend([[r * math.cos(t), r * math.sin(t), z] for t in th])
    faces: list[list[int]] = []
    for a, b in zip(rings[:-1], rings[1:]):
        for j in range(n):
            j2 = (j + 1) % n
            q = [a[j], a[j2], b[j2], b[j]]
            tri = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
            for t in tri:
                if len(set(t)) == 3:
                    faces.append(t)
    return np.array(verts), np.array(faces)


def orient_outward(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    t = v[f]
    vol = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()
    return f if vol > 0 else f[:, [0, 2, 1]]


def tube_arc(centre: np.ndarray, arc_r: float, tube_r: float, a0: float, a1: float,
             n_arc: int = 24, n_tube: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A tube of radius ``tube_r`` along an arc in the xz-plane (centre, radius ``arc_r``, angles
    a0..a1 from +x towards +z), closed by flat end caps."""
    verts, rings = [], []
    for a in np.linspace(a0, a1, n_arc + 1):
        c = centre + arc_r * np.array([math.cos(a), 0.0, math.sin(a)])
        radial = np.array([math.cos(a), 0.0, math.sin(a)])
        side = np.array([0.0, 1.0, 0.0])
        ring = []
        for k in range(n_tube):
            b = 2 * math.pi * k / n_tube
            ring.append(len(verts))
            verts.append(c + tube_r * (math.cos(b) * radial + math.sin(b) * side))
        rings.append(ring)
    faces = []
    for a, b in zip(rings[:-1], rings[1:]):
        for k in range(n_tube):
            k2 = (k + 1) % n_tube
            faces += [[a[k], a[k2], b[k2]], [a[k], b[k2], b[k]]]
    for ring, rev in ((rings[0], True), (rings[-1], False)):
        c = len(verts)
        verts.append(np.mean([verts[i] for i in ring], axis=0))
        for k in range(n_tube):
            t = [c, ring[k], ring[(k + 1) % n_tube]]
            faces.append(t[::-1] if rev else t)
    v = np.array(verts)
    return v, orient_outward(v, np.array(faces))


def box(size: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    hx, hy, hz = (s / 2 for s in size)
    v = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, orient_outward(v, f)


def extrude(poly: list[tuple[float, float]], depth: float) -> tuple[np.ndarray, np.ndarray]:
    """A prism: polygon (x, z) (CCW, star-shaped about its first vertex) extruded along y in
    [-depth/2, depth/2]."""
    n = len(poly)
    v = np.array([[x, y, z] for y in (-depth / 2, depth / 2) for x, z in poly])
    f = []
    for i in range(1, n - 1):                         # caps: fan from vertex 0
        f.append([0, i, i + 1])
        f.append([n, n + i + 1, n + i])
    for i in range(n):
        j = (i + 1) % n
        f += [[j, i, n + i], [j, n + i, n + j]]
    return v, orient_outward(v, np.array(f))


def centre_bbox(v: np.ndarray) -> np.ndarray:
    return v - 0.5 * (v.min(axis=0) + v.max(axis=0))


def write_obj(path: Path, parts: list[tuple[np.ndarray, np.ndarray]], comment: str) -> None:
    offset = 0
    lines = [f"# {comment}", "# generated by objects/generate_objects.py (metres, z up)"]
    allv = np.concatenate([p[0] for p in parts])
    shift = 0.5 * (allv.min(axis=0) + allv.max(axis=0))
    for v, _ in parts:
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v - shift]
    for v, f in parts:
        lines += [f"f {a + 1 + offset} {b + 1 + offset} {c + 1 + offset}" for a, b, c in f]
        offset += len(v)
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    bottle = revolve([(0.0, 0.0), (0.033, 0.0), (0.035, 0.003), (0.035, 0.16), (0.030, 0.18),
                      (0.020, 0.195), (0.013, 0.205), (0.013, 0.235), (0.0145, 0.237),
                      (0.0145, 0.24), (0.0, 0.24)])
    write_obj(HERE / "bottle.obj", [bottle], "bottle: revolved profile with a neck, 24 cm")

    R, H, wall, bottom = 0.04, 0.12, 0.005, 0.008
    body = revolve([(0.0, 0.0), (R, 0.0), (R, H), (R - wall, H), (R - wall, bottom), (0.0, bottom)],
                   n=48)
    handle = tube_arc(np.array([R - 0.002, 0.0, 0.065]), 0.032, 0.006, -math.pi / 2, math.pi / 2)
    write_obj(HERE / "mug.obj", [body, handle], "mug: shell with a handle, 12 cm")

    write_obj(HERE / "box.obj", [box((0.07, 0.05, 0.18))], "box 7 x 5 x 18 cm")

    w, t, F, Ht = 0.04, 0.03, 0.09, 0.18
    bracket = extrude([(w, t), (w, Ht), (0.0, Ht), (0.0, 0.0), (F, 0.0), (F, t)], 0.04)
    write_obj(HERE / "bracket.obj", [bracket], "L-shaped bracket: post 4x4x18 cm, foot 9 cm")


if __name__ == "__main__":
    main()
