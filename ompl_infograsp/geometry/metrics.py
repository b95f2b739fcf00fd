"""The distances of the paper's cost functions (Sec. II.B, Eqs. 1-2).

* ``d``       -- SE(3) distance of the hand: translation plus weighted rotation angle.
* ``d_bound`` -- the paper's "ad-hoc distance ... that penalises pairs of configurations far apart
  in joint space": workspace travel of the hand along the edge plus a joint-space term.
* ``d_Q``     -- Mahalanobis distance of the hand to its goal position under the object-position
  covariance Q (Eq. 1, Eq. 2), regularised so that it equals ``d`` when there is no uncertainty.
* ``d_cfg``   -- a penalty for configurations near joint limits ("dangerous configurations").

All functions are pure numpy; the objective (:mod:`ompl_infograsp.planning.objective`) evaluates them on
hand placements computed with pinocchio.
"""

from __future__ import annotations

import numpy as np


def rotation_angle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Geodesic angle [rad] between rotations ``r1`` and ``r2`` (broadcast over leading axes).

    The angle of ``r1^T r2``: ``arccos((trace - 1) / 2)``, clipped for round-off. It is a metric on
    SO(3), so sums of it obey the triangle inequality (used by the admissible heuristic).
    """
    tr = np.einsum("...ij,...ij->...", r1, r2)
    return np.arccos(np.clip((tr - 1.0) * 0.5, -1.0, 1.0))


def se3_distance(
    p1: np.ndarray, r1: np.ndarray, p2: np.ndarray, r2: np.ndarray, rotation_weight: float
) -> np.ndarray:
    """``d`` of Eqs. 1-2: ``|p1 - p2| + rotation_weight * angle(r1, r2)`` [m].

    ``rotation_weight`` [m/rad] converts the rotation angle into a length. The sum of two metrics,
    hence a metric on SE(3).
    """
    return np.linalg.norm(np.asarray(p1) - np.asarray(p2), axis=-1) + rotation_weight * rotation_angle(
        r1, r2
    )


def hand_travel(positions: np.ndarray, rotations: np.ndarray, rotation_weight: float) -> float:
    """Length [m] of the hand's motion through waypoints: the sum of ``d`` between neighbours.

    ``positions`` (W, 3), ``rotations`` (W, 3, 3). At least the SE(3) distance of the two ends.
    """
    if len(positions) < 2:
        return 0.0
    dp = positions[1:] - positions[:-1]
    lin = np.sqrt((dp * dp).sum(axis=1)).sum()
    tr = (rotations[1:] * rotations[:-1]).sum(axis=(1, 2))  # trace(R_a^T R_b)
    ang = np.arccos(np.clip((tr - 1.0) * 0.5, -1.0, 1.0)).sum()
    return float(lin + rotation_weight * ang)


def d_bound(travel: float, q_a: np.ndarray, q_b: np.ndarray, joint_weight: float) -> float:
    """``d_bound(x, x')`` of Eq. 2 for the edge x -> x' [m].

    Hand travel along the edge in SE(3) plus ``joint_weight`` [m/rad] times the joint-space
    Euclidean distance, so that pairs far apart in joint space are penalised even where the hand
    barely moves (the paper's description of d_bound). The paper prints ``d_bound(x, x_root)``; an
    edge cost searched by A* must depend on the edge, so we read it as the edge's own length.
    """
    return float(travel + joint_weight * np.linalg.norm(np.asarray(q_b) - np.asarray(q_a)))


class GoalDistance:
    """``d_Q(x, x_goal)`` of Eqs. 1-2: the Mahalanobis distance of the hand to its goal.

    ``d_Q = s * sqrt(a^T (Q + s^2 I)^-1 a) + w_rot * angle(R, R_goal)`` with ``a`` the hand's
    position offset from its goal position and ``s`` = ``position_floor`` [m].

    Q (the covariance of the object-position particles) is singular when there is no uncertainty
    (or none along some axis). Adding ``s^2 I`` makes it invertible, and the factor ``s`` keeps the
    result a length: with Q = 0 it is exactly ``|a|``, so d_Q reduces to the SE(3) distance ``d``
    of the paper's uncertainty-free c1/c2. Along an axis with standard deviation sigma >> s an
    offset costs only ``s / sqrt(sigma^2 + s^2)`` of its length: the goal is "wide" where the
    object may be, which lets the hand approach along the uncertain axis.
    """

    def __init__(
        self,
        goal_position: np.ndarray,
        goal_rotation: np.ndarray,
        covariance: np.ndarray | None,
        position_floor: float,
        rotation_weight: float,
    ) -> None:
        self.goal_position = np.asarray(goal_position, dtype=float).reshape(3)
        self.goal_rotation = np.asarray(goal_rotation, dtype=float).reshape(3, 3)
        self.rotation_weight = float(rotation_weight)
        s2 = float(position_floor) ** 2
        q = np.zeros((3, 3)) if covariance is None else np.asarray(covariance, dtype=float)
        # s^2 (Q + s^2 I)^-1: the metric tensor of d_Q's position part (identity when Q = 0).
        self.metric = s2 * np.linalg.inv(q + s2 * np.eye(3))

    def position_part(self, positions: np.ndarray) -> np.ndarray:
        a = np.asarray(positions, dtype=float) - self.goal_position
        return np.sqrt(np.maximum(np.einsum("...i,ij,...j->...", a, self.metric, a), 0.0))

    def __call__(self, position: np.ndarray, rotation: np.ndarray) -> float:
        return float(
            self.position_part(position)
            + self.rotation_weight * rotation_angle(rotation, self.goal_rotation)
        )


def joint_limit_penalty(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, margin: float) -> float:
    """``d_cfg(x)``: penalty for joints within ``margin`` [rad] of a limit (dimensionless).

    ``sum_j max(0, 1 - dist_j / margin)^2`` with ``dist_j`` the distance of joint j to its nearer
    limit: 0 in the comfortable interior, 1 per joint at the limit. Non-negative.
    """
    q = np.asarray(q, dtype=float)
    dist = np.minimum(q - lower, upper - q)
    return float(np.sum(np.maximum(0.0, 1.0 - dist / margin) ** 2))
