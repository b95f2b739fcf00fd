"""OMPL SpaceInformation over the arm joints (any number) with the collision checker installed."""

from __future__ import annotations

import math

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
        if self.n == 6:
            return self.valid_arm((s[0], s[1], s[2], s[3], s[4], s[5]))
        return self.valid_arm([s[i] for i in range(self.n)])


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


def make_space_information(robot: RobotModel, checker: CollisionChecker,
                           lower: np.ndarray | None = None, upper: np.ndarray | None = None,
                           resolution: float = 0.01,
                           max_edge: float | None = None) -> ob.SpaceInformation:
    """A set-up ``SpaceInformation`` on ``RealVectorStateSpace(6)`` (the arm joints).

    Bounds default to the arm's model limits clipped to [-pi, pi]. The validity checker is
    ``checker.is_valid_arm`` (hand open). ``resolution`` is OMPL's state validity checking
    resolution: a fraction of the space's maximum extent (for 6 joints in [-pi, pi] the extent is
    about 15.4 rad, so 0.01 checks a motion every ~0.15 rad in joint space). ``max_edge``
    [rad]: motions longer than this are invalid (see :class:`EdgeLengthMotionValidator`).
    ``si._infograsp_validity.calls`` counts the collision checks.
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
    if max_edge is not None:
        inner = make()
        inner.setup()
        validator = EdgeLengthMotionValidator(si, inner, float(max_edge))
        si.setMotionValidator(validator)
        si._infograsp_motion = (inner, validator)  # keep them alive with si
    si.setup()
    si._infograsp_validity = validity  # keep the callable alive with si; .calls counts checks
    return si


def arm_state(si: ob.SpaceInformation, q_arm: np.ndarray):
    """A newly allocated OMPL state holding ``q_arm``."""
    s = si.allocState()
    for i, v in enumerate(np.asarray(q_arm, dtype=float)):
        s[i] = float(v)
    return s


def state_to_array(state, n: int | None = None) -> np.ndarray:
    """The first ``n`` values of an OMPL RealVector state as an array (``None``: 6, the UR5's
    joints; pass the arm's DOF for other arms)."""
    n = 6 if n is None else n
    return np.array([state[i] for i in range(n)], dtype=float)
