"""The uncertainty sweep of issue 15: paired closed-loop trials on the x scenario at several belief
spreads along the major axis.

For each level the shipped ``configs/x_uncertainty.yaml`` is written out with ``belief.std =
(level, 0.0025, 0)`` (minor axis 0.25 cm, as shipped), and ``ompl-infograsp trials`` runs on it
(the same code path as the command line: paired, seeded, resumable; one folder per level). Then
one table (``sweep.md``), one JSON (``sweep.json``) and one figure (``sweep.png``) gather:
success at the first closing and within R (95 % Wilson), re-plans and contacts until success,
and the belief error after each update over each trial's own prior error (median).

    .venv/bin/python benchmarks/uncertainty_sweep.py --trials 50 --workers 2 \
        --simulator kinematic --out benchmarks/uncertainty_sweep

Resumable: rerunning the command skips finished trials (each level folder is a ``trials``
result folder). Asserts nothing; prints the table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
OBJECTIVES = ("information", "nominal", "path_length")


def level_config(base: Path, std_major: float, out: Path) -> Path:
    """The base config with the major-axis std set to ``std_major`` [m], written into ``out``."""
    raw = yaml.safe_load(base.read_text())
    cm = f"{std_major * 100:g}"
    raw["name"] = f"x_std_{cm}cm"
    raw["belief"]["std"] = [float(std_major), float(raw["belief"]["std"][1]), float(raw["belief"]["std"][2])]
    raw.setdefault("output", {})["dir"] = f"out/x_std_{cm}cm"
    path = out / "configs" / f"x_std_{cm}cm.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = f"# written by benchmarks/uncertainty_sweep.py from {base.name}: belief.std[0] = {std_major} m\n"
    text += yaml.safe_dump(raw, sort_keys=False)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def _plot(rows: list[dict], path: Path, simulator: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    stds = np.array([r["std_major"] for r in rows]) * 100
    for j, o in enumerate(OBJECTIVES):
        off, colour = (j - 1) * 0.12, f"C{j}"
        for ax, key in ((axes[0], "success_first_closing"), (axes[1], "success_within_replans")):
            v = np.array([r["objectives"][o][key] for r in rows])
            ci = np.array([r["objectives"][o][key + "_wilson95"] for r in rows])
            ax.errorbar(stds + off, v, yerr=[v - ci[:, 0], ci[:, 1] - v], marker="o", capsize=3, label=o,
                        color=colour)
        med = [r["objectives"][o]["pose_error_ratio_after_update"] for r in rows]
        first = [m[0]["median"] if m else np.nan for m in med]
        axes[2].plot(stds + off, first, marker="o", color=colour, label=f"{o}, 1st update")
        second = [m[1]["median"] if len(m) > 1 else np.nan for m in med]
        axes[2].plot(stds + off, second, marker="x", linestyle="--", color=colour, label=f"{o}, 2nd update (n small)")
    axes[0].set_title("success at the 1st closing")
    axes[1].set_title(f"success within R = {rows[0]['max_replans']}")
    axes[2].set_title("belief error / own prior error (median)")
    for ax in axes:
        ax.set_xlabel("belief std along the major axis [cm]")
        ax.set_xticks(stds)
    axes[0].set_ylim(0, 1)
    axes[1].set_ylim(0, 1)
    axes[2].axhline(1.0, color="grey", lw=0.5)
    axes[0].legend()
    axes[2].legend(fontsize=7)
    fig.suptitle(f"x scenario, {rows[0]['trials']} paired trials per level ({simulator})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _table(rows: list[dict], simulator: str) -> str:
    r0 = rows[0]
    lines = [f"Uncertainty sweep, x scenario, {simulator} trials, re-plan limit R = {r0['max_replans']}.", "",
             "| std major [cm] | objective | n | success 1st closing [95% Wilson] | success within R [95% Wilson] "
             "| re-plans / contacts until success | error ratio after 1st / 2nd update (median, n) "
             "| info vs this: 1st closing (info only / this only, p) | within R |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pairs = r.get("paired_discordant", {})
        for o in OBJECTIVES:
            s = r["objectives"][o]
            w1, wr = s["success_first_closing_wilson95"], s["success_within_replans_wilson95"]
            rat = s["pose_error_ratio_after_update"]
            ratios = " / ".join(f"{e['median']:.2f} ({e['n']})" for e in rat[:2]) or "-"
            p = pairs.get(o)
            c1 = (f"{p['first_closing_information_only']} / {p[f'first_closing_{o}_only']}, "
                  f"p = {p['first_closing_sign_test_p']:.2g}") if p else "-"
            cr = f"{p['information_only']} / {p[f'{o}_only']}, p = {p['sign_test_p']:.2g}" if p else "-"
            lines.append(f"| {r['std_major'] * 100:g} | {o} | {s['n']} | {s['success_first_closing']:.2f} "
                         f"[{w1[0]:.2f}, {w1[1]:.2f}] | {s['success_within_replans']:.2f} [{wr[0]:.2f}, {wr[1]:.2f}] "
                         f"| {s['mean_replans_until_success']:.2f} / {s['mean_contacts_until_success']:.2f} "
                         f"| {ratios} | {c1} | {cr} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT))
    from ompl_infograsp.errors import ConfigError
    from ompl_infograsp.experiments.trials import run_trials

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "x_uncertainty.yaml"))
    ap.add_argument("--levels", default="0.01,0.02,0.04,0.06", help="major-axis stds [m]")
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--simulator", default="kinematic", choices=("kinematic", "mujoco"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "uncertainty_sweep"))
    ap.add_argument("--report-only", action="store_true",
                    help="only gather the levels' summary.json into the table, JSON and figure")
    args = ap.parse_args(argv)
    out = Path(args.out)
    levels = [float(x) for x in args.levels.split(",") if x.strip()]
    rows = []
    for std in levels:
        cfg = level_config(Path(args.config), std, out)
        folder = out / f"{args.simulator}_std_{std * 100:g}cm"
        print(f"== std {std * 100:g} cm: {folder}", flush=True)
        if not args.report_only:
            try:
                run_trials(cfg, args.trials, folder, OBJECTIVES, workers=args.workers, simulator=args.simulator)
            except ConfigError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
        summary = json.loads((folder / "summary.json").read_text())
        rows.append({"std_major": std, **summary})
    (out / f"sweep_{args.simulator}.json").write_text(json.dumps(rows, indent=2))
    table = _table(rows, args.simulator)
    (out / f"sweep_{args.simulator}.md").write_text(table)
    _plot(rows, out / f"sweep_{args.simulator}.png", args.simulator)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
