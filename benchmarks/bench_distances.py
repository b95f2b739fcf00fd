"""Time the sensor/object distances per configuration: closed form vs a coal loop, and J.

Run: /work/venv/bin/python benchmarks/bench_distances.py [--reps N]
Prints microseconds per configuration (a batch of W waypoints timed, divided by W) for all
S = 6 sensor distances to k = 16, 64, 256 cylinder particles. Target: <= 50 us at k = 64.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.geometry.distances import sensor_object_distances, sensor_object_distances_coal
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.model.scene import Cylinder


def best_time(fn, reps: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean seconds per call over ``reps`` calls."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--reps", type=int, default=300)
    ap.add_argument("--waypoints", type=int, default=15)
    args = ap.parse_args()
    import pinocchio as pin

    rng = np.random.default_rng(0)
    w, s = args.waypoints, 6
    cyl = Cylinder(0.04, 0.2)
    mean = pin.SE3(np.eye(3), np.array([0.6, 0.0, 0.1]))
    radii = np.full(s, 0.01)
    model = ObservationModel()
    print(f"W = {w} waypoints, S = {s} sensors; microseconds per configuration (batch / W)")
    print(f"{'k':>5} {'closed form':>12} {'coal loop':>12} {'speed-up':>9} "
          f"{'J (near)':>10}")
    for k in (16, 64, 256):
        bel = PoseBelief.sample(mean, BeliefOptions(k=k, std=(0.04, 0.0025, 0.0), yaw_std=0.1),
                                rng)
        rot, tr = np.asarray(bel.rotations), np.asarray(bel.translations)
        near = mean.translation + rng.uniform(-0.12, 0.12, (w, s, 3))
        t_cf = best_time(lambda: sensor_object_distances(near, radii, rot, tr, cyl), args.reps)
        t_coal = best_time(lambda: sensor_object_distances_coal(near, radii, rot, tr, cyl),
                           max(1, args.reps // 100), repeat=2)
        t_j = best_time(lambda: model.information_factor(sensor_object_distances(near, radii, rot, tr, cyl)),
                        args.reps)
        us = 1e6 / w
        print(f"{k:>5} {t_cf * us:>12.2f} {t_coal * us:>12.1f} {t_coal / t_cf:>8.0f}x "
              f"{t_j * us:>10.2f}")
    print("J (near): distances + Eq. 3, per configuration")


if __name__ == "__main__":
    main()
