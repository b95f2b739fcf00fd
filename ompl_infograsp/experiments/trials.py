"""Closed-loop grasp trials: plan, execute until contact, update the belief, re-plan, grasp.

One **trial** (:func:`run_trial`):

1. Draw the TRUE object pose from the belief's own distribution (the same Gaussian
   ``PoseBelief.sample`` draws the particles from: ``std`` along the principal axes, ``yaw_std``),
   with a seeded numpy Generator (never the global RNG).
2. Build one collision-checked PRM* roadmap (OMPL's own ``growRoadmap``/``expandRoadmap`` via
   :class:`~ompl_infograsp.planning.planner.RoadmapSession`, with the object at the initial ``p^1``) and
   cache it (:class:`~ompl_infograsp.planning.roadmap.Roadmap`). PRM* joins every new milestone to its k
   nearest neighbours whatever the objective, so the graph is the same for every objective:
   the objectives of one trial are compared on the same roadmap, the same true pose and the same
   filter random stream (paired trials).
3. For each objective: search the roadmap toward the pre-grasp of ``p^1``
   (:func:`~ompl_infograsp.grasp.pregrasp.find_pregrasp` on the scene with the object at ``p^1``); execute
   the path in a kinematic simulation at ``exec_step`` joint steps; stop at the first contact
   between the hand and the TRUE object (a tactile sensor sphere at signed distance <= 0, by
   :func:`~ompl_infograsp.geometry.distances.sensor_object_distances`, or any robot geometry in collision
   with the true object, by coal). **Guarded motion: the object does not move when touched**;
   there is no contact dynamics.
4. At a contact: the sensors at distance <= 0 are the ones that touched; the belief is updated
   with :func:`~ompl_infograsp.belief.filter.observation_likelihood` (the contact and the absence of
   contact along the segment executed so far) and :func:`~ompl_infograsp.belief.filter.update`. A
   contact of a link without a sensor is known by its link, not its point: the object's surface
   must pass through that link's geometry
   (:func:`~ompl_infograsp.belief.filter.link_contact_likelihood`), and no sensor touched. The hand
   retreats ``retreat`` [rad of joint travel] back along the executed path (further if that
   configuration is in collision with the new ``p^1``), and re-plans on the cached roadmap to
   the pre-grasp of the new ``p^1``.
5. At the pre-grasp without contact: the fingers close on the TRUE object
   (:func:`~ompl_infograsp.grasp.closing.close_fingers`: the real hand closes on the real object) and the
   grasp is judged on the true pose (:func:`~ompl_infograsp.grasp.quality.judge_grasp`). A failed
   closing is itself an observation (the closed hand's sensors that touch, and those that do not)
   and, within the re-plan limit, the hand re-opens, retreats and re-plans.

:class:`ObjectiveTrial` is that loop for one objective, one method per step (``plan``,
``execute``, ``observe_contact``, ``retarget``, ``close_and_judge``, ``observe_failed_closing``).
:func:`run_trials` runs paired trials over processes (``sweep.run_sweep``, one fresh process
per trial: OMPL's RNG is seeded once per process), appends one JSON line per finished trial to
``trials.jsonl`` (written by the parent as each trial ends, so an interrupted sweep resumes where
it stopped, with nothing lost or repeated), and writes
``summary.json``, ``trials.csv``, ``summary.md`` and ``summary.png``.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..storage import jsonlog
from ..run import pipeline
from .. import validate
from ..belief.particles import PoseBelief, rot_z
from ..model.collision import CollisionChecker, robot_object_distances
from ..run.config import RunConfig, load_config
from ..geometry.distances import sensor_object_distances
from ..errors import ConfigError
from ..belief.filter import (contact_likelihood, link_contact_likelihood, no_contact_likelihood,
                             observation_likelihood, pose_error, update, yaw_of)
from ..grasp.closing import close_fingers
from ..grasp.pregrasp import find_pregrasp, reach_in
from ..grasp.quality import GraspVerdict, judge_robot_grasp
from ..planning.objective import OBJECTIVE_NAMES, InformationGainObjective, make_objective
from ..storage.folders import claim, fingerprint
from ..planning.planner import RoadmapSession
from ..planning.roadmap import ReplanOptions, Roadmap
from ..planning.smoothing import smooth_for_objective
from ..planning.space import dense_path
from ..seeding import Stream, generator, quiet_ompl, seed_ompl
from ..run.trial_options import TrialOptions
from .trial_summary import markdown, read_trials, write_summary

__all__ = ["TrialOptions", "ObjectiveTrial", "sample_true_pose", "run_trial", "run_trial_job", "run_trials",
           "trial_seed"]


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


@dataclass(frozen=True)
class Execution:
    """One executed reach: the waypoints run (up to the first contact, if any), their sensor
    centres and sensor-to-true-object distances, where it touched, and what touched at the goal."""

    dense: np.ndarray  # (W, n_arm)
    centres: np.ndarray  # (W, S, 3)
    d_true: np.ndarray  # (W, S)
    contact: int | None  # waypoint of a contact before the pre-grasp (None: none)
    goal_touch: np.ndarray | None  # (S,) sensors touching when a guarded approach stopped at the goal


class ObjectiveTrial:
    """The closed loop of one objective in one trial (module docstring, steps 3-5)."""

    def __init__(self, name: str, cfg: RunConfig, setup: pipeline.Setup, roadmap: Roadmap, belief: PoseBelief,
                 true_pose: pin.SE3, q_root: np.ndarray, q_goal: np.ndarray, seed: int,
                 replan: ReplanOptions) -> None:
        self.name, self.cfg, self.setup, self.roadmap, self.seed = name, cfg, setup, roadmap, seed
        self.options: TrialOptions = cfg.trials
        self.replan_options = replan
        self.true_pose = true_pose
        self.r_true, self.t_true = np.asarray(true_pose.rotation), np.asarray(true_pose.translation)
        self.true_checker = CollisionChecker(setup.robot, setup.scene.with_object_pose(true_pose))
        self.rng = generator(seed, Stream.FILTER)
        self.belief, self.checker, self.q_root, self.q_goal = belief, setup.checker, q_root, q_goal
        self.n_back = max(0, int(round(self.options.retreat / self.options.exec_step)))
        self.replans = self.contacts = self.lazy = 0
        self.closings: list[bool] = []
        self.observations: list[str] = []   # per update: "sensor", "link", "free_path", "closing"
        self.reasons: list[str] = []
        self.errors: list[float] = []
        self.plan_times: list[float] = []
        self.smoothed_length: list[tuple[float, float]] = []   # (raw, smoothed) joint travel per plan
        self.joint_travel = 0.0
        self.error0 = pose_error(belief, true_pose)[0]

    # ------------------------------------------------------------------ the steps
    def plan(self) -> np.ndarray | None:
        """Search the cached roadmap from the current root to the current pre-grasp."""
        cfg, setup = self.cfg, self.setup
        problem = pipeline.make_problem(cfg, setup, self.belief, self.q_root, self.q_goal)
        objective = make_objective(self.name, setup.si, problem, cfg.weights)
        obj = objective if isinstance(objective, InformationGainObjective) else None
        res = self.roadmap.query(self.name, problem, obj, self.checker, self.replan_options)
        self.plan_times.append(res.seconds)
        self.lazy += res.lazy_rejected
        if res.status != "exact":
            return None
        if not (self.options.smooth and cfg.smoothing.enabled and len(res.path) > 2):
            return res.path
        # the cost-aware smoothing of `plan` (planning/smoothing.py), under this objective
        evaluator = obj if obj is not None and obj.information else InformationGainObjective(setup.si, problem,
                                                                                              cfg.weights)
        step = min(cfg.smoothing.collision_step, cfg.planner.collision_step)
        smoothed = smooth_for_objective(res.path, objective, setup.si, self.checker.is_valid_arm, cfg.smoothing,
                                        generator(self.seed, Stream.TRIAL_SMOOTHING, self.replans), step,
                                        cfg.planner.max_edge, pipeline.touched_along(evaluator))
        self.smoothed_length.append((float(np.abs(np.diff(res.path, axis=0)).sum()),
                                     float(np.abs(np.diff(smoothed.path, axis=0)).sum())))
        return smoothed.path

    def execute(self, path: np.ndarray) -> Execution:
        """Run the path and the guarded final approach until the first contact with the TRUE object."""
        robot, hand, opts = self.setup.robot, self.setup.hand, self.options
        dense = dense_path(path, opts.exec_step)
        dense = np.vstack([dense, reach_in(robot, dense[-1], self.cfg.grasp.reach_in_distance, self.cfg.grasp)])
        pos, rot = hand.palm_batch(dense)
        centres = hand.sensor_centres(pos, rot)
        d_true = sensor_object_distances(centres, hand.sensor_radii, self.r_true[None], self.t_true[None],
                                         self.setup.scene.object_shape)[:, :, 0]
        c = self._first_contact(dense, d_true)
        goal_touch = None
        if c is not None and float(np.linalg.norm(pos[c] - pos[-1])) <= opts.close_radius:
            # the guarded approach stopped at the object near the pre-grasp: grasp here
            self.contacts += 1
            dense, centres, d_true = dense[: c + 1], centres[: c + 1], d_true[: c + 1]
            goal_touch, c = d_true[c] <= 0.0, None
        if c is not None:
            self.contacts += 1
            self.joint_travel += float(np.abs(np.diff(dense[: c + 1], axis=0)).sum()) if c > 0 else 0.0
        else:
            self.joint_travel += float(np.abs(np.diff(dense, axis=0)).sum())
        return Execution(dense, centres, d_true, c, goal_touch)

    def observe_contact(self, ex: Execution) -> None:
        """Update the belief with a contact at ``ex.contact`` and the free path before it."""
        c = ex.contact
        touched = ex.d_true[c] <= 0.0
        d_part = self._particle_distances(ex.centres[: c + 1], self.setup.hand.sensor_radii)
        obs, filt = self.cfg.observation, self.cfg.filter
        lik = observation_likelihood(d_part, touched, obs, filt)
        if touched.any():
            self.observations.append("sensor")
        else:  # a link without a sensor touched: the object's surface is at that link
            robot = self.setup.robot
            q_full = robot.full_q(ex.dense[c])
            links = self.true_checker.object_contact_geometries(q_full)
            if links:
                b = self.belief
                lik = lik * link_contact_likelihood(
                    robot_object_distances(robot, q_full, links, b.rotations, b.translations,
                                           self.setup.scene.object_shape), filt)
                self.observations.append("link")
            else:   # touching within the checker's tolerance only: the free path is what is known
                lik = no_contact_likelihood(d_part[:-1], obs, filt)
                self.observations.append("free_path")
        self._update(lik)

    def close_and_judge(self, ex: Execution) -> tuple[GraspVerdict, np.ndarray]:
        """Close the fingers on the TRUE object at the end of ``ex`` and judge the grasp."""
        robot = self.setup.robot
        closure = close_fingers(robot, self.true_pose, self.setup.scene.object_shape, ex.dense[-1], self.cfg.grasp)
        s_pos = robot.sensor_positions(closure.q)
        verdict = judge_robot_grasp(robot, s_pos, self.r_true, self.t_true,
                                    self.setup.scene.object_shape, self.cfg.grasp_quality)
        self.closings.append(bool(verdict.success))
        self.reasons.append(verdict.reason)
        return verdict, s_pos

    def observe_failed_closing(self, ex: Execution, s_pos: np.ndarray) -> None:
        """A failed closing is an observation: the path, and which closed-hand sensors touch."""
        robot = self.setup.robot
        d_close_true = sensor_object_distances(s_pos[None], robot.sensor_radii, self.r_true[None], self.t_true[None],
                                               self.setup.scene.object_shape)[0, :, 0]
        self._observe_closing(ex, s_pos, d_close_true <= self.cfg.grasp_quality.contact_tol)

    def _observe_closing(self, ex: Execution, s_pos: np.ndarray, touched: np.ndarray) -> None:
        """Update with the path of ``ex`` and the closed hand's sensors at ``s_pos`` (S, 3), of
        which ``touched`` (S,) read a contact."""
        robot, obs, filt = self.setup.robot, self.cfg.observation, self.cfg.filter
        d_path = self._particle_distances(ex.centres, self.setup.hand.sensor_radii)
        d_close = self._particle_distances(s_pos[None], robot.sensor_radii)
        if ex.goal_touch is None:
            lik = no_contact_likelihood(d_path, obs, filt)
        elif ex.goal_touch.any():
            lik = observation_likelihood(d_path, ex.goal_touch, obs, filt)
        else:
            lik = no_contact_likelihood(d_path[:-1], obs, filt)
        self.observations.append("closing")
        if touched.any():
            lik = lik * contact_likelihood(d_close[0], touched, obs, filt)
        else:
            lik = lik * no_contact_likelihood(d_close, obs, filt)
        self._update(lik)

    def retarget(self, dense: np.ndarray, index: int, d_true: np.ndarray) -> bool:
        """Back off along the executed path from ``index`` and aim at the new p^1's pre-grasp."""
        robot, scene = self.setup.robot, self.setup.scene.with_object_pose(self.belief.most_likely)
        self.checker = CollisionChecker(robot, scene)
        r = self._retreat_index(dense, index, self.checker, d_true)
        self.q_root = dense[r].copy()
        try:
            cands = find_pregrasp(robot, scene, self.checker, self.cfg.grasp,
                                  generator(self.seed, Stream.REGRASP, self.replans), self.q_root,
                                  self.cfg.grasp_quality)
        except ConfigError:
            return False
        self.q_goal = np.asarray(cands[0].q_arm, float)
        return True

    # ------------------------------------------------------------------ the loop
    def run(self) -> dict[str, Any]:
        """Plan, execute, observe, re-plan ... until a grasp succeeds or the re-plan limit."""
        limit = self.options.max_replans
        while True:
            path = self.plan()
            if path is None:
                return self.record("plan_failed")
            ex = self.execute(path)
            if ex.contact is not None:
                self.observe_contact(ex)
                if self.replans >= limit:
                    return self.record("replan_limit")
                self.replans += 1
                if not self.retarget(ex.dense, ex.contact, ex.d_true):
                    return self.record("no_pregrasp")
                continue
            verdict, s_pos = self.close_and_judge(ex)
            if verdict.success:
                return self.record("success")
            self.observe_failed_closing(ex, s_pos)
            if self.replans >= limit:
                return self.record("grasp_failed")
            self.replans += 1
            if not self.retarget(ex.dense, len(ex.dense) - 1, ex.d_true):
                return self.record("no_pregrasp")

    def record(self, outcome: str) -> dict[str, Any]:
        """The JSON-ready result of this objective in this trial."""
        return {
            "objective": self.name,
            "outcome": outcome,
            "success": outcome == "success",
            "closed": bool(self.closings),
            "success_first_closing": bool(self.closings[0]) if self.closings else False,
            "closings": len(self.closings),
            "closing_reasons": self.reasons,
            "replans": self.replans,
            "contacts": self.contacts,
            "pose_error_initial": float(self.error0),
            "pose_errors": [float(e) for e in self.errors],
            "observations": list(self.observations),
            "plan_time_first": float(self.plan_times[0]),
            "plan_time_total": float(sum(self.plan_times)),
            "lazy_rejected_edges": int(self.lazy),
            "joint_travel": float(self.joint_travel),
            **({"smoothed_joint_length": [list(p) for p in self.smoothed_length]} if self.options.smooth else {}),
        }

    # ------------------------------------------------------------------ helpers
    def _update(self, likelihood: np.ndarray) -> None:
        self.belief = update(self.belief, likelihood, self.rng, self.cfg.filter)
        self.errors.append(pose_error(self.belief, self.true_pose)[0])

    def _particle_distances(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        b = self.belief
        return sensor_object_distances(centres, radii, b.rotations, b.translations, self.setup.scene.object_shape)

    def _first_contact(self, dense: np.ndarray, d_true: np.ndarray) -> int | None:
        """Index of the first waypoint touching the true object (sensor d <= 0 or link collision)."""
        sensor_hit = (d_true <= 0.0).any(axis=1)
        for i, q in enumerate(dense):
            if sensor_hit[i] or not self.true_checker.is_valid_arm(q):
                return i
        return None

    def _retreat_steps(self, dense: np.ndarray, c: int) -> int:
        """Waypoints to back off from ``c``: ``trials.retreat`` / ``exec_step`` (the executed
        waypoints are ``exec_step`` apart)."""
        return self.n_back

    def _retreat_index(self, dense: np.ndarray, c: int, checker: CollisionChecker, d_true: np.ndarray) -> int:
        r = max(0, c - self._retreat_steps(dense, c))
        while r > 0 and not (checker.is_valid_arm(dense[r]) and self.true_checker.is_valid_arm(dense[r])
                             and float(d_true[r].min()) > 0.0):
            r -= 1
        return r


SIMULATORS = ("kinematic", "mujoco")


def run_trial(cfg: RunConfig, index: int, seed: int, objectives: tuple[str, ...],
              simulator: str = "kinematic") -> dict[str, Any]:
    """One paired trial (module docstring); needs a fresh process for a repeatable roadmap
    (OMPL's RNG is seeded once per process with ``seed``). Returns a JSON-ready dict.

    ``simulator``: ``"kinematic"`` (this module's guarded kinematic execution) or ``"mujoco"``
    (:class:`~.physics_trial.PhysicsTrial`: MuJoCo moves, senses and judges the lift)."""
    t0 = time.perf_counter()
    quiet_ompl()
    seed_ompl(seed)
    from ..grasp import closing, pregrasp, quality
    cfg = replace(cfg, seed=int(seed))
    # the cached-roadmap query keeps the roadmap's neighbour threshold
    replan = replace(cfg.replan, max_edge=cfg.planner.max_edge)
    setup = pipeline.build_setup(cfg)
    true_pose = sample_true_pose(setup.scene.object_pose, cfg, generator(seed, Stream.TRUE_POSE))
    query, _ = pipeline.first_query(cfg, setup)
    problem = query.problem
    belief, q_root, q_goal = problem.belief, problem.q_root, problem.q_goal
    pdef = query.definition(make_objective("path_length", query.si, problem, cfg.weights))
    t1 = time.perf_counter()
    session = RoadmapSession(query.si, pdef, cfg.planner)
    session.grow(cfg.planner.max_milestones, cfg.planner.time)
    roadmap = Roadmap.from_planner(session.planner, query.si, setup.hand, cfg.weights,
                                   setup.robot.arm_lower, setup.robot.arm_upper)
    build = time.perf_counter() - t1
    if simulator == "mujoco":
        from .physics_trial import PhysicsTrial as trial_class
    else:
        trial_class = ObjectiveTrial
    results = {name: trial_class(name, cfg, setup, roadmap, belief, true_pose, q_root, q_goal, seed, replan).run()
               for name in objectives}
    return {
        "trial": int(index),
        "seed": int(seed),
        "config": cfg.name,
        "simulator": simulator,
        "true_position": np.asarray(true_pose.translation).tolist(),
        "true_yaw": float(yaw_of(np.asarray(true_pose.rotation))),
        "initial_offset": float(np.linalg.norm(np.asarray(true_pose.translation) - np.asarray(belief.translations[0]))),
        "milestones": int(len(roadmap.vertices)),
        "edges": int(len(roadmap.edges)),
        "roadmap_build_time": float(build),
        "roadmap_cache_time": float(roadmap.cache_seconds),
        "seconds": float(time.perf_counter() - t0),
        "code_sha1": {m.__name__.rsplit(".", 1)[-1]: hashlib.sha1(Path(m.__file__).read_bytes()).hexdigest()[:12]
                      for m in (pregrasp, closing, quality)},
        "results": results,
    }


def run_trial_job(cfg: RunConfig, index: int, seed: int, objectives: tuple[str, ...],
                  simulator: str = "kinematic") -> dict[str, Any]:
    """A sweep job: :func:`run_trial` (the parent appends its record to the log)."""
    return run_trial(cfg, index, seed, objectives, simulator)


def parse_objectives(text: str, key: str = "--objectives") -> tuple[str, ...]:
    """``"information,nominal"`` -> a tuple of known, distinct objective names."""
    objectives = tuple(o.strip() for o in str(text).split(",") if o.strip())
    if not objectives:
        raise ConfigError(key, "needs at least one objective")
    for o in objectives:
        if o not in OBJECTIVE_NAMES:
            raise ConfigError(key, f"unknown objective {o!r}; valid: {', '.join(OBJECTIVE_NAMES)}")
    if len(set(objectives)) != len(objectives):
        raise ConfigError(key, f"repeated objective in {text!r}")
    return objectives


def run_trials(config: str | Path, trials: int, out: str | Path, objectives: tuple[str, ...],
               replans: int | None = None, workers: int = 1, simulator: str = "kinematic") -> int:
    """``trials`` paired trials of ``objectives`` on ``config`` into the folder ``out``.

    Everything is checked before any work: the numbers, the config, and the output folder (new,
    empty, or trials of the same config, which are resumed: :mod:`.outputs`). Each finished
    trial is appended to ``trials.jsonl`` by this process as soon as it ends; a torn last line
    left by a killed run is cut off (and reported) before anything is appended. ``replans``
    overrides ``trials.max_replans``. ``simulator``: ``"kinematic"`` or ``"mujoco"`` (recorded
    in every trial and in the folder's fingerprint: a folder of one is never resumed with the
    other). Returns the exit status: 0 if every trial completed.
    """
    from .sweep import SweepOptions, run_sweep

    n = validate.integer("--trials", trials, lo=1)
    workers = validate.integer("--workers", workers, lo=1)
    simulator = validate.choice("--simulator", simulator, SIMULATORS)
    if simulator == "mujoco":
        from ..sim.execute import require_mujoco
        require_mujoco("--simulator")
    cfg = load_config(config)
    if replans is not None:
        cfg = replace(cfg, trials=replace(cfg.trials, max_replans=validate.integer("--replans", replans, lo=0)))
    config_dict = {k: v for k, v in cfg.to_dict().items() if k != "output"}
    if simulator == "kinematic":   # the physics options do not change a kinematic trial
        config_dict.pop("simulation", None)
    else:
        config_dict["simulator"] = simulator
    target = claim(out, "trials", "--out", fingerprint(config_dict))
    out = target.path
    jsonl = out / "trials.jsonl"
    cut = jsonlog.repair(jsonl)
    if cut:
        print(f"{jsonl}: cut off a torn last line ({cut} bytes) left by an interrupted run; that trial runs again")
    done = read_trials(jsonl)
    target.open()
    todo = [i for i in range(n) if not (i in done and all(o in done[i]["results"] for o in objectives))]
    jobs = [dict(cfg=cfg, index=i, seed=trial_seed(cfg.seed, i), objectives=objectives, simulator=simulator)
            for i in todo]

    def log(record) -> None:
        if record.ok:
            jsonlog.append(jsonl, record.value)

    failed = []
    if jobs:
        try:
            records = run_sweep(run_trial_job, jobs, SweepOptions(backend="processes", workers=workers,
                                                                  description="trials"), on_record=log)
        except BaseException:          # Ctrl-C before the first trial ended: no folder left
            target.discard_if_unused(("trials.jsonl",))
            raise
        failed = [r for r in records if not r.ok]
        for r in failed:
            print(f"trial {r.args['index']} failed: {r.error}")
    done = read_trials(jsonl)
    trials_done = [done[i] for i in sorted(done) if i < n]
    max_replans = cfg.trials.max_replans
    summary = write_summary(trials_done, objectives, max_replans, out, requested=n, failed=len(failed))
    print(markdown(summary, objectives))
    print(f"trials: {n} requested, {len(trials_done)} completed ({len(todo) - len(failed)} new), "
          f"{len(failed)} failed; log {jsonl}; wrote summary.json, trials.csv, summary.md, summary.png in {out}")
    return 0 if not failed and len(trials_done) == n else 1
