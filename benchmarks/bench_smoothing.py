"""Cost-aware smoothing and TOPP-RA timing (issue 15) on the shipped x / y scenarios.

One ``ompl-infograsp plan`` per (config, seed) in its own process (OMPL's RNG is seeded once per
process), the information objective, figures off. Per run, from result.json's ``execution``:
joint path length, particle coverage, duration and RMS jerk of the raw (planner's) path and of
the smoothed one, and from the written ``trajectory.csv``: every sampled joint velocity within
the limits (1e-3 relative slack) and the time column increasing. The issue's goal: joint path
length at least 20% shorter, coverage within 10% of the raw path's.

    python benchmarks/bench_smoothing.py --json benchmarks/smoothing.json
    python benchmarks/bench_smoothing.py --set smoothing.iterations=0   # a variant of the config
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ("configs/x_uncertainty.yaml", "configs/y_uncertainty.yaml")


def _set(raw: dict[str, Any], assignment: str) -> None:
    key, value = assignment.split("=", 1)
    node = raw
    *parents, last = key.split(".")
    for p in parents:
        node = node.setdefault(p, {})
    node[last] = yaml.safe_load(value)


def check_csv(path: Path, v_lim: list[float], arm: list[str]) -> dict[str, Any]:
    """Velocity limits and monotone time from ``trajectory.csv`` itself."""
    with open(path) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    t = data[:, head.index("t")]
    v = data[:, [head.index(f"{n}_vel") for n in arm]]
    ratio = float((np.abs(v) / np.asarray(v_lim)).max()) if len(v) else 0.0
    return {"rows": len(data), "time_increasing": bool(np.all(np.diff(t) > 0)),
            "peak_velocity_ratio_csv": ratio, "velocity_ok": ratio <= 1.0 + 1e-3}


def run_one(config: str, seed: int, tmp: Path, sets: list[str]) -> dict[str, Any]:
    raw = yaml.safe_load((ROOT / config).read_text())
    raw["output"] = {"figure": False, "html": False}
    raw["objective"] = {**raw.get("objective", {}), "name": "information"}
    for s in sets:
        _set(raw, s)
    name = Path(config).stem
    cfg = tmp / f"{name}_{seed}.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp / f"{name}_{seed}"
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--seed", str(seed), "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    row: dict[str, Any] = {"config": name, "seed": seed}
    if proc.returncode != 0:
        return {**row, "status": f"rc {proc.returncode}", "error": proc.stderr.strip().splitlines()[-1:]}
    r = json.loads((out / "result.json").read_text())
    ex = r["execution"]
    b, a = ex["before"], ex["after"]
    row.update({
        "status": r["status"],
        "length_raw": b["joint_path_length"], "length_smoothed": a["joint_path_length"],
        "length_ratio": a["joint_path_length"] / b["joint_path_length"],
        "coverage_raw": b["particle_coverage"], "coverage_smoothed": a["particle_coverage"],
        "duration_raw": b["duration"], "duration_smoothed": a["duration"],
        "rms_jerk_raw": b["rms_jerk"], "rms_jerk_smoothed": a["rms_jerk"],
        "isj_raw": b["integrated_squared_jerk"], "isj_smoothed": a["integrated_squared_jerk"],
        "cost_raw": b["objective_cost"], "cost_smoothed": a["objective_cost"],
        "waypoints_raw": b["waypoints"], "waypoints_smoothed": a["waypoints"],
        "samples_collision_free": ex["trajectory"]["samples_collision_free"],
        "smoothing_seconds": r["timing"].get("smoothing_and_timing"),
        **check_csv(out / "trajectory.csv", ex["trajectory"]["velocity_limits"], r["arm_joint_names"]),
    })
    return row


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out = {}
    for name in sorted({r["config"] for r in rows}):
        rs = [r for r in rows if r["config"] == name and "length_raw" in r]
        m = lambda k: float(np.mean([r[k] for r in rs]))  # noqa: E731
        cov_raw, cov_s = m("coverage_raw"), m("coverage_smoothed")
        out[name] = {
            "runs": len(rs), "length_raw": m("length_raw"), "length_smoothed": m("length_smoothed"),
            "length_ratio": m("length_smoothed") / m("length_raw"),
            "coverage_raw": cov_raw, "coverage_smoothed": cov_s,
            "coverage_ratio": cov_s / cov_raw if cov_raw > 0 else float("nan"),
            "duration_raw": m("duration_raw"), "duration_smoothed": m("duration_smoothed"),
            "rms_jerk_raw": m("rms_jerk_raw"), "rms_jerk_smoothed": m("rms_jerk_smoothed"),
            "isj_raw": m("isj_raw"), "isj_smoothed": m("isj_smoothed"),
            "cost_never_rose": all(r["cost_smoothed"] <= r["cost_raw"] for r in rs),
            "velocity_ok": all(r["velocity_ok"] and r["time_increasing"] for r in rs),
            "samples_collision_free": all(r["samples_collision_free"] for r in rs),
            "goal_length": m("length_smoothed") / m("length_raw") <= 0.8,
            "goal_coverage": cov_raw == 0 or abs(cov_s / cov_raw - 1.0) <= 0.1,
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], help="config override KEY=YAML, e.g. smoothing.iterations=0")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    jobs = [(c, s) for c in CONFIGS for s in range(1, a.seeds + 1)]
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(a.workers) as pool:
        rows = list(pool.map(lambda j: run_one(j[0], j[1], Path(tmp), a.set), jobs))
    for r in rows:
        print(json.dumps(r), file=sys.stderr)
    s = summary(rows)
    print(f"{'config':15s} {'seed':>4s} {'len raw':>8s} {'len sm':>7s} {'ratio':>6s} {'cov raw':>8s} {'cov sm':>7s} "
          f"{'dur raw':>8s} {'dur sm':>7s} {'rmsj raw':>9s} {'rmsj sm':>8s} {'isj raw':>8s} {'isj sm':>7s} {'v ok':>5s}")
    for r in rows:
        if "length_raw" not in r:
            print(f"{r['config']:15s} {r['seed']:4d} {r['status']}")
            continue
        print(f"{r['config']:15s} {r['seed']:4d} {r['length_raw']:8.2f} {r['length_smoothed']:7.2f} {r['length_ratio']:6.2f} "
              f"{r['coverage_raw']:8.3f} {r['coverage_smoothed']:7.3f} {r['duration_raw']:8.2f} {r['duration_smoothed']:7.2f} "
              f"{r['rms_jerk_raw']:9.1f} {r['rms_jerk_smoothed']:8.1f} {r['isj_raw']:8.0f} {r['isj_smoothed']:7.0f} "
              f"{str(r['velocity_ok']):>5s}")
    for name, v in s.items():
        print(f"{name}: length {v['length_raw']:.2f} -> {v['length_smoothed']:.2f} rad (x{v['length_ratio']:.2f}), "
              f"coverage {v['coverage_raw']:.3f} -> {v['coverage_smoothed']:.3f} (x{v['coverage_ratio']:.2f}), "
              f"duration {v['duration_raw']:.2f} -> {v['duration_smoothed']:.2f} s, RMS jerk {v['rms_jerk_raw']:.1f} -> "
              f"{v['rms_jerk_smoothed']:.1f} rad/s^3, integrated squared jerk {v['isj_raw']:.0f} -> {v['isj_smoothed']:.0f} "
              f"rad^2/s^5; goal length {'met' if v['goal_length'] else 'MISSED'}, "
              f"coverage {'met' if v['goal_coverage'] else 'MISSED'}; velocity limits "
              f"{'hold' if v['velocity_ok'] else 'VIOLATED'}; cost never rose: {v['cost_never_rose']}")
    if a.json:
        a.json.write_text(json.dumps({"command": " ".join(["python", "benchmarks/bench_smoothing.py", *sys.argv[1:]]),
                                      "overrides": a.set, "summary": s, "runs": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
