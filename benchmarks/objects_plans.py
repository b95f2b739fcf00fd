#!/usr/bin/env python3
"""Plan every shipped object with ``information`` and ``path_length`` on 4 seeds (README "Objects").

    python benchmarks/objects_plans.py [--seeds 1 2 3 4] [--objects bottle mug box bracket]
                                       [--json benchmarks/objects_plans.json]

Each run is ``ompl-infograsp plan configs/<object>.yaml --objective O --seed S`` in a fresh
process (OMPL's RNG seed is process-global). Reported per run: status, the grasp's fingertip
contacts on the true pose (= p^1 here: ``plan`` closes the fingers on the most likely pose), and
the particle coverage (fraction of particles some sensor comes within d_max of along the path).
Prints a Markdown table: per object and objective, exact runs / seeds, min tip contacts, mean
coverage, and the information / path_length coverage ratio; with 8 seeds or more, per object, how
the ratio varies with them (``plan_grid.seed_spread``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_grid import OBJECTIVES, ROOT, coverage_ratio, plan, run_grid, spread_lines, spread_of  # noqa: E402

OBJECTS = ("bottle", "mug", "box", "bracket")


def run_one(obj: str, objective: str, seed: int, out: Path) -> dict:
    """One ``plan`` in a subprocess; the summary of its result.json."""
    r, row = plan(ROOT / "configs" / f"{obj}.yaml", objective, seed, out)
    row = {"object": obj, "objective": objective, "seed": seed, **row}
    if r is None:
        return row
    closure = (r.get("grasp") or {}).get("closure") or {}
    row.update(tip_contacts=int(sum(closure.get("contact", []))), max_penetration=closure.get("max_penetration"),
               coverage=r["metrics"]["particle_coverage"], planning_time=(r.get("planner") or {}).get("planning_time"))
    return row


def run_all(objects: tuple[str, ...] = OBJECTS, seeds: tuple[int, ...] = (1, 2, 3, 4)) -> list[dict]:
    return run_grid(objects, seeds, run_one)


def summary(rows: list[dict]) -> list[dict]:
    out = []
    for obj in dict.fromkeys(r["object"] for r in rows):
        s = {"object": obj}
        for objective in OBJECTIVES:
            rs = [r for r in rows if r["object"] == obj and r["objective"] == objective]
            ok = [r for r in rs if r["status"] == "exact"]
            s[objective] = {"exact": len(ok), "runs": len(rs),
                            "min_contacts": min((r["tip_contacts"] for r in ok), default=0),
                            "coverage": sum(r["coverage"] for r in ok) / len(ok) if ok else float("nan")}
        s["ratio"] = coverage_ratio(s)
        s["spread"] = spread_of(rows, "object", obj)
        out.append(s)
    return out


def table(summ: list[dict]) -> str:
    lines = ["| object | information exact | path_length exact | min tip contacts (inf / pl) | "
             "coverage information | coverage path_length | ratio |",
             "|---|---|---|---|---|---|---|"]
    for s in summ:
        i, p = s["information"], s["path_length"]
        lines.append(f"| {s['object']} | {i['exact']}/{i['runs']} | {p['exact']}/{p['runs']} | "
                     f"{i['min_contacts']} / {p['min_contacts']} | {i['coverage']:.3f} | "
                     f"{p['coverage']:.3f} | {s['ratio']:.2f} |")
    return "\n".join(lines + spread_lines(summ, "object"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS))
    ap.add_argument("--json", help="also write the rows and the summary here")
    a = ap.parse_args()
    rows = run_all(tuple(a.objects), tuple(a.seeds))
    summ = summary(rows)
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "summary": summ}, indent=1) + "\n")
    print(table(summ))


if __name__ == "__main__":
    main()
