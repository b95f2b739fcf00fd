"""Cost-aware smoothing of a planned joint path: shortcuts and a light midpoint pass, each
accepted only where the path's cost under the *planning objective* does not rise.

**Why not OMPL's simplifier.** ``PathSimplifier`` shortens by joint-space length. Under the
information objective that erases the exploratory sweep the planner paid for: the sweep is a
detour whose edges have a small J (Eq. 3), hence a small edge cost c2-bar (Eq. 2),

    c2-bar(x, x') = delta J(x, u, p^{1:k}) d_bound(x, x') + beta d_Q(x', goal) + gamma d_cfg(x),

evaluated as the objective's symmetric edge weight ``w`` (:func:`..objective.edge_weight`, J over
the edge's waypoints at ``edge_step``). The cost of a (sub-)path is the sum of its edge weights,
exactly what PRM's A* minimised; a motion longer than ``planner.max_edge`` is costed as the chain
of roadmap edges it would take (:func:`split_edge_cost`), so that dropping vertices is not
rewarded for its own sake (each vertex adds its trapezoidal d_Q / d_cfg terms). A candidate
change replaces the edges of a sub-path by new edges; it is accepted only if the new edges' cost
sum is <= the old one and they are collision-free: the smoothed path is never worse than the raw
one under the objective that chose it. For ``path_length`` (OMPL's stock objective) the cost is
the joint distance, so every collision-free shortcut is accepted; ``nominal`` is c2 with J = 1.

**Why that alone does not keep the sweep, and ``keep_coverage``.** A shortcut across a sweep
drops the waypoints at which the sensors pass the particles p^2..p^k: its J is near 1 where the
sweep's was small, and if ``J_eff d_bound`` of the detour is below the shortcut's, the shortcut
is rejected. But PRM's path is optimal only on its roadmap: the sweep it returns is often also a
detour the roadmap forced, and in the continuum the information objective (alpha = ... = delta =
1, ``j_floor`` 0.05) prefers a shorter, less informative motion. Measured on the shipped x / y
scenarios (``benchmarks/bench_smoothing.py``, ``keep_coverage: false``), the cost rule alone cut
the joint length by 39% and 36% and the particle coverage by 44% and 29%, every change lowering
c2-bar. ``keep_coverage`` (default true) therefore also refuses a change after which a particle
that the path came within d_max of (at the objective's ``edge_step`` waypoints, as the reported
coverage) is touched by no edge: the coverage can only stay or rise, and the path is still
shortened wherever that is free (35% and 34% on the same runs).

**Moves** (both on the arm joints; root and goal are fixed):

* *shortcut*: two positions drawn uniformly by joint arc length (a ``numpy`` Generator from
  ``seeding.generator(seed, Stream.SMOOTHING)``: the same seed, the same smoothed path), on
  different edges; the sub-path between them is replaced by the straight motion (plus the
  pieces from and to the neighbouring vertices when a position falls inside an edge);
* *midpoint* (``midpoint_passes`` sweeps over the interior vertices, in order): move vertex
  ``i`` by ``midpoint_step`` towards the midpoint of its neighbours, accepted under the same rule.

**Collision checking** is at ``collision_step`` [rad] (finer than the planner's
``planner.collision_step``; the smaller of the two is used): every new motion is interpolated
(:func:`..space.interpolate`) and each point checked with ``CollisionChecker.is_valid_arm`` (the
planner's own validity check: hand open, joint limits). Edges of the raw path that are kept are
not re-checked (the planner checked them); :func:`path_is_valid` checks a whole path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from ompl import base as ob

from .. import validate
from .space import interpolate

EdgeCost = Callable[[np.ndarray, np.ndarray], float]
Validity = Callable[[np.ndarray], bool]
#: (K,) bool per straight motion: particle i comes within d_max of some sensor along it
Touched = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SmoothingOptions:
    """Config section ``smoothing`` (applied by ``plan`` after the planner; the raw path is kept).

    enabled: smooth the planned path (default true).
    iterations: shortcut attempts (integer >= 0, <= 100,000).
    midpoint_passes: sweeps of the midpoint move over the interior vertices (>= 0, <= 1,000).
    midpoint_step: (0, 1], the fraction of the way to the neighbours' midpoint a vertex moves.
    collision_step: [rad] >= 1e-4, <= 0.5, joint step between collision checks of a new motion (the
        smaller of this and ``planner.collision_step`` is used).
    min_gain: >= 0, a change must lower the cost by at least this (0: non-increasing).
    keep_coverage: also refuse a change after which a particle p^2..p^k that the path came
        within d_max of is no longer touched (the path's particle coverage never falls).
    """

    enabled: bool = True
    iterations: int = 300
    midpoint_passes: int = 5
    midpoint_step: float = 0.5
    collision_step: float = 0.005
    min_gain: float = 0.0
    keep_coverage: bool = True

    def __post_init__(self) -> None:
        validate.boolean("smoothing.enabled", self.enabled)
        validate.boolean("smoothing.keep_coverage", self.keep_coverage)
        object.__setattr__(self, "iterations", validate.integer("smoothing.iterations", self.iterations, lo=0, hi=100_000))
        object.__setattr__(self, "midpoint_passes",
                           validate.integer("smoothing.midpoint_passes", self.midpoint_passes, lo=0, hi=1_000))
        object.__setattr__(self, "midpoint_step", validate.number("smoothing.midpoint_step", self.midpoint_step,
                                                                  lo=0.0, lo_open=True, hi=1.0))
        object.__setattr__(self, "collision_step", validate.number("smoothing.collision_step", self.collision_step,
                                                                   lo=validate.MIN_STEPS["smoothing.collision_step"], hi=0.5))
        object.__setattr__(self, "min_gain", validate.number("smoothing.min_gain", self.min_gain, lo=0.0))


@dataclass(frozen=True)
class SmoothingResult:
    """The smoothed path (N', n) and what it took: costs before/after under the objective,
    accepted/rejected moves by reason."""

    path: np.ndarray
    cost_before: float
    cost_after: float
    shortcuts_accepted: int
    midpoints_accepted: int
    rejected_cost: int
    rejected_collision: int
    rejected_coverage: int = 0

    def as_dict(self) -> dict[str, float | int]:
        return {"cost_before": self.cost_before, "cost_after": self.cost_after,
                "shortcuts_accepted": self.shortcuts_accepted, "midpoints_accepted": self.midpoints_accepted,
                "rejected_cost": self.rejected_cost, "rejected_collision": self.rejected_collision,
                "rejected_coverage": self.rejected_coverage,
                "waypoints_after": int(len(self.path))}


def objective_edge_cost(objective: ob.OptimizationObjective, si: ob.SpaceInformation) -> EdgeCost:
    """The planning objective's cost of the straight edge q_a -> q_b: ``edge_cost`` of an
    :class:`~.objective.InformationGainObjective` (c2-bar's symmetric weight), otherwise OMPL's
    ``motionCost`` on two states (``path_length``: the joint distance)."""
    if hasattr(objective, "edge_cost"):
        return objective.edge_cost
    sa, sb = si.allocState(), si.allocState()
    n = si.getStateDimension()

    def cost(q_a: np.ndarray, q_b: np.ndarray) -> float:
        for i in range(n):
            sa[i] = float(q_a[i])
            sb[i] = float(q_b[i])
        return float(objective.motionCost(sa, sb).value())

    cost._states = (sa, sb)  # keep the states alive with the closure
    return cost


def split_edge_cost(edge_cost: EdgeCost, max_edge: float | None) -> EdgeCost:
    """``edge_cost`` of a motion longer than ``max_edge`` (joint distance) taken as the sum over
    ``ceil(|q_b - q_a| / max_edge)`` equal pieces: the cost of the chain of roadmap edges the
    planner would need for it (its edges are at most ``planner.max_edge`` long). Motions up to
    ``max_edge`` -- every edge of the raw path -- cost exactly ``edge_cost``. ``None``: no split."""
    if max_edge is None:
        return edge_cost

    def cost(q_a: np.ndarray, q_b: np.ndarray) -> float:
        pieces = max(1, math.ceil(float(np.linalg.norm(q_b - q_a)) / max_edge - 1e-12))
        if pieces == 1:
            return edge_cost(q_a, q_b)
        pts = q_a + np.multiply.outer(np.arange(pieces + 1) / pieces, q_b - q_a)
        pts[-1] = q_b
        return float(sum(edge_cost(a, b) for a, b in zip(pts[:-1], pts[1:])))

    return cost


def path_cost(path: np.ndarray, edge_cost: EdgeCost, max_edge: float | None = None) -> float:
    """The objective's cost of ``path``: the sum of its edge costs (edges longer than
    ``max_edge`` split as in :func:`split_edge_cost`)."""
    c = split_edge_cost(edge_cost, max_edge)
    return float(sum(c(a, b) for a, b in zip(path[:-1], path[1:])))


def motion_is_valid(q_a: np.ndarray, q_b: np.ndarray, valid: Validity, step: float) -> bool:
    """Every point of the straight motion at ``step`` [rad] (ends included) is valid."""
    return all(valid(q) for q in interpolate(q_a, q_b, step))


def path_is_valid(path: np.ndarray, valid: Validity, step: float) -> bool:
    """Every edge of ``path`` is valid at ``step`` (:func:`motion_is_valid`)."""
    if len(path) == 1:
        return bool(valid(path[0]))
    return all(motion_is_valid(a, b, valid, step) for a, b in zip(path[:-1], path[1:]))


def _dedupe(path: np.ndarray) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(path)) if np.any(path[i] != path[i - 1])]
    return path[keep]


def smooth_path(path: np.ndarray, edge_cost: EdgeCost, valid: Validity, options: SmoothingOptions,
                rng: np.random.Generator, collision_step: float | None = None,
                max_edge: float | None = None, touched: Touched | None = None) -> SmoothingResult:
    """Smooth ``path`` (N, n), root and goal fixed, with every accepted change cost-non-increasing
    under ``edge_cost`` (the module docstring). ``collision_step``: the planner's, if finer than
    ``options.collision_step``. ``max_edge``: the planner's longest roadmap edge; a longer motion
    is costed as that many roadmap edges (:func:`split_edge_cost`). Repeatable: the result
    depends only on the inputs and ``rng``. ``touched`` (with ``options.keep_coverage``): the
    particles each motion comes within d_max of; a change must keep every particle p^2..p^k the
    path touched touched."""
    path = np.array(path, dtype=float)
    edge_cost = split_edge_cost(edge_cost, max_edge)
    guard = touched if options.keep_coverage else None
    step = options.collision_step if collision_step is None else min(options.collision_step, collision_step)
    cost0 = path_cost(path, edge_cost) if len(path) > 1 else 0.0
    tol = options.min_gain
    shortcuts = midpoints = rej_cost = rej_coll = rej_cov = 0
    # zero-length edges only add node terms: drop them if that does not raise the cost
    if len(path) > 1:
        d = _dedupe(path)
        if len(d) < len(path) and path_cost(d, edge_cost) <= cost0:
            path = d
    costs = [edge_cost(a, b) for a, b in zip(path[:-1], path[1:])]
    hits = [guard(a, b) for a, b in zip(path[:-1], path[1:])] if guard is not None else []
    need = np.any(hits, axis=0) if hits else None       # the particles the path touches (p^1 too)

    def keeps(new_hits: list[np.ndarray], lo: int, hi: int) -> bool:
        if guard is None:
            return True
        got = np.any(hits[:lo] + new_hits + hits[hi:], axis=0)
        return bool(np.all(got[1:] | ~need[1:]))

    for _ in range(options.iterations if len(path) > 2 else 0):
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if len(path) < 3 or cum[-1] <= 0:
            break
        u, v = np.sort(rng.uniform(0.0, cum[-1], 2))
        a = min(int(np.searchsorted(cum, u, side="right")) - 1, len(seg) - 1)
        b = min(int(np.searchsorted(cum, v, side="right")) - 1, len(seg) - 1)
        if a == b:
            continue
        # positions on edges a and b; snap to a vertex within 1% of the edge
        fa = (u - cum[a]) / seg[a] if seg[a] > 0 else 0.0
        fb = (v - cum[b]) / seg[b] if seg[b] > 0 else 1.0
        fa = 0.0 if fa < 0.01 else 1.0 if fa > 0.99 else fa
        fb = 0.0 if fb < 0.01 else 1.0 if fb > 0.99 else fb
        # the replaced sub-path runs from vertex lo_v to vertex hi_v; a position inside an edge
        # becomes a new vertex (head / tail) on that edge
        lo_v = a + 1 if fa == 1.0 else a
        hi_v = b if fb == 0.0 else b + 1
        if hi_v - lo_v < 2:
            continue              # at most one edge between the positions: nothing to cut
        head = [path[a] + fa * (path[a + 1] - path[a])] if 0.0 < fa < 1.0 else []
        tail = [path[b] + fb * (path[b + 1] - path[b])] if 0.0 < fb < 1.0 else []
        new_pts = [path[lo_v], *head, *tail, path[hi_v]]
        old = float(sum(costs[lo_v:hi_v]))
        new_costs = [edge_cost(p, q) for p, q in zip(new_pts[:-1], new_pts[1:])]
        if sum(new_costs) > old - tol:
            rej_cost += 1
            continue
        # the shortcut, and the pieces of edges a and b kept, checked at the fine step
        new_hits = [guard(p, q) for p, q in zip(new_pts[:-1], new_pts[1:])] if guard is not None else []
        if not keeps(new_hits, lo_v, hi_v):
            rej_cov += 1
            continue
        if not all(motion_is_valid(p, q, valid, step) for p, q in zip(new_pts[:-1], new_pts[1:])):
            rej_coll += 1
            continue
        path = np.vstack([path[:lo_v], np.array(new_pts), path[hi_v + 1:]])
        costs = costs[:lo_v] + new_costs + costs[hi_v:]
        if guard is not None:
            hits = hits[:lo_v] + new_hits + hits[hi_v:]
        shortcuts += 1

    for _ in range(options.midpoint_passes):
        moved = False
        for i in range(1, len(path) - 1):
            target = 0.5 * (path[i - 1] + path[i + 1])
            q = path[i] + options.midpoint_step * (target - path[i])
            if np.array_equal(q, path[i]):
                continue
            c1, c2 = edge_cost(path[i - 1], q), edge_cost(q, path[i + 1])
            if c1 + c2 > costs[i - 1] + costs[i] - tol:
                rej_cost += 1
                continue
            new_hits = [guard(path[i - 1], q), guard(q, path[i + 1])] if guard is not None else []
            if not keeps(new_hits, i - 1, i + 1):
                rej_cov += 1
                continue
            if not (motion_is_valid(path[i - 1], q, valid, step) and motion_is_valid(q, path[i + 1], valid, step)):
                rej_coll += 1
                continue
            path[i] = q
            costs[i - 1], costs[i] = c1, c2
            if guard is not None:
                hits[i - 1], hits[i] = new_hits
            midpoints += 1
            moved = True
        if not moved:
            break
    cost1 = float(sum(costs)) if len(path) > 1 else 0.0
    return SmoothingResult(path, cost0, cost1, shortcuts, midpoints, rej_cost, rej_coll, rej_cov)


def smooth_for_objective(path: np.ndarray, objective: ob.OptimizationObjective, si: ob.SpaceInformation,
                         valid: Validity, options: SmoothingOptions, rng: np.random.Generator,
                         collision_step: float | None = None, max_edge: float | None = None,
                         touched: Touched | None = None) -> SmoothingResult:
    """:func:`smooth_path` with the planning objective's edge cost (:func:`objective_edge_cost`)."""
    return smooth_path(path, objective_edge_cost(objective, si), valid, options, rng, collision_step, max_edge, touched)


__all__ = ["SmoothingOptions", "SmoothingResult", "smooth_path", "smooth_for_objective", "objective_edge_cost",
           "path_cost", "motion_is_valid", "path_is_valid"]
