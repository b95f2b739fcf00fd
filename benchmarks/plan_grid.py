"""Shared by ``objects_plans.py`` and ``robots_plans.py``: one ``ompl-infograsp plan`` per
(name, objective, seed) in its own process (OMPL's RNG is seeded once per process), one after
another, and the coverage ratio of a summary row."""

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


def plan(config: Path, objective: str, seed: int, out: Path) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """Run ``plan`` on ``config``: (result.json or None, a row with status (and error) filled)."""
    cmd = [sys.executable, "-m", "ompl_infograsp", "plan", str(config), "--objective", objective,
           "--seed", str(seed), "--out", str(out)]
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
