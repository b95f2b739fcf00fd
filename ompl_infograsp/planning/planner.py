"""Planning with OMPL's own planners on a route that cannot deadlock.

**PRM and PRM\\*.** In ompl 2.0.1 ``PRM::solve`` starts a C++ thread (``checkForSolution``) that
calls the objective; with a Python objective that thread needs the GIL, which the calling thread
holds while it waits for it: ``solve(t)`` hangs (measured 30 of 30 runs,
``shared/notes/ompl_python_pitfalls.md``). We therefore never let that thread do any work:

1. ``solve(0.0)`` once, before construction: PRM adds the root and goal milestones on the calling
   thread; the solution thread sees an expired termination condition and exits at once.
2. Grow the roadmap on the calling thread with PRM's own single-threaded ``growRoadmap`` /
   ``expandRoadmap`` (2:1, as ``constructRoadmap`` does), stopped by a milestone count and/or a
   time budget through a termination condition evaluated on the calling thread.
3. ``solve(0.0)`` again: the solution thread exits at once and PRM answers the query on the
   calling thread with its own A\\* (``constructApproximateSolution``), guided by the objective's
   admissible ``motionCostHeuristic``; a path ending at the goal with difference 0 is exact.

Adding root and goal first means the roadmap after n2 > n1 milestones contains the one after n1
(same seed), so PRM\\*'s cost cannot increase with the budget. Growth and expansion alternate by
milestone counts, not by wall-clock slices, so a ``max_milestones`` run is repeatable bit for bit.

**Other planners** (RRT\\*, Informed RRT\\*, SORRT\\*, BIT\\*, FMT\\*, BFMT\\*, RRT, RRTConnect ...) run
their ordinary ``solve`` on the calling thread; they have no helper thread calling Python.

Planner settings come as a MoveIt-like spec (``type: geometric::PRMstar`` plus flat parameters),
mapped to the planners' explicit setters (``params()`` is not bound in ompl 2.0.1).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from .. import validate
from ..errors import ConfigError
from .space import state_to_array

#: Planners the entry point accepts (``geometric::<name>``); PRM-family use the safe route.
PLANNER_TYPES: tuple[str, ...] = (
    "PRM",
    "PRMstar",
    "RRTstar",
    "InformedRRTstar",
    "SORRTstar",
    "BITstar",
    "FMT",
    "BFMT",
    "RRT",
    "RRTConnect",
)
ROADMAP_PLANNERS = ("PRM", "PRMstar")
_NOT_PARAMETERS = {"setup", "setDefaultConnectionStrategy", "setProjectionEvaluator", "setName"}
#: Milestones grown per growth slice (expansion slices are half of it), as PRM's 2:1 ratio.
GROW_CHUNK = 64
#: Termination checks (about one per sampling attempt) after which a growth slice ends.
SLICE_CHECKS = 4000


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def _setter_type(method: Any) -> str | None:
    """``bool``, ``int`` or ``float``: the one argument's type in a binding's signature
    (``setRange(self, distance: float) -> None``); None for anything else (a ProblemDefinition)."""
    m = re.match(r"\s*\w+\(self, \w+: (bool|int|float)\)", getattr(method, "__doc__", None) or "")
    return m.group(1) if m else None


def planner_parameters(type_name: str) -> dict[str, str]:
    """Flat parameter names of a planner -> the OMPL setter they map to (``range`` -> setRange):
    the setters of one bool, int or float."""
    cls = getattr(og, type_name)
    return {
        _snake(m[3:]): m
        for m in dir(cls)
        if m.startswith("set") and m not in _NOT_PARAMETERS and callable(getattr(cls, m))
        and _setter_type(getattr(cls, m)) is not None
    }


#: float parameters that are fractions
_FRACTIONS = ("goal_bias", "prune_threshold_fraction")


def check_parameter(type_name: str, key: str, value: Any) -> Any:
    """A flat planner parameter's value checked against its setter's type: a bool, an integer
    >= 0 (counts; at most ``planner.max_milestones``' limit), a finite number >= 0 (a fraction:
    <= 1). ``ConfigError(planner.<key>)`` otherwise; the value is returned as given."""
    kind = _setter_type(getattr(getattr(og, type_name), planner_parameters(type_name)[key]))
    name = f"planner.{key}"
    if kind == "bool":
        validate.boolean(name, value)
    elif kind == "int":
        validate.integer(name, value, lo=0, hi=validate.LIMITS["planner.max_milestones"])
    else:
        validate.number(name, value, lo=0.0, hi=1.0 if key in _FRACTIONS else None)
    return value


@dataclass(frozen=True)
class PlannerSpec:
    """A MoveIt-like planner spec (config section ``planner``).

    ``type``: ``geometric::<name>`` with name in :data:`PLANNER_TYPES`. ``time`` [s]: budget.
    ``max_milestones``: PRM/PRM* stop growing the roadmap at this many milestones (the repeatable
    budget). ``collision_step`` [rad]: the largest joint step between collision checks along a
    motion (OMPL's validity checking resolution). ``max_edge`` [rad]: the longest motion (joint
    distance) the roadmap may connect -- the paper's "neighbouring nodes within a given
    threshold"; ``None``: no limit. ``bounds_margin`` [rad]: sample the roadmap only in the box
    spanned by root and goal, widened by this margin (``None``: the whole joint range). ``simplify``: OMPL path simplification after planning (off by default: shortcutting
    would erase the exploratory sweep). ``params``: flat planner parameters.
    """

    type: str = "geometric::PRMstar"
    time: float = 5.0
    max_milestones: int | None = None
    simplify: bool = False
    params: Mapping[str, Any] = field(default_factory=dict)
    collision_step: float = 0.03
    max_edge: float | None = None
    bounds_margin: float | None = None

    def __post_init__(self) -> None:
        name = self.name
        if name not in PLANNER_TYPES:
            valid = ", ".join(f"geometric::{p}" for p in PLANNER_TYPES)
            raise ConfigError("planner.type", f"unknown planner {self.type!r}; valid: {valid}")
        num = validate.number
        object.__setattr__(self, "time", num("planner.time", self.time, lo=0.0, lo_open=True))
        if self.max_milestones is not None:
            object.__setattr__(self, "max_milestones",
                               validate.integer("planner.max_milestones", self.max_milestones, lo=1))
        object.__setattr__(self, "collision_step",
                           num("planner.collision_step", self.collision_step,
                               lo=validate.MIN_STEPS["planner.collision_step"], hi=0.5))
        for attr in ("max_edge", "bounds_margin"):          # [rad] or None (no limit)
            if getattr(self, attr) is not None:
                object.__setattr__(self, attr, num(f"planner.{attr}", getattr(self, attr), lo=0.0, lo_open=True))
        validate.boolean("planner.simplify", self.simplify)
        valid_params = planner_parameters(name)
        for key, value in dict(self.params).items():
            if key not in valid_params:
                raise ConfigError(
                    f"planner.{key}",
                    f"unknown parameter for {name}; valid: {', '.join(sorted(valid_params))}",
                )
        params = {key: check_parameter(name, key, value) for key, value in dict(self.params).items()}
        object.__setattr__(self, "params", params)

    @property
    def name(self) -> str:
        return self.type.split("::", 1)[1] if self.type.startswith("geometric::") else self.type


@dataclass(frozen=True)
class PlanResult:
    """What a planning query returned.

    ``path`` (N, n_arm): the planner's waypoints (roadmap vertices for PRM), root first. ``status``
    is ``exact`` (ends at the goal), ``approximate`` (ends elsewhere) or ``failed`` (no path).
    """

    status: str
    path: np.ndarray
    cost: float
    planning_time: float
    milestones: int
    edges: int
    planner: str
    objective: str
    ompl_status: str


def make_planner(si: ob.SpaceInformation, spec: PlannerSpec):
    """An OMPL planner of ``spec.type`` with ``spec.params`` applied through its setters.

    A planner with a ``range`` (RRT, RRT*, Informed RRT*, SORRT*, RRTConnect) not given one has
    it set to ``spec.max_edge``: the space rejects every motion longer than that, and OMPL's
    default range (a fifth of the space's extent, about 1.8 rad on the UR5's box) made most
    extensions invalid (RRT* on default.yaml: approximate after 10 s; with range = max_edge,
    exact)."""
    planner = getattr(og, spec.name)(si)
    setters = planner_parameters(spec.name)
    if spec.max_edge is not None and "range" in setters and "range" not in spec.params:
        planner.setRange(float(spec.max_edge))
    for key, value in spec.params.items():
        try:
            getattr(planner, setters[key])(value)
        except TypeError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"planner.{key}", f"rejected by {spec.name}: {first}") from None
    return planner


class RoadmapSession:
    """A PRM/PRM* roadmap that can be grown, queried and re-queried (anytime, re-planning).

    All work happens on the calling thread (see the module docstring).
    """

    def __init__(self, si: ob.SpaceInformation, pdef: ob.ProblemDefinition, spec: PlannerSpec) -> None:
        if spec.name not in ROADMAP_PLANNERS:
            raise ConfigError("planner.type", f"{spec.type} is not a roadmap planner")
        self.si, self.pdef, self.spec = si, pdef, spec
        self.planner = make_planner(si, spec)
        self.planner.setProblemDefinition(pdef)
        self.planner.setup()
        self.build_time = 0.0
        self._grow = True
        self.planner.solve(0.0)  # adds root and goal milestones on this thread; finds nothing yet

    def grow(self, max_milestones: int | None, seconds: float) -> None:
        """Add milestones until ``max_milestones`` or ``seconds`` have passed, PRM's 2:1 ratio."""
        planner = self.planner
        deadline = time.perf_counter() + seconds
        t0 = time.perf_counter()
        cap = max_milestones if max_milestones is not None else 2**62
        while planner.milestoneCount() < cap and time.perf_counter() < deadline:
            chunk = GROW_CHUNK if self._grow else GROW_CHUNK // 2
            target = min(cap, planner.milestoneCount() + chunk)
            # A slice also ends after a fixed number of termination checks (one per attempt), so
            # an expansion that cannot add milestones (every bounce motion rejected) cannot stall,
            # and the sequence of slices stays independent of the clock.
            checks = [0]

            def done() -> bool:
                checks[0] += 1
                return (
                    planner.milestoneCount() >= target
                    or checks[0] > SLICE_CHECKS
                    or time.perf_counter() >= deadline
                )

            ptc = ob.PlannerTerminationCondition(done)
            if self._grow:
                planner.growRoadmapPtc(ptc)
            else:
                planner.expandRoadmapPtc(ptc)
            self._grow = not self._grow
        self.build_time += time.perf_counter() - t0

    def query(self) -> tuple[str, og.PathGeometric | None, str]:
        """PRM's own A* over the current roadmap: (status, path, OMPL status text)."""
        self.pdef.clearSolutionPaths()
        status = self.planner.solve(0.0)
        text = str(status)
        if not self.pdef.hasSolution():
            return "failed", None, text
        path = self.pdef.getSolutionPath()
        exact = self.pdef.hasExactSolution() or self.pdef.getSolutionDifference() <= 1e-12
        if exact and not self.pdef.hasExactSolution():
            # PRM's zero-time query files a path that reaches the goal as approximate (difference
            # 0); filed again as exact, so that pdef.hasExactSolution() agrees with the status
            self.pdef.clearSolutionPaths()
            self.pdef.addSolutionPath(path, False, 0.0, self.planner.getName())
            path = self.pdef.getSolutionPath()
        return ("exact" if exact else "approximate"), path, text


def path_to_array(path: og.PathGeometric, n: int) -> np.ndarray:
    """The states of an OMPL path as an array (N, n) (:func:`~.space.state_to_array`)."""
    return np.array([state_to_array(path.getState(i), n) for i in range(path.getStateCount())]).reshape(-1, n)


def solve(
    si: ob.SpaceInformation,
    pdef: ob.ProblemDefinition,
    spec: PlannerSpec,
    objective_name: str,
) -> PlanResult:
    """Run ``spec`` on ``pdef`` (objective already set) and return the path; never hangs."""
    n = si.getStateDimension()
    obj = pdef.getOptimizationObjective()
    t0 = time.perf_counter()
    if spec.name in ROADMAP_PLANNERS:
        session = RoadmapSession(si, pdef, spec)
        session.grow(spec.max_milestones, spec.time)
        status, path, text = session.query()
        planner = session.planner
        milestones, edges = planner.milestoneCount(), planner.edgeCount()
    else:
        planner = make_planner(si, spec)
        planner.setProblemDefinition(pdef)
        planner.setup()
        result = planner.solve(ob.timedPlannerTerminationCondition(spec.time))
        text = str(result)
        if pdef.hasSolution():
            path = pdef.getSolutionPath()
            status = "exact" if pdef.hasExactSolution() else "approximate"
        else:
            path, status = None, "failed"
        pd = ob.PlannerData(si)
        planner.getPlannerData(pd)
        milestones, edges = pd.numVertices(), pd.numEdges()
    if path is not None and spec.simplify:
        og.PathSimplifier(si, pdef.getGoal(), obj).simplify(path, 1.0)
    elapsed = time.perf_counter() - t0
    if path is None:
        return PlanResult("failed", np.zeros((0, n)), math.inf, elapsed, milestones, edges, spec.name, objective_name, text)
    return PlanResult(
        status,
        path_to_array(path, n),
        float(path.cost(obj).value()),
        elapsed,
        int(milestones),
        int(edges),
        spec.name,
        objective_name,
        text,
    )
