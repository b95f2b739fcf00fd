"""Run one planning query in this (fresh) process and print its result as JSON (used by tests).

    python tests/solve_once.py CONFIG [--planner P] [--objective O] [--time T] [--milestones N] [--seed S]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--planner")
    ap.add_argument("--objective")
    ap.add_argument("--time", type=float)
    ap.add_argument("--milestones", type=int, default=None)
    ap.add_argument("--no-milestones", action="store_true", help="stop by time only")
    ap.add_argument("--seed", type=int)
    a = ap.parse_args()

    from ompl_infograsp.run import pipeline
    from ompl_infograsp.run.config import apply_overrides, load_yaml, parse_config
    from ompl_infograsp.seeding import quiet_ompl, seed_ompl

    raw = apply_overrides(load_yaml(a.config), seed=a.seed, planner=a.planner, objective=a.objective, time=a.time)
    if a.milestones is not None or a.no_milestones:
        raw["planner"] = {**raw.get("planner", {}), "max_milestones": a.milestones}
    cfg = parse_config(raw)
    quiet_ompl()
    seed_ompl(cfg.seed)
    setup = pipeline.build_setup(cfg)
    out = pipeline.run(cfg, setup)
    path = out.plan.path
    # re-check the whole path at a fine joint resolution (0.005 rad)
    fine_ok = True
    for a_, b_ in zip(path[:-1], path[1:]):
        n = max(2, int(np.ceil(np.max(np.abs(b_ - a_)) / 0.005)) + 1)
        for t in np.linspace(0.0, 1.0, n):
            if not setup.checker.is_valid_arm(a_ + t * (b_ - a_)):
                fine_ok = False
                break
    print(
        json.dumps(
            {
                "status": out.plan.status,
                "path": path.tolist(),
                "cost": out.plan.cost if np.isfinite(out.plan.cost) else None,
                "milestones": out.plan.milestones,
                "root": out.q_root.tolist(),
                "goal": out.q_goal.tolist(),
                "fine_valid": fine_ok,
                "coverage": out.evaluation.coverage if out.evaluation else None,
                "edge_cost_sum": float(out.evaluation.edge_costs.sum()) if out.evaluation else None,
            }
        )
    )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
