"""Statistics, tables and plots of paired closed-loop trials (``summary.json``, ``trials.csv``,
``summary.md``, ``summary.png``).

Success rates carry 95 % Wilson score intervals; the paired comparison of the information
objective with each other objective is an exact two-sided sign test (McNemar's exact test) on
the discordant pairs, both from ``scipy.stats``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..storage import jsonlog
from ..storage.folders import atomic_file

__all__ = ["wilson_interval", "sign_test", "read_trials", "summarise", "markdown", "write_summary"]


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (``(0, 1)`` for ``n = 0``)."""
    if n == 0:
        return (0.0, 1.0)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (max(0.0, float(ci.low)), min(1.0, float(ci.high)))


def sign_test(a_only: int, b_only: int) -> float:
    """Two-sided exact sign test p-value of ``a_only`` vs ``b_only`` discordant pairs (1 if none)."""
    n = int(a_only) + int(b_only)
    return 1.0 if n == 0 else float(stats.binomtest(int(a_only), n, 0.5).pvalue)


def read_trials(path: str | Path) -> dict[int, dict[str, Any]]:
    """Trials in a ``trials.jsonl``, by index (a later record of an index replaces an earlier one).
    A torn last line must have been cut off first (:func:`.jsonlog.repair`)."""
    return {int(rec["trial"]): rec for rec in jsonlog.read(path, "--out")}


def _rate(k: int, n: int) -> float:
    return k / n if n else float("nan")


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def _agreement(checks: list[dict[str, Any]]) -> dict[str, Any] | None:
    """2x2 counts of the kinematic grasp criterion against the physics lift test on the same
    closings (``closing_checks`` of a physics trial: ``{"kinematic": bool, "physics": bool}``);
    None for kinematic trials."""
    if not checks:
        return None
    both = sum(c["kinematic"] and c["physics"] for c in checks)
    kin = sum(c["kinematic"] and not c["physics"] for c in checks)
    phys = sum(c["physics"] and not c["kinematic"] for c in checks)
    none = len(checks) - both - kin - phys
    # physics successes with an arm link on the object at the end (wedged, not grasped; records
    # written before 2026-12-18 do not say and count as not)
    wedged = sum(c["physics"] and bool(c.get("arm_holds")) for c in checks)
    return {"n": len(checks), "both": both, "kinematic_only": kin, "physics_only": phys, "neither": none,
            "agreement": (both + none) / len(checks), "physics_with_arm": wedged}


def summarise(trials: list[dict[str, Any]], objectives: tuple[str, ...], max_replans: int,
              requested: int | None = None, failed: int = 0) -> dict[str, Any]:
    """Per-objective statistics of paired trials; ``requested`` trials were asked for, ``failed``
    of them raised (or their process died) and are not among ``trials``."""
    out: dict[str, Any] = {"trials": len(trials), "requested": len(trials) if requested is None else requested,
                           "completed": len(trials), "failed": failed, "max_replans": max_replans,
                           "objectives": {}}
    for name in objectives:
        rs = [t["results"][name] for t in trials if name in t["results"]]
        n = len(rs)
        k1 = sum(r["success_first_closing"] for r in rs)
        kr = sum(r["success"] for r in rs)
        depth = max((len(r["pose_errors"]) for r in rs), default=0)
        err_after = []
        for j in range(depth):
            vals = [r["pose_errors"][j] for r in rs if len(r["pose_errors"]) > j]
            err_after.append({"n": len(vals), "mean": float(np.mean(vals)), "median": float(np.median(vals))})
        ratio_after = []   # each trial's own error after update j / its prior error
        for j in range(depth):
            vals = [r["pose_errors"][j] / r["pose_error_initial"] for r in rs
                    if len(r["pose_errors"]) > j and r["pose_error_initial"] > 0.0]
            ratio_after.append({"n": len(vals), "median": float(np.median(vals)) if vals else float("nan"),
                                "mean": _mean(vals)})
        won = [r for r in rs if r["success"]]
        kinds: dict[str, int] = {}
        for r in rs:
            for o in r.get("observations", []):
                kinds[o] = kinds.get(o, 0) + 1
        checks = [c for r in rs for c in r.get("closing_checks", [])]
        out["objectives"][name] = {
            "n": n,
            "success_first_closing": _rate(k1, n),
            "success_first_closing_wilson95": wilson_interval(k1, n),
            "success_within_replans": _rate(kr, n),
            "success_within_replans_wilson95": wilson_interval(kr, n),
            "mean_replans": _mean([r["replans"] for r in rs]),
            "mean_contacts": _mean([r["contacts"] for r in rs]),
            "first_plan_contact_rate": _mean([r["contacts"] > 0 for r in rs]),
            "pose_error_initial_mean": _mean([r["pose_error_initial"] for r in rs]),
            "pose_error_after_update": err_after,
            "pose_error_ratio_after_update": ratio_after,
            "mean_replans_until_success": _mean([r["replans"] for r in won]),
            "mean_contacts_until_success": _mean([r["contacts"] for r in won]),
            "observations": kinds,
            "closing_agreement": _agreement(checks),
            "plan_time_first_mean": _mean([r["plan_time_first"] for r in rs]),
            "plan_time_total_mean": _mean([r["plan_time_total"] for r in rs]),
            "outcomes": {o: sum(r["outcome"] == o for r in rs) for o in sorted({r["outcome"] for r in rs})},
        }
    if trials:
        out["roadmap_build_time_mean"] = float(np.mean([t["roadmap_build_time"] for t in trials]))
        out["milestones_mean"] = float(np.mean([t["milestones"] for t in trials]))
    if "information" in objectives:  # paired: information vs each other objective
        pairs = {}
        for other in objectives:
            if other == "information":
                continue
            both = [t for t in trials if "information" in t["results"] and other in t["results"]]
            entry: dict[str, Any] = {"n": len(both)}
            for key, label in (("success", ""), ("success_first_closing", "first_closing_")):
                a = sum(t["results"]["information"][key] and not t["results"][other][key] for t in both)
                b = sum(t["results"][other][key] and not t["results"]["information"][key] for t in both)
                entry.update({f"{label}information_only": a, f"{label}{other}_only": b,
                              f"{label}sign_test_p": sign_test(a, b)})
            pairs[other] = entry
        out["paired_discordant"] = pairs
    return out


def markdown(summary: dict[str, Any], objectives: tuple[str, ...]) -> str:
    """``summary.md``: the table of :func:`summarise` and the paired comparisons."""
    r = summary["max_replans"]
    lines = [
        f"Paired trials: {summary['requested']} requested, {summary['completed']} completed, "
        f"{summary['failed']} failed; re-plan limit R = {r}.",
        "",
        f"| objective | n | success at 1st closing [95% Wilson] | success within R={r} [95% Wilson] "
        "| mean re-plans | mean contacts | p1 error 0 / after 1st / 2nd update [mm] | plan time first / total [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in objectives:
        s = summary["objectives"][name]
        w1, wr = s["success_first_closing_wilson95"], s["success_within_replans_wilson95"]
        errs = [f"{s['pose_error_initial_mean'] * 1e3:.1f}"] + \
               [f"{e['mean'] * 1e3:.1f} (n={e['n']})" for e in s["pose_error_after_update"][:2]]
        lines.append(
            f"| {name} | {s['n']} | {s['success_first_closing']:.2f} [{w1[0]:.2f}, {w1[1]:.2f}] "
            f"| {s['success_within_replans']:.2f} [{wr[0]:.2f}, {wr[1]:.2f}] | {s['mean_replans']:.2f} "
            f"| {s['mean_contacts']:.2f} | {' / '.join(errs)} "
            f"| {s['plan_time_first_mean']:.3f} / {s['plan_time_total_mean']:.3f} |"
        )
    lines += ["", "Belief error per update, each trial's own error over its prior error (median, n trials), "
              "and the trials that succeeded:", "",
              "| objective | after 1st | after 2nd | after 3rd | re-plans / contacts until success | observations |",
              "|---|---|---|---|---|---|"]
    for name in objectives:
        s = summary["objectives"][name]
        ratios = [f"{e['median']:.2f} (n={e['n']})" for e in s["pose_error_ratio_after_update"][:3]]
        ratios += ["-"] * (3 - len(ratios))
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(s["observations"].items())) or "-"
        lines.append(f"| {name} | {' | '.join(ratios)} | {s['mean_replans_until_success']:.2f} / "
                     f"{s['mean_contacts_until_success']:.2f} | {kinds} |")
    agreements = {n: summary["objectives"][n]["closing_agreement"] for n in objectives}
    if any(a is not None for a in agreements.values()):
        lines += ["", "Kinematic grasp criterion vs the physics lift test on the same closings:", "",
                  "| objective | closings | both succeed | kinematic only | physics only | neither | agreement "
                  "| physics successes with an arm link on the object |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, a in agreements.items():
            if a is not None:
                lines.append(f"| {name} | {a['n']} | {a['both']} | {a['kinematic_only']} | {a['physics_only']} "
                             f"| {a['neither']} | {a['agreement']:.2f} | {a.get('physics_with_arm', 0)} |")
    if "paired_discordant" in summary:
        lines += ["", "Paired comparisons, information vs each other objective (discordant pairs, exact two-sided sign test):",
                  "", "| vs | success at 1st closing | success within R |", "|---|---|---|"]
        for other, p in summary["paired_discordant"].items():
            lines.append(f"| {other} | {p['first_closing_information_only']} information only / "
                         f"{p[f'first_closing_{other}_only']} {other} only, p = {p['first_closing_sign_test_p']:.3g} "
                         f"| {p['information_only']} / {p[f'{other}_only']}, p = {p['sign_test_p']:.3g} |")
    return "\n".join(lines) + "\n"


def _plot(summary: dict[str, Any], objectives: tuple[str, ...], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(objectives))
    for off, key, label in ((-0.2, "success_first_closing", "1st closing"),
                            (0.2, "success_within_replans", f"within R={summary['max_replans']}")):
        vals = [summary["objectives"][o][key] for o in objectives]
        ci = [summary["objectives"][o][key + "_wilson95"] for o in objectives]
        err = np.clip(np.array([[v - c[0] for v, c in zip(vals, ci)], [c[1] - v for v, c in zip(vals, ci)]]), 0.0, None)
        a1.bar(x + off, vals, 0.4, yerr=err, capsize=4, label=label)
    a1.set_xticks(x, objectives)
    a1.set_ylim(0, 1)
    a1.set_ylabel("grasp success rate (95% Wilson)")
    a1.legend()
    a1.set_title(f"{summary['trials']} paired trials")
    for o in objectives:
        s = summary["objectives"][o]
        ys = [s["pose_error_initial_mean"]] + [e["mean"] for e in s["pose_error_after_update"]]
        a2.plot(range(len(ys)), np.array(ys) * 1e3, marker="o", label=o)
    a2.set_xlabel("belief updates (contacts / failed closings)")
    a2.set_ylabel("mean error of p^1 [mm]")
    a2.legend()
    fig.tight_layout()
    with atomic_file(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


CSV_COLUMNS = ("trial", "seed", "objective", "outcome", "success", "success_first_closing", "closings",
               "replans", "contacts", "pose_error_initial", "pose_error_final", "plan_time_first",
               "plan_time_total", "initial_offset")


def write_summary(trials: list[dict[str, Any]], objectives: tuple[str, ...], max_replans: int, out: Path,
                  requested: int | None = None, failed: int = 0) -> dict[str, Any]:
    """summary.json, trials.csv, summary.md and summary.png in ``out`` (each written atomically)."""
    summary = summarise(trials, objectives, max_replans, requested, failed)
    with atomic_file(out / "summary.json") as f:
        json.dump(summary, f, indent=2)
    with atomic_file(out / "trials.csv") as f:
        wr = csv.writer(f)
        wr.writerow(CSV_COLUMNS)
        for t in trials:
            for name in objectives:
                r = t["results"].get(name)
                if r is None:
                    continue
                final = r["pose_errors"][-1] if r["pose_errors"] else r["pose_error_initial"]
                wr.writerow([t["trial"], t["seed"], name, r["outcome"], r["success"], r["success_first_closing"],
                             r["closings"], r["replans"], r["contacts"], f"{r['pose_error_initial']:.5f}",
                             f"{final:.5f}", f"{r['plan_time_first']:.4f}", f"{r['plan_time_total']:.4f}",
                             f"{t['initial_offset']:.5f}"])
    with atomic_file(out / "summary.md") as f:
        f.write(markdown(summary, objectives))
    _plot(summary, objectives, out / "summary.png")
    return summary
