"""Microseconds per ``motionCost`` call of the information objective at k = 16, 64, 256,
with and without the broad phase (``InformationGainObjective(..., broad_phase=False)``).

The problem is the scenario's (default ``configs/default.yaml``): its start, IK goal and belief
with k particles. Edges: ``--pairs`` random valid motions in two families, measured separately:

* ``near``: both ends near the straight start -> goal segment (Gaussian, ``--spread`` rad), the
  region an exploratory path sweeps, where the hand can reach the particles;
* ``random``: uniform valid configurations with an end ``--step`` rad away (a PRM-like edge
  anywhere in the space; the broad phase mostly skips these).

Each call goes through the OMPL-facing ``motionCost(s1, s2)`` on OMPL states (fresh states for
every call: no node-cache hits). All in this one process, one configuration after another.
``us/call`` is the mean over the family; ``in range`` the mean over its edges that some sensor
brings within d_max of some particle (J < 1: the full distance + J work, no culling possible).
Prints the figures (goal near the object: <= 40 us at k = 64, <= 60 us at k = 256); asserts
nothing.

Run: ``.venv/bin/python benchmarks/bench_objective.py [--pairs 400]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ompl_infograsp.run import pipeline  # noqa: E402
from ompl_infograsp.run.config import apply_overrides, load_raw, parse_config  # noqa: E402
from ompl_infograsp.planning.objective import InformationGainObjective  # noqa: E402
from ompl_infograsp.seeding import quiet_ompl, seed_ompl  # noqa: E402
from ompl_infograsp.planning.space import arm_state  # noqa: E402


def edge_pairs(checker, q_root: np.ndarray, q_goal: np.ndarray, lo: np.ndarray, hi: np.ndarray, n: int,
               family: str, spread: float, step: float, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` valid (q_a, q_b) pairs of the given family (see the module docstring)."""
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    while len(pairs) < n:
        if family == "near":
            a = q_root + rng.uniform() * (q_goal - q_root) + rng.normal(0.0, spread, len(lo))
            b = a + rng.normal(0.0, step / np.sqrt(len(lo)), len(lo))
        else:
            a = rng.uniform(lo, hi)
            d = rng.normal(size=len(lo))
            b = a + step * d / np.linalg.norm(d)
        a, b = np.clip(a, lo, hi), np.clip(b, lo, hi)
        if checker.is_valid_arm(a) and checker.is_valid_arm(b):
            pairs.append((a, b))
    return pairs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    ap.add_argument("--ks", default="16,64,256")
    ap.add_argument("--pairs", type=int, default=400, help="edges per family")
    ap.add_argument("--spread", type=float, default=0.15, help="near family: std [rad] around start -> goal")
    ap.add_argument("--step", type=float, default=0.4, help="edge length [rad]")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    quiet_ompl()
    seed_ompl(args.seed)
    raw = apply_overrides(load_raw(args.config), seed=args.seed)
    cfg0 = parse_config(raw)
    setup = pipeline.build_setup(cfg0)
    q_root = pipeline.start_configuration(cfg0, setup)
    q_goal = pipeline.pregrasp_goal(cfg0, setup, q_root).q
    lo, hi = np.clip(setup.robot.arm_lower, -np.pi, np.pi), np.clip(setup.robot.arm_upper, -np.pi, np.pi)
    rng = np.random.default_rng(args.seed)
    families = {f: edge_pairs(setup.checker, q_root, q_goal, lo, hi, args.pairs, f, args.spread, args.step, rng)
                for f in ("near", "random")}
    si = setup.si
    print(f"scenario {args.config}: belief std {cfg0.belief.std}, edge_step {cfg0.weights.edge_step} rad, "
          f"{args.pairs} edges per family, edge length ~{args.step} rad")
    print(f"{'k':>5} {'family':>7} {'broad phase':>12} {'us/call':>9} {'in range':>9} {'(n)':>5} {'skipped':>8}  mean cost")
    first_objective = True
    for k in (int(v) for v in args.ks.split(",")):
        cfg = parse_config({**raw, "belief": {**(raw.get("belief") or {}), "k": k}})
        belief = pipeline.sample_belief(cfg, setup.scene)
        problem = pipeline.make_problem(cfg, setup, belief, q_root, q_goal)
        for family, pairs in families.items():
            states = [(arm_state(si, a), arm_state(si, b)) for a, b in pairs]
            for broad in (True, False):
                t_new = time.perf_counter()
                obj = InformationGainObjective(si, problem, cfg.weights, information=True, broad_phase=broad)
                t_new = time.perf_counter() - t_new
                obj.motionCost(*states[0])  # warm-up (first-call allocations)
                obj._node_cache.clear()
                obj.broad_phase_skips = 0
                times = np.empty(len(states))
                total = 0.0
                for i, (s1, s2) in enumerate(states):
                    t = time.perf_counter()
                    total += obj.motionCost(s1, s2).value()
                    times[i] = time.perf_counter() - t
                skipped = obj.broad_phase_skips
                in_range = np.array([obj.edge_terms(a, b).J < 1.0 for a, b in pairs])
                print(f"{k:5d} {family:>7} {'on' if broad else 'off':>12} {times.mean() * 1e6:9.1f} "
                      f"{times[in_range].mean() * 1e6 if in_range.any() else float('nan'):9.1f} {int(in_range.sum()):5d} "
                      f"{skipped / len(states):8.1%}  {total / len(states):.4f}")
                if first_objective:
                    print(f"      (first objective of the process: {t_new * 1e3:.0f} ms, kernel load included)")
                    first_objective = False

if __name__ == "__main__":
    main()
