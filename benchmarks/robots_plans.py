#!/usr/bin/env python3
"""Plan every shipped robot with ``information`` and ``path_length`` on 4 seeds (README "Robots").

    python benchmarks/robots_plans.py [--seeds 1 2 3 4] [--robots ur5_fivefinger ur5_allegro panda]
                                      [--planner PRMstar] [--json benchmarks/robots_plans.json]

Each run is ``ompl-infograsp plan <config> --objective O --seed S`` in a fresh process (OMPL's
RNG seed is process-global), one after the other. The configs: ``configs/x_uncertainty.yaml``
(ur5_fivefinger), ``configs/ur5_allegro_x_uncertainty.yaml``, ``configs/panda_x_uncertainty.yaml``
(x uncertainty, k = 32, PRM with 2,000 milestones; ``--planner`` runs another, as ``plan --planner``). Reported per run: status, whether every
finger / jaw closed onto the object on the true pose (= p^1: ``plan`` closes on the most likely
pose), the largest penetration, and the particle coverage (fraction of particles some sensor
comes within d_max of along the path), and the robot's grasp criterion on the closed posture
(``judge_robot_grasp``: thumb + two fingers opposed, or the two-jaw test). Prints a Markdown table: per robot and objective, exact
runs / seeds, runs with every finger / jaw touching, runs passing the criterion, mean coverage, and the information / path_length coverage ratio.
With 8 seeds or more it adds, per robot, how the ratio varies with them (``plan_grid.seed_spread``:
the ratio of each 4 consecutive seeds, a paired bootstrap interval, seeds won / tied / lost).
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import lru_cache
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_grid import OBJECTIVES, ROOT, coverage_ratio, plan, run_grid, spread_lines, spread_of  # noqa: E402

import numpy as np

CONFIGS = {"ur5_fivefinger": "x_uncertainty.yaml",
           "ur5_allegro": "ur5_allegro_x_uncertainty.yaml",
           "panda": "panda_x_uncertainty.yaml"}


@lru_cache(maxsize=None)
def _judge_setup(robot: str):
    from ompl_infograsp.model.robot import load_robot
    from ompl_infograsp.run.config import load_config

    cfg = load_config(ROOT / "configs" / CONFIGS[robot])
    return load_robot(cfg.robot.description), cfg.scene.build(), cfg.grasp_quality


def judge(robot: str, q: list[float]) -> dict:
    """The robot's grasp criterion (``judge_robot_grasp``: thumb + fingers, or two jaws) on the
    closed posture ``q`` against the configured (= most likely) object pose."""
    from ompl_infograsp.grasp.quality import judge_robot_grasp

    model, scene, quality = _judge_setup(robot)
    v = judge_robot_grasp(model, model.sensor_positions(np.asarray(q)), scene.object_pose.rotation,
                          scene.object_pose.translation, scene.object_shape, quality)
    return {"grasp_ok": bool(v.success), "grasp_reason": v.reason}


def run_one(robot: str, objective: str, seed: int, out: Path, planner: str | None = None) -> dict:
    """One ``plan`` in a subprocess; the summary of its result.json."""
    r, status = plan(ROOT / "configs" / CONFIGS[robot], objective, seed, out, planner)
    row: dict = {"robot": robot, "objective": objective, "seed": seed, **status}
    if r is None:
        return row
    closure = (r.get("grasp") or {}).get("closure") or {}
    contact = closure.get("contact", [])
    row.update(contacts=int(sum(contact)), fingers=len(contact),
               closed=bool(contact) and all(contact),
               max_penetration=closure.get("max_penetration"),
               coverage=r["metrics"]["particle_coverage"],
               joint_path_length=r["metrics"]["joint_path_length"],
               planner=(r.get("planner") or {}).get("type"),
               planning_time=(r.get("timing") or {}).get("planning"))
    if closure.get("q"):
        row.update(judge(robot, closure["q"]))
    return row


def run_all(robots: tuple[str, ...] = tuple(CONFIGS), seeds: tuple[int, ...] = (1, 2, 3, 4),
            planner: str | None = None) -> list[dict]:
    return run_grid(robots, seeds, lambda *a: run_one(*a, planner=planner))


def summary(rows: list[dict]) -> list[dict]:
    out = []
    for robot in dict.fromkeys(r["robot"] for r in rows):
        s: dict = {"robot": robot}
        for objective in OBJECTIVES:
            rs = [r for r in rows if r["robot"] == robot and r["objective"] == objective]
            ok = [r for r in rs if r["status"] == "exact"]
            s[objective] = {"exact": len(ok), "runs": len(rs),
                            "closed": sum(1 for r in ok if r["closed"]),
                            "grasp_ok": sum(1 for r in ok if r.get("grasp_ok")),
                            "max_penetration": max((r["max_penetration"] or 0.0 for r in ok), default=0.0),
                            "coverage": sum(r["coverage"] for r in ok) / len(ok) if ok else float("nan"),
                            "coverage_per_seed": [round(r["coverage"], 3) for r in ok]}
        s["ratio"] = coverage_ratio(s)
        s["spread"] = spread_of(rows, "robot", robot)
        out.append(s)
    return out


def table(summ: list[dict]) -> str:
    lines = ["| robot | information exact / all closed / criterion | path_length exact / all closed / criterion | "
             "coverage information (per seed) | coverage path_length (per seed) | ratio |",
             "|---|---|---|---|---|---|"]
    for s in summ:
        i, p = s["information"], s["path_length"]
        lines.append(f"| {s['robot']} | {i['exact']}/{i['runs']} / {i['closed']} / {i['grasp_ok']} | "
                     f"{p['exact']}/{p['runs']} / {p['closed']} / {p['grasp_ok']} | "
                     f"{i['coverage']:.3f} ({', '.join(f'{c:.2f}' for c in i['coverage_per_seed'])}) | "
                     f"{p['coverage']:.3f} ({', '.join(f'{c:.2f}' for c in p['coverage_per_seed'])}) | "
                     f"{s['ratio']:.2f} |")
    return "\n".join(lines + spread_lines(summ, "robot"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--robots", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--planner", help="plan with this planner.type instead of the configs' (plan --planner)")
    ap.add_argument("--json", help="also write the rows and the summary here")
    a = ap.parse_args()
    rows = run_all(tuple(a.robots), tuple(a.seeds), a.planner)
    summ = summary(rows)
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "summary": summ}, indent=1) + "\n")
    print(table(summ))


if __name__ == "__main__":
    main()
