"""Re-planning on a cached roadmap: a belief update never rebuilds the collision-checked graph.

OMPL 2.0.1's Python bindings do not bind PRM's ``PlannerData`` constructor, so a PRM cannot be
re-seeded with an old graph. Instead :class:`Roadmap` keeps, from the first build
(``planner.getPlannerData``):

* the vertices (V, n) and the undirected, collision-checked edges (E, 2);
* per vertex: the palm placement (FK) and ``d_cfg`` (belief-independent);
* per edge: the palm placements of its waypoints (:func:`~.space.interpolate` at ``edge_step``,
  as the objective's own edges), ``d_bound`` and the joint-space length (belief-independent).

:meth:`Roadmap.query` then recomputes only what depends on the belief and the goal -- ``J`` per
edge (numpy over the cached palm placements, broad phase first) and ``d_Q`` per vertex -- and
searches the graph with Dijkstra (``scipy.sparse.csgraph``). The new root and goal are joined to their
``connect_k`` nearest vertices by edges checked at ``check_step`` against the *current* checker.

**Collision checking after the belief moved p^1.** The roadmap's edges were checked with the
object at the first p^1. Robot-self and table collisions do not change; only the (assumed)
object moved. The edges of a found path are therefore re-validated lazily (LazyPRM style) at
``check_step`` joint resolution against a checker with the object at the new p^1; an invalid
edge is removed for this query and the search is repeated. Edges that were rejected at the first
build because of the old p^1 are not recovered (conservative, the graph only loses edges).

The edge weights are exactly those of :class:`~ompl_infograsp.planning.objective.InformationGainObjective`
(``information`` / ``nominal``: the symmetric trapezoidal c2-bar) or the joint-space length
(``path_length``), so the reported cost equals the objective's own cost of the path.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from ompl import base as ob

from .. import validate
from ..model.collision import CollisionChecker
from ..geometry.metrics import GoalDistance, hand_travel, joint_limit_penalty, rotation_angle
from .objective import InformationGainObjective, ObjectiveWeights, edge_weight, effective_information
from .problem import PlanningProblem
from .space import interpolate, state_to_array

__all__ = ["ReplanOptions", "Roadmap", "ReplanResult", "motion_valid"]


@dataclass(frozen=True)
class ReplanOptions:
    """Options of a roadmap re-plan (config section ``replan``; ``max_edge`` comes from the planner).

    connect_k: nearest roadmap vertices the new root / goal are joined to (collision-checked).
    check_step: [rad] largest joint step at which edges are collision-checked (fine resolution).
    max_lazy_rounds: searches allowed while invalid edges are being removed.
    max_edge: [rad] the roadmap's neighbour threshold (``planner.max_edge``): root and goal are
        joined only to vertices (and to each other) within it, as the roadmap's own edges are.
    """

    connect_k: int = 12
    check_step: float = 0.01
    max_lazy_rounds: int = 200
    max_edge: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "connect_k", validate.integer("replan.connect_k", self.connect_k, lo=1, hi=10_000))
        object.__setattr__(self, "check_step", validate.number("replan.check_step", self.check_step, lo=0.0, lo_open=True))
        object.__setattr__(self, "max_lazy_rounds",
                           validate.integer("replan.max_lazy_rounds", self.max_lazy_rounds, lo=1, hi=1_000_000))
        if self.max_edge is not None:
            object.__setattr__(self, "max_edge", validate.number("planner.max_edge", self.max_edge, lo=0.0, lo_open=True))


@dataclass(frozen=True)
class ReplanResult:
    """A path found on the cached roadmap: status ``exact`` or ``failed``; cost under the
    objective; ``seconds`` of wall time; ``lazy_rejected`` roadmap edges found invalid."""

    status: str
    path: np.ndarray
    cost: float
    seconds: float
    lazy_rejected: int
    edge_costs: np.ndarray


def motion_valid(checker: CollisionChecker, a: np.ndarray, b: np.ndarray, step: float) -> bool:
    """The straight joint motion a -> b is valid at every ``step`` point (ends included)."""
    for q in interpolate(a, b, step):
        if not checker.is_valid_arm(q):
            return False
    return True


class Roadmap:
    """A collision-checked roadmap with cached FK, re-weighted per belief (module docstring)."""

    def __init__(self, vertices: np.ndarray, edges: np.ndarray, hand, weights: ObjectiveWeights,
                 lower: np.ndarray, upper: np.ndarray) -> None:
        self.vertices = np.asarray(vertices, dtype=float)
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.hand = hand
        self.weights = w = weights
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        t0 = time.perf_counter()
        self.v_pos, self.v_rot = hand.palm_batch(self.vertices)
        self.v_cfg = np.array([joint_limit_penalty(q, self.lower, self.upper, w.cfg_margin)
                               for q in self.vertices])
        pos_chunks, rot_chunks, offsets, travel = [], [], [0], []
        for a, b in self.edges:
            qs = interpolate(self.vertices[a], self.vertices[b], w.edge_step)
            p, r = hand.palm_batch(qs)
            pos_chunks.append(p)
            rot_chunks.append(r)
            offsets.append(offsets[-1] + len(qs))
            travel.append(hand_travel(p, r, w.rotation_weight))
        self.e_pos = np.concatenate(pos_chunks) if pos_chunks else np.zeros((0, 3))
        self.e_rot = np.concatenate(rot_chunks) if rot_chunks else np.zeros((0, 3, 3))
        self.e_off = np.asarray(offsets, dtype=np.int64)
        qa, qb = self.vertices[self.edges[:, 0]], self.vertices[self.edges[:, 1]]
        self.e_len = np.linalg.norm(qb - qa, axis=1)
        self.e_bound = np.asarray(travel) + w.joint_weight * self.e_len  # d_bound, as metrics.d_bound
        self.cache_seconds = time.perf_counter() - t0
        self.build_seconds = 0.0

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_planner(cls, planner, si: ob.SpaceInformation, hand, weights: ObjectiveWeights,
                     lower: np.ndarray, upper: np.ndarray) -> "Roadmap":
        """The vertices and undirected edges of an OMPL planner's graph (``getPlannerData``)."""
        pd = ob.PlannerData(si)
        planner.getPlannerData(pd)
        n = si.getStateDimension()
        nv = pd.numVertices()
        verts = np.array([state_to_array(pd.getVertex(i).getState(), n) for i in range(nv)]).reshape(-1, n)
        edges = {(min(i, j), max(i, j)) for i in range(nv) for j in pd.getEdges(i) if i != j}
        return cls(verts, np.array(sorted(edges), dtype=np.int64).reshape(-1, 2), hand, weights,
                   lower, upper)

    # -- belief-dependent weights ---------------------------------------------------------------
    def edge_J(self, objective: InformationGainObjective) -> np.ndarray:
        """J per roadmap edge under ``objective``'s belief (1 where nothing can be touched)."""
        e = len(self.edges)
        J = np.ones(e)
        if not objective.evaluates_J or e == 0:
            return J
        # broad phase per waypoint, then per edge (the objective's own criterion)
        near_wp = objective.palm_in_reach(self.e_pos)
        is_cand = np.add.reduceat(near_wp.astype(np.int64), self.e_off[:-1]) > 0
        cand = np.flatnonzero(is_cand)
        if len(cand):
            lengths = np.diff(self.e_off)
            rows = np.repeat(is_cand, lengths)
            offsets = np.concatenate([[0], np.cumsum(lengths[cand])])
            J[cand] = objective.information_factors(self.e_pos[rows], self.e_rot[rows], offsets)
        return J

    def vertex_dq(self, goal: GoalDistance, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """d_Q of palm placements (vectorised :class:`GoalDistance`)."""
        ang = rotation_angle(rot, goal.goal_rotation[None])
        return goal.position_part(pos) + goal.rotation_weight * ang

    # -- query ------------------------------------------------------------------------------------
    def query(self, objective_name: str, problem: PlanningProblem, objective: InformationGainObjective | None,
              checker: CollisionChecker, options: ReplanOptions = ReplanOptions()) -> ReplanResult:
        """Shortest root -> goal path under ``objective_name`` on the cached roadmap.

        ``objective``: the :class:`InformationGainObjective` of ``problem`` (information or
        nominal); None for ``path_length``. ``checker``: the collision checker of the current
        scene (object at the current p^1), for the root/goal connections and lazy re-validation.
        """
        t0 = time.perf_counter()
        w = self.weights
        V, n = len(self.vertices), self.vertices.shape[1]
        root, goal = np.asarray(problem.q_root, float), np.asarray(problem.q_goal, float)
        iroot, igoal = V, V + 1
        allv = np.vstack([self.vertices, root, goal])
        # vertex terms
        if objective is not None:
            rp, rr, _, _ = objective.node(root)
            gp, gr, _, _ = objective.node(goal)
            pos = np.vstack([self.v_pos, rp[None], gp[None]])
            rot = np.concatenate([self.v_rot, rr[None], gr[None]])
            dq = self.vertex_dq(objective.goal_distance, pos, rot)
            dq[iroot] = objective.node(root)[2]
            dq[igoal] = objective.node(goal)[2]
            cfg = np.concatenate([self.v_cfg, [objective.node(root)[3], objective.node(goal)[3]]])
            J = self.edge_J(objective)
            jeff = effective_information(w, J, objective.information)
            a, b = self.edges[:, 0], self.edges[:, 1]
            wts = edge_weight(w, jeff, self.e_bound, dq[a], dq[b], cfg[a], cfg[b])
        else:
            wts = self.e_len.copy()
        graph = _Graph(V + 2, self.edges[:, 0], self.edges[:, 1], wts)
        # connect root and goal (collision-checked now, against the current checker)

        def edge_cost(qa: np.ndarray, qb: np.ndarray) -> float:
            if objective is None:
                return float(np.linalg.norm(qb - qa))
            return objective.edge_cost(qa, qb)

        reach = math.inf if options.max_edge is None else options.max_edge
        for iv, q in ((iroot, root), (igoal, goal)):
            d = np.linalg.norm(self.vertices - q, axis=1)
            for j in np.argsort(d)[: options.connect_k]:
                if d[j] <= reach and motion_valid(checker, q, self.vertices[j], options.check_step):
                    c = edge_cost(q, self.vertices[j]) if iv == iroot else edge_cost(self.vertices[j], q)
                    graph.add(iv, int(j), c, checked=True)
        if np.linalg.norm(goal - root) <= reach and motion_valid(checker, root, goal, options.check_step):
            graph.add(iroot, igoal, edge_cost(root, goal), checked=True)
        rejected = 0
        for _ in range(options.max_lazy_rounds):
            seq = graph.shortest_path(iroot, igoal)
            if seq is None:
                break
            bad = False
            for u, v in zip(seq[:-1], seq[1:]):
                if graph.checked(u, v):
                    continue
                if not motion_valid(checker, allv[u], allv[v], options.check_step):
                    graph.remove(u, v)
                    rejected += 1
                    bad = True
                    break
            if not bad:
                path = allv[seq]
                costs = np.array([graph.cost(u, v) for u, v in zip(seq[:-1], seq[1:])])
                return ReplanResult("exact", path, float(costs.sum()), time.perf_counter() - t0, rejected, costs)
        return ReplanResult("failed", np.zeros((0, n)), math.inf, time.perf_counter() - t0, rejected, np.zeros(0))


class _Graph:
    """The undirected weighted roadmap of one query: edge arrays, a liveness mask (lazy removal)
    and ``scipy.sparse.csgraph.dijkstra`` for the shortest root-goal path."""

    def __init__(self, n: int, u: np.ndarray, v: np.ndarray, w: np.ndarray) -> None:
        self.n = n
        self.u, self.v = list(map(int, u)), list(map(int, v))
        self.w = list(map(float, w))
        self.alive = [True] * len(self.w)
        self.valid = [False] * len(self.w)  # collision-checked at the query's resolution
        self.index = {(min(a, b), max(a, b)): i for i, (a, b) in enumerate(zip(self.u, self.v))}

    def add(self, a: int, b: int, w: float, checked: bool = False) -> None:
        self.index[(min(a, b), max(a, b))] = len(self.w)
        self.u.append(a)
        self.v.append(b)
        self.w.append(float(w))
        self.alive.append(True)
        self.valid.append(checked)

    def _edge(self, a: int, b: int) -> int:
        return self.index[(min(a, b), max(a, b))]

    def checked(self, a: int, b: int) -> bool:
        """True once the edge a-b is known collision-free; marks it so from now on."""
        i = self._edge(a, b)
        was, self.valid[i] = self.valid[i], True
        return was

    def remove(self, a: int, b: int) -> None:
        self.alive[self._edge(a, b)] = False

    def cost(self, a: int, b: int) -> float:
        return self.w[self._edge(a, b)]

    def shortest_path(self, s: int, g: int) -> list[int] | None:
        """Dijkstra from ``s`` to ``g`` over the live edges (None if unreachable)."""
        alive = np.asarray(self.alive)
        graph = csr_matrix((np.asarray(self.w)[alive], (np.asarray(self.u)[alive], np.asarray(self.v)[alive])),
                           shape=(self.n, self.n))
        dist, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
        if not np.isfinite(dist[g]):
            return None
        seq = [g]
        while seq[-1] != s:
            seq.append(int(pred[seq[-1]]))
        return seq[::-1]
