"""Observation model h (Sec. II.A), Phi and J (Eq. 3), against hand computation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_infograsp.geometry.distances import sensor_object_distances
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.belief.observation import J_MIN, ObservationModel

from ompl_infograsp.model.scene import Cylinder


M = ObservationModel(eta=1.0, lam=50.0, d_max=0.05, noise_std=0.1)
FAR = 0.2


def j_from_centers(centers, radii, rotations, translations, shape) -> float:
    """J (Eq. 3) from sensor-sphere centres (W, S, 3) along an edge, through the exact distances."""
    return M.information_factor(sensor_object_distances(centers, radii, rotations, translations, shape))


def wsk(*columns):
    """(W, S=1, K) distances from one list of W distances per particle."""
    return np.array(columns, dtype=float).T[:, None, :]


def test_likelihood_by_hand():
    assert M.likelihood(0.02) == pytest.approx(math.exp(-1.0))
    assert M.likelihood(0.05) == pytest.approx(math.exp(-2.5))     # d_max is inside the range
    assert M.likelihood(0.0500001) == 0.0
    assert M.likelihood(1.0) == 0.0
    assert M.likelihood(0.0) == 1.0          # touching: certain contact, h = eta
    assert M.likelihood(-0.01) == 1.0        # penetrating: certain contact
    m2 = ObservationModel(eta=2.0, lam=10.0, d_max=0.3, noise_std=1.0)
    np.testing.assert_allclose(m2.likelihood([[-1.0, 0.1], [0.3, 0.31]]),
                               [[2.0, 2 * math.exp(-1)], [2 * math.exp(-3), 0.0]])
    assert isinstance(M.likelihood(0.01), float)


def test_expected_observations_layout():
    d = np.array([[[0.0, 0.01], [FAR, 0.02]],            # waypoint 1: sensors 1, 2
                  [[0.03, FAR], [0.04, -0.1]]])          # waypoint 2
    h = M.expected_observations(d)
    assert h.shape == (2, 4)
    e = math.exp
    np.testing.assert_allclose(h[0], [1.0, 0.0, e(-1.5), e(-2.0)])
    np.testing.assert_allclose(h[1], [e(-0.5), e(-1.0), 0.0, 1.0])


def test_two_particles_one_sensor_by_hand():
    d = wsk([FAR, FAR, FAR], [FAR, 0.02, FAR])
    phi = M.phi(d)
    assert phi.shape == (1,)
    assert phi[0] == pytest.approx(math.exp(-2.0) / 0.01)
    assert M.information_factor(d) == pytest.approx(math.exp(-math.exp(-2.0) / 0.01))


def test_three_particles_one_sensor_by_hand():
    d = wsk([FAR, 0.03, FAR, FAR], [FAR, 0.03, 0.04, FAR], [0.01, FAR, FAR, FAR])
    h1 = np.array([0, math.exp(-1.5), 0, 0])
    h2 = np.array([0, math.exp(-1.5), math.exp(-2.0), 0])
    h3 = np.array([math.exp(-0.5), 0, 0, 0])
    phi2 = np.sum((h2 - h1) ** 2) / 0.01
    phi3 = np.sum((h3 - h1) ** 2) / 0.01
    np.testing.assert_allclose(M.phi(d), [phi2, phi3])
    assert M.information_factor(d) == pytest.approx(0.5 * (math.exp(-phi2) + math.exp(-phi3)))
    # the 1/(k-1) normalisation (not Eq. 3's printed 1/k)
    assert M.information_factor(wsk([FAR], [FAR], [FAR])) == 1.0


def test_j_is_one_far_away():
    d = np.full((10, 6, 16), 0.0501)
    assert M.information_factor(d) == 1.0
    np.testing.assert_array_equal(M.phi(d), np.zeros(15))


def test_j_below_one_only_when_a_distinguishing_particle_is_in_range():
    # sensor within d_max of particle 2 only
    assert M.information_factor(wsk([FAR, FAR], [FAR, 0.049])) < 1.0
    # within d_max of p^1 only also distinguishes (p^2 would give no contact)
    assert M.information_factor(wsk([FAR, 0.049], [FAR, FAR])) < 1.0
    # within range of both at the same distance: no information
    assert M.information_factor(wsk([FAR, 0.03], [FAR, 0.03])) == 1.0


def test_j_falls_as_the_sensor_comes_nearer():
    js = [M.information_factor(wsk([FAR, FAR], [FAR, dist]))
          for dist in (0.05, 0.04, 0.03, 0.02, 0.01, 0.0)]
    assert all(a > b for a, b in zip(js, js[1:]))
    assert js[0] < 1.0
    # and more waypoints near the distinguishing particle lower J further
    assert (M.information_factor(wsk([FAR, FAR, FAR], [0.02, 0.02, FAR]))
            < M.information_factor(wsk([FAR, FAR, FAR], [FAR, 0.02, FAR])))


def test_j_is_one_when_all_particles_coincide():
    rng = np.random.default_rng(0)
    col = rng.uniform(-0.02, 0.1, (7, 6, 1))
    d = np.repeat(col, 12, axis=2)
    assert M.information_factor(d) == 1.0
    # the same through geometry: coinciding cylinder poses, sensors touching them
    cyl = Cylinder(0.04, 0.2)
    rot = np.tile(np.eye(3), (5, 1, 1))
    tr = np.tile([0.5, 0.0, 0.1], (5, 1))
    centers = tr[0] + rng.uniform(-0.1, 0.1, (9, 6, 3))
    radii = np.full(6, 0.01)
    assert j_from_centers(centers, radii, rot, tr, cyl) == 1.0


def test_k_one_gives_one():
    d = np.full((4, 6, 1), -0.01)
    assert M.information_factor(d) == 1.0
    assert M.phi(d).shape == (0,)
    cyl = Cylinder(0.04, 0.2)
    assert j_from_centers(np.zeros((3, 2, 3)), np.full(2, 0.01), np.eye(3)[None], np.zeros((1, 3)), cyl) == 1.0


def test_j_in_unit_interval_on_random_inputs_and_never_zero():
    rng = np.random.default_rng(1)
    for _ in range(200):
        w, s, k = rng.integers(1, 12), rng.integers(1, 7), rng.integers(1, 40)
        d = rng.uniform(-0.03, 0.12, (w, s, k))
        j = M.information_factor(d)
        assert 0.0 < j <= 1.0
    # underflow: Phi ~ 1e20, exp(-Phi) == 0.0, yet J stays positive
    sharp = ObservationModel(eta=1.0, lam=50.0, d_max=0.05, noise_std=1e-10)
    j = sharp.information_factor(wsk([FAR, FAR], [-0.01, -0.01]))
    assert j == J_MIN and j > 0.0


def test_geometric_scenario_sweep_near_other_particle():
    """p^1 at the origin, p^2 shifted 0.1 m along x; a sensor sweeping along y at x = x0."""
    cyl = Cylinder(0.03, 0.2)
    rot = np.tile(np.eye(3), (2, 1, 1))
    tr = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    radii = np.array([0.005])

    def sweep(x0):
        ys = np.linspace(-0.2, 0.2, 15)
        return np.stack([np.full_like(ys, x0), ys, np.zeros_like(ys)], axis=1)[:, None, :]

    far = sweep(0.5)
    assert j_from_centers(far, radii, rot, tr, cyl) == 1.0
    js = [j_from_centers(sweep(x0), radii, rot, tr, cyl)
          for x0 in (0.18, 0.17, 0.16, 0.15)]
    # 0.18: sensor surface 0.045 m from p^2 (in range), 0.145 m from p^1
    assert js[0] < 1.0
    assert all(a > b for a, b in zip(js, js[1:]))
    # exactly what the exact distances give
    d = sensor_object_distances(sweep(0.16), radii, rot, tr, cyl)
    assert js[2] == M.information_factor(d)


@pytest.mark.parametrize("kwargs,key", [
    (dict(eta=0.0), "observation.eta"),
    (dict(eta=-1.0), "observation.eta"),
    (dict(lam=0.0), "observation.lambda"),
    (dict(lam=-5.0), "observation.lambda"),
    (dict(lam=float("nan")), "observation.lambda"),
    (dict(d_max=0.0), "observation.d_max"),
    (dict(d_max=-0.01), "observation.d_max"),
    (dict(d_max=float("nan")), "observation.d_max"),
    (dict(d_max=float("inf")), "observation.d_max"),
    (dict(noise_std=0.0), "observation.noise_std"),
    (dict(noise_std="0.1"), "observation.noise_std"),
])
def test_bad_observation_options_name_the_key(kwargs, key):
    with pytest.raises(ConfigError) as err:
        ObservationModel(**kwargs)
    assert err.value.key == key


def test_distances_shape_checked():
    with pytest.raises(ValueError):
        M.information_factor(np.zeros((3, 2)))


def test_far_particles_left_out_give_the_same_j():
    import numpy as np

    from ompl_infograsp.belief.observation import ObservationModel

    m = ObservationModel(eta=1.0, lam=80.0, d_max=0.03, noise_std=0.2)
    rng = np.random.default_rng(3)
    d = rng.uniform(-0.005, 0.05, size=(7, 4, 12))
    far = rng.uniform(0.031, 0.2, size=(7, 4, 5))  # beyond d_max everywhere: h = 0
    full = np.concatenate([d, far], axis=2)
    assert m.information_factor(d, n_far=5) == m.information_factor(full) or abs(
        m.information_factor(d, n_far=5) - m.information_factor(full)
    ) < 1e-14


def test_compiled_information_factors_equal_information_factor():
    """The objective's compiled J (kernels.information_factors on (rows, K) segments, one per
    edge) gives the (W, S, K) reference's J, including J = 1, contacts (d <= 0) and distances
    just beyond d_max."""
    from ompl_infograsp import kernels
    from ompl_infograsp.belief.observation import J_MIN

    rng = np.random.default_rng(4)
    informative = 1.0
    for trial in range(50):
        k = int(rng.integers(1, 40))
        edges = [rng.uniform(-0.01, 0.12, size=(rng.integers(1, 9), rng.integers(1, 7), k)) for _ in range(3)]
        if trial % 10 == 0:
            edges[1][:] = 0.2  # nothing in range
        refs = [M.information_factor(e) for e in edges]
        rows = [e.reshape(-1, k) for e in edges]
        d = np.ascontiguousarray(np.concatenate(rows))
        starts = np.cumsum([0] + [len(r) for r in rows[:-1]]).astype(np.int64)
        out = np.empty(3)
        kernels.information_factors(d, starts, len(d), M.eta, M.lam, M.d_max, M.noise_std ** 2, J_MIN, np.empty(0), out)
        assert out == pytest.approx(refs, rel=1e-12, abs=1e-300)
        if trial % 10 == 0:
            assert out[1] == 1.0
        informative = min(informative, min(refs))
    assert informative < 0.5  # J well below 1 was exercised
