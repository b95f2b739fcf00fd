"""OMPL SpaceInformation over the arm joints (any number) with the collision checker installed,
and the one conversion between OMPL states and numpy arrays (:func:`arm_state`,
:func:`state_to_array`) and the one joint-space interpolation (:func:`interpolate`,
:func:`dense_path`) the rest of the package uses."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ompl import base as ob

from ..model.collision import CollisionChecker
from ..errors import ConfigError
from ..model.robot import RobotModel


class CountingValidity:
    """OMPL's state validity callable: ``checker.is_valid_arm`` on the state, counting its calls."""

    def __init__(self, checker: CollisionChecker, n: int) -> None:
        self.valid_arm = checker.is_valid_arm
        self.n = n
        self.calls = 0

    def __call__(self, s) -> bool:
        self.calls += 1
        return self.valid_arm(state_values(s, self.n))


class EdgeLengthMotionValidator(ob.MotionValidator):
    """Motions longer than ``max_edge`` (OMPL's state distance) are invalid; others are checked
    by an inner SpaceInformation with OMPL's own discrete motion validator.

    This is the paper's roadmap rule: PRM "finds all its neighbouring nodes within a given
    threshold" (Sec. II.B). OMPL's PRM connects k nearest neighbours, and its connection
    strategy/filter setters are not bound in Python, so the threshold is applied here.
    """

    def __init__(self, si: ob.SpaceInformation, inner: ob.SpaceInformation, max_edge: float) -> None:
        super().__init__(si)
        self.inner = inner
        self.max_edge = max_edge

    def checkMotion(self, s1, s2, *last_valid) -> bool:  # noqa: N802 (OMPL's name)
        if self.inner.distance(s1, s2) > self.max_edge:
            return False
        return self.inner.checkMotion(s1, s2)


@dataclass(frozen=True)
class ArmSpace:
    """A set-up ``SpaceInformation`` over the arm joints and the Python objects installed in it.

    ``validity.calls`` counts the collision checks made through ``si``; ``motion_validator`` is
    the :class:`EdgeLengthMotionValidator` (None without ``max_edge``). Holding them here keeps
    them alive as long as the caller uses ``si``, and none of them refers back to ``si`` (a
    Python reference to ``si`` from an object ``si`` holds is a cycle through C++ that no
    garbage collector sees: nanobind's "leaked instances" at exit).
    """

    si: ob.SpaceInformation
    validity: CountingValidity
    motion_validator: EdgeLengthMotionValidator | None
    lower: np.ndarray
    upper: np.ndarray

    @property
    def dimension(self) -> int:
        """Number of arm joints (the state's values ``0..n-1``)."""
        return len(self.lower)


def make_space_information(robot: RobotModel, checker: CollisionChecker,
                           lower: np.ndarray | None = None, upper: np.ndarray | None = None,
                           resolution: float = 0.01,
                           max_edge: float | None = None) -> ArmSpace:
    """A set-up ``SpaceInformation`` on ``RealVectorStateSpace(n)`` (the arm joints), as an
    :class:`ArmSpace`.

    Bounds default to the arm's model limits clipped to [-pi, pi]. The validity checker is
    ``checker.is_valid_arm`` (hand open). ``resolution`` is OMPL's state validity checking
    resolution: a fraction of the space's maximum extent (for 6 joints in [-pi, pi] the extent is
    about 15.4 rad, so 0.01 checks a motion every ~0.15 rad in joint space). ``max_edge``
    [rad]: motions longer than this are invalid (see :class:`EdgeLengthMotionValidator`).
    ``ArmSpace.validity.calls`` counts the collision checks.
    """
    n = len(robot.arm_joint_names)
    lo = np.clip(robot.arm_lower, -math.pi, math.pi) if lower is None else np.asarray(lower, float)
    hi = np.clip(robot.arm_upper, -math.pi, math.pi) if upper is None else np.asarray(upper, float)
    if lo.shape != (n,) or hi.shape != (n,):
        raise ConfigError("bounds", f"lower and upper must have {n} values")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ConfigError("bounds", f"need finite lower < upper, got {lo} / {hi}")
    if not (0.0 < resolution < 1.0):
        raise ConfigError("resolution", f"must be in (0, 1), got {resolution}")
    validity = CountingValidity(checker, n)

    def make() -> ob.SpaceInformation:
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(validity)
        si.setStateValidityCheckingResolution(resolution)
        return si

    si = make()
    validator = None
    if max_edge is not None:
        inner = make()
        inner.setup()
        validator = EdgeLengthMotionValidator(si, inner, float(max_edge))
        si.setMotionValidator(validator)
    si.setup()
    return ArmSpace(si, validity, validator, lo.copy(), hi.copy())


def arm_state(si: ob.SpaceInformation, q_arm: np.ndarray):
    """A newly allocated OMPL state of ``si`` holding ``q_arm`` (the one array -> state conversion)."""
    s = si.allocState()
    set_state(s, q_arm)
    return s


def set_state(state, q_arm: np.ndarray) -> None:
    """Write ``q_arm`` into the first values of an OMPL RealVector ``state``."""
    for i, v in enumerate(np.asarray(q_arm, dtype=float)):
        state[i] = float(v)


def state_values(state, n: int) -> tuple[float, ...]:
    """The first ``n`` values of an OMPL RealVector state (a tuple: the hot path of the validity
    checker and the objective's ``motionCost``)."""
    if n == 6:
        return (state[0], state[1], state[2], state[3], state[4], state[5])
    return tuple([state[i] for i in range(n)])


def state_to_array(state, n: int | None = None) -> np.ndarray:
    """The first ``n`` values of an OMPL RealVector state as an array (``None``: 6, the UR5's
    joints; pass the arm's DOF for other arms). The one state -> array conversion."""
    return np.array(state_values(state, 6 if n is None else n), dtype=float)


def interpolate(q_a: np.ndarray, q_b: np.ndarray, step: float) -> np.ndarray:
    """The straight joint-space motion q_a -> q_b at ``n + 1`` points ``q_a + (i / n) (q_b - q_a)``,
    ``n = max(1, ceil(max|q_b - q_a| / step))``: the waypoints at which the objective evaluates an
    edge (``step`` = ``edge_step``; :func:`kernels.edge_geometry` computes the same points, with
    the ends exactly q_a and q_b, where this may differ from q_b in the last bit), at which a
    path is reported (``result.json``'s ``path.q``) and at which a motion is executed or checked."""
    q_a, q_b = np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)
    delta = q_b - q_a
    steps = max(1, math.ceil(float(np.abs(delta).max()) / step)) if delta.size else 1
    return q_a + np.multiply.outer(np.arange(steps + 1) / steps, delta)


def dense_path(path: np.ndarray, step: float) -> np.ndarray:
    """``path`` (N, n) interpolated edge by edge (:func:`interpolate`), so that no joint moves more
    than ``step`` between points; the vertices are kept."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path.copy()
    return np.concatenate([path[:1], *(interpolate(a, b, step)[1:] for a, b in zip(path[:-1], path[1:]))])
