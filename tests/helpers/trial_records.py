"""Shared by the trial tests: a trial record without its wall-clock fields."""

from __future__ import annotations

import json


def strip_times(rec: dict) -> dict:
    """``rec`` (a ``run_trial`` record) without the fields that measure wall time."""
    out = json.loads(json.dumps(rec))
    for k in ("seconds", "roadmap_build_time", "roadmap_cache_time"):
        out.pop(k)
    for r in out["results"].values():
        r.pop("plan_time_first")
        r.pop("plan_time_total")
    return out
