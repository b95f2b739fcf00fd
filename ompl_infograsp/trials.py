"""Closed-loop grasp trials: plan, execute until contact, update the belief, re-plan, grasp.

One **trial** (:func:`run_trial`):

1. Draw the TRUE object pose from the belief's own distribution (the same Gaussian
   ``PoseBelief.sample`` draws the particles from: ``std`` along the principal axes, ``yaw_std``),
   with a seeded numpy Generator (never the global RNG).
2. Build one collision-checked PRM* roadmap (OMPL's own ``growRoadmap``/``expandRoadmap`` via
   :class:`~ompl_infograsp.planner.RoadmapSession`, with the object at the initial ``p^1``) and
   cache it (:class:`~ompl_infograsp.replan.Roadmap`). PRM* joins every new milestone to its k
   nearest neighbours whatever the objective, so the graph is the same for every objective:
   the objectives of one trial are compared on the same roadmap, the same true pose and the same
   filter random stream (paired trials).
3. For each objective: search the roadmap toward the pre-grasp of ``p^1``
   (:func:`~ompl_infograsp.grasp.find_pregrasp` on the scene with the object at ``p^1``); execute
   the path in a kinematic simulation at ``exec_step`` joint steps; stop at the first contact
   between the hand and the TRUE object (a tactile sensor sphere at signed distance <= 0, by
   :func:`~ompl_infograsp.distances.sensor_object_distances`, or any robot geometry in collision
   with the true object, by coal). **Guarded motion: the object does not move when touched**;
   there is no contact dynamics.
4. At a contact: the sensors at distance <= 0 are the ones that touched; the belief is updated
   with :func:`~ompl_infograsp.filter.observation_likelihood` (the contact and the absence of
   contact along the segment executed so far) and :func:`~ompl_infograsp.filter.update`. A
   contact of a non-sensor link (no tactile reading) uses only the free path before it. The hand
   retreats ``retreat`` [rad of joint travel] back along the executed path (further if that
   configuration is in collision with the new ``p^1``), and re-plans on the cached roadmap to
   the pre-grasp of the new ``p^1``.
5. At the pre-grasp without contact: the fingers close on the TRUE object
   (:func:`~ompl_infograsp.grasp.close_fingers`: the real hand closes on the real object) and the
   grasp is judged on the true pose (:func:`~ompl_infograsp.grasp_quality.judge_grasp`). A failed
   closing is itself an observation (the closed hand's sensors that touch, and those that do not)
   and, within the re-plan limit, the hand re-opens, retreats and re-plans.

:func:`main_trials` runs paired trials over processes (``sweep.run_sweep``, one fresh process
per trial: OMPL's RNG is seeded once per process), appends one JSON line per finished trial to
``trials.jsonl`` (written by the parent as each trial ends, so an interrupted sweep resumes where
it stopped, with nothing lost or repeated), and writes
``summary.json``, ``trials.csv``, ``summary.md`` and ``summary.png``.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from . import jsonlog, pipeline, validate
from .belief import PoseBelief, rot_z
from .collision import CollisionChecker
from .config import RunConfig, load_config
from .distances import sensor_object_distances
from .errors import ConfigError
from .filter import (FilterOptions, contact_likelihood, no_contact_likelihood,
                     observation_likelihood, pose_error, update, yaw_of)
from .grasp import close_fingers, find_pregrasp, reach_in
from .grasp_quality import GraspCriterion, judge_grasp
from .outputs import atomic_file, claim, fingerprint
from .objective import OBJECTIVE_NAMES, InformationGainObjective, make_objective
from .planner import RoadmapSession
from .replan import ReplanOptions, Roadmap, dense_path
from .seeding import generator, quiet_ompl, seed_ompl

__all__ = ["TrialOptions", "sample_true_pose", "run_trial", "run_trial_job", "wilson_interval",
           "summarise", "main_trials", "trial_seed"]

#: numpy sub-streams of a trial seed (pipeline uses 1 = belief, 2 = grasp)
STREAM_TRUE, STREAM_FILTER, STREAM_REGRASP = 11, 12, 13


@dataclass(frozen=True)
class TrialOptions:
    """Options of one closed-loop trial.

    max_replans: re-plans allowed after the first plan (after a contact or a failed closing).
    exec_step: [rad] largest joint step of the kinematic execution (contact detection).
    retreat: [rad] joint-path length the hand backs off along the executed path after a contact.
    close_radius: [m] a contact with the palm this close to its pre-grasp position counts as the
        pre-grasp reached (guarded approach): the fingers close there instead of re-planning.
    filter: particle-filter options. criterion: the grasp criterion. replan: roadmap re-plan
    options.
    """

    max_replans: int = 3
    exec_step: float = 0.01
    retreat: float = 0.1
    close_radius: float = 0.02
    filter: FilterOptions = field(default_factory=FilterOptions)
    criterion: GraspCriterion = field(default_factory=GraspCriterion)
    replan: ReplanOptions = field(default_factory=ReplanOptions)

    def __post_init__(self) -> None:
        if isinstance(self.max_replans, bool) or not isinstance(self.max_replans, int) or self.max_replans < 0:
            raise ConfigError("replans", f"must be an integer >= 0, got {self.max_replans!r}")
        if not self.exec_step > 0:
            raise ConfigError("trials.exec_step", f"must be > 0, got {self.exec_step!r}")
        if not self.retreat >= 0:
            raise ConfigError("trials.retreat", f"must be >= 0, got {self.retreat!r}")


def trial_seed(base_seed: int, index: int) -> int:
    """The seed of trial ``index`` (shared by every objective of that trial)."""
    return int(base_seed) * 100_003 + int(index)


def sample_true_pose(mean: pin.SE3, cfg: RunConfig, rng: np.random.Generator) -> pin.SE3:
    """One draw from the belief's distribution about ``mean`` (as ``PoseBelief.sample``)."""
    opts = cfg.belief
    n = rng.standard_normal(3)
    yaw = float(rng.standard_normal() * opts.yaw_std)
    offset = (n * np.asarray(opts.std)) @ opts.principal_axes.T
    rot = rot_z(yaw) @ np.asarray(mean.rotation)
    return pin.SE3(rot, np.asarray(mean.translation) + offset)


# ---------------------------------------------------------------------------------- one trial
def _first_contact(dense: np.ndarray, d_true: np.ndarray, true_checker: CollisionChecker) -> int | None:
    """Index of the first waypoint touching the true object (sensor d <= 0 or link collision)."""
    sensor_hit = (d_true <= 0.0).any(axis=1)
    for i, q in enumerate(dense):
        if sensor_hit[i] or not true_checker.is_valid_arm(q):
            return i
    return None


def _retreat_index(dense: np.ndarray, c: int, n_back: int, checker: CollisionChecker,
                   true_checker: CollisionChecker, d_true: np.ndarray) -> int:
    r = max(0, c - n_back)
    while r > 0 and not (checker.is_valid_arm(dense[r]) and true_checker.is_valid_arm(dense[r])
                         and float(d_true[r].min()) > 0.0):
        r -= 1
    return r


def _run_objective(name: str, cfg: RunConfig, setup: pipeline.Setup, roadmap: Roadmap,
                   belief0: PoseBelief, true_pose: pin.SE3, q_root0: np.ndarray, q_goal0: np.ndarray,
                   seed: int, options: TrialOptions) -> dict[str, Any]:
    robot, hand = setup.robot, setup.hand
    shape = setup.scene.object_shape
    radii = hand.sensor_radii
    r_true = np.asarray(true_pose.rotation)
    t_true = np.asarray(true_pose.translation)
    true_checker = CollisionChecker(robot, setup.scene.with_object_pose(true_pose))
    rng = generator(seed, STREAM_FILTER)
    belief, checker, q_root, q_goal = belief0, setup.checker, q_root0, q_goal0
    n_back = max(0, int(round(options.retreat / options.exec_step)))
    replans = contacts = 0
    closings: list[bool] = []
    reasons: list[str] = []
    errors: list[float] = []
    plan_times: list[float] = []
    lazy = 0
    joint_travel = 0.0
    outcome = "replan_limit"
    e0 = pose_error(belief, true_pose)[0]

    def observe(lik: np.ndarray) -> None:
        nonlocal belief
        belief = update(belief, lik, rng, options.filter)
        errors.append(pose_error(belief, true_pose)[0])

    def new_target(step: int) -> bool:
        nonlocal checker, q_goal
        scene_k = setup.scene.with_object_pose(belief.most_likely)
        checker = CollisionChecker(robot, scene_k)
        try:
            cands = find_pregrasp(robot, scene_k, checker, cfg.grasp,
                                  generator(seed, STREAM_REGRASP, step), q_root)
        except ConfigError:
            return False
        q_goal = np.asarray(cands[0].q_arm, float)
        return True

    def retreat_and_retarget(dense: np.ndarray, index: int, d_true: np.ndarray) -> bool:
        """Back off along the executed path from ``index`` and aim at the new p^1's pre-grasp."""
        nonlocal q_root
        scene_k = setup.scene.with_object_pose(belief.most_likely)
        r = _retreat_index(dense, index, n_back, CollisionChecker(robot, scene_k), true_checker, d_true)
        q_root = dense[r].copy()
        return new_target(replans)

    while True:
        problem = pipeline.make_problem(cfg, setup, belief, q_root, q_goal)
        objective = make_objective(name, setup.si, problem, cfg.weights)
        obj = objective if isinstance(objective, InformationGainObjective) else None
        res = roadmap.query(name, problem, obj, checker, options.replan)
        plan_times.append(res.seconds)
        lazy += res.lazy_rejected
        if res.status != "exact":
            outcome = "plan_failed"
            break
        dense = dense_path(res.path, options.exec_step)
        # the guarded final approach from the pre-grasp to the closing stand-off
        dense = np.vstack([dense, reach_in(robot, dense[-1], cfg.grasp.reach_in_distance, cfg.grasp)])
        pos, rot = hand.palm_batch(dense)
        centres = hand.sensor_centres(pos, rot)
        d_true = sensor_object_distances(centres, radii, r_true[None], t_true[None], shape)[:, :, 0]
        c = _first_contact(dense, d_true, true_checker)
        at_goal = c is not None and float(np.linalg.norm(pos[c] - pos[-1])) <= options.close_radius
        goal_touch = None
        if at_goal:  # guarded approach stopped at the object near the pre-grasp: grasp here
            contacts += 1
            dense, centres, d_true = dense[: c + 1], centres[: c + 1], d_true[: c + 1]
            goal_touch = d_true[c] <= 0.0
            c = None
        if c is not None:
            contacts += 1
            joint_travel += float(np.abs(np.diff(dense[: c + 1], axis=0)).sum()) if c > 0 else 0.0
            touched = d_true[c] <= 0.0
            d_part = sensor_object_distances(centres[: c + 1], radii, belief.rotations,
                                             belief.translations, shape)
            if touched.any():
                lik = observation_likelihood(d_part, touched, cfg.observation, options.filter)
            else:  # a link without a sensor touched: only the free path before it is known
                lik = no_contact_likelihood(d_part[:-1], cfg.observation, options.filter)
            observe(lik)
            if replans >= options.max_replans:
                outcome = "replan_limit"
                break
            replans += 1
            if not retreat_and_retarget(dense, c, d_true):
                outcome = "no_pregrasp"
                break
            continue
        # pre-grasp reached without contact: close on the TRUE object and judge
        joint_travel += float(np.abs(np.diff(dense, axis=0)).sum())
        closure = close_fingers(robot, true_pose, shape, dense[-1], cfg.grasp)
        s_pos = robot.sensor_positions(closure.q)
        verdict = judge_grasp(s_pos, robot.sensor_names, robot.sensor_radii, r_true, t_true, shape,
                              options.criterion)
        closings.append(bool(verdict.success))
        reasons.append(verdict.reason)
        if verdict.success:
            outcome = "success"
            break
        d_path = sensor_object_distances(centres, radii, belief.rotations, belief.translations, shape)
        d_close = sensor_object_distances(s_pos[None], robot.sensor_radii, belief.rotations,
                                          belief.translations, shape)
        d_close_true = sensor_object_distances(s_pos[None], robot.sensor_radii, r_true[None],
                                               t_true[None], shape)[0, :, 0]
        touched = d_close_true <= options.criterion.contact_tol
        if goal_touch is None:
            lik = no_contact_likelihood(d_path, cfg.observation, options.filter)
        elif goal_touch.any():
            lik = observation_likelihood(d_path, goal_touch, cfg.observation, options.filter)
        else:
            lik = no_contact_likelihood(d_path[:-1], cfg.observation, options.filter)
        if touched.any():
            lik = lik * contact_likelihood(d_close[0], touched, cfg.observation, options.filter)
        else:
            lik = lik * no_contact_likelihood(d_close, cfg.observation, options.filter)
        observe(lik)
        if replans >= options.max_replans:
            outcome = "grasp_failed"
            break
        replans += 1
        if not retreat_and_retarget(dense, len(dense) - 1, d_true):
            outcome = "no_pregrasp"
            break
    return {
        "objective": name,
        "outcome": outcome,
        "success": outcome == "success",
        "closed": bool(closings),
        "success_first_closing": bool(closings[0]) if closings else False,
        "closings": len(closings),
        "closing_reasons": reasons,
        "replans": replans,
        "contacts": contacts,
        "pose_error_initial": float(e0),
        "pose_errors": [float(e) for e in errors],
        "plan_time_first": float(plan_times[0]),
        "plan_time_total": float(sum(plan_times)),
        "lazy_rejected_edges": int(lazy),
        "joint_travel": float(joint_travel),
    }


def run_trial(cfg: RunConfig, index: int, seed: int, objectives: tuple[str, ...],
              options: TrialOptions = TrialOptions()) -> dict[str, Any]:
    """One paired trial (module docstring); needs a fresh process for a repeatable roadmap
    (OMPL's RNG is seeded once per process with ``seed``). Returns a JSON-ready dict."""
    t0 = time.perf_counter()
    quiet_ompl()
    seed_ompl(seed)
    from . import grasp as _grasp, grasp_quality as _gq
    cfg = replace(cfg, seed=int(seed))
    # the cached-roadmap query keeps the roadmap's neighbour threshold
    options = replace(options, replan=replace(options.replan, max_edge=cfg.planner.max_edge))
    setup = pipeline.build_setup(cfg)
    q_root = pipeline.start_configuration(cfg, setup)
    belief = pipeline.sample_belief(cfg, setup.scene)
    true_pose = sample_true_pose(setup.scene.object_pose, cfg, generator(seed, STREAM_TRUE))
    cands = find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp,
                          generator(seed, pipeline.STREAM_GRASP), q_root)
    q_goal = np.asarray(cands[0].q_arm, float)
    problem = pipeline.prepare_query(cfg, setup, belief, q_root, q_goal)
    pdef = pipeline.problem_definition(setup.si, q_root, q_goal,
                                       make_objective("path_length", setup.si, problem, cfg.weights))
    t1 = time.perf_counter()
    session = RoadmapSession(setup.si, pdef, cfg.planner)
    session.grow(cfg.planner.max_milestones, cfg.planner.time)
    roadmap = Roadmap.from_planner(session.planner, setup.si, setup.hand, cfg.weights,
                                   setup.robot.arm_lower, setup.robot.arm_upper)
    build = time.perf_counter() - t1
    results = {name: _run_objective(name, cfg, setup, roadmap, belief, true_pose, q_root, q_goal,
                                    seed, options) for name in objectives}
    return {
        "trial": int(index),
        "seed": int(seed),
        "config": cfg.name,
        "true_position": np.asarray(true_pose.translation).tolist(),
        "true_yaw": float(yaw_of(np.asarray(true_pose.rotation))),
        "initial_offset": float(np.linalg.norm(np.asarray(true_pose.translation) - np.asarray(belief.translations[0]))),
        "milestones": int(len(roadmap.vertices)),
        "edges": int(len(roadmap.edges)),
        "roadmap_build_time": float(build),
        "roadmap_cache_time": float(roadmap.cache_seconds),
        "seconds": float(time.perf_counter() - t0),
        "code_sha1": {m.__name__.rsplit(".", 1)[-1]: hashlib.sha1(Path(m.__file__).read_bytes()).hexdigest()[:12]
                      for m in (_grasp, _gq)},
        "results": results,
    }


def run_trial_job(cfg: RunConfig, index: int, seed: int, objectives: tuple[str, ...],
                  options: TrialOptions) -> dict[str, Any]:
    """A sweep job: :func:`run_trial` (the parent appends its record to the log)."""
    return run_trial(cfg, index, seed, objectives, options)


# ---------------------------------------------------------------------------------- summary
def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a binomial proportion k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def read_trials(path: str | Path) -> dict[int, dict[str, Any]]:
    """Trials in a ``trials.jsonl``, by index (a later record of an index replaces an earlier one).
    A torn last line must have been cut off first (:func:`.jsonlog.repair`)."""
    return {int(rec["trial"]): rec for rec in jsonlog.read(path, "--out")}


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
        out["objectives"][name] = {
            "n": n,
            "success_first_closing": k1 / n if n else float("nan"),
            "success_first_closing_wilson95": wilson_interval(k1, n),
            "success_within_replans": kr / n if n else float("nan"),
            "success_within_replans_wilson95": wilson_interval(kr, n),
            "mean_replans": float(np.mean([r["replans"] for r in rs])) if n else float("nan"),
            "mean_contacts": float(np.mean([r["contacts"] for r in rs])) if n else float("nan"),
            "first_plan_contact_rate": float(np.mean([r["contacts"] > 0 for r in rs])) if n else float("nan"),
            "pose_error_initial_mean": float(np.mean([r["pose_error_initial"] for r in rs])) if n else float("nan"),
            "pose_error_after_update": err_after,
            "plan_time_first_mean": float(np.mean([r["plan_time_first"] for r in rs])) if n else float("nan"),
            "plan_time_total_mean": float(np.mean([r["plan_time_total"] for r in rs])) if n else float("nan"),
            "outcomes": {o: sum(r["outcome"] == o for r in rs) for o in sorted({r["outcome"] for r in rs})},
        }
    if trials:
        out["roadmap_build_time_mean"] = float(np.mean([t["roadmap_build_time"] for t in trials]))
        out["milestones_mean"] = float(np.mean([t["milestones"] for t in trials]))
    # paired comparison information vs each other objective (success within R)
    if "information" in objectives:
        pairs = {}
        for other in objectives:
            if other == "information":
                continue
            both = [t for t in trials if "information" in t["results"] and other in t["results"]]
            a = sum(t["results"]["information"]["success"] and not t["results"][other]["success"] for t in both)
            b = sum(t["results"][other]["success"] and not t["results"]["information"]["success"] for t in both)
            pairs[other] = {"information_only": a, f"{other}_only": b, "n": len(both)}
        out["paired_discordant"] = pairs
    return out


def _markdown(summary: dict[str, Any], objectives: tuple[str, ...]) -> str:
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
    if "paired_discordant" in summary:
        lines.append("")
        for other, p in summary["paired_discordant"].items():
            lines.append(f"Discordant pairs (success within R), information vs {other}: "
                         f"{p['information_only']} information only, {p[f'{other}_only']} {other} only, of {p['n']}.")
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


def write_summary(trials: list[dict[str, Any]], objectives: tuple[str, ...], max_replans: int, out: Path,
                  requested: int | None = None, failed: int = 0) -> dict[str, Any]:
    """summary.json, trials.csv, summary.md and summary.png in ``out`` (each written atomically)."""
    summary = summarise(trials, objectives, max_replans, requested, failed)
    with atomic_file(out / "summary.json") as f:
        json.dump(summary, f, indent=2)
    cols = ["trial", "seed", "objective", "outcome", "success", "success_first_closing", "closings",
            "replans", "contacts", "pose_error_initial", "pose_error_final", "plan_time_first",
            "plan_time_total", "initial_offset"]
    with atomic_file(out / "trials.csv") as f:
        wr = csv.writer(f)
        wr.writerow(cols)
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
        f.write(_markdown(summary, objectives))
    _plot(summary, objectives, out / "summary.png")
    return summary


# ---------------------------------------------------------------------------------- CLI
def main_trials(args: argparse.Namespace) -> int:
    """``ompl-infograsp trials CONFIG --trials N --out DIR [--objectives ..] [--replans R] [--workers W]``.

    Everything is checked before any work: the options, the config, and the output folder (new,
    empty, or trials of the same config and re-plan limit, which are resumed: :mod:`.outputs`).
    Each finished trial is appended to ``trials.jsonl`` by this process as soon as it ends; a
    torn last line left by a killed run is cut off (and reported) before anything is appended.
    """
    from .sweep import SweepOptions, run_sweep

    n = validate.integer("--trials", args.trials, lo=1)
    objectives = tuple(o.strip() for o in str(args.objectives).split(",") if o.strip())
    if not objectives:
        raise ConfigError("--objectives", "needs at least one objective")
    for o in objectives:
        if o not in OBJECTIVE_NAMES:
            raise ConfigError("--objectives", f"unknown objective {o!r}; valid: {', '.join(OBJECTIVE_NAMES)}")
    if len(set(objectives)) != len(objectives):
        raise ConfigError("--objectives", f"repeated objective in {args.objectives!r}")
    replans = 3 if args.replans is None else validate.integer("--replans", args.replans, lo=0)
    workers = validate.integer("--workers", args.workers, lo=1)
    cfg = load_config(args.config)
    options = TrialOptions(max_replans=replans)
    config = {k: v for k, v in cfg.to_dict().items() if k != "output"}
    target = claim(args.out, "trials", "--out", fingerprint({"config": config, "max_replans": replans}))
    out = target.path
    jsonl = out / "trials.jsonl"
    cut = jsonlog.repair(jsonl)
    if cut:
        print(f"{jsonl}: cut off a torn last line ({cut} bytes) left by an interrupted run; that trial runs again")
    done = read_trials(jsonl)
    target.open()
    todo = [i for i in range(n) if not (i in done and all(o in done[i]["results"] for o in objectives))]
    jobs = [dict(cfg=cfg, index=i, seed=trial_seed(cfg.seed, i), objectives=objectives, options=options)
            for i in todo]

    def log(record) -> None:
        if record.ok:
            jsonlog.append(jsonl, record.value)

    failed = []
    if jobs:
        records = run_sweep(run_trial_job, jobs, SweepOptions(backend="processes", workers=workers,
                                                              description="trials"), on_record=log)
        failed = [r for r in records if not r.ok]
        for r in failed:
            print(f"trial {r.args['index']} failed: {r.error}")
    done = read_trials(jsonl)
    trials = [done[i] for i in sorted(done) if i < n]
    summary = write_summary(trials, objectives, replans, out, requested=n, failed=len(failed))
    print(_markdown(summary, objectives))
    print(f"trials: {n} requested, {len(trials)} completed ({len(todo) - len(failed)} new), "
          f"{len(failed)} failed; log {jsonl}; wrote summary.json, trials.csv, summary.md, summary.png in {out}")
    return 0 if not failed and len(trials) == n else 1
