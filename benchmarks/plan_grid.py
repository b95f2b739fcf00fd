"""Shared by ``objects_plans.py`` and ``robots_plans.py``: one ``ompl-infograsp plan`` per
(name, objective, seed) in its own process (OMPL's RNG is seeded once per process), one after
another, the coverage ratio of a summary row, and how that ratio varies with the seeds."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OBJECTIVES = ("information", "path_length")


def plan(config: Path, objective: str, seed: int, out: Path,
         planner: str | None = None) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """Run ``plan`` on ``config`` (``planner``: ``plan --planner``, else the config's):
    (result.json or None, a row with status (and error) filled)."""
    cmd = [sys.executable, "-m", "ompl_infograsp", "plan", str(config), "--objective", objective,
           "--seed", str(seed), "--out", str(out)] + ([] if planner is None else ["--planner", planner])
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        return None, {"status": f"rc {proc.returncode}",
                      "error": proc.stderr.strip().splitlines()[-1:] if proc.stderr else []}
    r = json.loads((out / "result.json").read_text())
    return r, {"status": r["status"]}


def run_grid(names: tuple[str, ...], seeds: tuple[int, ...],
             run_one: Callable[[str, str, int, Path], dict[str, Any]]) -> list[dict[str, Any]]:
    """``run_one(name, objective, seed, out)`` for every combination, rows echoed to stderr."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            for objective in OBJECTIVES:
                for seed in seeds:
                    rows.append(run_one(name, objective, seed, Path(tmp) / f"{name}_{objective}_{seed}"))
                    print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def coverage_ratio(s: dict[str, Any]) -> float:
    """information's mean coverage over path_length's (inf when path_length covers nothing)."""
    pl = s["path_length"]["coverage"]
    return s["information"]["coverage"] / pl if pl > 0 else float("inf")


def seed_spread(information: dict[int, float], path_length: dict[int, float], window: int = 4,
                resamples: int = 10_000, seed: int = 0) -> dict[str, Any]:
    """How much the coverage ratio (information's mean over path_length's) rests on the seeds.

    ``information`` / ``path_length``: coverage per seed; only the seeds in both count. Returns the
    ratio over all of them, the ratio of each run of ``window`` consecutive seeds (in seed order;
    a shorter last run is left out), how many seeds information covers more / as many / fewer
    particles on, and a 95% paired bootstrap interval of the ratio (``resamples`` draws of the
    seeds with replacement, a numpy Generator seeded with ``seed``; a draw whose path_length mean
    is 0 is left out).
    """
    import numpy as np

    seeds = sorted(set(information) & set(path_length))
    a = np.array([information[s] for s in seeds], dtype=float)
    b = np.array([path_length[s] for s in seeds], dtype=float)

    def ratio(x: np.ndarray, y: np.ndarray) -> float:
        return float(x.mean() / y.mean()) if y.mean() > 0 else float("inf")

    windows = [{"seeds": [seeds[i], seeds[i + window - 1]], "ratio": ratio(a[i:i + window], b[i:i + window])}
               for i in range(0, len(seeds) - window + 1, window)]
    ci: list[float] | None = None
    if len(seeds) >= 2:
        idx = np.random.default_rng(seed).integers(0, len(seeds), size=(resamples, len(seeds)))
        den = b[idx].mean(axis=1)
        keep = den > 0
        if keep.any():
            draws = a[idx].mean(axis=1)[keep] / den[keep]
            ci = [float(v) for v in np.percentile(draws, [2.5, 97.5])]
    return {"seeds": len(seeds), "ratio": ratio(a, b) if seeds else float("nan"), "windows": windows,
            "more": int((a > b).sum()), "equal": int((a == b).sum()), "fewer": int((a < b).sum()),
            "ci95": ci}


def spread_of(rows: list[dict[str, Any]], key: str, name: str) -> dict[str, Any]:
    """:func:`seed_spread` of the exact runs whose ``key`` (``robot``, ``object``) is ``name``."""
    per = {o: {r["seed"]: r["coverage"] for r in rows
               if r[key] == name and r["objective"] == o and r["status"] == "exact"} for o in OBJECTIVES}
    return seed_spread(per["information"], per["path_length"])


def spread_lines(summ: list[dict[str, Any]], key: str) -> list[str]:
    """A line per summary row with two windows of seeds or more (8 seeds): how its ratio varies."""
    out = []
    for s in summ:
        sp = s["spread"]
        if len(sp["windows"]) < 2:
            continue
        ci = "" if sp["ci95"] is None else f" (95% paired bootstrap over the seeds: {sp['ci95'][0]:.2f}-{sp['ci95'][1]:.2f})"
        windows = ", ".join(f"{w['ratio']:.2f}" for w in sp["windows"])
        out.append(f"\n{s[key]}: {sp['seeds']} seeds, ratio {sp['ratio']:.2f}{ci}; by 4 consecutive seeds {windows}; "
                   f"information covers more particles on {sp['more']} seeds, as many on {sp['equal']}, "
                   f"fewer on {sp['fewer']}.")
    return out
