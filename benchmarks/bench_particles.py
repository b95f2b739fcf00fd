"""Scaling with the particle count: planning time at k = 256 / at k = 16, same roadmap (goal <= 1.3).

PRM* with the information objective, the same seed and the same number of milestones: the
roadmap comes from OMPL's RNG and the IK goal from its own numpy stream, the particles from
another, so only the belief differs (the printed milestone/edge/collision-check counts show it).
Every run is its own fresh process, run one at a time. Prints the figure; asserts nothing.

Run: ``.venv/bin/python benchmarks/bench_particles.py [--milestones 300] [--repeats 2]``
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from bench_overhead import ROOT, job_config  # also puts the repo on sys.path

from ompl_infograsp.experiments.bench import bench_job
from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    ap.add_argument("--ks", default="16,256", help="particle counts; the ratio is last / first")
    ap.add_argument("--milestones", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    ks = [int(k) for k in args.ks.split(",")]
    jobs = [
        {"scenario": "particles", "planner": "PRMstar", "objective": "information", "run": r, "seed": args.seed,
         "raw": job_config(Path(args.config), k, args.milestones, "information", args.seed), "k": k}
        for r in range(args.repeats) for k in ks
    ]
    records = run_sweep(bench_job, [{kk: v for kk, v in j.items() if kk != "k"} for j in jobs],
                        SweepOptions(backend="sequential", description="particles"))
    times: dict[int, list[float]] = {k: [] for k in ks}
    for job, rec in zip(jobs, records):
        if not rec.ok:
            raise SystemExit(f"run failed: {rec.error}\n{rec.traceback}")
        v = rec.value
        times[job["k"]].append(v["time"])
        print(f"k = {job['k']:4d}  planning {v['time']:7.3f} s  milestones {v['graph states']}  edges {v['graph motions']}  "
              f"collision checks {v['collision checks']}  motionCost calls {v['motion cost calls']}  "
              f"cost {v['best cost']}  coverage {v['particle coverage']}")
    med = {k: statistics.median(t) for k, t in times.items()}
    print(f"\nplanning time, PRM* {args.milestones} milestones, information objective (median of {args.repeats}): "
          + ", ".join(f"k = {k}: {t:.3f} s" for k, t in med.items()))
    print(f"ratio time(k = {ks[-1]}) / time(k = {ks[0]}) = {med[ks[-1]] / med[ks[0]]:.2f}  (goal <= 1.3)")


if __name__ == "__main__":
    main()
