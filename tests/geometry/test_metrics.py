"""d, d_bound, d_Q and d_cfg (Eqs. 1-2) against hand computation."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.geometry.metrics import (
    GoalDistance,
    d_bound,
    hand_travel,
    joint_limit_penalty,
    rotation_angle,
    se3_distance,
)


def rz(a: float) -> np.ndarray:
    return pin.utils.rotate("z", a)


def test_rotation_angle_matches_axis_angle():
    rng = np.random.default_rng(0)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0, math.pi)
        r1 = pin.exp3(rng.normal(size=3))
        r2 = r1 @ pin.exp3(axis * angle)
        assert rotation_angle(r1, r2) == pytest.approx(angle, abs=1e-7)


def test_se3_distance_is_translation_plus_weighted_angle():
    d = se3_distance(np.zeros(3), np.eye(3), np.array([0.3, 0.4, 0.0]), rz(0.5), 0.2)
    assert d == pytest.approx(0.5 + 0.2 * 0.5)


def test_hand_travel_sums_steps_and_bounds_end_distance():
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    rot = np.stack([np.eye(3), rz(0.1), rz(0.3)])
    assert hand_travel(pos, rot, 1.0) == pytest.approx(2.0 + 0.3)
    assert hand_travel(pos, rot, 1.0) >= se3_distance(pos[0], rot[0], pos[-1], rot[-1], 1.0)
    assert hand_travel(pos[:1], rot[:1], 1.0) == 0.0


def test_d_bound_adds_joint_space_distance():
    qa, qb = np.zeros(6), np.array([3.0, 4.0, 0, 0, 0, 0])
    assert d_bound(0.25, qa, qb, 0.1) == pytest.approx(0.25 + 0.5)


def test_d_q_reduces_to_euclidean_without_uncertainty():
    g = GoalDistance(np.zeros(3), np.eye(3), np.zeros((3, 3)), 0.0025, 0.1)
    assert g(np.array([0.3, 0.0, 0.4]), rz(0.2)) == pytest.approx(0.5 + 0.1 * 0.2)
    g_none = GoalDistance(np.zeros(3), np.eye(3), None, 0.0025, 0.1)
    assert g_none(np.array([0.1, 0.2, 0.0]), np.eye(3)) == pytest.approx(math.hypot(0.1, 0.2))


def test_d_q_is_mahalanobis_with_floor():
    s, sx, sy = 0.0025, 0.04, 0.0025
    q = np.diag([sx**2, sy**2, 0.0])
    g = GoalDistance(np.zeros(3), np.eye(3), q, s, 0.0)
    a = np.array([0.1, 0.0, 0.0])
    assert g(a, np.eye(3)) == pytest.approx(s * 0.1 / math.sqrt(sx**2 + s**2))
    b = np.array([0.0, 0.1, 0.0])
    assert g(b, np.eye(3)) == pytest.approx(s * 0.1 / math.sqrt(sy**2 + s**2))
    # an offset along the uncertain axis costs much less than the same offset across it
    assert g(a, np.eye(3)) < 0.1 * g(b, np.eye(3))


def test_joint_limit_penalty():
    lo, hi = -np.ones(2), np.ones(2)
    assert joint_limit_penalty(np.zeros(2), lo, hi, 0.3) == 0.0
    assert joint_limit_penalty(np.array([0.85, 0.0]), lo, hi, 0.3) == pytest.approx((1 - 0.15 / 0.3) ** 2)
    assert joint_limit_penalty(np.array([1.0, -1.0]), lo, hi, 0.3) == pytest.approx(2.0)
