"""Batched closed-form sensor/object signed distances against coal and hand references."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.geometry.distances import (
    ParticleFrames,
    bounding_radius,
    sensor_object_distances,
    sensor_object_distances_coal,
    shape_kind,
)

from ompl_infograsp.model.scene import Cylinder


# Unvalidated stand-ins for scene.Box / scene.Sphere (geometry dispatches on ``kind`` and checks
# the dimensions itself, so a bad one can be built here).
@dataclass(frozen=True)
class Box:
    size: tuple[float, float, float]
    kind: ClassVar[str] = "box"


@dataclass(frozen=True)
class Sphere:
    radius: float
    kind: ClassVar[str] = "sphere"


def random_rotations(rng: np.random.Generator, k: int) -> np.ndarray:
    q = rng.standard_normal((k, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.stack([pin.Quaternion(*qi).toRotationMatrix() for qi in q])  # (w, x, y, z)


def random_scene(rng: np.random.Generator, w: int, s: int, k: int, spread: float):
    rot = random_rotations(rng, k)
    tr = rng.uniform(-0.1, 0.1, (k, 3))
    centers = rng.uniform(-spread, spread, (w, s, 3))
    radii = rng.uniform(0.002, 0.02, s)
    return centers, radii, rot, tr


def test_shape_is_a_real_cylinder_or_duck_typed():
    cyl = Cylinder(0.04, 0.2)
    assert shape_kind(cyl) == "cylinder"
    assert bounding_radius(cyl) == pytest.approx(np.hypot(0.04, 0.1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cylinder_matches_coal_on_separated_pairs(seed):
    rng = np.random.default_rng(seed)
    cyl = Cylinder(float(rng.uniform(0.02, 0.06)), float(rng.uniform(0.08, 0.3)))
    centers, radii, rot, tr = random_scene(rng, w=6, s=6, k=40, spread=0.3)   # 1440 pairs
    d = sensor_object_distances(centers, radii, rot, tr, cyl)
    ref = sensor_object_distances_coal(centers, radii, rot, tr, cyl)
    assert d.shape == ref.shape == (6, 6, 40)
    sep = ref > 1e-4
    assert sep.sum() >= 1000
    np.testing.assert_allclose(d[sep], ref[sep], atol=1e-6, rtol=0)


def test_cylinder_matches_coal_close_to_the_surface():
    """Pairs just outside the surface (0.1 to 10 mm), side and caps, all rotations."""
    rng = np.random.default_rng(7)
    cyl = Cylinder(0.035, 0.12)
    k, w, s = 30, 8, 6
    rot = random_rotations(rng, k)
    tr = rng.uniform(-0.1, 0.1, (k, 3))
    radii = np.full(s, 0.005)
    # points on random surface locations of particle 0, pushed outwards
    centers = np.empty((w, s, 3))
    for wi in range(w):
        for si in range(s):
            phi = rng.uniform(0, 2 * np.pi)
            if rng.random() < 0.5:   # side
                p = np.array([np.cos(phi) * (cyl.radius + 0.005 + rng.uniform(1e-4, 1e-2)),
                              np.sin(phi) * (cyl.radius + 0.005 + rng.uniform(1e-4, 1e-2)),
                              rng.uniform(-0.06, 0.06)])
            else:                    # cap
                rr = rng.uniform(0, cyl.radius)
                p = np.array([np.cos(phi) * rr, np.sin(phi) * rr,
                              np.sign(rng.standard_normal()) * (0.06 + 0.005
                                                                + rng.uniform(1e-4, 1e-2))])
            centers[wi, si] = rot[0] @ p + tr[0]
    d = sensor_object_distances(centers, radii, rot, tr, cyl)
    ref = sensor_object_distances_coal(centers, radii, rot, tr, cyl)
    sep = ref > 1e-5
    assert sep[:, :, 0].all()
    np.testing.assert_allclose(d[sep], ref[sep], atol=1e-6, rtol=0)


# (local sensor centre, sensor radius, expected signed distance) for Cylinder(0.05, 0.2)
HAND_CASES = [
    ((0.04, 0.0, 0.0), 0.005, -0.015),     # inside near the side: 10 mm deep + radius
    ((0.0, 0.03, 0.05), 0.005, -0.025),    # inside near the side, off-centre
    ((0.0, 0.0, 0.09), 0.005, -0.015),     # inside near the top cap
    ((0.03, 0.0, -0.095), 0.005, -0.010),  # inside near the bottom cap, off axis
    ((0.0, 0.0, 0.0), 0.005, -0.055),      # at the centre: side is nearest (50 mm)
    ((0.045, 0.0, 0.0), 0.01, -0.015),     # centre inside, sphere pokes out
    ((0.055, 0.0, 0.0), 0.01, -0.005),     # centre outside, overlapping the side
    ((0.0, 0.0, 0.105), 0.01, -0.005),     # centre outside, overlapping the cap
    ((0.08, 0.0, 0.14), 0.005, 0.045),     # outside beyond the rim: 3-4-5 triangle
    ((0.0, 0.07, 0.0), 0.005, 0.015),      # outside the side
    ((0.0, 0.0, -0.13), 0.005, 0.025),     # outside below the cap
    ((0.05, 0.0, 0.1), 0.0, 0.0),          # on the rim, zero radius
]


@pytest.mark.parametrize("local,radius,expected", HAND_CASES)
def test_hand_cases_identity_pose(local, radius, expected):
    cyl = Cylinder(0.05, 0.2)
    d = sensor_object_distances(np.array(local, float)[None, None], np.array([radius]),
                                np.eye(3)[None], np.zeros((1, 3)), cyl)
    assert d.shape == (1, 1, 1)
    assert d[0, 0, 0] == pytest.approx(expected, abs=1e-12)


def test_hand_cases_batched_under_random_poses():
    """The same hand cases, all at once, in several random object frames (batch layout)."""
    rng = np.random.default_rng(3)
    cyl = Cylinder(0.05, 0.2)
    k = 5
    rot = random_rotations(rng, k)
    tr = rng.uniform(-0.2, 0.2, (k, 3))
    local = np.array([c[0] for c in HAND_CASES])            # (S, 3)
    radii = np.array([c[1] for c in HAND_CASES])            # (S,)
    expected = np.array([c[2] for c in HAND_CASES])
    # waypoint j holds the hand cases expressed in particle j's frame
    centers = np.einsum("kij,sj->ksi", rot, local) + tr[:, None, :]   # (W=k, S, 3)
    d = sensor_object_distances(centers, radii, rot, tr, cyl)        # (k, S, k)
    for j in range(k):
        np.testing.assert_allclose(d[j, :, j], expected, atol=1e-12)
    # the off-diagonal entries agree with coal where separated
    ref = sensor_object_distances_coal(centers, radii, rot, tr, cyl)
    sep = ref > 1e-4
    np.testing.assert_allclose(d[sep], ref[sep], atol=1e-6)


def test_coal_agrees_when_penetrating_near_the_side_but_not_near_the_caps():
    """Documents the measured coal 3.0.3 limitation: our closed form is the reference there."""
    cyl = Cylinder(0.05, 0.2)
    side = np.array([[[0.04, 0.0, 0.0], [0.045, 0.0, 0.01]]])
    cap = np.array([[[0.0, 0.0, 0.09], [0.03, 0.0, 0.095]]])
    radii = np.array([0.005, 0.005])
    args = (np.eye(3)[None], np.zeros((1, 3)), cyl)
    np.testing.assert_allclose(sensor_object_distances(side, radii, *args),
                               sensor_object_distances_coal(side, radii, *args), atol=1e-6)
    ours = sensor_object_distances(cap, radii, *args)
    np.testing.assert_allclose(ours.ravel(), [-0.015, -0.010], atol=1e-12)


@pytest.mark.parametrize("shape", [Box((0.05, 0.08, 0.2)), Sphere(0.04)])
def test_other_shapes_match_coal_when_separated(shape):
    rng = np.random.default_rng(11)
    centers, radii, rot, tr = random_scene(rng, w=4, s=5, k=20, spread=0.3)
    d = sensor_object_distances(centers, radii, rot, tr, shape)
    ref = sensor_object_distances_coal(centers, radii, rot, tr, shape)
    sep = ref > 1e-4
    assert sep.sum() > 300
    np.testing.assert_allclose(d[sep], ref[sep], atol=1e-6)


def test_box_and_sphere_penetration_by_hand():
    box = Box((0.1, 0.2, 0.4))
    pts = np.array([[[0.04, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]])
    radii = np.array([0.0, 0.0, 0.01])
    d = sensor_object_distances(pts, radii, np.eye(3)[None], np.zeros((1, 3)), box)
    np.testing.assert_allclose(d.ravel(), [-0.01, -0.05, 0.04], atol=1e-12)
    d = sensor_object_distances(pts, radii, np.eye(3)[None], np.zeros((1, 3)), Sphere(0.05))
    np.testing.assert_allclose(d.ravel(), [-0.01, -0.05, 0.04], atol=1e-12)


def test_bad_inputs_are_rejected():
    cyl = Cylinder(0.05, 0.2)
    ok = (np.zeros((2, 3, 3)), np.zeros(3), np.eye(3)[None], np.zeros((1, 3)))
    assert sensor_object_distances(*ok, cyl).shape == (2, 3, 1)
    with pytest.raises(ValueError):
        sensor_object_distances(np.zeros((3, 3)), *ok[1:], cyl)
    with pytest.raises(ValueError):
        sensor_object_distances(ok[0], np.zeros(2), *ok[2:], cyl)
    with pytest.raises(ValueError):
        sensor_object_distances(*ok[:3], np.zeros((2, 3)), cyl)
    with pytest.raises(ValueError):  # a scene.Cylinder may already refuse to be built
        sensor_object_distances(*ok, Sphere(-0.05))
    with pytest.raises(TypeError):
        sensor_object_distances(*ok, object())
    with pytest.raises(TypeError, match="kind"):   # dimensions alone do not make a shape
        sensor_object_distances(*ok, type("Ball", (), {"radius": 0.05})())


def test_batched_fast_path_equals_pointwise_formula():
    """The in-place per-axis fast path equals the generic (..., 3) formula."""
    from ompl_infograsp.geometry.distances import point_cylinder_signed_distance, to_object_frame

    rng = np.random.default_rng(5)
    cyl = Cylinder(0.03, 0.15)
    centers, radii, rot, tr = random_scene(rng, w=7, s=6, k=33, spread=0.2)
    d = sensor_object_distances(centers, radii, rot, tr, cyl)
    local = to_object_frame(centers.reshape(-1, 3), rot, tr)
    ref = point_cylinder_signed_distance(local, 0.03, 0.15).reshape(7, 6, 33) - radii[:, None]
    np.testing.assert_allclose(d, ref, atol=1e-14)
    # the loop-free result equals an explicit loop over particles
    for j in range(33):
        loc = (centers - tr[j]) @ rot[j]
        np.testing.assert_allclose(
            d[:, :, j], point_cylinder_signed_distance(loc, 0.03, 0.15) - radii, atol=1e-14)
    assert (d < 0).any() and (d > 0).any()


@pytest.mark.parametrize("shape", [Cylinder(0.04, 0.2), Box((0.1, 0.06, 0.2)), Sphere(0.05)],
                         ids=["cylinder", "box", "sphere"])
def test_particle_frames_match_sensor_object_distances(shape):
    """The prepared one-GEMM path gives the same distances as the per-call function."""
    rng = np.random.default_rng(11)
    rot = random_rotations(rng, 20)
    tr = rng.normal(scale=0.1, size=(20, 3))
    centres = rng.normal(scale=0.15, size=(7, 5, 3))
    radii = np.zeros(5)
    ref = sensor_object_distances(centres, radii, rot, tr, shape)            # (W, S, K)
    got = ParticleFrames(rot, tr, shape).point_distances(centres.reshape(-1, 3))
    assert got.shape == (35, 20)
    assert np.allclose(got, ref.reshape(35, 20), atol=1e-12)
