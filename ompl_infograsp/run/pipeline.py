"""One planning run, from a validated config to a result: the paper's pipeline end to end.

robot + scene -> belief p^1..p^k -> pre-grasp goal by IK -> OMPL problem with the chosen objective
-> PRM/PRM* (or another planner) -> the fingers closed by IK -> the path evaluated with the
information objective's terms (J along the path, particle coverage), whatever objective planned.

Two frozen objects carry a run: the :class:`Setup` (robot, scene, collision checker, hand, the
full-box :class:`~ompl_infograsp.planning.space.ArmSpace`), built once by :func:`build_setup`, and
a :class:`Query` (its own SpaceInformation with the query's sampling box and roadmap sampler, the
:class:`~ompl_infograsp.planning.problem.PlanningProblem`), returned by :func:`prepare_query`
without touching the set-up. :func:`first_query` is the steps every orchestrator shares (start
configuration, belief, pre-grasp goal, query): :func:`run` here, ``experiments.trials.run_trial``
and ``experiments.bench.bench_job`` (through :func:`run`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob

from ..belief.particles import PoseBelief
from ..model.collision import CollisionChecker
from .config import RunConfig
from ..geometry.distances import sensor_object_distances
from ..errors import ConfigError, ModelError
from ..grasp.closing import close_fingers
from ..grasp.pregrasp import GraspCandidate, find_pregrasp, reach_in
from ..grasp.quality import GraspVerdict, judge_robot_grasp
from ..model.hand_kinematics import RigidHand
from ..planning.objective import InformationGainObjective, make_objective
from ..planning.planner import PlanResult, solve
from ..planning.problem import PlanningProblem
from ..model.robot import RobotModel, load_robot
from ..planning.sampler import HypothesisValidStateSampler, install_hypothesis_sampler
from ..planning.smoothing import SmoothingResult, motion_is_valid, smooth_for_objective
from ..planning.timing import TimedTrajectory, time_path, velocity_limits
from ..model.scene import Scene
from ..model.shapes import grasp_centre
from ..seeding import Stream, generator
from ..planning.space import ArmSpace, arm_state, dense_path, make_space_information

#: numpy sub-streams of the run seed (named in ``seeding.Stream``)
STREAM_BELIEF, STREAM_GRASP, STREAM_SAMPLER = Stream.BELIEF, Stream.GRASP, Stream.SAMPLER
STREAM_SMOOTHING = Stream.SMOOTHING


@dataclass(frozen=True)
class PathEvaluation:
    """The path's terms under the information objective, whichever objective planned it."""

    dense: np.ndarray  # (W, n_arm) arm waypoints at the objective's edge_step
    J_edges: np.ndarray  # J per planner edge
    edge_costs: np.ndarray  # w(x, x') per edge under the information objective
    d_bound: np.ndarray
    coverage: float  # fraction of particles p^2..p^k some sensor came within d_max of
    touched: np.ndarray  # (K,) bool: particle i came within d_max of a sensor
    joint_length: float  # joint-space length of the path [rad]
    palm_length: float  # workspace length of the palm's path [m]


@dataclass(frozen=True)
class Setup:
    """The objects a run builds once (every query and re-plan reuses them, none changes them).

    ``space``: the SpaceInformation over the arm's whole joint box (a query with
    ``planner.bounds_margin`` or a roadmap sampler gets its own: :func:`prepare_query`).
    """

    robot: RobotModel
    scene: Scene
    checker: CollisionChecker
    space: ArmSpace
    hand: RigidHand

    @property
    def si(self) -> ob.SpaceInformation:
        """The full-box SpaceInformation (for objectives evaluated outside a planner query)."""
        return self.space.si


@dataclass(frozen=True)
class Query:
    """One planning query, fixed: its own :class:`ArmSpace` (sampling box, roadmap sampler, the
    validity checker counting its collision checks), the :class:`PlanningProblem` (root, goal,
    belief) and the roadmap samplers made so far (``samplers``: appended to by OMPL's allocator
    while a planner runs; empty with ``sampler.type: uniform``)."""

    space: ArmSpace
    problem: PlanningProblem
    samplers: list[HypothesisValidStateSampler]

    @property
    def si(self) -> ob.SpaceInformation:
        return self.space.si

    @property
    def collision_checks(self) -> int:
        """Validity checks made through this query's SpaceInformation so far."""
        return self.space.validity.calls

    def definition(self, objective: ob.OptimizationObjective) -> ob.ProblemDefinition:
        """OMPL's ProblemDefinition of this query under ``objective`` (:func:`problem_definition`)."""
        return problem_definition(self.si, self.problem.q_root, self.problem.q_goal, objective)


@dataclass(frozen=True)
class Goal:
    """The pre-grasp goal of a run: the IK candidates (best first), the goal configuration (the
    first's arm joints) and the IK's wall time."""

    candidates: list[GraspCandidate]
    q: np.ndarray
    seconds: float


def joint_box(robot: RobotModel, q_root: np.ndarray | None = None, q_goal: np.ndarray | None = None, margin: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sampling bounds: the arm's limits within [-pi, pi], or the root-goal box widened by ``margin``.
    Given a root and a goal, the box always holds both: a joint whose limits go beyond [-pi, pi]
    (a +-2 pi wrist) may start outside [-pi, pi], and OMPL drops a start outside its bounds."""
    lo = np.maximum(robot.arm_lower, -np.pi)
    hi = np.minimum(robot.arm_upper, np.pi)
    if q_root is not None and q_goal is not None:
        ends_lo, ends_hi = np.minimum(q_root, q_goal), np.maximum(q_root, q_goal)
        if margin is not None:
            lo = np.maximum(lo, ends_lo - margin)
            hi = np.minimum(hi, ends_hi + margin)
        lo, hi = np.minimum(lo, ends_lo), np.maximum(hi, ends_hi)
    return lo, hi


def space_information(cfg: RunConfig, robot: RobotModel, checker: CollisionChecker, lo: np.ndarray, hi: np.ndarray) -> ArmSpace:
    """OMPL's SpaceInformation on the box [lo, hi], checking motions every ``collision_step`` rad."""
    resolution = float(cfg.planner.collision_step / np.linalg.norm(hi - lo))
    return make_space_information(robot, checker, lo, hi, resolution=min(resolution, 0.5), max_edge=cfg.planner.max_edge)


def model_files(robot: RobotModel) -> dict[str, str]:
    """The robot description and the model files it names (for result.json)."""
    from ..model.resources import resolve

    spec = robot.spec
    files = {"description": str(robot.spec_path)}
    for part in ("arm", "hand"):
        for key in ("urdf", "srdf", "collision"):
            if key in spec.get(part, {}):
                files[f"{part}_{key}"] = str(resolve(spec[part][key], robot.spec_path.parent))
    if "srdf" in spec:
        files["srdf"] = str(resolve(spec["srdf"], robot.spec_path.parent))
    return files


#: Largest working set one edge's J may need (distances, h and temporaries over W x S x k).
EDGE_MEMORY_BUDGET = 4 * 2**30


def check_edge_memory(cfg: RunConfig, robot: RobotModel, sensors: int) -> None:
    """Refuse, before any work, a config whose longest possible edge would need more memory for
    J (Eq. 3) than :data:`EDGE_MEMORY_BUDGET`: W waypoints (edge length / ``edge_step``) x S
    sensors x k particles, a few float64 arrays of that size."""
    lo, hi = joint_box(robot)
    longest = cfg.planner.max_edge if cfg.planner.max_edge is not None else float(np.linalg.norm(hi - lo))
    waypoints = math.ceil(longest / cfg.weights.edge_step) + 1
    need = 4 * 8 * waypoints * sensors * cfg.belief.k
    if need > EDGE_MEMORY_BUDGET:
        raise ConfigError(
            "objective.edge_step",
            f"edges up to {longest:.2f} rad at edge_step {cfg.weights.edge_step:g} with belief.k = "
            f"{cfg.belief.k} and {sensors} sensors would need {need / 2**30:.1f} GiB per edge (limit "
            f"{EDGE_MEMORY_BUDGET / 2**30:.0f} GiB); raise edge_step, lower belief.k or set planner.max_edge",
        )


def build_setup(cfg: RunConfig) -> Setup:
    try:
        robot = load_robot(cfg.robot.description)
    except ModelError as exc:
        raise ConfigError("robot.description", str(exc)) from None
    if not robot.sensors:       # the objectives, the belief update and the grasp criteria all need them
        raise ConfigError("robot.description", f"{cfg.robot.description}: sensors: the robot has no tactile "
                          "sensor (give at least one: {name, frame, radius})")
    check_edge_memory(cfg, robot, len(robot.sensors))
    cfg.timing.acceleration_limits(len(robot.arm_idx_q))   # a per-joint list must fit the arm (before any work)
    scene = cfg.scene.build()
    checker = CollisionChecker(robot, scene)
    space = space_information(cfg, robot, checker, *joint_box(robot))
    return Setup(robot, scene, checker, space, RigidHand(robot))


def start_configuration(cfg: RunConfig, setup: Setup) -> np.ndarray:
    robot = setup.robot
    q = np.array(cfg.robot.start) if cfg.robot.start is not None else robot.q_start[robot.arm_idx_q]
    if q.shape != (len(robot.arm_idx_q),):
        raise ConfigError("robot.start", f"must be a list of {len(robot.arm_idx_q)} numbers (the arm joints of {robot.name}), got {len(q)}")
    if not setup.checker.is_valid_arm(q):
        raise ConfigError("robot.start", start_problem(robot, setup.checker, q))
    return q


def start_problem(robot: RobotModel, checker: CollisionChecker, q_arm: np.ndarray) -> str:
    """Why ``q_arm`` (hand open) is no valid start: the joints beyond their limits, else the
    colliding pairs (geometry names; the object and the table by name)."""
    out = [f"{n} = {v:g} outside [{lo:g}, {hi:g}]" for n, v, lo, hi in
           zip(robot.arm_joint_names, q_arm, robot.arm_lower, robot.arm_upper) if not lo <= v <= hi]
    if out:
        return "outside the joint limits: " + "; ".join(out)
    pairs = checker.colliding_pairs(robot.full_q(q_arm))
    shown = ", ".join(f"{a}-{b}" for a, b in pairs[:4]) + (f" and {len(pairs) - 4} more" if len(pairs) > 4 else "")
    return f"the start configuration is in collision ({shown})" if pairs else "the start configuration is in collision"


def sample_belief(cfg: RunConfig, scene: Scene) -> PoseBelief:
    return PoseBelief.sample(scene.object_pose, cfg.belief, generator(cfg.seed, STREAM_BELIEF))


def make_problem(cfg: RunConfig, setup: Setup, belief: PoseBelief, q_root: np.ndarray, q_goal: np.ndarray) -> PlanningProblem:
    """The :class:`PlanningProblem` root -> goal under ``belief`` (hand open during the reach)."""
    robot = setup.robot
    return PlanningProblem(robot, setup.scene, belief, cfg.observation, q_root, q_goal, robot.q_hand_open)


def query_space(cfg: RunConfig, setup: Setup, q_root: np.ndarray, q_goal: np.ndarray) -> ArmSpace:
    """The query's SpaceInformation: with ``planner.bounds_margin``, a new one on the root-goal
    box widened by the margin; without it, a new one on the full box (widened to hold the root and
    the goal) if a roadmap sampler will be installed on it or the root or goal lies outside the
    set-up's box; otherwise the set-up's own (nothing is installed on it)."""
    if cfg.planner.bounds_margin is not None:
        box = joint_box(setup.robot, q_root, q_goal, cfg.planner.bounds_margin)
        return space_information(cfg, setup.robot, setup.checker, *box)
    box = joint_box(setup.robot, q_root, q_goal)
    if cfg.sampler.type != "uniform" or not np.array_equal(np.stack(box), np.stack(joint_box(setup.robot))):
        return space_information(cfg, setup.robot, setup.checker, *box)
    return setup.space


def prepare_query(cfg: RunConfig, setup: Setup, belief: PoseBelief, q_root: np.ndarray, q_goal: np.ndarray) -> Query:
    """The :class:`Query` root -> goal under ``belief``: its SpaceInformation (:func:`query_space`),
    the problem, and ``cfg.sampler`` installed on that SpaceInformation (never on the set-up's)."""
    space = query_space(cfg, setup, q_root, q_goal)
    problem = make_problem(cfg, setup, belief, q_root, q_goal)
    samplers: list[HypothesisValidStateSampler] = []
    if cfg.sampler.type != "uniform":
        jac = setup.hand.palm_jacobian(problem.q_goal)
        samplers = install_hypothesis_sampler(space.si, cfg.sampler, problem.q_goal, jac, problem.belief.translations,
                                              generator(cfg.seed, STREAM_SAMPLER), problem.belief.rotations,
                                              grasp_centre(setup.scene.object_shape))
    return Query(space, problem, samplers)


def pregrasp_goal(cfg: RunConfig, setup: Setup, q_root: np.ndarray) -> Goal:
    """The pre-grasp by IK on the set-up's scene (object at p^1), seeded by ``Stream.GRASP``."""
    t0 = time.perf_counter()
    candidates = find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp, generator(cfg.seed, STREAM_GRASP), q_root,
                               cfg.grasp_quality)
    return Goal(candidates, np.asarray(candidates[0].q_arm, dtype=float), time.perf_counter() - t0)


def first_query(cfg: RunConfig, setup: Setup) -> tuple[Query, Goal]:
    """The steps every run starts with: the start configuration x_root, the belief p^1..p^k
    (``Stream.BELIEF``), the pre-grasp goal (:func:`pregrasp_goal`) and the query."""
    q_root = start_configuration(cfg, setup)
    belief = sample_belief(cfg, setup.scene)
    goal = pregrasp_goal(cfg, setup, q_root)
    return prepare_query(cfg, setup, belief, q_root, goal.q), goal


def problem_definition(si: ob.SpaceInformation, q_root: np.ndarray, q_goal: np.ndarray, objective: ob.OptimizationObjective) -> ob.ProblemDefinition:
    """OMPL's ProblemDefinition root -> goal on ``si`` under ``objective``."""
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(arm_state(si, q_root), arm_state(si, q_goal))
    pdef.setOptimizationObjective(objective)
    return pdef


def evaluate_path(evaluator: InformationGainObjective, path: np.ndarray) -> PathEvaluation:
    """J per edge, the information-objective edge costs and the particle coverage of ``path``."""
    problem = evaluator.problem
    terms = [evaluator.edge_terms(a, b) for a, b in zip(path[:-1], path[1:])]
    dense_q = dense_path(path, evaluator.weights.edge_step) if len(path) else np.zeros((0, evaluator.n))
    pos, rot = evaluator.hand.palm_batch(dense_q)
    centres = evaluator.hand.sensor_centres(pos, rot)
    belief = problem.belief
    d = sensor_object_distances(centres, evaluator.hand.sensor_radii, belief.rotations, belief.translations, problem.scene.object_shape)
    touched = (d <= problem.observation.d_max).any(axis=(0, 1)) if len(dense_q) else np.zeros(belief.k, bool)
    coverage = float(touched[1:].mean()) if belief.k > 1 else 0.0
    return PathEvaluation(
        dense=dense_q,
        J_edges=np.array([t.J for t in terms]),
        edge_costs=np.array([t.cost for t in terms]),
        d_bound=np.array([t.d_bound for t in terms]),
        coverage=coverage,
        touched=touched,
        joint_length=float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0,
        palm_length=float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum()) if len(pos) > 1 else 0.0,
    )


@dataclass(frozen=True)
class Execution:
    """The executable trajectory of a run (issue 15): the planned path smoothed under the planning
    objective (:mod:`~ompl_infograsp.planning.smoothing`; the raw path when ``smoothing.enabled``
    is false) and timed with TOPP-RA (:mod:`~ompl_infograsp.planning.timing`), and the raw path's
    timing and evaluation for the before/after report.

    ``path`` (N', n_arm): the executed waypoints; ``evaluation``: its terms under the information
    objective (coverage, lengths); ``trajectory`` / ``raw_trajectory``: the timed executed / raw
    path; ``samples_valid``: every sample of ``trajectory`` and the straight motion between
    consecutive samples (at ``smoothing.collision_step``) is collision-free.
    """

    path: np.ndarray
    smoothing: SmoothingResult | None
    evaluation: PathEvaluation
    trajectory: TimedTrajectory
    raw_trajectory: TimedTrajectory
    samples_valid: bool
    seconds: float


def touched_along(evaluator: InformationGainObjective):
    """``touched(q_a, q_b)`` -> (K,) bool: particle i comes within d_max of a sensor along the
    straight motion, at the objective's ``edge_step`` waypoints (as :func:`evaluate_path`'s
    coverage, which is the union over the path's edges)."""
    problem, hand = evaluator.problem, evaluator.hand
    belief, shape, d_max = problem.belief, problem.scene.object_shape, problem.observation.d_max
    step = evaluator.weights.edge_step

    def touched(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        from ..planning.space import interpolate

        pos, rot = hand.palm_batch(interpolate(q_a, q_b, step))
        d = sensor_object_distances(hand.sensor_centres(pos, rot), hand.sensor_radii, belief.rotations,
                                    belief.translations, shape)
        return (d <= d_max).any(axis=(0, 1))

    return touched


def make_execution(cfg: RunConfig, setup: Setup, query: Query, objective: ob.OptimizationObjective,
                   evaluator: InformationGainObjective, plan: PlanResult, raw_evaluation: PathEvaluation) -> Execution:
    """Smooth ``plan.path`` under the planning ``objective`` (``Stream.SMOOTHING``), then time the
    raw and the smoothed path (``cfg.timing``, the URDF's velocity limits)."""
    t0 = time.perf_counter()
    step = min(cfg.smoothing.collision_step, cfg.planner.collision_step)
    valid = setup.checker.is_valid_arm
    smoothing = None
    path = plan.path
    if cfg.smoothing.enabled and len(plan.path) > 2:
        smoothing = smooth_for_objective(plan.path, objective, query.si, valid, cfg.smoothing,
                                         generator(cfg.seed, STREAM_SMOOTHING), step, cfg.planner.max_edge,
                                         touched_along(evaluator))
        path = smoothing.path
    evaluation = evaluate_path(evaluator, path) if smoothing is not None else raw_evaluation
    limits = velocity_limits(setup.robot, cfg.timing)
    a_max = cfg.timing.acceleration_limits(len(setup.robot.arm_idx_q))
    raw_traj = time_path(plan.path, limits.limits, a_max, cfg.timing, limits.fallbacks)
    traj = time_path(path, limits.limits, a_max, cfg.timing, limits.fallbacks) if smoothing is not None else raw_traj
    ok = all(valid(q) for q in traj.q) and all(motion_is_valid(a, b, valid, step) for a, b in zip(traj.q[:-1], traj.q[1:]))
    return Execution(np.asarray(path), smoothing, evaluation, traj, raw_traj, bool(ok), time.perf_counter() - t0)


@dataclass(frozen=True)
class RunOutcome:
    """Everything a run produced (``results.py`` turns it into result.json)."""

    config: RunConfig
    setup: Setup
    query: Query
    belief: PoseBelief
    q_root: np.ndarray
    q_goal: np.ndarray
    grasp_candidates: list
    plan: PlanResult
    evaluation: PathEvaluation | None
    closure: Any | None
    objective: ob.OptimizationObjective
    objective_terms: dict[str, float]
    timing: dict[str, float]
    execution: Execution | None = None
    verdict: GraspVerdict | None = None       # the robot's grasp criterion on the closed grasp (p^1)


def run(cfg: RunConfig, setup: Setup | None = None, execute: bool = True) -> RunOutcome:
    """Plan one reach-to-grasp for ``cfg`` (OMPL's RNG must already be seeded). ``execute``: also
    smooth and time the path (:func:`make_execution`; the planned path itself is unchanged)."""
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    setup = setup or build_setup(cfg)
    timing["setup"] = time.perf_counter() - t0
    query, goal = first_query(cfg, setup)
    timing["goal_ik"] = goal.seconds
    problem = query.problem
    objective = make_objective(cfg.objective, query.si, problem, cfg.weights)
    plan = solve(query.si, query.definition(objective), cfg.planner, cfg.objective)
    timing["planning"] = plan.planning_time
    evaluation, closure, terms, execution, verdict = None, None, {}, None, None
    if plan.status != "failed":
        evaluator = objective if isinstance(objective, InformationGainObjective) and objective.information else InformationGainObjective(query.si, problem, cfg.weights)
        evaluation = evaluate_path(evaluator, plan.path)
        terms = {
            "information_cost": float(evaluation.edge_costs.sum()),
            "d_bound_sum": float(evaluation.d_bound.sum()),
            "J_mean": float(evaluation.J_edges.mean()) if len(evaluation.J_edges) else 1.0,
            "J_min": float(evaluation.J_edges.min()) if len(evaluation.J_edges) else 1.0,
        }
        if execute:
            execution = make_execution(cfg, setup, query, objective, evaluator, plan, evaluation)
            timing["smoothing_and_timing"] = execution.seconds
        t2 = time.perf_counter()
        if plan.status == "exact":
            approach = reach_in(setup.robot, plan.path[-1], cfg.grasp.reach_in_distance, cfg.grasp)
            q_close = approach[-1] if len(approach) else plan.path[-1]
            closure = close_fingers(setup.robot, setup.scene.object_pose, setup.scene.object_shape, q_close, cfg.grasp)
            pose = setup.scene.object_pose
            verdict = judge_robot_grasp(setup.robot, setup.robot.sensor_positions(closure.q), pose.rotation,
                                        pose.translation, setup.scene.object_shape, cfg.grasp_quality)
        timing["finger_closing"] = time.perf_counter() - t2
    timing["total"] = time.perf_counter() - t0
    return RunOutcome(cfg, setup, query, problem.belief, problem.q_root, problem.q_goal, goal.candidates, plan,
                      evaluation, closure, objective, terms, timing, execution, verdict)
