"""The information objective as a plug-in for a user's own OMPL pipeline.

A user who already has an ``ob.SpaceInformation`` over their arm's joints (any number of them)
builds the paper's objective c2-bar (Eq. 2) from a pinocchio model, the tactile sensor frames with
their radii, the palm frame, a belief ``p^1..p^k`` about the object's pose, an observation model
and the goal configuration, and hands it to any OMPL planner::

    from ompl_infograsp.run.plugin import information_objective
    objective = information_objective(si, model, palm_frame="panda_hand",
                                      sensors={"panda_leftfinger": 0.01, "panda_rightfinger": 0.01},
                                      belief=belief, observation=ObservationModel(),
                                      q_goal=q_goal, object_shape=Cylinder(0.03, 0.2))
    pdef.setOptimizationObjective(objective)

No description YAML, collision checker or CLI pipeline is involved: the objective needs only
kinematics (the palm placement along edges and the sensors' offsets from the palm with the hand
held at ``q_hand``), the object's shape and the particles. The state's values ``0..n-1`` are the
arm joints named by ``arm_joints`` (default: the model's first ``n`` joints, ``n`` the state
space's dimension).

PRM and PRM* deadlock in ompl 2.0.1 with any Python objective; use :func:`solve_roadmap` (or
:class:`~ompl_infograsp.planning.planner.RoadmapSession` for anytime growth and re-queries), which grows
the roadmap and answers the query on the calling thread. Tree planners (RRT*, BIT*, FMT*, ...)
may be run as usual, e.g. through ``og.SimpleSetup``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence, Union

import numpy as np
import pinocchio as pin
from ompl import base as ob

from ..belief.particles import PoseBelief
from ..errors import ConfigError, ModelError
from ..planning.objective import InformationGainObjective, ObjectiveWeights
from ..belief.observation import ObservationModel
from ..planning.planner import ROADMAP_PLANNERS, PlannerSpec, PlanResult, solve
from ..planning.problem import PlanningProblem
from ..model.robot import TactileSensor, frame_index
from ..model.scene import Box, Cylinder, Sphere
from ..model.shapes import Capsule, Mesh

__all__ = ["KinematicRobot", "ObjectModel", "information_objective", "solve_roadmap", "path_information"]

#: the object shapes the objective's distance step supports (closed forms; a mesh's SDF grid)
ObjectShape = Union[Cylinder, Box, Sphere, Capsule, Mesh]


def _sensor_triples(sensors: Any) -> list[tuple[str, str, float]]:
    """``{frame: radius}`` or ``[(name, frame, radius), ...]`` as (name, frame, radius) triples;
    ConfigError("sensors") for anything else (a list of frame names raised numpy's unpacking
    error)."""
    form = "{frame: radius} or [(name, frame, radius), ...]"
    if isinstance(sensors, Mapping):
        raw = [(f, f, r) for f, r in sensors.items()]
    elif isinstance(sensors, (str, bytes)) or not isinstance(sensors, Sequence):
        raise ConfigError("sensors", f"expected {form}, got {type(sensors).__name__}")
    else:
        raw = []
        for item in sensors:
            if isinstance(item, (str, bytes)) or not isinstance(item, Sequence) or len(item) != 3:
                raise ConfigError("sensors", f"expected {form}, got the item {item!r}")
            raw.append(tuple(item))
    if not raw:
        raise ConfigError("sensors", "need at least one sensor frame")
    out = []
    for n, f, r in raw:
        if isinstance(r, bool) or not isinstance(r, (int, float, np.integer, np.floating)):
            raise ConfigError("sensors", f"{f}: the radius must be a number [m], got {r!r}")
        out.append((str(n), str(f), float(r)))
    return out


class KinematicRobot:
    """The kinematic part of a robot the objective and the IK need, from a bare pinocchio model.

    ``arm_joints``: the planned joints, in the order of the OMPL state's values; every other joint
    of the model is a hand joint, held at ``q_hand`` (full-model joint values by name, or an
    array over the hand joints; default: the model's neutral posture clipped to its limits).
    ``sensors``: ``{frame: radius}`` or ``[(name, frame, radius), ...]``.
    """

    def __init__(self, model: pin.Model, arm_joints: Sequence[str], palm_frame: str,
                 sensors: Mapping[str, float] | Sequence[tuple[str, str, float]],
                 q_hand: Mapping[str, float] | Sequence[float] | None = None,
                 q_start: Sequence[float] | None = None) -> None:
        self.model = model
        self.name = model.name or "robot"
        self.data = model.createData()
        dup = sorted({j for j in arm_joints if list(arm_joints).count(j) > 1})
        if dup:       # six copies of one name planned six values onto that one joint
            raise ConfigError("arm_joints", f"listed more than once: {', '.join(map(str, dup))}")
        for jn in arm_joints:
            if not model.existJointName(jn):
                raise ConfigError("arm_joints", f"{jn!r} is not a joint of the model")
            j = model.joints[model.getJointId(jn)]
            if j.nq == 2 and j.nv == 1:    # a URDF continuous joint: (cos, sin)
                raise ConfigError("arm_joints", f"{jn!r} is a continuous joint (two configuration "
                                  "values, cos and sin); build the model from "
                                  "ompl_infograsp.model.robot.urdf_text(path), which makes it revolute within +-2 pi")
            if j.nq != 1:
                raise ConfigError("arm_joints", f"{jn!r} is not a 1-DOF joint of the model")
        self.arm_joint_names = tuple(arm_joints)
        self.hand_joint_names = tuple(n for n in model.names[1:] if n not in self.arm_joint_names)
        jq = lambda n: int(model.joints[model.getJointId(n)].idx_q)  # noqa: E731
        self.arm_idx_q = np.array([jq(n) for n in self.arm_joint_names], dtype=int)
        self.hand_idx_q = np.array([jq(n) for n in self.hand_joint_names], dtype=int)
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.arm_lower = self.lower[self.arm_idx_q].copy()
        self.arm_upper = self.upper[self.arm_idx_q].copy()
        neutral = np.clip(pin.neutral(model), self.lower, self.upper)
        q_open = neutral[self.hand_idx_q].copy()
        if isinstance(q_hand, Mapping):
            for jn, v in q_hand.items():
                if jn not in self.hand_joint_names:
                    raise ConfigError("q_hand", f"unknown hand joint {jn!r}")
                q_open[self.hand_joint_names.index(jn)] = float(v)
        elif q_hand is not None:
            q_open = np.asarray(q_hand, dtype=float)
            if q_open.shape != (len(self.hand_idx_q),):
                raise ConfigError("q_hand", f"needs {len(self.hand_idx_q)} values (hand joints "
                                  f"{', '.join(self.hand_joint_names)})")
        self.q_hand_open = q_open
        self.palm_frame = palm_frame
        self.palm_frame_id = self.frame_id(palm_frame, "palm_frame")
        triples = _sensor_triples(sensors)
        self.sensors = tuple(TactileSensor(n, f, self.frame_id(f, "sensors"), r) for n, f, r in triples)
        for s in self.sensors:
            if not s.radius > 0:
                raise ConfigError("sensors", f"{s.name}: radius must be > 0, got {s.radius}")
        start = neutral[self.arm_idx_q] if q_start is None else np.asarray(q_start, dtype=float)
        self.q_start = self.full_q(start)

    def frame_id(self, frame: str, key: str = "frame") -> int:
        """The model's frame ``frame``; ``ConfigError(key)`` if it has none of that name."""
        fid = frame_index(self.model, frame)
        if fid is None:
            raise ConfigError(key, f"unknown frame {frame!r} in the model")
        return fid

    @property
    def sensor_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.sensors)

    @property
    def sensor_radii(self) -> np.ndarray:
        return np.array([s.radius for s in self.sensors])

    def full_q(self, q_arm: np.ndarray, q_hand: np.ndarray | None = None) -> np.ndarray:
        """The full configuration from the arm values and the hand values (default: ``q_hand``)."""
        q = np.clip(pin.neutral(self.model), self.lower, self.upper)
        q[self.arm_idx_q] = np.asarray(q_arm, dtype=float)
        q[self.hand_idx_q] = self.q_hand_open if q_hand is None else np.asarray(q_hand, dtype=float)
        return q


@dataclass(frozen=True)
class ObjectModel:
    """What the objective needs of the scene: the object's shape (``scene.object_shape``)."""

    object_shape: ObjectShape
    object_pose: pin.SE3


def information_objective(
    si: ob.SpaceInformation,
    model: pin.Model,
    *,
    palm_frame: str,
    sensors: Mapping[str, float] | Sequence[tuple[str, str, float]],
    belief: PoseBelief,
    observation: ObservationModel,
    q_goal: Sequence[float],
    object_shape: ObjectShape,
    q_root: Sequence[float] | None = None,
    arm_joints: Sequence[str] | None = None,
    q_hand: Mapping[str, float] | Sequence[float] | None = None,
    weights: ObjectiveWeights | None = None,
    information: bool = True,
) -> InformationGainObjective:
    """The paper's edge cost c2-bar (Eq. 2) as an ``ob.OptimizationObjective`` on ``si``.

    ``q_goal`` (and ``q_root``, used only by c1-bar reports; default ``q_goal``) are arm
    configurations with as many values as ``si``'s state space has dimensions. ``belief``'s
    particle 0 is the most likely pose p^1. ``information=False`` gives the nominal c2 (J = 1,
    d in place of d_Q) for comparisons. ``object_shape``: a primitive, or a mesh from
    :func:`~ompl_infograsp.model.shapes.load_mesh` (its signed-distance grid is built on first
    use and cached on disk). The returned object also evaluates paths
    (:func:`path_information`).
    """
    if not isinstance(object_shape, (Cylinder, Box, Sphere, Capsule, Mesh)):
        raise ConfigError("object_shape", f"must be a Cylinder, Box, Sphere, Capsule or Mesh "
                          f"(shapes.load_mesh for a file), got {type(object_shape).__name__}")
    if not isinstance(si.getStateSpace(), ob.RealVectorStateSpace):
        raise ConfigError("si", f"the state space must be an ob.RealVectorStateSpace of the arm joints (one "
                          f"value per joint), got {type(si.getStateSpace()).__name__}")
    if not isinstance(belief, PoseBelief):
        raise ConfigError("belief", f"must be a PoseBelief (PoseBelief(rotations (K, 3, 3), translations (K, 3)) "
                          f"for arrays, PoseBelief.sample for a Gaussian), got {type(belief).__name__}")
    if not isinstance(observation, ObservationModel):
        raise ConfigError("observation", f"must be an ObservationModel, got {type(observation).__name__}")
    if weights is not None and not isinstance(weights, ObjectiveWeights):
        raise ConfigError("weights", f"must be an ObjectiveWeights or None, got {type(weights).__name__}")
    n = int(si.getStateDimension())
    named = arm_joints is not None
    if arm_joints is None:    # the model's first n joints (skipping a 2-value one took a finger instead)
        arm_joints = [model.names[j] for j in range(1, min(model.njoints, n + 1))]
    if len(arm_joints) != n:
        raise ConfigError("arm_joints", f"the state space has {n} dimensions but "
                          + (f"{len(arm_joints)} arm joints were named" if named else
                             f"the model has only {len(arm_joints)} joints"))
    try:
        robot = KinematicRobot(model, arm_joints, palm_frame, sensors, q_hand)
    except ModelError as exc:  # pragma: no cover - KinematicRobot raises ConfigError itself
        raise ConfigError("model", str(exc)) from None
    def values(name: str, q: Sequence[float]) -> np.ndarray:
        try:
            a = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(name, f"expected {n} arm joint values, got {q!r}") from None
        if a.shape != (n,) or not np.isfinite(a).all():   # was q_root's ValueError for a bad q_goal
            raise ConfigError(name, f"expected {n} finite arm joint values (the state space's "
                                    f"dimension), got {a.tolist() if a.ndim else q!r}")
        return a

    q_goal = values("q_goal", q_goal)
    root = q_goal if q_root is None else values("q_root", q_root)
    scene = ObjectModel(object_shape, belief.most_likely)
    problem = PlanningProblem(robot, scene, belief, observation, root, q_goal, robot.q_hand_open)  # type: ignore[arg-type]
    return InformationGainObjective(si, problem, weights, information=information)


class _MaxEdgeValidator(ob.MotionValidator):
    """``inner`` (the user's motion validator) on motions up to ``max_edge`` (the state space's
    distance); longer motions are invalid: PRM's neighbour threshold (``solve_roadmap``)."""

    def __init__(self, si: ob.SpaceInformation, inner: ob.MotionValidator, max_edge: float) -> None:
        super().__init__(si)
        self.inner, self.space, self.max_edge = inner, si.getStateSpace(), max_edge

    def checkMotion(self, s1, s2, *last_valid) -> bool:  # noqa: N802 (OMPL's name)
        if self.space.distance(s1, s2) > self.max_edge:
            return False
        return self.inner.checkMotion(s1, s2)


def solve_roadmap(si: ob.SpaceInformation, pdef: ob.ProblemDefinition, planner: str = "PRMstar",
                  max_milestones: int = 1000, seconds: float = 60.0,
                  max_edge: float | None = None) -> PlanResult:
    """OMPL's PRM or PRM* on ``pdef`` (objective set), on the calling thread: no deadlock with a
    Python objective. ``planner``: ``PRM`` or ``PRMstar``; growth stops at ``max_milestones`` or
    after ``seconds``. ``max_edge`` [rad]: the longest motion the roadmap connects (the paper's
    neighbour threshold; the state space's distance); for the call, ``si``'s motion validator
    also refuses longer motions, and it is restored afterwards."""
    if planner not in ROADMAP_PLANNERS:   # "RRTstar" ran RRT* for all of ``seconds``, max_milestones ignored
        raise ConfigError("planner", f"solve_roadmap runs {' or '.join(ROADMAP_PLANNERS)}, got {planner!r}; "
                                     "run a tree planner through og.SimpleSetup or its own solve()")
    spec = PlannerSpec(type=f"geometric::{planner}", time=seconds, max_milestones=max_milestones,
                       max_edge=max_edge)
    obj = pdef.getOptimizationObjective()
    name = "information" if isinstance(obj, InformationGainObjective) else "custom"
    if spec.max_edge is None:
        return solve(si, pdef, spec, name)
    if not si.isSetup():
        si.setup()
    original = si.getMotionValidator()
    si.setMotionValidator(_MaxEdgeValidator(si, original, spec.max_edge))
    si.setup()
    try:
        return solve(si, pdef, spec, name)
    finally:
        si.setMotionValidator(original)
        si.setup()


def path_information(objective: InformationGainObjective, path: np.ndarray) -> dict[str, float]:
    """J along a path (W, n) and the share of particles p^2..p^k a sensor came within d_max of."""
    from .pipeline import evaluate_path

    if not isinstance(objective, InformationGainObjective):
        raise ConfigError("objective", f"must be the objective information_objective returned, got "
                                       f"{type(objective).__name__}")
    try:
        q = np.asarray(path, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("path", f"expected (W, {objective.n}) arm waypoints, got {path!r}") from None
    if q.ndim != 2 or q.shape[1] != objective.n or len(q) == 0 or not np.isfinite(q).all():
        raise ConfigError("path", f"expected (W, {objective.n}) finite arm waypoints, W >= 1, got shape {q.shape}"
                                  + ("" if np.isfinite(q).all() else " with non-finite values"))
    ev = evaluate_path(objective, q)
    return {
        "information_cost": float(ev.edge_costs.sum()),
        "J_mean": float(ev.J_edges.mean()) if len(ev.J_edges) else 1.0,
        "J_min": float(ev.J_edges.min()) if len(ev.J_edges) else 1.0,
        "coverage": ev.coverage,
        "joint_length": ev.joint_length,
    }
