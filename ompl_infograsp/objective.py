"""The information-gain optimisation objective (Eq. 2) and the objectives it is compared with.

``InformationGainObjective`` is a direct subclass of ``ompl.base.OptimizationObjective`` (a Python
``stateCost`` on a ``StateCostIntegralObjective`` subclass is never called by OMPL 2.0.1), whose
``motionCost`` is the paper's edge cost c2-bar:

    c2-bar(x, x') = delta * J(x, u, p^{1:k}) * d_bound(x, x') + beta * d_Q(x', goal) + gamma * d_cfg(x)

**Symmetric edge weights.** OMPL's PRM stores one weight per undirected edge, computed once as
``motionCost(neighbour, new)``, so a cost with end-state terms would be wrong for half the edges.
We use the trapezoidal form

    w(x, x') = delta * J_eff * d_bound + beta * (d_Q(x) + d_Q(x')) / 2 + gamma * (d_cfg(x) + d_cfg(x')) / 2,

symmetric because J and d_bound are (the edge's waypoints are the same set both ways). Along any
path root = v_0, ..., v_n = goal, the sum of w differs from the sum of the directed c2-bar by the
constant ``beta * d_Q(root) / 2 - gamma * (d_cfg(root) - d_cfg(goal)) / 2`` (every interior node
is counted once in both; d_Q(goal) = 0), which is the same for every path: the two searches have
the same optimal paths, and PRM's A* optimises the paper's cost exactly.

**J floor.** ``J_eff = j_floor + (1 - j_floor) * J`` keeps every edge's length term at least
``j_floor`` of its length, so that no edge is free and the heuristic below stays informative.

**Admissible heuristic** (``motionCostHeuristic``), built from c1-bar (Eq. 1): c1-bar's
``alpha * d(x, x_root)`` is the cost-to-come, which A* tracks exactly; its goal and joint-limit
terms give the lower bound

    h(x, y) = delta * J_min * (d(x, y) + joint_weight * |q_x - q_y|) + beta * (d_Q(x) + d_Q(y)) / 2
              + gamma * (d_cfg(x) + d_cfg(y)) / 2,

with ``J_min = j_floor`` (1 for the nominal objective). It never exceeds the cost of a path from x
to y: the hand's travel along a path is at least the SE(3) distance of its ends (triangle
inequality), and the first and last edges carry at least half of ``d_Q``/``d_cfg`` at x and y. It
is 0 from a state to itself and positive between distinct states, which PRM's A* fallback needs.

``make_objective`` selects by name: ``information`` (Eq. 2), ``nominal`` (the paper's
uncertainty-free c2: J = 1 and d in place of d_Q) and ``path_length`` (OMPL's stock
``PathLengthOptimizationObjective``), so every comparison goes through one code path.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
from ompl import base as ob

from .distances import ParticleFrames, bounding_radius, particle_sphere
from .errors import ConfigError
from .hand_kinematics import RigidHand
from .metrics import GoalDistance, d_bound, hand_travel, joint_limit_penalty, se3_distance
from .problem import PlanningProblem

OBJECTIVE_NAMES: tuple[str, ...] = ("information", "nominal", "path_length")


@dataclass(frozen=True)
class ObjectiveWeights:
    """Weights and scales of Eqs. 1-2 (config section ``objective``).

    alpha, beta, gamma, delta: the paper's weights (>= 0). ``rotation_weight`` [m/rad] turns hand
    rotation into length in d and d_Q; ``joint_weight`` [m/rad] is d_bound's joint-space share;
    ``j_floor`` in [0, 1) bounds J_eff below; ``position_floor`` [m] regularises Q in d_Q;
    ``cfg_margin`` [rad] is d_cfg's band near a joint limit; ``edge_step`` [rad] is the largest
    joint step between the waypoints at which J is evaluated along an edge.
    """

    alpha: float = 1.0
    beta: float = 1.0
    gamma: float = 1.0
    delta: float = 1.0
    rotation_weight: float = 0.1
    joint_weight: float = 0.05
    j_floor: float = 0.05
    position_floor: float = 0.0025
    cfg_margin: float = 0.3
    edge_step: float = 0.05

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"objective.{f.name}", f"must be a finite number, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("alpha", "beta", "gamma", "delta", "rotation_weight", "joint_weight"):
            if getattr(self, name) < 0:
                raise ConfigError(f"objective.{name}", f"must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.j_floor < 1.0:
            raise ConfigError("objective.j_floor", f"must be in [0, 1), got {self.j_floor}")
        for name in ("position_floor", "cfg_margin", "edge_step"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"objective.{name}", f"must be > 0, got {getattr(self, name)}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class EdgeTerms:
    """The terms of one edge's cost, for reports: J, J_eff, d_bound, d_Q and d_cfg at both ends."""

    J: float
    J_eff: float
    d_bound: float
    d_Q_a: float
    d_Q_b: float
    d_cfg_a: float
    d_cfg_b: float
    cost: float
    waypoints: int


def _values(state, n: int) -> np.ndarray:
    return np.array([state[i] for i in range(n)])


class InformationGainObjective(ob.OptimizationObjective):
    """c2-bar (Eq. 2) as an OMPL objective; with ``information=False`` the nominal c2.

    Counters ``motion_cost_calls``, ``heuristic_calls`` and ``broad_phase_skips`` let tests and
    benchmarks see what OMPL asked for.
    """

    def __init__(
        self,
        si: ob.SpaceInformation,
        problem: PlanningProblem,
        weights: ObjectiveWeights | None = None,
        information: bool = True,
        broad_phase: bool = True,
    ) -> None:
        super().__init__(si)
        self.problem = problem
        self.weights = w = weights or ObjectiveWeights()
        self.information = information
        self.broad_phase = broad_phase
        self.n = len(problem.robot.arm_idx_q)
        self.hand = RigidHand(problem.robot, problem.q_hand)
        self.lower = np.asarray(problem.robot.arm_lower, dtype=float)
        self.upper = np.asarray(problem.robot.arm_upper, dtype=float)
        belief = problem.belief
        self._rotations = np.ascontiguousarray(belief.rotations)
        self._translations = np.ascontiguousarray(belief.translations)
        self._shape = problem.scene.object_shape
        self._frames = ParticleFrames(self._rotations, self._translations, self._shape)
        # Broad phase: a sensor can be within d_max of a particle only if the palm is within
        # `near` of its origin, hence within `near + rho` of the centre of all particle origins.
        near = self.hand.reach_radius + problem.observation.d_max + bounding_radius(self._shape)
        self._centre, rho = particle_sphere(self._translations)
        self._reach2 = (near + rho) ** 2
        # per sensor centre: within this of the particles' centre, or no particle in range
        row_reach = bounding_radius(self._shape) + problem.observation.d_max + float(self.hand.sensor_radii.max()) + rho
        self._row_reach2 = row_reach**2
        self._radii_cols: dict[int, np.ndarray] = {}
        goal_pos, goal_rot = self.hand.palm(problem.q_goal)
        self.goal_distance = GoalDistance(
            goal_pos,
            goal_rot,
            belief.covariance if information else None,
            w.position_floor,
            w.rotation_weight,
        )
        self.j_min = w.j_floor if information else 1.0
        self._node_cache: dict[bytes, tuple[np.ndarray, np.ndarray, float, float]] = {}
        self.motion_cost_calls = 0
        self.heuristic_calls = 0
        self.broad_phase_skips = 0
        self.setCostThreshold(ob.Cost(0.0))

    # -- per-node terms ---------------------------------------------------------------------
    def node(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Palm position, rotation, d_Q(x, goal) and d_cfg(x) at an arm configuration (cached)."""
        key = q.tobytes()
        hit = self._node_cache.get(key)
        if hit is None:
            pos, rot = self.hand.palm(q)
            hit = (
                pos,
                rot,
                self.goal_distance(pos, rot),
                joint_limit_penalty(q, self.lower, self.upper, self.weights.cfg_margin),
            )
            if len(self._node_cache) > 200_000:
                self._node_cache.clear()
            self._node_cache[key] = hit
        return hit

    def node_cost(self, q: np.ndarray) -> float:
        """c1-bar (Eq. 1): alpha d(x, x_root) + beta d_Q(x, goal) + gamma d_cfg(x)."""
        w = self.weights
        pos, rot, dq, dcfg = self.node(np.asarray(q, dtype=float))
        rpos, rrot, _, _ = self.node(self.problem.q_root)
        d_root = float(se3_distance(pos, rot, rpos, rrot, w.rotation_weight))
        return w.alpha * d_root + w.beta * dq + w.gamma * dcfg

    # -- per-edge terms ---------------------------------------------------------------------
    def waypoints(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """Arm waypoints along the straight joint-space edge, at most ``edge_step`` apart."""
        delta = q_b - q_a
        steps = max(1, math.ceil(float(np.abs(delta).max()) / self.weights.edge_step))
        return q_a + np.multiply.outer(np.arange(steps + 1) / steps, delta)

    def information_factor(self, palm_pos: np.ndarray, palm_rot: np.ndarray) -> float:
        """J (Eq. 3) along waypoints given by their palm placements; 1 if nothing can be touched.

        Broad phase (exact: it only skips edges where every h is 0, so J = 1): the palm never
        comes within reach of the sphere around all particle origins. Otherwise every sensor's
        distance to every particle at every waypoint (:class:`ParticleFrames`, one GEMM) and J
        by :meth:`ObservationModel.information_factor_rows`.
        """
        if not self.information or len(self._translations) < 2:
            return 1.0
        if self.broad_phase and not self.palm_in_reach(palm_pos).any():
            self.broad_phase_skips += 1
            return 1.0
        centres = self.hand.sensor_centres(palm_pos, palm_rot)
        d = self._frames.point_distances(centres.reshape(-1, 3))
        d -= self._radii_column(len(palm_pos))
        return self.problem.observation.information_factor_rows(d)

    def information_factors(self, palm_pos: np.ndarray, palm_rot: np.ndarray, offsets: np.ndarray,
                            max_rows: int = 100_000) -> np.ndarray:
        """J (Eq. 3) of many edges at once (no broad phase): edge e's waypoints are rows
        ``offsets[e]:offsets[e + 1]`` of ``palm_pos`` (N, 3) / ``palm_rot`` (N, 3, 3).

        The same values as :meth:`information_factor` edge by edge (tested), with the distances,
        ``h`` and ``Phi`` of all edges in one pass per chunk of about ``max_rows`` (waypoint,
        sensor) rows: what a re-plan on a cached roadmap needs for thousands of edges.
        """
        offsets = np.asarray(offsets, dtype=np.int64)
        n_edges = len(offsets) - 1
        out = np.ones(n_edges)
        k = len(self._translations)
        if not self.information or k < 2 or n_edges == 0:
            return out
        obs = self.problem.observation
        n_s = len(self.hand.sensor_radii)
        start = 0
        while start < n_edges:
            # the most edges whose rows fit in max_rows (at least one)
            stop = int(np.searchsorted(offsets, offsets[start] + max_rows // n_s, side="right")) - 1
            stop = min(max(stop, start + 1), n_edges)
            lo, hi = offsets[start], offsets[stop]
            centres = self.hand.sensor_centres(palm_pos[lo:hi], palm_rot[lo:hi]).reshape(-1, 3)
            # rows (waypoint, sensor) out of every particle's reach have h = 0 for all particles
            # and add nothing to any Phi_i: leave them out (exact); an edge left with no rows has J = 1
            dc = centres - self._centre
            keep = np.einsum("ri,ri->r", dc, dc) <= self._row_reach2
            if keep.any():
                counts = np.add.reduceat(keep.astype(np.int64), (offsets[start:stop] - lo) * n_s)
                d = self._frames.point_distances(centres[keep])
                d -= self._radii_column(hi - lo)[keep]
                seen = counts > 0
                starts = (np.cumsum(counts) - counts)[seen]
                block = out[start:stop]
                block[seen] = obs.information_factors_rows(d, starts)
            start = stop
        return out

    def palm_in_reach(self, palm_pos: np.ndarray) -> np.ndarray:
        """Per palm position (W, 3): could a sensor be within d_max of some particle? (False
        is certain: the palm is beyond reach of the sphere around all particle origins.)"""
        diff = palm_pos - self._centre
        return np.einsum("wi,wi->w", diff, diff) <= self._reach2

    def _radii_column(self, waypoints: int) -> np.ndarray:
        """The sensor radii stacked for ``waypoints`` waypoints, as a (W*S, 1) column (cached)."""
        col = self._radii_cols.get(waypoints)
        if col is None:
            col = np.tile(self.hand.sensor_radii, waypoints)[:, None]
            if waypoints <= 64:  # single edges; batches (re-plans) vary in size
                self._radii_cols[waypoints] = col
        return col

    def edge_terms(self, q_a: np.ndarray, q_b: np.ndarray) -> EdgeTerms:
        """All terms of the symmetric edge weight w(x, x') (see the module docstring)."""
        w = self.weights
        pos_a, rot_a, dq_a, dcfg_a = self.node(q_a)
        pos_b, rot_b, dq_b, dcfg_b = self.node(q_b)
        qs = self.waypoints(q_a, q_b)
        pos, rot = self.hand.palm_batch(qs, ends=(pos_a, rot_a, pos_b, rot_b))
        db = d_bound(hand_travel(pos, rot, w.rotation_weight), q_a, q_b, w.joint_weight)
        j = self.information_factor(pos, rot)
        j_eff = w.j_floor + (1.0 - w.j_floor) * j if self.information else 1.0
        cost = w.delta * j_eff * db + 0.5 * w.beta * (dq_a + dq_b) + 0.5 * w.gamma * (dcfg_a + dcfg_b)
        return EdgeTerms(j, j_eff, db, dq_a, dq_b, dcfg_a, dcfg_b, cost, len(qs))

    def edge_cost(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        return self.edge_terms(q_a, q_b).cost

    def heuristic(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        """The admissible lower bound h(x, y) of the module docstring."""
        if np.array_equal(q_a, q_b):
            return 0.0
        w = self.weights
        pos_a, rot_a, dq_a, dcfg_a = self.node(q_a)
        pos_b, rot_b, dq_b, dcfg_b = self.node(q_b)
        lb = float(se3_distance(pos_a, rot_a, pos_b, rot_b, w.rotation_weight))
        lb += w.joint_weight * float(np.linalg.norm(q_b - q_a))
        return w.delta * self.j_min * lb + 0.5 * w.beta * (dq_a + dq_b) + 0.5 * w.gamma * (dcfg_a + dcfg_b)

    # -- OMPL interface -----------------------------------------------------------------------
    def stateCost(self, s) -> ob.Cost:  # noqa: N802 (OMPL's name)
        return ob.Cost(0.0)

    def motionCost(self, s1, s2) -> ob.Cost:  # noqa: N802
        self.motion_cost_calls += 1
        return ob.Cost(self.edge_cost(_values(s1, self.n), _values(s2, self.n)))

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802
        self.heuristic_calls += 1
        return ob.Cost(self.heuristic(_values(s1, self.n), _values(s2, self.n)))


def make_objective(
    name: str,
    si: ob.SpaceInformation,
    problem: PlanningProblem,
    weights: ObjectiveWeights | None = None,
) -> ob.OptimizationObjective:
    """The objective called ``name`` (one of :data:`OBJECTIVE_NAMES`) for ``problem``."""
    if name == "information":
        return InformationGainObjective(si, problem, weights, information=True)
    if name == "nominal":
        return InformationGainObjective(si, problem, weights, information=False)
    if name == "path_length":
        obj = ob.PathLengthOptimizationObjective(si)
        obj.setCostThreshold(ob.Cost(0.0))
        return obj
    raise ConfigError("objective.name", f"unknown objective {name!r}; valid: {', '.join(OBJECTIVE_NAMES)}")


def path_evaluator(si: ob.SpaceInformation, problem: PlanningProblem, weights: ObjectiveWeights | None = None) -> InformationGainObjective:
    """An information objective used only to report J and the c2-bar terms of any path."""
    return InformationGainObjective(si, problem, weights, information=True)
