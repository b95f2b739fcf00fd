"""Overhead of the information objective: planning time with it / with path_length (goal <= 1.25
on the shipped belief-sampled roadmap, <= 1.15 on the uniform one, ``--sampler uniform``).

Same planner (PRM*), same seed, same number of milestones (so the same roadmap and the same
collision checks), k particles (default 64). Every run is its own fresh process (OMPL's RNG is
seeded once per process), run one at a time so the two objectives are measured side by side on an
otherwise idle machine. Prints the figure; asserts nothing.

Run: ``.venv/bin/python benchmarks/bench_overhead.py [--k 64] [--milestones 300] [--repeats 2]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ompl_infograsp.experiments.bench import bench_job  # noqa: E402
from ompl_infograsp.run.config import apply_overrides, load_raw  # noqa: E402
from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep  # noqa: E402


def job_config(config: Path, k: int, milestones: int, objective: str, seed: int,
               sampler: str | None = None) -> dict[str, Any]:
    """The scenario config with k particles, PRM*, ``milestones`` milestones and ``objective``
    (and ``sampler.type`` if given)."""
    raw = apply_overrides(load_raw(config), seed=seed, planner="PRMstar", objective=objective, time=600.0)
    if sampler is not None:
        raw["sampler"] = {**(raw.get("sampler") or {}), "type": sampler}
    raw["belief"] = {**(raw.get("belief") or {}), "k": int(k)}
    raw["planner"] = {**raw["planner"], "max_milestones": int(milestones)}
    raw["output"] = {**(raw.get("output") or {}), "figure": False, "html": False}
    return raw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    ap.add_argument("--k", type=int, default=64)
    ap.add_argument("--milestones", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2, help="runs per objective (alternating)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sampler", choices=("uniform", "belief", "goal"), default=None,
                    help="override the config's sampler.type (default: as configured)")
    args = ap.parse_args()
    objectives = ("information", "path_length")
    jobs = [
        {"scenario": "overhead", "planner": "PRMstar", "objective": o, "run": r, "seed": args.seed,
         "raw": job_config(Path(args.config), args.k, args.milestones, o, args.seed, args.sampler)}
        for r in range(args.repeats) for o in objectives
    ]
    records = run_sweep(bench_job, jobs, SweepOptions(backend="sequential", description="overhead"))
    times: dict[str, list[float]] = {o: [] for o in objectives}
    totals: dict[str, list[float]] = {o: [] for o in objectives}
    for rec in records:
        if not rec.ok:
            raise SystemExit(f"run failed: {rec.error}\n{rec.traceback}")
        v, o = rec.value, rec.args["objective"]
        times[o].append(v["time"])
        totals[o].append(v["total time"])
        print(f"{o:12s} planning {v['time']:7.3f} s  milestones {v['graph states']}  edges {v['graph motions']}  "
              f"collision checks {v['collision checks']}  motionCost calls {v['motion cost calls']}  status {v['status']}  "
              f"whole run {v['total time']:.3f} s")
    t_info, t_len = statistics.median(times["information"]), statistics.median(times["path_length"])
    print(f"\nplanning time, PRM* {args.milestones} milestones, k = {args.k}, seed {args.seed} "
          f"(median of {args.repeats}): information {t_info:.3f} s, path_length {t_len:.3f} s")
    ratios = sorted(a / b for a, b in zip(times["information"], times["path_length"]))
    print(f"overhead ratio information / path_length = {t_info / t_len:.2f}  (pairs {ratios[0]:.2f}-{ratios[-1]:.2f}; "
          "goal <= 1.25 shipped belief roadmap, <= 1.15 uniform)")
    w_info, w_len = statistics.median(totals["information"]), statistics.median(totals["path_length"])
    print(f"whole run (setup, IK, planning, evaluation) information / path_length = {w_info / w_len:.2f}")


if __name__ == "__main__":
    main()
