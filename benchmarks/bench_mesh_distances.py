#!/usr/bin/env python3
"""Microseconds per configuration for all sensor distances: each shipped mesh (its SDF grid,
``mesh_sdf.MeshSDF``) next to the cylinder's closed form, at k = 16, 64, 256 particles.

    python benchmarks/bench_mesh_distances.py [--waypoints 64] [--repeats 20]

One "configuration" = one waypoint: the robot's S sensor spheres against the object at each of
the k particle poses, through the objective's distance step (``distances.ParticleFrames.
point_distances`` on W waypoints x S sensors in one batch, divided by W). Sensor centres are
random within 10 cm of the object, a stress case: about 16% of the pairs are within 1.5 cm of
the object's box and read the grid, against 2-7% of the rows real plans hand to the step
(``bench_mesh_distances_planning.py`` times those). Particle poses x-uncertain (std 4 cm /
2.5 mm) with yaw noise 0.2 rad. Goal (issue 13): mesh at most 2x the cylinder at k = 64. Prints
a Markdown table.

Each mesh is measured exact everywhere (``cutoff`` inf) and as the objective calls it
(``ParticleFrames(..., cutoff=d_max)``: pairs whose bounding-box distance exceeds ``d_max`` skip
the grid; J reads nothing beyond d_max), at the shipped configs' d_max (1.5 cm) and at the
observation model's default (5 cm).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from ompl_infograsp.geometry.distances import ParticleFrames
from ompl_infograsp.model.scene import Cylinder
from ompl_infograsp.model.shapes import load_mesh

ROOT = Path(__file__).resolve().parent.parent
RESOLUTION = {"bottle": 0.0025, "mug": 0.002, "box": 0.0025, "bracket": 0.0025}


def frames_for(shape, k: int, rng: np.random.Generator, cutoff: float = math.inf) -> ParticleFrames:
    """The shape at k x-uncertain particle poses (std 4 cm / 2.5 mm, yaw noise 0.2 rad)."""
    rot = np.stack([pin.rpy.rpyToMatrix(0.0, 0.0, a) for a in rng.normal(0.0, 0.2, k)])
    tr = np.column_stack([rng.normal(0, 0.04, k), rng.normal(0, 0.0025, k), np.zeros(k)])
    return ParticleFrames(rot, tr, shape, cutoff=cutoff)


def best_of(calls: list[Callable[[], object]], repeats: int) -> list[float]:
    """Best-of-``repeats`` seconds of each of ``calls``, timed round-robin (every repeat times
    every call once, after one warm-up each), so that a disturbance of the machine hits them
    alike."""
    for call in calls:
        call()                                         # warm-up (and builds a grid once)
    best = [math.inf] * len(calls)
    for _ in range(repeats):
        for i, call in enumerate(calls):
            t = time.perf_counter()
            call()
            best[i] = min(best[i], time.perf_counter() - t)
    return best


def best_times(frames: list[ParticleFrames], points: np.ndarray, repeats: int) -> list[float]:
    """:func:`best_of` ``point_distances(points)`` for each of ``frames``."""
    return best_of([lambda f=f: f.point_distances(points) for f in frames], repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--waypoints", type=int, default=64)
    ap.add_argument("--sensors", type=int, default=6, help="sensor spheres per configuration (the hand has 6)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--cutoffs", type=float, nargs="+", default=[math.inf, 0.05, 0.015],
                    help="cutoffs [m] each mesh is measured at (inf: exact everywhere)")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.1, 0.1, (a.waypoints * a.sensors, 3))
    cases = [("cylinder (closed form)", Cylinder(0.04, 0.2), math.inf)]
    for name, res in RESOLUTION.items():
        mesh = load_mesh(str(ROOT / "objects" / f"{name}.obj"), sdf_resolution=res)
        cases += [(name, mesh, c) for c in a.cutoffs]
    ks = (16, 64, 256)
    # each mesh case is timed round-robin with the cylinder at the same k, one pair at a time:
    # the mesh's grid stays in cache between its repeats (as one object's grid does in a plan),
    # and the cylinder, timed next to every case, is the best of all its timings
    cyl = {k: frames_for(cases[0][1], k, np.random.default_rng(k)) for k in ks}
    cyl_best = {k: math.inf for k in ks}
    rows = []
    for name, shape, cutoff in cases[1:]:
        v = []
        for k in ks:
            t_cyl, t_mesh = best_times([cyl[k], frames_for(shape, k, np.random.default_rng(k), cutoff)],
                                       points, a.repeats)
            cyl_best[k] = min(cyl_best[k], t_cyl)
            v.append(t_mesh / a.waypoints * 1e6)
        rows.append((name, cutoff, v))
    rows.insert(0, (cases[0][0], math.inf, [cyl_best[k] / a.waypoints * 1e6 for k in ks]))
    base = rows[0][2]
    print(f"us per configuration ({a.sensors} sensors, batch of {a.waypoints} waypoints; best of {a.repeats}, "
          "each next to the cylinder)\n")
    print("| object | cutoff | " + " | ".join(f"k = {k}" for k in ks) + " | ratio at k = 64 |")
    print("|---|---|" + "---|" * (len(ks) + 1))
    for name, cutoff, v in rows:
        cut = "exact" if math.isinf(cutoff) else f"{cutoff * 100:g} cm"
        print(f"| {name} | {cut} | " + " | ".join(f"{x:.1f}" for x in v) + f" | {v[1] / base[1]:.2f} |")


if __name__ == "__main__":
    main()
