"""Tests of the tactile particle filter (ompl_infograsp.belief.filter) on the real belief, observation
and distance modules."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.belief.particles import PoseBelief, rot_z
from ompl_infograsp.geometry.distances import sensor_object_distances
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.belief.filter import (
    FilterOptions,
    contact_likelihood,
    contact_probability,
    effective_sample_size,
    no_contact_likelihood,
    observation_likelihood,
    pose_error,
    update,
    update_with_report,
    yaw_of,
)
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.model.scene import Cylinder

CYL = Cylinder(radius=0.03, height=0.10)
RHO = 0.01                       # sensor-sphere radius
MODEL = ObservationModel(eta=1.0, lam=50.0, d_max=0.05, noise_std=0.1)


def _belief_along_x(xs: np.ndarray, yaws: np.ndarray | None = None) -> PoseBelief:
    k = xs.size
    tr = np.zeros((k, 3))
    tr[:, 0] = xs
    rot = rot_z(np.zeros(k) if yaws is None else yaws)
    return PoseBelief(rot, tr, np.full(k, 1.0 / k))


def _dist(centers: np.ndarray, belief: PoseBelief) -> np.ndarray:
    c = np.asarray(centers, dtype=float)
    return sensor_object_distances(c, np.full(c.shape[1], RHO), belief.rotations,
                                   belief.translations, CYL)


def _weighted_std_x(b: PoseBelief) -> float:
    x = b.translations[:, 0]
    m = float(b.weights @ x)
    return math.sqrt(float(b.weights @ (x - m) ** 2))


# ----------------------------------------------------------------- ESS
def test_effective_sample_size_math() -> None:
    assert effective_sample_size(np.full(10, 0.1)) == pytest.approx(10.0)
    assert effective_sample_size([0.0, 3.0, 0.0]) == pytest.approx(1.0)
    assert effective_sample_size([1.0, 1.0, 0.0, 0.0]) == pytest.approx(2.0)   # unnormalised
    w = np.array([0.5, 0.25, 0.25])
    assert effective_sample_size(w) == pytest.approx(1.0 / (0.25 + 0.0625 + 0.0625))
    for bad in ([0.0, 0.0], [-1.0, 2.0], [np.nan, 1.0], []):
        with pytest.raises(ValueError):
            effective_sample_size(bad)


# ----------------------------------------------------------------- likelihood models
def test_contact_probability_shape() -> None:
    d = np.array([-0.01, 0.0, 0.01, 0.05, 0.051])
    p = contact_probability(d, MODEL, FilterOptions(miss_scale=1.0))
    np.testing.assert_allclose(p, [1.0, 1.0, math.exp(-0.5), math.exp(-2.5), 0.0])
    p0 = contact_probability(d, MODEL, FilterOptions(miss_scale=0.0))
    np.testing.assert_allclose(p0, [1.0, 1.0, 0.0, 0.0, 0.0])
    ph = contact_probability(d, MODEL, FilterOptions(miss_scale=0.5))
    np.testing.assert_allclose(ph, [1.0, 1.0, 0.5 * math.exp(-0.5), 0.5 * math.exp(-2.5), 0.0])


def test_contact_likelihood_values() -> None:
    opts = FilterOptions(contact_std=0.005, miss_scale=1.0)
    # 2 sensors x 3 particles: sensor 0 touched, sensor 1 not.
    d = np.array([[0.0, 0.005, -0.01],
                  [0.2, 0.01, 0.2]])
    lik = contact_likelihood(d, np.array([True, False]), MODEL, opts)
    expected = np.array([1.0, math.exp(-0.5) * (1.0 - math.exp(-0.5)), math.exp(-2.0)])
    np.testing.assert_allclose(lik, expected, rtol=1e-12)
    # An untouched sensor inside a particle's object rules that particle out.
    d2 = np.array([[0.0, 0.0], [0.3, -0.001]])
    np.testing.assert_allclose(contact_likelihood(d2, [True, False], MODEL, opts), [1.0, 0.0])
    with pytest.raises(ValueError):
        contact_likelihood(d, np.array([True]), MODEL, opts)


def test_no_contact_likelihood_values_and_aggregation() -> None:
    # W=2 waypoints, S=1 sensor, K=3 particles.
    d = np.array([[[0.01, 0.2, 0.01]],
                  [[0.02, -0.001, 0.2]]])
    lik = no_contact_likelihood(d, MODEL, FilterOptions(miss_scale=1.0,
                                                        path_aggregation="waypoints"))
    q1, q2 = 1.0 - math.exp(-0.5), 1.0 - math.exp(-1.0)
    np.testing.assert_allclose(lik, [q1 * q2, 0.0, q1], rtol=1e-12)
    closest = no_contact_likelihood(d, MODEL, FilterOptions(miss_scale=1.0))
    np.testing.assert_allclose(closest, [q1, 0.0, q1], rtol=1e-12)
    # No executed waypoint: no information.
    np.testing.assert_allclose(no_contact_likelihood(np.zeros((0, 1, 3)), MODEL), np.ones(3))


def test_observation_likelihood_combines_path_and_contact() -> None:
    d = np.array([[[0.2, 0.01]],
                  [[0.0, 0.0]]])      # contact at the last waypoint for both particles
    opts = FilterOptions(miss_scale=1.0)
    lik = observation_likelihood(d, np.array([True]), MODEL, opts)
    np.testing.assert_allclose(lik, [1.0, 1.0 - math.exp(-0.5)], rtol=1e-12)
    np.testing.assert_allclose(observation_likelihood(d, None, MODEL),
                               no_contact_likelihood(d, MODEL))


def test_closest_aggregation_does_not_depend_on_waypoint_density() -> None:
    prior = _belief_along_x(np.linspace(-0.03, 0.0, 7))
    coarse = _dist(_sweep_x(0.3, 0.045, step=0.004), prior)
    fine = _dist(_sweep_x(0.3, 0.045, step=0.001), prior)
    closest = FilterOptions()
    np.testing.assert_allclose(no_contact_likelihood(coarse, MODEL, closest),
                               no_contact_likelihood(fine, MODEL, closest), rtol=1e-12)
    per_wp = FilterOptions(path_aggregation="waypoints")
    lc = no_contact_likelihood(coarse, MODEL, per_wp)
    lf = no_contact_likelihood(fine, MODEL, per_wp)
    assert lf[-1] < 0.5 * lc[-1]          # the same path, "less likely" when sampled finer


# ----------------------------------------------------------------- update: contact
def test_contact_concentrates_particles_on_consistent_poses() -> None:
    xs = np.linspace(-0.05, 0.05, 41)
    prior = _belief_along_x(xs)
    j = 30                                             # x_j = +0.025
    # A sensor touching the +x side of the cylinder if it were at particle j.
    centre = np.array([[[xs[j] + CYL.radius + RHO, 0.0, 0.0]]])
    d = _dist(centre, prior)[0]                        # (S=1, K)
    assert abs(d[0, j]) < 1e-12
    lik = contact_likelihood(d, np.array([True]), MODEL, FilterOptions(contact_std=0.003))
    opts = FilterOptions(contact_std=0.003, roughening_std=(0.001, 0.001, 0.0),
                         roughening_yaw_std=0.0)
    step = update_with_report(prior, lik, np.random.default_rng(3), opts)
    post = step.belief
    assert step.resampled and not step.collapsed
    mean_x = float(post.weights @ post.translations[:, 0])
    assert abs(mean_x - xs[j]) < 0.003                 # was 0.0 before
    assert _weighted_std_x(post) < 0.25 * _weighted_std_x(prior)
    # p^1 is a particle consistent with the contact.
    assert abs(post.translations[0, 0] - xs[j]) < 0.004
    assert np.all(np.abs(post.translations[:, 1]) < 0.006)     # roughened only
    np.testing.assert_allclose(post.translations[:, 2], 0.0)   # z roughening std 0


def test_contact_after_an_approach_reweights_only() -> None:
    """A contact alone is ambiguous (the sensor could touch either side of a cylinder); the
    contact-free approach before it removes the side the hand came through."""
    xs = np.linspace(-0.05, 0.05, 21)
    prior = _belief_along_x(xs)
    j = 5                                               # x_j = -0.025
    x_contact = xs[j] + CYL.radius + RHO
    path = _sweep_x(0.3, x_contact)                     # approach from +x, contact at the end
    d = _dist(path, prior)
    lik = observation_likelihood(d, np.array([True]), MODEL)
    # Contact only: particles beyond the sensor (x ~ x_contact + R + rho) explain it as well.
    lik_contact = contact_likelihood(d[-1], [True], MODEL)
    assert lik_contact[-1] > 0.5                         # x = 0.05: 5 mm short of 0.055
    step = update_with_report(prior, lik, np.random.default_rng(0),
                              FilterOptions(resample_threshold=0.0))
    assert not step.resampled
    post = step.belief
    # The particle set is unchanged (a permutation), the weight peaks at particle j.
    assert sorted(post.translations[:, 0].tolist()) == pytest.approx(xs.tolist())
    x_best = post.translations[int(np.argmax(post.weights)), 0]
    assert x_best == pytest.approx(xs[j])
    assert post.translations[0, 0] == pytest.approx(xs[j], abs=0.006)
    assert float(post.weights @ post.translations[:, 0]) == pytest.approx(xs[j], abs=0.003)
    assert float(post.weights[post.translations[:, 0] > xs[j] + 0.011].sum()) < 1e-4
    assert step.ess_before_resampling < 0.5 * prior.k
    # With h/eta itself as the miss probability, per waypoint, the close approach that precedes
    # the contact pushes the weight off the true pose (why miss_scale and "closest" default).
    harsh = observation_likelihood(d, np.array([True]), MODEL,
                                   FilterOptions(miss_scale=1.0, path_aggregation="waypoints"))
    assert xs[int(np.argmax(harsh))] < xs[j] - 0.004


# ----------------------------------------------------------------- update: no contact
def _sweep_x(x_from: float, x_to: float, step: float = 0.004) -> np.ndarray:
    n = int(math.ceil((x_from - x_to) / step)) + 1
    xs = x_to + (x_from - x_to) * np.linspace(1.0, 0.0, n)      # ends exactly at x_to
    c = np.zeros((xs.size, 1, 3))
    c[:, 0, 0] = xs
    return c


def test_no_contact_removes_particles_the_path_passed_through() -> None:
    rng0 = np.random.default_rng(11)
    xs = rng0.uniform(-0.05, 0.05, 200)
    prior = _belief_along_x(xs)
    # A sensor sweeping in from +x down to x = 0.041: it passes through every cylinder whose
    # centre is at x >= 0.001 (d <= 0 there) and never senses a contact.
    path = _sweep_x(0.3, CYL.radius + RHO + 0.001)
    d = _dist(path, prior)
    lik = no_contact_likelihood(d, MODEL, FilterOptions(miss_scale=0.2))
    hit = xs >= 0.001 + 1e-9
    assert np.all(lik[hit] == 0.0) and np.all(lik[~hit] > 0.0)

    # Reweighting alone: no weight left where the path went.
    opts_w = FilterOptions(resample_threshold=0.0)
    rw = update(prior, lik, np.random.default_rng(1), opts_w)
    assert float(rw.weights[rw.translations[:, 0] > 0.001 + 1e-9].sum()) < 1e-4

    # Resampling + roughening: every particle is at x < 0.001 up to the roughening.
    sx = 0.002
    opts = FilterOptions(resample_threshold=1.0, roughening_std=(sx, sx, 0.0))
    post = update(prior, lik, np.random.default_rng(2), opts)
    assert np.all(post.translations[:, 0] < 0.001 + 4.5 * sx)
    assert float(post.weights @ post.translations[:, 0]) < -0.01
    assert pose_error(post, (np.eye(3), np.array([-0.025, 0.0, 0.0])))[0] < 0.01


def test_p1_choice_after_a_no_contact_cut_in_two() -> None:
    xs = np.linspace(-0.1, 0.1, 81)
    prior = _belief_along_x(xs)
    # A sensor sweeping along y at x = 0 eliminates every cylinder with |x| <= 0.04.
    ys = np.arange(-0.3, 0.3, 0.004)
    path = np.zeros((ys.size, 1, 3))
    path[:, 0, 1] = ys
    lik = no_contact_likelihood(_dist(path, prior), MODEL, FilterOptions(miss_scale=0.0))
    assert np.all(lik[np.abs(xs) <= 0.04 - 1e-9] == 0.0)
    base = dict(resample_threshold=0.0)
    medoid = update(prior, lik, np.random.default_rng(0), FilterOptions(**base))
    mean = update(prior, lik, np.random.default_rng(0), FilterOptions(**base, p1="mean"))
    best = update(prior, lik, np.random.default_rng(0), FilterOptions(**base, p1="best"))
    # The posterior mean sits where the path just proved the object is not ...
    assert abs(mean.translations[0, 0]) < 1e-9
    # ... the medoid and the best particle are supported poses.
    assert abs(medoid.translations[0, 0]) > 0.04
    assert abs(best.translations[0, 0]) > 0.04
    assert medoid.weights[0] > 1e-3


# ----------------------------------------------------------------- collapse, seeds, options
def test_all_zero_likelihood_keeps_prior_and_reports() -> None:
    prior = _belief_along_x(np.linspace(-0.05, 0.05, 10))
    prior = prior.with_weights(np.arange(1.0, 11.0))
    step = update_with_report(prior, np.zeros(10), np.random.default_rng(0),
                              FilterOptions(resample_threshold=0.0))
    assert step.collapsed and step.floored == 10
    np.testing.assert_allclose(np.sort(step.belief.weights), np.sort(prior.weights))
    ok = update_with_report(prior, np.ones(10), np.random.default_rng(0),
                            FilterOptions(resample_threshold=0.0))
    assert not ok.collapsed and ok.floored == 0


def test_floor_keeps_eliminated_particles_alive_but_negligible() -> None:
    prior = _belief_along_x(np.linspace(-0.05, 0.05, 4))
    lik = np.array([1e-3, 0.0, 0.0, 0.0])          # only relative values matter
    post = update(prior, lik, np.random.default_rng(0),
                  FilterOptions(resample_threshold=0.0, likelihood_floor=1e-6))
    w = np.sort(post.weights)
    np.testing.assert_allclose(w[:3], 1e-6 / (1 + 3e-6), rtol=1e-9)
    assert post.translations[int(np.argmax(post.weights)), 0] == pytest.approx(-0.05)


def test_reproducible_with_a_fixed_seed() -> None:
    rng0 = np.random.default_rng(5)
    prior = _belief_along_x(rng0.uniform(-0.05, 0.05, 50), rng0.normal(0.0, 0.2, 50))
    lik = np.exp(-0.5 * ((prior.translations[:, 0] - 0.02) / 0.01) ** 2)
    opts = FilterOptions(resample_threshold=1.0)
    a = update(prior, lik, np.random.default_rng(42), opts)
    b = update(prior, lik, np.random.default_rng(42), opts)
    c = update(prior, lik, np.random.default_rng(43), opts)
    np.testing.assert_array_equal(a.translations, b.translations)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert not np.array_equal(a.translations, c.translations)
    # Resampled weights are uniform; the rotations stay proper and upright.
    np.testing.assert_allclose(a.weights, 1.0 / 50)
    np.testing.assert_allclose(a.rotations[:, 2, 2], 1.0)


def test_roughening_yaw_is_about_world_z() -> None:
    prior = _belief_along_x(np.zeros(30))
    post = update(prior, np.ones(30), np.random.default_rng(0),
                  FilterOptions(resample_threshold=1.0, roughening_std=0.0,
                                roughening_yaw_std=0.1))
    yaw = yaw_of(post.rotations)
    assert 0.05 < float(np.std(yaw)) < 0.2
    np.testing.assert_allclose(post.translations, 0.0)
    np.testing.assert_allclose(post.rotations[:, 2], [[0.0, 0.0, 1.0]] * 30, atol=1e-12)


def test_pose_error() -> None:
    b = PoseBelief(rot_z(np.array([0.3, -0.3])), np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]]),
                   np.array([0.5, 0.5]))
    true = pin.SE3(rot_z(-0.1), np.array([0.1, 0.04, 0.03]))
    pos, yaw = pose_error(b, true)
    assert pos == pytest.approx(0.05)
    assert yaw == pytest.approx(0.4)
    pos_m, yaw_m = pose_error(b, true, estimate="mean")
    assert pos_m == pytest.approx(math.hypot(0.05, math.hypot(0.04, 0.03)))
    assert yaw_m == pytest.approx(0.1)
    # Wrap-around: 3.1 vs -3.1 is 0.083 rad apart.
    b2 = PoseBelief(rot_z(np.array([3.1])), np.zeros((1, 3)), np.ones(1))
    assert pose_error(b2, (rot_z(-3.1), np.zeros(3)))[1] == pytest.approx(2 * math.pi - 6.2)


@pytest.mark.parametrize("kwargs, key", [
    ({"roughening_std": (0.1, -0.1, 0.0)}, "filter.roughening_std[1]"),
    ({"roughening_std": (0.1, 0.1)}, "filter.roughening_std"),
    ({"roughening_yaw_std": -1.0}, "filter.roughening_yaw_std"),
    ({"resample_threshold": 1.5}, "filter.resample_threshold"),
    ({"likelihood_floor": 1.0}, "filter.likelihood_floor"),
    ({"contact_std": 0.0}, "filter.contact_std"),
    ({"miss_scale": 2.0}, "filter.miss_scale"),
    ({"path_aggregation": "max"}, "filter.path_aggregation"),
    ({"p1": "mode"}, "filter.p1"),
    ({"rotation_weight": float("nan")}, "filter.rotation_weight"),
])
def test_options_validated(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        FilterOptions(**kwargs)
    assert err.value.key == key


def test_scalar_roughening_std_is_broadcast() -> None:
    assert FilterOptions(roughening_std=0.003).roughening_std == (0.003, 0.003, 0.003)


def test_likelihood_shape_checked() -> None:
    prior = _belief_along_x(np.zeros(3))
    with pytest.raises(ValueError):
        update(prior, np.ones(4), np.random.default_rng(0))
    with pytest.raises(ValueError):
        update(prior, np.array([1.0, -1.0, 1.0]), np.random.default_rng(0))


def test_closed_loop_approach_until_contact_finds_the_true_pose() -> None:
    """Simulated execution: a sensor approaches along -x -> +x until it touches the TRUE
    cylinder; filtering the whole executed segment puts p^1 within a few mm of the truth."""
    rng = np.random.default_rng(7)
    xs = np.concatenate(([0.0], rng.normal(0.0, 0.03, 199)))   # p^1 = 0 (wrong), sd 3 cm
    prior = _belief_along_x(xs)
    x_true = 0.021
    true_t = np.array([[x_true, 0.0, 0.0]])
    waypoints = []
    for xw in np.arange(-0.3, 0.3, 0.002):
        c = np.array([[xw, 0.0, 0.0]])
        waypoints.append(c)
        d_true = sensor_object_distances(c[None], [RHO], np.eye(3)[None], true_t, CYL)
        if d_true[0, 0, 0] <= 0.0:
            break
    path = np.stack(waypoints)                                   # (W, 1, 3)
    lik = observation_likelihood(_dist(path, prior), np.array([True]), MODEL)
    post = update(prior, lik, np.random.default_rng(8), FilterOptions())
    err_before = pose_error(prior, (np.eye(3), true_t[0]))[0]
    err_after = pose_error(post, (np.eye(3), true_t[0]))[0]
    assert err_before > 0.02
    assert err_after < 0.004
    assert math.sqrt(post.covariance[0, 0]) < 0.005


def test_single_particle_belief() -> None:
    prior = PoseBelief.from_pose(pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.0])))
    post = update(prior, np.array([0.3]), np.random.default_rng(0))
    np.testing.assert_allclose(post.translations, prior.translations)
    np.testing.assert_allclose(post.weights, [1.0])
