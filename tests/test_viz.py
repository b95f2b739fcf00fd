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
from ompl_infograsp.viz.figure import PARTICLE_COLOR, TRACE_COLOR, read_view_data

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
