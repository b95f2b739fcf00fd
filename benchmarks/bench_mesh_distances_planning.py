#!/usr/bin/env python3
"""The mesh distance kernel against the cylinder's closed form on the sensor rows real plans
hand to the objective's distance step (issue 13's kernel goal, on the objective's own rows).

    python benchmarks/bench_mesh_distances_planning.py [--milestones 600] [--seeds 1 2] [--ks 16 64 256]
    python benchmarks/bench_mesh_distances_planning.py --configs my_object.yaml    (your own mesh)

``bench_mesh_distances.py`` times sensor centres drawn uniformly within 10 cm of the object, a
stress case: about 16% of its pairs read the grid. Here the rows are recorded instead. For each
shipped object config, seed and particle count k, PRM (``--milestones``) plans with the
information objective, whose distance step is wrapped to keep every batch of sensor rows it is
asked for. These are the rows left after the objective's own culling (``kernels.segment_rows``):
only rows that can be within d_max of some particle reach the step. The recorded rows are then
replayed in batches of ``--batch`` rows, best of ``--repeats`` (timed round-robin), through
(a) the mesh's grid kernel as the objective calls it (cutoff d_max), and
(b) the closed form of the default scenario's cylinder (``configs/x_uncertainty.yaml``) at the
    same particle poses.
Prints a Markdown table per object and seed: rows recorded, the share of pairs within the
cutoff (they read the grid), us per configuration (``S`` sensor rows) and the ratio mesh /
cylinder. The configs' belief is used with k and the yaw noise (``--yaw-std``) replaced.
OMPL's RNG is seeded once per process (with the first seed), so a plan's roadmap also depends on
the plans before it in the same invocation: the same command repeats the same rows.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from ompl_infograsp.errors import InfograspError
from ompl_infograsp.geometry.distances import ParticleFrames
from ompl_infograsp.planning.objective import InformationGainObjective
from ompl_infograsp.planning.planner import PlannerSpec, solve
from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.seeding import quiet_ompl, seed_ompl

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_mesh_distances import best_of  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
OBJECTS = ("bottle", "mug", "box", "bracket")


class RecordingStep:
    """A :class:`~ompl_infograsp.geometry.distances.DistanceStep` that keeps a copy of every
    batch of rows it computes, then defers to ``inner``."""

    def __init__(self, inner: ParticleFrames) -> None:
        self.inner, self.k = inner, inner.k
        self.pts: list[np.ndarray] = []
        self.prad: list[np.ndarray] = []

    def distances(self, pts: np.ndarray, prad: np.ndarray, n: int, out: np.ndarray) -> None:
        self.pts.append(pts[:n].copy())
        self.prad.append(prad[:n].copy())
        self.inner.distances(pts, prad, n, out)


def record(config: Path, seed: int, milestones: int, k: int, yaw_std: float
           ) -> tuple[np.ndarray, np.ndarray, ParticleFrames, int]:
    """Sensor rows (centres, radii) the information objective's distance step saw in one PRM plan
    on ``config`` (seed ``seed``, ``k`` particles, yaw noise ``yaw_std``); the frames; sensors
    per configuration."""
    cfg = load_config(config)
    cfg = dataclasses.replace(cfg, seed=seed, belief=dataclasses.replace(cfg.belief, k=k, yaw_std=yaw_std))
    setup = pipeline.build_setup(cfg)
    query, _ = pipeline.first_query(cfg, setup)
    problem = query.problem
    frames = InformationGainObjective.default_distance_step(problem)
    step = RecordingStep(frames)
    objective = InformationGainObjective(query.si, problem, cfg.weights, distance_step=step)
    spec = PlannerSpec(type="geometric::PRM", max_milestones=milestones, max_edge=cfg.planner.max_edge)
    solve(query.si, query.definition(objective), spec, "information")
    sensors = len(objective.hand.sensor_radii)
    if not step.pts:
        return np.empty((0, 3)), np.empty(0), frames, sensors
    return np.concatenate(step.pts), np.concatenate(step.prad), frames, sensors


def cylinder_at(frames: ParticleFrames, cylinder: object) -> ParticleFrames:
    """The closed form of ``cylinder`` at the particle poses of ``frames`` (``a[i, j, k] =
    R_k[j, i]``, ``b_k = R_k^T t_k``, so ``t_k = R_k b_k``)."""
    rot = frames.a.transpose(2, 1, 0)                     # (K, 3, 3): R_k
    return ParticleFrames(rot, np.einsum("kij,jk->ki", rot, frames.b), cylinder)


def replay(frames: list[ParticleFrames], pts: np.ndarray, prad: np.ndarray, batch: int,
           repeats: int) -> list[float]:
    """Best-of-``repeats`` seconds for each of ``frames`` to compute all rows in batches of
    ``batch``, timed round-robin (:func:`bench_mesh_distances.best_of`)."""
    out = np.empty((batch, frames[0].k))
    chunks = [(np.ascontiguousarray(pts[i:i + batch]), np.ascontiguousarray(prad[i:i + batch]))
              for i in range(0, len(pts), batch)]

    def all_rows(f: ParticleFrames) -> None:
        for p, r in chunks:
            f.distances(p, r, len(p), out)

    return best_of([lambda f=f: all_rows(f) for f in frames], repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--milestones", type=int, default=600, help="PRM milestones per recorded plan")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--batch", type=int, default=384, help="rows per kernel call (64 waypoints x 6 sensors)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--ks", type=int, nargs="+", default=[16, 64, 256],
                    help="particle counts (the configs ship 32; the goal is at 64)")
    ap.add_argument("--yaw-std", type=float, default=0.2,
                    help="belief yaw noise [rad] (as bench_mesh_distances.py; the configs ship 0)")
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS), choices=OBJECTS,
                    help="shipped object configs (configs/<name>.yaml)")
    ap.add_argument("--configs", nargs="+", type=Path, default=[],
                    help="any other run configs (a mesh object of your own); replaces --objects")
    a = ap.parse_args()
    configs = a.configs or [ROOT / "configs" / f"{name}.yaml" for name in a.objects]
    for config in configs:                                # bad input: one line, exit 2
        try:
            load_config(config).scene.shape()
        except InfograspError as e:
            print(f"{Path(__file__).name}: {config}: {e}", file=sys.stderr)
            raise SystemExit(2) from None
    quiet_ompl()
    seed_ompl(a.seeds[0])                                 # once per process
    cyl_shape = load_config(ROOT / "configs" / "x_uncertainty.yaml").scene.shape()
    print(f"us per configuration (mesh / cylinder) on the rows PRM ({a.milestones} milestones) asked for; "
          f"yaw std {a.yaw_std} rad; batches of {a.batch} rows, best of {a.repeats}\n")
    print("| object | seed | " + " | ".join(f"k = {k}: rows, near | mesh / cyl [us] | ratio" for k in a.ks) + " |")
    print("|---|---|" + "---|---|---|" * len(a.ks))
    for config in configs:
        name = config.stem
        for seed in a.seeds:
            cells = []
            for k in a.ks:
                pts, prad, frames, sensors = record(config, seed, a.milestones, k, a.yaw_std)
                if not len(pts):
                    cells.append("0 | - | -")
                    continue
                cyl = cylinder_at(frames, cyl_shape)
                t_mesh, t_cyl = replay([frames, cyl], pts, prad, a.batch, a.repeats)
                d = np.empty((len(pts), k))
                frames.distances(pts, prad, len(pts), d)
                near = float(np.mean(d <= frames.cutoff))           # pairs that read the grid
                per = 1e6 * sensors / len(pts)
                cells.append(f"{len(pts)}, {near:.3f} | {t_mesh * per:.2f} / {t_cyl * per:.2f} | {t_mesh / t_cyl:.2f}")
            print(f"| {name} | {seed} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
