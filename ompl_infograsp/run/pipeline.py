"""One planning run, from a validated config to a result: the paper's pipeline end to end.

robot + scene -> belief p^1..p^k -> pre-grasp goal by IK -> OMPL problem with the chosen objective
-> PRM/PRM* (or another planner) -> the fingers closed by IK -> the path evaluated with the
information objective's terms (J along the path, particle coverage), whatever objective planned.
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
from ..grasp.pregrasp import close_fingers, find_pregrasp, reach_in
from ..model.hand_kinematics import RigidHand
from ..planning.objective import InformationGainObjective, make_objective
from ..planning.planner import PlanResult, solve
from ..planning.problem import PlanningProblem
from ..model.robot import RobotModel, load_robot
from ..planning.sampler import install_hypothesis_sampler
from ..model.scene import Scene
from ..seeding import Stream, generator
from ..planning.space import make_space_information

#: numpy sub-streams of the run seed (named in ``seeding.Stream``)
STREAM_BELIEF, STREAM_GRASP, STREAM_SAMPLER = Stream.BELIEF, Stream.GRASP, Stream.SAMPLER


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


@dataclass
class Setup:
    """The objects a run builds once (a re-plan reuses them)."""

    robot: RobotModel
    scene: Scene
    checker: CollisionChecker
    si: ob.SpaceInformation
    hand: RigidHand


def joint_box(robot: RobotModel, q_root: np.ndarray | None = None, q_goal: np.ndarray | None = None, margin: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sampling bounds: the arm's limits within [-pi, pi], or the root-goal box widened by ``margin``."""
    lo = np.maximum(robot.arm_lower, -np.pi)
    hi = np.minimum(robot.arm_upper, np.pi)
    if margin is not None and q_root is not None and q_goal is not None:
        lo = np.maximum(lo, np.minimum(q_root, q_goal) - margin)
        hi = np.minimum(hi, np.maximum(q_root, q_goal) + margin)
    return lo, hi


def space_information(cfg: RunConfig, robot: RobotModel, checker: CollisionChecker, lo: np.ndarray, hi: np.ndarray) -> ob.SpaceInformation:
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


def restrict_to_query(cfg: RunConfig, setup: Setup, q_root: np.ndarray, q_goal: np.ndarray) -> None:
    """With ``planner.bounds_margin``, replace ``setup.si`` by one sampling the root-goal box."""
    if cfg.planner.bounds_margin is not None:
        box = joint_box(setup.robot, q_root, q_goal, cfg.planner.bounds_margin)
        setup.si = space_information(cfg, setup.robot, setup.checker, *box)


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
    check_edge_memory(cfg, robot, len(robot.sensors))
    scene = cfg.scene.build()
    checker = CollisionChecker(robot, scene)
    si = space_information(cfg, robot, checker, *joint_box(robot))
    return Setup(robot, scene, checker, si, RigidHand(robot))


def start_configuration(cfg: RunConfig, setup: Setup) -> np.ndarray:
    robot = setup.robot
    q = np.array(cfg.robot.start) if cfg.robot.start is not None else robot.q_start[robot.arm_idx_q]
    if q.shape != (len(robot.arm_idx_q),):
        raise ConfigError("robot.start", f"must be a list of {len(robot.arm_idx_q)} numbers (the arm joints of {robot.name}), got {len(q)}")
    if not setup.checker.is_valid_arm(q):
        raise ConfigError("robot.start", "the start configuration is in collision or outside the joint limits")
    return q


def sample_belief(cfg: RunConfig, scene: Scene) -> PoseBelief:
    return PoseBelief.sample(scene.object_pose, cfg.belief, generator(cfg.seed, STREAM_BELIEF))


def make_problem(cfg: RunConfig, setup: Setup, belief: PoseBelief, q_root: np.ndarray, q_goal: np.ndarray) -> PlanningProblem:
    robot = setup.robot
    return PlanningProblem(robot, setup.scene, belief, cfg.observation, q_root, q_goal, robot.q_hand_open)


def use_sampler(cfg: RunConfig, setup: Setup, problem: PlanningProblem) -> None:
    """Install ``cfg.sampler`` on ``setup.si`` for this query (before any planner is set up)."""
    if cfg.sampler.type != "uniform":
        jac = setup.hand.palm_jacobian(problem.q_goal)
        install_hypothesis_sampler(setup.si, cfg.sampler, problem.q_goal, jac, problem.belief.translations,
                                   generator(cfg.seed, STREAM_SAMPLER))


def prepare_query(cfg: RunConfig, setup: Setup, belief: PoseBelief, q_root: np.ndarray, q_goal: np.ndarray) -> PlanningProblem:
    """The query's SpaceInformation, problem and roadmap sampler, in the order they need:
    :func:`restrict_to_query` replaces ``setup.si``, so the sampler goes on the new one."""
    restrict_to_query(cfg, setup, q_root, q_goal)
    problem = make_problem(cfg, setup, belief, q_root, q_goal)
    use_sampler(cfg, setup, problem)
    return problem


def problem_definition(si: ob.SpaceInformation, q_root: np.ndarray, q_goal: np.ndarray, objective: ob.OptimizationObjective) -> ob.ProblemDefinition:
    space = si.getStateSpace()
    s, g = space.allocState(), space.allocState()
    for i, (a, b) in enumerate(zip(q_root, q_goal)):
        s[i], g[i] = float(a), float(b)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(s, g)
    pdef.setOptimizationObjective(objective)
    return pdef


def evaluate_path(evaluator: InformationGainObjective, path: np.ndarray) -> PathEvaluation:
    """J per edge, the information-objective edge costs and the particle coverage of ``path``."""
    problem = evaluator.problem
    terms = [evaluator.edge_terms(a, b) for a, b in zip(path[:-1], path[1:])]
    dense = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        dense.append(evaluator.waypoints(a, b)[1:])
    dense_q = np.concatenate(dense) if len(path) else np.zeros((0, evaluator.n))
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
class RunOutcome:
    """Everything a run produced (``results.py`` turns it into result.json)."""

    config: RunConfig
    setup: Setup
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


def run(cfg: RunConfig, setup: Setup | None = None) -> RunOutcome:
    """Plan one reach-to-grasp for ``cfg`` (OMPL's RNG must already be seeded)."""
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    setup = setup or build_setup(cfg)
    timing["setup"] = time.perf_counter() - t0
    q_root = start_configuration(cfg, setup)
    belief = sample_belief(cfg, setup.scene)
    t1 = time.perf_counter()
    candidates = find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp, generator(cfg.seed, STREAM_GRASP), q_root)
    q_goal = np.asarray(candidates[0].q_arm, dtype=float)
    timing["goal_ik"] = time.perf_counter() - t1
    problem = prepare_query(cfg, setup, belief, q_root, q_goal)
    objective = make_objective(cfg.objective, setup.si, problem, cfg.weights)
    pdef = problem_definition(setup.si, q_root, q_goal, objective)
    plan = solve(setup.si, pdef, cfg.planner, cfg.objective)
    timing["planning"] = plan.planning_time
    evaluation, closure, terms = None, None, {}
    if plan.status != "failed":
        evaluator = objective if isinstance(objective, InformationGainObjective) and objective.information else InformationGainObjective(setup.si, problem, cfg.weights)
        evaluation = evaluate_path(evaluator, plan.path)
        terms = {
            "information_cost": float(evaluation.edge_costs.sum()),
            "d_bound_sum": float(evaluation.d_bound.sum()),
            "J_mean": float(evaluation.J_edges.mean()) if len(evaluation.J_edges) else 1.0,
            "J_min": float(evaluation.J_edges.min()) if len(evaluation.J_edges) else 1.0,
        }
        t2 = time.perf_counter()
        if plan.status == "exact":
            approach = reach_in(setup.robot, plan.path[-1], cfg.grasp.reach_in_distance, cfg.grasp)
            q_close = approach[-1] if len(approach) else plan.path[-1]
            closure = close_fingers(setup.robot, setup.scene.object_pose, setup.scene.object_shape, q_close, cfg.grasp)
        timing["finger_closing"] = time.perf_counter() - t2
    timing["total"] = time.perf_counter() - t0
    return RunOutcome(cfg, setup, belief, q_root, q_goal, candidates, plan, evaluation, closure, objective, terms, timing)
