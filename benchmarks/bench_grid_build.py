#!/usr/bin/env python3
"""Seconds to build a mesh's signed-distance grid (``mesh_sdf.MeshSDF.build``): coal's distance
queries in one process next to shared among worker processes (``geometry/surface_distances``),
for each shipped object at its config's spacing and the mug finer. The values are the same
bit for bit (tests/geometry/test_surface_distances.py); nothing is read from or written to the
disk cache.

    python benchmarks/bench_grid_build.py [--objects mug bottle] [--fine 0.0015]

Prints a Markdown table. The workers are as many as usable CPUs; a build predicted under
``PARALLEL_AFTER_S`` (3 s) in one process stays in it (ratio about 1).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ompl_infograsp.geometry import surface_distances as sd
from ompl_infograsp.geometry.mesh_sdf import MeshSDF
from ompl_infograsp.model.shapes import load_mesh

ROOT = Path(__file__).resolve().parent.parent
RESOLUTION = {"bottle": 0.0025, "mug": 0.002, "box": 0.0025, "bracket": 0.0025}


def build_seconds(name: str, h: float, parallel_after: float) -> tuple[float, int]:
    mesh = load_mesh(str(ROOT / "objects" / f"{name}.obj"), sdf_resolution=h)
    sd.PARALLEL_AFTER_S = parallel_after
    t = time.perf_counter()
    sdf = MeshSDF.build(mesh.triangles, mesh.to_coal(), h, mesh.sdf_margin)
    return time.perf_counter() - t, int(sdf.values.size)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=list(RESOLUTION), choices=list(RESOLUTION))
    ap.add_argument("--fine", type=float, default=0.0015, help="also the mug at this spacing [m] (0: no)")
    a = ap.parse_args()
    cases = [(n, RESOLUTION[n]) for n in a.objects] + ([("mug", a.fine)] if a.fine > 0 else [])
    shared_after = sd.PARALLEL_AFTER_S
    print(f"{sd.usable_cpus()} usable CPUs\n")
    print("| object | spacing | nodes | one process | shared | ratio |")
    print("|---|---|---|---|---|---|")
    for name, h in cases:
        one, nodes = build_seconds(name, h, float("inf"))
        shared, _ = build_seconds(name, h, shared_after)
        print(f"| {name} | {h * 1000:g} mm | {nodes / 1e6:.2f} M | {one:.1f} s | {shared:.1f} s | {one / shared:.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
