"""``benchmarks/plan_grid.seed_spread``: how the coverage ratio of ``robots_plans.py`` varies
with the seeds (windows of 4 seeds, seeds won / tied / lost, a paired bootstrap interval),
against hand computation; and the lines ``robots_plans.table`` and ``objects_plans.table`` print
from it."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from plan_grid import seed_spread  # noqa: E402

INFO = {1: 0.5, 2: 0.5, 3: 0.3, 4: 0.1, 5: 0.6, 6: 0.2, 7: 0.4, 8: 0.4, 9: 0.9, 10: 0.7}
PL = {1: 0.4, 2: 0.5, 3: 0.3, 4: 0.2, 5: 0.2, 6: 0.2, 7: 0.2, 8: 0.2, 10: 0.1, 11: 0.5}


def test_ratio_windows_and_counts_by_hand() -> None:
    s = seed_spread(INFO, PL)
    # seeds in both: 1-8 and 10 (9 has no path_length run, 11 no information run)
    assert s["seeds"] == 9
    assert s["ratio"] == pytest.approx((3.0 + 0.7) / 9 / ((1.4 + 0.8 + 0.1) / 9))
    assert [w["seeds"] for w in s["windows"]] == [[1, 4], [5, 8]]      # seed 10 alone: no window
    assert s["windows"][0]["ratio"] == pytest.approx(1.4 / 1.4)
    assert s["windows"][1]["ratio"] == pytest.approx(1.6 / 0.8)
    # more on seeds 1, 5, 7, 8, 10; as many on 2, 3, 6; fewer on 4
    assert (s["more"], s["equal"], s["fewer"]) == (5, 3, 1)


def test_interval_of_a_constant_ratio_is_that_ratio() -> None:
    """information = 1.5 x path_length on every seed: every resample's ratio of means is 1.5."""
    pl = {s: 0.1 + 0.05 * s for s in range(1, 13)}
    s = seed_spread({k: 1.5 * v for k, v in pl.items()}, pl)
    assert s["ratio"] == pytest.approx(1.5)
    assert s["ci95"] == pytest.approx([1.5, 1.5])
    assert [w["ratio"] for w in s["windows"]] == pytest.approx([1.5, 1.5, 1.5])


def test_interval_is_seeded_and_brackets_the_spread() -> None:
    a, b = seed_spread(INFO, PL, seed=3), seed_spread(INFO, PL, seed=3)
    assert a["ci95"] == b["ci95"]
    lo, hi = a["ci95"]
    assert lo < a["ratio"] < hi
    # a ratio of means lies between the smallest and the largest per-seed ratio (0.1/0.2, 0.7/0.1)
    assert 0.5 <= lo and hi <= 7.0
    assert seed_spread(INFO, PL, seed=4)["ci95"] != a["ci95"]


def test_path_length_covering_nothing() -> None:
    s = seed_spread({1: 0.3, 2: 0.1}, {1: 0.0, 2: 0.0})
    assert s["ratio"] == float("inf") and s["ci95"] is None
    assert seed_spread({}, {})["seeds"] == 0


def test_table_prints_the_spread_with_two_windows_or_more() -> None:
    import robots_plans as rp

    def rows(seeds: range) -> list[dict]:
        return [{"robot": "arm", "objective": o, "seed": s, "status": "exact", "closed": True, "grasp_ok": True,
                 "max_penetration": 0.0, "coverage": (0.6 if o == "information" else 0.4)}
                for o in ("information", "path_length") for s in seeds]

    short = rp.table(rp.summary(rows(range(1, 5))))
    assert "by 4 consecutive seeds" not in short and "| arm |" in short
    long = rp.table(rp.summary(rows(range(1, 9))))
    assert ("arm: 8 seeds, ratio 1.50 (95% paired bootstrap over the seeds: 1.50-1.50); by 4 consecutive "
            "seeds 1.50, 1.50; information covers more particles on 8 seeds, as many on 0, fewer on 0.") in long


def test_objects_table_prints_the_spread_per_object() -> None:
    import objects_plans as op

    rows = [{"object": name, "objective": o, "seed": s, "status": "exact", "tip_contacts": 5,
             "coverage": cov if o == "information" else 0.5}
            for name, cov in (("mug", 0.5), ("box", 0.75)) for o in ("information", "path_length") for s in range(1, 10)]
    rows[0]["status"] = "approximate"           # mug, information, seed 1: not counted
    out = op.table(op.summary(rows))
    assert "mug: 8 seeds, ratio 1.00" in out and "information covers more particles on 0 seeds, as many on 8" in out
    assert "box: 9 seeds, ratio 1.50 (95% paired bootstrap over the seeds: 1.50-1.50)" in out
    assert op.table(op.summary([r for r in rows if r["seed"] <= 7])).count("consecutive") == 0  # one window
