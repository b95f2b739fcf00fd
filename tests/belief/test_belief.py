"""PoseBelief sampling, covariance Q, reordering/resampling; BeliefOptions validation."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief, rot_z
from ompl_infograsp.errors import ConfigError


def mean_pose() -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.7), np.array([0.55, -0.12, 0.83]))


def test_same_seed_same_particles_and_different_seed_differs():
    opts = BeliefOptions(k=32, std=(0.04, 0.0025, 0.01), axes_yaw=0.3, yaw_std=0.1)
    a = PoseBelief.sample(mean_pose(), opts, np.random.default_rng(5))
    b = PoseBelief.sample(mean_pose(), opts, np.random.default_rng(5))
    c = PoseBelief.sample(mean_pose(), opts, np.random.default_rng(6))
    np.testing.assert_array_equal(a.translations, b.translations)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    assert not np.allclose(a.translations[1:], c.translations[1:])


def test_global_numpy_rng_is_not_used():
    opts = BeliefOptions(k=8, std=(0.01, 0.01, 0.01))
    np.random.seed(0)
    state = np.random.get_state()[1].copy()
    PoseBelief.sample(mean_pose(), opts, np.random.default_rng(1))
    np.testing.assert_array_equal(np.random.get_state()[1], state)


def test_seed_option_used_without_rng():
    opts = BeliefOptions(k=8, std=(0.01, 0.02, 0.0), seed=3)
    a = PoseBelief.sample(mean_pose(), opts)
    b = PoseBelief.sample(mean_pose(), opts, np.random.default_rng(3))
    np.testing.assert_array_equal(a.translations, b.translations)
    with pytest.raises(ValueError):
        PoseBelief.sample(mean_pose(), BeliefOptions(k=8))


def test_p1_is_the_mean_exactly():
    m = mean_pose()
    bel = PoseBelief.sample(m, BeliefOptions(k=16, std=(0.05, 0.02, 0.01), yaw_std=0.5),
                            np.random.default_rng(0))
    np.testing.assert_array_equal(bel.translations[0], m.translation)
    np.testing.assert_array_equal(bel.rotations[0], m.rotation)
    np.testing.assert_array_equal(bel.most_likely.homogeneous, m.homogeneous)
    assert bel.k == len(bel) == 16
    np.testing.assert_allclose(bel.weights, np.full(16, 1 / 16))
    assert bel.weights.sum() == pytest.approx(1.0)
    assert not np.allclose(bel.translations[1:], m.translation)


def test_covariance_approaches_rotated_diag_for_large_k():
    std = np.array([0.04, 0.0025, 0.01])
    yaw = 0.6
    opts = BeliefOptions(k=40000, std=tuple(std), axes_yaw=yaw)
    bel = PoseBelief.sample(mean_pose(), opts, np.random.default_rng(2))
    a = rot_z(yaw)
    expected = a @ np.diag(std ** 2) @ a.T
    np.testing.assert_allclose(opts.model_covariance, expected, atol=1e-15)
    q = bel.covariance
    np.testing.assert_allclose(q, q.T)
    # standard error of a variance ~ sqrt(2/k) relative: 0.7 % at k = 40000
    np.testing.assert_allclose(q, expected, atol=0.03 * std.max() ** 2)
    # the principal axes are where we asked: major eigenvector ~ (cos yaw, sin yaw, 0)
    evals, evecs = np.linalg.eigh(q)
    major = evecs[:, -1] * np.sign(evecs[0, -1])
    np.testing.assert_allclose(major, [math.cos(yaw), math.sin(yaw), 0.0], atol=0.01)
    np.testing.assert_allclose(bel.positions, bel.translations)


def test_yaw_noise_rotates_about_world_z_only():
    m = mean_pose()
    bel = PoseBelief.sample(m, BeliefOptions(k=50, yaw_std=0.3), np.random.default_rng(4))
    rel = bel.rotations @ m.rotation.T                     # R_i R_mean^T = Rz(yaw_i)
    np.testing.assert_allclose(rel[:, 2, :], np.tile([0, 0, 1.0], (50, 1)), atol=1e-12)
    yaws = np.arctan2(rel[:, 1, 0], rel[:, 0, 0])
    assert 0.15 < yaws[1:].std() < 0.45
    np.testing.assert_array_equal(bel.translations, np.tile(m.translation, (50, 1)))


def test_zero_std_coinciding_particles_and_zero_q():
    m = mean_pose()
    bel = PoseBelief.sample(m, BeliefOptions(k=20), np.random.default_rng(9))
    np.testing.assert_array_equal(bel.translations, np.tile(m.translation, (20, 1)))
    np.testing.assert_array_equal(bel.rotations, np.tile(m.rotation, (20, 1, 1)))
    np.testing.assert_array_equal(bel.covariance, np.zeros((3, 3)))


def test_covariance_by_hand_with_weights():
    t = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 2.0, 0]])
    rot = np.tile(np.eye(3), (3, 1, 1))
    bel = PoseBelief(rot, t, np.array([0.5, 0.25, 0.25]))
    mean = np.array([0.25, 0.5, 0.0])
    d = t - mean
    expected = (0.5 * np.outer(d[0], d[0]) + 0.25 * np.outer(d[1], d[1])
                + 0.25 * np.outer(d[2], d[2]))
    np.testing.assert_allclose(bel.covariance, expected, atol=1e-15)
    np.testing.assert_allclose(bel.mean_position, mean)


def test_xyzquat_round_trip():
    bel = PoseBelief.sample(mean_pose(), BeliefOptions(k=6, std=(0.1, 0.1, 0.1), yaw_std=1.0),
                            np.random.default_rng(0))
    xq = bel.as_xyzquat()
    assert xq.shape == (6, 7)
    np.testing.assert_array_equal(xq[:, :3], bel.translations)
    np.testing.assert_allclose(np.linalg.norm(xq[:, 3:], axis=1), 1.0)
    for i in range(6):
        x, y, z, w = xq[i, 3:]
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(),
                                   bel.rotations[i], atol=1e-12)


def test_arrays_are_read_only_and_dataclass_frozen():
    bel = PoseBelief.sample(mean_pose(), BeliefOptions(k=4, std=(0.01, 0, 0)),
                            np.random.default_rng(0))
    with pytest.raises(ValueError):
        bel.translations[0, 0] = 1.0
    with pytest.raises(AttributeError):
        bel.weights = np.ones(4) / 4  # type: ignore[misc]


def test_with_particles_reorder_and_resample():
    rot = np.tile(np.eye(3), (4, 1, 1))
    t = np.arange(12, dtype=float).reshape(4, 3)
    bel = PoseBelief(rot, t)
    np.testing.assert_allclose(bel.weights, 0.25)
    new = bel.with_particles(rot, t, [1.0, 2.0, 5.0, 2.0])   # normalised
    np.testing.assert_allclose(new.weights, [0.1, 0.2, 0.5, 0.2])
    first = new.reordered_most_likely_first()
    np.testing.assert_array_equal(first.translations, t[[2, 0, 1, 3]])
    np.testing.assert_allclose(first.weights, [0.5, 0.1, 0.2, 0.2])
    assert first.reordered_most_likely_first() is first
    w = bel.with_weights([0.0, 0.0, 1.0, 0.0])
    res = w.resampled(np.random.default_rng(0))
    np.testing.assert_array_equal(res.translations, np.tile(t[2], (4, 1)))
    res = new.resampled(np.random.default_rng(1), k=1000)
    assert res.k == 1000
    np.testing.assert_array_equal(res.translations[0], t[2])
    counts = [(res.translations[:, 0] == t[i, 0]).sum() for i in range(4)]
    np.testing.assert_allclose(counts, [100, 200, 500, 200], atol=1)
    with pytest.raises(ValueError):
        bel.with_weights([1.0, -1.0, 0.5, 0.5])
    with pytest.raises(ValueError):
        bel.with_weights([0.0, 0.0, 0.0, 0.0])


def test_posebelief_rejects_bad_arrays():
    rot = np.tile(np.eye(3), (2, 1, 1))
    with pytest.raises(ValueError):
        PoseBelief(rot, np.zeros((3, 3)))
    with pytest.raises(ValueError):
        PoseBelief(rot, np.zeros((2, 3)), np.array([0.6, 0.6]))
    with pytest.raises(ValueError):
        PoseBelief(rot * 2.0, np.zeros((2, 3)))
    with pytest.raises(ValueError):
        PoseBelief(rot, np.full((2, 3), np.nan))


@pytest.mark.parametrize("kwargs,key", [
    (dict(k=0), "belief.k"),
    (dict(k=-3), "belief.k"),
    (dict(k=2.5), "belief.k"),
    (dict(k=True), "belief.k"),
    (dict(std=(-0.01, 0.0, 0.0)), "belief.std[0]"),
    (dict(std=(float("nan"), 0.0, 0.0)), "belief.std[0]"),
    (dict(std=(0.0, float("inf"), 0.0)), "belief.std[1]"),
    (dict(std=(0.1, 0.1)), "belief.std"),
    (dict(std="abc"), "belief.std"),
    (dict(axes_yaw=float("nan")), "belief.axes_yaw"),
    (dict(yaw_std=-0.1), "belief.yaw_std"),
    (dict(yaw_std=float("nan")), "belief.yaw_std"),
    (dict(seed=-1), "belief.seed"),
])
def test_bad_options_name_the_key(kwargs, key):
    with pytest.raises(ConfigError) as err:
        BeliefOptions(**kwargs)
    assert err.value.key == key
    assert str(err.value).startswith(key + ": ")


def test_good_options_are_normalised():
    o = BeliefOptions(k=np.int64(3), std=[0, 0.01, 0.0], axes_yaw=1, yaw_std=0)
    assert o.k == 3 and isinstance(o.k, int)
    assert o.std == (0.0, 0.01, 0.0)
    assert isinstance(o.axes_yaw, float)
    assert hash(o) == hash(BeliefOptions(k=3, std=(0.0, 0.01, 0.0), axes_yaw=1.0))
