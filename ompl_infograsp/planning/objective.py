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

**Compiled path.** Every edge is one call of :func:`kernels.edge_geometry` (waypoints, FK, hand
travel, end-node terms, the sensor rows some particle can be in range of), then, if any row is
left, the distance step (a :class:`~ompl_infograsp.geometry.distances.DistanceStep`, the object's
representation: pluggable) and :func:`kernels.information_factors` (h, Phi, J). No arrays are
allocated per call. The numpy implementation it replaced is kept in
``tests/helpers/reference_objective.py``, and the costs are tested equal to it (1e-9 relative).

``make_objective`` selects by name: ``information`` (Eq. 2), ``nominal`` (the paper's
uncertainty-free c2: J = 1 and d in place of d_Q) and ``path_length`` (OMPL's stock
``PathLengthOptimizationObjective``), so every comparison goes through one code path.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from ompl import base as ob

from .. import kernels
from .. import validate
from ..geometry.distances import DistanceStep, ParticleFrames, bounding_radius, particle_sphere
from ..errors import ConfigError
from ..model.hand_kinematics import RigidHand
from ..geometry.metrics import GoalDistance, joint_limit_penalty
from ..belief.observation import J_MIN
from .problem import PlanningProblem
from .space import interpolate, state_to_array

OBJECTIVE_NAMES: tuple[str, ...] = ("information", "nominal", "path_length")


@dataclass(frozen=True)
class ObjectiveWeights:
    """Weights and scales of Eqs. 1-2 (config section ``objective``).

    alpha, beta, gamma, delta: the paper's weights (>= 0). ``rotation_weight`` [m/rad] turns hand
    rotation into length in d and d_Q; ``joint_weight`` [m/rad] is d_bound's joint-space share;
    ``j_floor`` in [0, 1) bounds J_eff below; ``position_floor`` [m] regularises Q in d_Q;
    ``cfg_margin`` [rad] is d_cfg's band near a joint limit; ``edge_step`` [rad] is the largest
    joint step between the waypoints at which J is evaluated along an edge. ``j_weighted``: J
    as the belief's weighted mean over p^2..p^k (``sum w_i exp(-Phi_i) / sum w_i``) instead of
    Eq. 3's plain mean; the two are equal when the weights are (a fresh or resampled belief).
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
    j_weighted: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):   # alpha .. delta, rotation_weight, joint_weight (and new fields): >= 0
            key, v = f"objective.{f.name}", getattr(self, f.name)
            if f.name == "j_weighted":
                object.__setattr__(self, f.name, validate.boolean(key, v))
                continue
            if f.name == "j_floor":
                x = validate.number(key, v, lo=0.0, hi=1.0, hi_open=True)
            else:
                x = validate.number(key, v, lo=0.0, lo_open=f.name in ("position_floor", "cfg_margin", "edge_step"))
            object.__setattr__(self, f.name, x)

    def as_dict(self) -> dict[str, float | bool]:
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


def effective_information(weights: ObjectiveWeights, J, information: bool = True):
    """``J_eff = j_floor + (1 - j_floor) J`` (module docstring); 1 for the nominal objective.
    ``J``: a number or an array (one per edge)."""
    if not information:
        return np.ones_like(J) if isinstance(J, np.ndarray) else 1.0
    return weights.j_floor + (1.0 - weights.j_floor) * J


def edge_weight(weights: ObjectiveWeights, j_eff, length, dq_a, dq_b, cfg_a, cfg_b):
    """The symmetric edge weight of the module docstring (the trapezoidal c2-bar of Eq. 2)::

        w(x, x') = delta J_eff d_bound + beta (d_Q(x) + d_Q(x')) / 2 + gamma (d_cfg(x) + d_cfg(x')) / 2

    ``length`` is d_bound for an edge cost, or its lower bound for the heuristic (with ``j_eff``
    = J_min). Numbers or arrays (one per edge): the objective's ``motionCost``, its heuristic and
    the cached-roadmap re-plan (:class:`~ompl_infograsp.planning.roadmap.Roadmap`) all use it.
    """
    w = weights
    return w.delta * j_eff * length + 0.5 * w.beta * (dq_a + dq_b) + 0.5 * w.gamma * (cfg_a + cfg_b)


class InformationGainObjective(ob.OptimizationObjective):
    """c2-bar (Eq. 2) as an OMPL objective; with ``information=False`` the nominal c2.

    Counters ``motion_cost_calls``, ``heuristic_calls`` and ``broad_phase_skips`` (edges whose J
    is 1 without any distance work) let tests and benchmarks see what OMPL asked for.
    ``distance_step``: the object representation's distances (default: the closed-form
    :class:`~ompl_infograsp.geometry.distances.ParticleFrames` of the scene's shape at the particles).
    """

    @staticmethod
    def default_distance_step(problem: PlanningProblem) -> ParticleFrames:
        """The distance step the objective uses unless given one: the scene's object shape at the
        belief's particles, cut off at d_max (J reads distances only up to d_max, h = 0 beyond,
        so a mesh may skip its grid there). A wrapper of it (a benchmark recording the rows) is
        passed back as ``distance_step``."""
        belief = problem.belief
        return ParticleFrames(belief.rotations, belief.translations, problem.scene.object_shape,
                              cutoff=problem.observation.d_max)

    def __init__(
        self,
        si: ob.SpaceInformation,
        problem: PlanningProblem,
        weights: ObjectiveWeights | None = None,
        information: bool = True,
        broad_phase: bool = True,
        distance_step: DistanceStep | None = None,
    ) -> None:
        super().__init__(si)
        self.problem = problem
        self.weights = w = weights or ObjectiveWeights()
        self.information = information
        self.broad_phase = broad_phase
        self.n = len(problem.robot.arm_idx_q)
        self.hand = RigidHand(problem.robot, problem.q_hand)
        self.lower = np.ascontiguousarray(problem.robot.arm_lower, dtype=float)
        self.upper = np.ascontiguousarray(problem.robot.arm_upper, dtype=float)
        belief = problem.belief
        self._translations = np.ascontiguousarray(belief.translations)
        self._shape = problem.scene.object_shape
        self._frames: DistanceStep = distance_step or self.default_distance_step(problem)
        # Broad phase: a sensor can be within d_max of a particle only if the palm is within
        # `near` of its origin, hence within `near + rho` of the centre of all particle origins.
        near = self.hand.reach_radius + problem.observation.d_max + bounding_radius(self._shape)
        self._centre, rho = particle_sphere(self._translations)
        self._reach2 = (near + rho) ** 2
        # per sensor centre: within this of the particles' centre, or no particle in range
        # (small relative slack keeps rounding on the conservative side)
        row_reach = bounding_radius(self._shape) + problem.observation.d_max + float(self.hand.sensor_radii.max()) + rho
        self._row_reach2 = (row_reach * (1.0 + 1e-9) + 1e-12) ** 2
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
        self._compiled_setup()
        self.setCostThreshold(ob.Cost(0.0))

    def _compiled_setup(self) -> None:
        """The constant arguments and reusable buffers of the compiled kernels."""
        w, obs = self.weights, self.problem.observation
        g = self.goal_distance
        params = np.zeros(kernels.N_PARAMS)
        params[kernels.P_EDGE_STEP] = w.edge_step
        params[kernels.P_ROT_W] = w.rotation_weight
        params[kernels.P_JOINT_W] = w.joint_weight
        params[kernels.P_CFG_MARGIN] = w.cfg_margin
        params[kernels.P_ROW_REACH2] = self._row_reach2
        params[kernels.P_CULL] = 1.0 if self.broad_phase else 0.0
        self._params = params
        self._sens_off = np.ascontiguousarray(self.hand.sensor_offsets, dtype=float)
        self._sens_r = np.ascontiguousarray(self.hand.sensor_radii, dtype=float)
        self._kconst = (self.hand.chain_f, self.hand.chain_i, np.ascontiguousarray(g.goal_position),
                        np.ascontiguousarray(g.goal_rotation), np.ascontiguousarray(g.metric),
                        self.lower, self.upper, params)
        self._centre_c = np.ascontiguousarray(self._centre, dtype=float)
        # J's particle weights (j_weighted), or none: Eq. 3's plain mean
        wts = np.asarray(self.problem.belief.weights, dtype=float) if w.j_weighted else np.empty(0)
        self._obs_args = (float(obs.eta), float(obs.lam), float(obs.d_max), float(obs.noise_std) ** 2, J_MIN,
                          np.ascontiguousarray(wts))
        self._terms = np.empty(7)
        self._hterms = np.empty(6)
        self._j = np.empty(1)
        self._start0 = np.zeros(1, dtype=np.int64)
        self._use_j = self.information and len(self._translations) >= 2
        self._grow(16)
        self._warm_up()

    def _warm_up(self) -> None:
        """Load (or, once per machine, compile) every kernel of the hot path now rather than in
        the planner's first ``motionCost``: one edge with the distance step forced."""
        q = np.ascontiguousarray(self.problem.q_root, dtype=float)
        kernels.heuristic_terms(q, q, *self._kconst, self._hterms)
        kernels.edge_geometry(q, q, *self._kconst, self._sens_off, self._sens_r, self._centre_c,
                              self._pos, self._rot, self._pts, self._prad, self._terms)
        if self._use_j:
            self._pts[0] = self._centre_c
            self._prad[0] = 0.0
            self._frames.distances(self._pts, self._prad, 1, self._d)
            kernels.information_factors(self._d, self._start0, 1, *self._obs_args, self._j)
            starts = np.zeros(1, dtype=np.int64)
            kernels.segment_rows(self._pos, self._rot, np.array([0, 1]), 0, 1, self._sens_off, self._sens_r,
                                 self._centre_c, self._row_reach2, self.broad_phase, self._pts, self._prad, starts)

    def _grow(self, waypoints: int) -> None:
        """Buffers for edges of up to ``waypoints`` waypoints."""
        s, k = len(self._sens_r), len(self._translations)
        self._pos = np.empty((waypoints, 3))
        self._rot = np.empty((waypoints, 3, 3))
        self._pts = np.empty((waypoints * s, 3))
        self._prad = np.empty(waypoints * s)
        self._d = np.empty((waypoints * s, k))

    @property
    def evaluates_J(self) -> bool:  # noqa: N802 (the paper's J)
        """True if J (Eq. 3) is computed: the information objective with at least two particles
        (otherwise J = 1 on every edge)."""
        return self._use_j

    # -- per-node terms ---------------------------------------------------------------------
    def node(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Palm position, rotation, d_Q(x, goal) and d_cfg(x) at an arm configuration (cached)."""
        key = q.tobytes()
        hit = self._node_cache.get(key)
        if hit is None:
            pos, rot = self.hand.palm_batch(q[None])
            hit = (
                pos[0],
                rot[0],
                self.goal_distance(pos[0], rot[0]),
                joint_limit_penalty(q, self.lower, self.upper, self.weights.cfg_margin),
            )
            if len(self._node_cache) > 200_000:
                self._node_cache.clear()
            self._node_cache[key] = hit
        return hit

    def _arm_q(self, q: Any, name: str) -> np.ndarray:
        """``q`` as the (n,) arm configuration the compiled kernels read; ValueError otherwise.
        The kernels do not check bounds: 5 values were read with a 6th from past the array, 7
        gave a joint-limit penalty read from past the limit arrays (both plausible numbers)."""
        a = np.ascontiguousarray(q, dtype=float)
        if a.shape != (self.n,):
            raise ValueError(f"{name}: expected {self.n} arm joint values, got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"{name}: must be finite, got {a.tolist()}")
        return a

    def node_cost(self, q: np.ndarray) -> float:
        """c1-bar (Eq. 1): alpha d(x, x_root) + beta d_Q(x, goal) + gamma d_cfg(x)."""
        w = self.weights
        q = self._arm_q(q, "q")
        kernels.heuristic_terms(q, np.ascontiguousarray(self.problem.q_root, dtype=float), *self._kconst, self._hterms)
        d_root, _, dq, _, dcfg, _ = self._hterms
        return w.alpha * float(d_root) + w.beta * float(dq) + w.gamma * float(dcfg)

    # -- per-edge terms ---------------------------------------------------------------------
    def waypoints(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """Arm waypoints along the straight joint-space edge, at most ``edge_step`` apart (as
        :func:`kernels.edge_geometry`, which places the last one at q_b exactly)."""
        return interpolate(q_a, q_b, self.weights.edge_step)

    def information_factor(self, palm_pos: np.ndarray, palm_rot: np.ndarray) -> float:
        """J (Eq. 3) along waypoints given by their palm placements; 1 if nothing can be touched
        (:meth:`information_factors` of one edge)."""
        return float(self.information_factors(palm_pos, palm_rot, np.array([0, len(palm_pos)]))[0])

    def information_factors(self, palm_pos: np.ndarray, palm_rot: np.ndarray, offsets: np.ndarray,
                            max_rows: int = 20_000) -> np.ndarray:
        """J (Eq. 3) of many edges at once: edge e's waypoints are rows
        ``offsets[e]:offsets[e + 1]`` of ``palm_pos`` (N, 3) / ``palm_rot`` (N, 3, 3).

        The same values as :meth:`edge_terms` edge by edge (tested), computed in chunks of about
        ``max_rows`` (waypoint, sensor) rows: the sensor rows some particle can be in range of
        (:func:`kernels.segment_rows`, exact culling with the broad phase on), the distance step,
        then ``h``, ``Phi`` and J of every edge (:func:`kernels.information_factors`): what a
        re-plan on a cached roadmap needs for thousands of edges.
        """
        offsets = np.ascontiguousarray(offsets, dtype=np.int64)
        n_edges = len(offsets) - 1
        out = np.ones(n_edges)
        if not self._use_j or n_edges == 0:
            return out
        pos = np.ascontiguousarray(palm_pos, dtype=float)
        rot = np.ascontiguousarray(palm_rot, dtype=float)
        n_s, k = len(self._sens_r), len(self._translations)
        cull = self.broad_phase
        start = 0
        while start < n_edges:
            # the most edges whose rows fit in max_rows (at least one)
            stop = int(np.searchsorted(offsets, offsets[start] + max_rows // n_s, side="right")) - 1
            stop = min(max(stop, start + 1), n_edges)
            rows = int(offsets[stop] - offsets[start]) * n_s
            pts, prad = np.empty((rows, 3)), np.empty(rows)
            starts = np.empty(stop - start, dtype=np.int64)
            n = kernels.segment_rows(pos, rot, offsets, start, stop, self._sens_off, self._sens_r,
                                     self._centre_c, self._row_reach2, cull, pts, prad, starts)
            if n:
                d = np.empty((n, k))
                self._frames.distances(pts, prad, n, d)
                kernels.information_factors(d, starts, n, *self._obs_args, out[start:stop])
            start = stop
        return out

    def palm_in_reach(self, palm_pos: np.ndarray) -> np.ndarray:
        """Per palm position (W, 3): could a sensor be within d_max of some particle? (False
        is certain: the palm is beyond reach of the sphere around all particle origins.)"""
        diff = palm_pos - self._centre
        return np.einsum("wi,wi->w", diff, diff) <= self._reach2

    def _edge_cost(self, q_a: np.ndarray, q_b: np.ndarray) -> tuple[float, float, float]:
        """(cost, J, J_eff) of the edge; its other terms are left in ``self._terms``:
        travel, |q_b - q_a|, d_Q(a), d_Q(b), d_cfg(a), d_cfg(b), waypoints."""
        w = self.weights
        t = self._terms
        n = kernels.edge_geometry(q_a, q_b, *self._kconst, self._sens_off, self._sens_r, self._centre_c,
                                  self._pos, self._rot, self._pts, self._prad, t)
        if n < 0:
            self._grow(-n)
            n = kernels.edge_geometry(q_a, q_b, *self._kconst, self._sens_off, self._sens_r, self._centre_c,
                                      self._pos, self._rot, self._pts, self._prad, t)
        j = 1.0
        if self._use_j:
            if n == 0:
                self.broad_phase_skips += 1
            else:
                self._frames.distances(self._pts, self._prad, n, self._d)
                kernels.information_factors(self._d, self._start0, n, *self._obs_args, self._j)
                j = float(self._j[0])
        j_eff = effective_information(w, j, self.information)
        db = t[0] + w.joint_weight * t[1]
        cost = edge_weight(w, j_eff, db, t[2], t[3], t[4], t[5])
        return float(cost), j, j_eff

    def edge_terms(self, q_a: np.ndarray, q_b: np.ndarray) -> EdgeTerms:
        """All terms of the symmetric edge weight w(x, x') (see the module docstring)."""
        cost, j, j_eff = self._edge_cost(self._arm_q(q_a, "q_a"), self._arm_q(q_b, "q_b"))
        t = self._terms
        db = float(t[0] + self.weights.joint_weight * t[1])
        return EdgeTerms(j, j_eff, db, float(t[2]), float(t[3]), float(t[4]), float(t[5]), cost, int(t[6]))

    def edge_cost(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        """w(x, x') of the edge q_a -> q_b (each (n,) arm joint values)."""
        return self._edge_cost(self._arm_q(q_a, "q_a"), self._arm_q(q_b, "q_b"))[0]

    def heuristic(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        """The admissible lower bound h(x, y) of the module docstring."""
        return self._heuristic(self._arm_q(q_a, "q_a"), self._arm_q(q_b, "q_b"))

    def _heuristic(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        if np.array_equal(q_a, q_b):
            return 0.0
        w = self.weights
        kernels.heuristic_terms(np.ascontiguousarray(q_a, dtype=float), np.ascontiguousarray(q_b, dtype=float),
                                *self._kconst, self._hterms)
        d, jl, dq_a, dq_b, dcfg_a, dcfg_b = self._hterms
        lb = float(d) + w.joint_weight * float(jl)
        return edge_weight(w, self.j_min, lb, float(dq_a), float(dq_b), float(dcfg_a), float(dcfg_b))

    # -- OMPL interface -----------------------------------------------------------------------
    def stateCost(self, s) -> ob.Cost:  # noqa: N802 (OMPL's name)
        return ob.Cost(0.0)

    def motionCost(self, s1, s2) -> ob.Cost:  # noqa: N802
        self.motion_cost_calls += 1
        return ob.Cost(self._edge_cost(state_to_array(s1, self.n), state_to_array(s2, self.n))[0])

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802
        self.heuristic_calls += 1
        return ob.Cost(self._heuristic(state_to_array(s1, self.n), state_to_array(s2, self.n)))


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
