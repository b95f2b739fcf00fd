"""Particle filter over the object pose, driven by tactile observations (closed loop).

The paper (Sec. I, II.B) plans the reach toward ``p^1``, the most likely pose of a sampled
belief ``p^1..p^k``, along a path chosen so that a contact (or its absence) is *informative*:
Eq. 3 rewards paths whose expected observations ``h_t`` (Sec. II.A) differ between ``p^1`` and
``p^{2:k}``. This module closes the loop the paper motivates: once (part of) a path has been
executed, the belief is updated with what the tactile sensors actually reported, and the planner
re-plans toward the new ``p^1``.

Observation model (Sec. II.A's ``h``, :class:`~ompl_infograsp.belief.observation.ObservationModel`):

* per reading, the probability that a sensor at signed distance ``d`` from the object would
  report a contact is

      P_c(d) = 1                                  if d <= 0   (touching / penetrating)
               miss_scale * h(d) / eta            if 0 < d <= d_max
               0                                  if d > d_max

* **no contact** along executed waypoints (:func:`no_contact_likelihood`):
  ``L_i = prod_{w,s} (1 - P_c(d_wsi))`` - a particle the executed path would have passed
  through gets ``L_i = 0`` (it is eliminated, up to the floor of :func:`update`);
* **a contact** at one instant (:func:`contact_likelihood`): touched sensors must be on the
  surface of particle ``i``'s object, a Gaussian ``exp(-d^2 / (2 contact_std^2))`` in the signed
  distance (the contact-position tolerance: sensor size, kinematic error, skin compliance);
  untouched sensors must not be touching it, ``1 - P_c(d)``.

Both are returned unnormalised (a particle that explains the readings exactly gets 1): only
likelihood ratios between particles matter to :func:`update`.

:func:`update` is a standard sequential-importance-resampling step with roughening (Gordon,
Salmond & Smith 1993): reweight, normalise (with a relative floor so a surprising observation
cannot zero every weight), systematic resampling when the effective sample size falls below
``resample_threshold * K``, Gaussian jitter in x, y, z and yaw of the resampled particles, and
``p^1`` put at index 0 (see :func:`update` for which particle that is, and why).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .particles import PoseBelief, rot_z
from .. import validate

__all__ = [
    "FilterOptions",
    "FilterStep",
    "contact_probability",
    "contact_likelihood",
    "no_contact_likelihood",
    "observation_likelihood",
    "link_contact_likelihood",
    "effective_sample_size",
    "update",
    "update_with_report",
    "yaw_of",
    "pose_error",
]

_log = logging.getLogger(__name__)

P1Choice = Literal["medoid", "best", "mean"]
_P1_CHOICES = ("medoid", "best", "mean")
PathAggregation = Literal["waypoints", "closest"]
_AGGREGATIONS = ("waypoints", "closest")


@dataclass(frozen=True)
class FilterOptions:
    """Options of the tactile particle filter (config section ``filter``).

    Attributes:
        roughening_std: (3,) std [m] >= 0 of the Gaussian jitter added to the x, y, z positions of
            resampled particles (a scalar is broadcast). Roughening keeps the resampled set from
            degenerating into copies of a few particles; it should be of the order of the
            contact tolerance. Default z = 0: the object rests on the table, its height is known.
        roughening_yaw_std: std [rad] >= 0 of the yaw jitter (rotation about world z through the
            object origin, the convention of ``PoseBelief.sample``).
        resample_threshold: in [0, 1]; resample when ``ESS < resample_threshold * K``
            (0: never, 1: always).
        likelihood_floor: in [0, 1); every particle keeps at least this fraction of the largest
            likelihood, so an observation no particle explains cannot collapse the belief and a
            wrongly eliminated true pose can still be recovered.
        contact_std: std [m] > 0 of the contact-position tolerance of :func:`contact_likelihood`.
        miss_scale: in [0, 1]; scales the per-reading contact probability ``h(d)/eta`` for
            ``0 < d <= d_max`` (0: only touching/penetrating counts as a contact, i.e. the sensor
            has no range). Default 0.2, not 1: Sec. II.A's ``h`` with ``lambda = 50/m`` says a
            sensor 1 cm away reads a contact with probability 0.61 -- a fine planning heuristic,
            but as a *miss* model it lets the close approach that precedes every real contact
            push the weight away from the true pose (measured in the tests).
        path_aggregation: ``"closest"`` (default): :func:`no_contact_likelihood` takes one
            reading per sensor, at its closest approach along the executed path;
            ``"waypoints"``: the product over every waypoint and sensor (independent readings).
            Readings at nearby waypoints are strongly correlated, and with ``"waypoints"`` the
            posterior depends on how finely the path happened to be sampled (twice the
            waypoints, squared likelihoods); ``"closest"`` does not. Both eliminate a particle
            the path passed through (some ``d <= 0``).
        p1: which pose becomes ``p^1`` after an update: ``"medoid"`` (default), ``"best"`` or
            ``"mean"`` -- see :func:`update`.
        rotation_weight: [m/rad] > 0, weighs yaw against position when picking the medoid.
        p1_support: in (0, 1]; only particles with a posterior weight of at least this
            fraction of the largest one (before resampling) can become ``p^1`` (``"medoid"``,
            ``"mean"``): a pose the observation (nearly) ruled out is never the grasp target.
    """

    roughening_std: tuple[float, float, float] = (0.002, 0.002, 0.0)
    roughening_yaw_std: float = 0.01
    resample_threshold: float = 0.5
    likelihood_floor: float = 1e-6
    contact_std: float = 0.005
    miss_scale: float = 0.2
    path_aggregation: PathAggregation = "closest"
    p1: P1Choice = "medoid"
    rotation_weight: float = 0.1
    p1_support: float = 0.01

    def __post_init__(self) -> None:
        num = validate.number
        object.__setattr__(self, "roughening_std",
                           validate.vector("filter.roughening_std", self.roughening_std, 3, lo=0.0,
                                           broadcast=True))
        object.__setattr__(self, "roughening_yaw_std",
                           num("filter.roughening_yaw_std", self.roughening_yaw_std, lo=0.0))
        object.__setattr__(self, "resample_threshold",
                           num("filter.resample_threshold", self.resample_threshold, lo=0.0, hi=1.0))
        object.__setattr__(self, "likelihood_floor",
                           num("filter.likelihood_floor", self.likelihood_floor, lo=0.0, hi=1.0,
                               hi_open=True))
        object.__setattr__(self, "contact_std",
                           num("filter.contact_std", self.contact_std, lo=0.0, lo_open=True))
        object.__setattr__(self, "miss_scale", num("filter.miss_scale", self.miss_scale, lo=0.0, hi=1.0))
        validate.choice("filter.path_aggregation", self.path_aggregation, _AGGREGATIONS)
        validate.choice("filter.p1", self.p1, _P1_CHOICES)
        object.__setattr__(self, "rotation_weight",
                           num("filter.rotation_weight", self.rotation_weight, lo=0.0, lo_open=True))
        object.__setattr__(self, "p1_support",
                           num("filter.p1_support", self.p1_support, lo=0.0, lo_open=True, hi=1.0))


# --------------------------------------------------------------------------- likelihoods
def contact_probability(d: ArrayLike, model: Any,
                        options: FilterOptions | None = None) -> NDArray[np.float64]:
    """Per-reading probability that a sensor at signed distance ``d`` [m] reports a contact.

    1 for ``d <= 0`` (the sensor sphere touches or penetrates the object: a contact is certain),
    ``miss_scale * h(d) / eta`` for ``0 < d <= d_max`` (Sec. II.A's ``h``, normalised to a
    probability in (0, 1]), 0 beyond ``d_max``. Same shape as ``d``.
    """
    opts = FilterOptions() if options is None else options
    d = np.asarray(d, dtype=float)
    h = np.asarray(model.likelihood(d), dtype=float) / float(model.eta)
    h = np.broadcast_to(h, d.shape)
    ranged = np.where(d <= float(model.d_max), opts.miss_scale * np.clip(h, 0.0, 1.0), 0.0)
    return np.where(d <= 0.0, 1.0, ranged)


def _no_contact_log(d: NDArray[np.float64], model: Any, opts: FilterOptions) -> NDArray[np.float64]:
    """sum over all but the last axis of log(1 - P_c(d)); -inf where a contact is certain."""
    miss = 1.0 - contact_probability(d, model, opts)
    with np.errstate(divide="ignore"):
        logs = np.log(np.clip(miss, 0.0, 1.0))
    return logs.reshape(-1, d.shape[-1]).sum(axis=0)


def contact_likelihood(distances_at_contact: ArrayLike, touched: ArrayLike, model: Any,
                       options: FilterOptions | None = None) -> NDArray[np.float64]:
    """Likelihood (K,) of the sensor readings at a contact instant for each particle.

    Args:
        distances_at_contact: (S, K) signed distances [m] sensor sphere -> object at particle
            ``i`` (``distances.sensor_object_distances(...)[w_contact]``).
        touched: (S,) bool, the sensors that reported the contact.
        model: the :class:`~ompl_infograsp.belief.observation.ObservationModel` (Sec. II.A).
        options: ``contact_std`` and ``miss_scale``.

    ``L_i = prod_{s touched} exp(-d_si^2 / (2 contact_std^2)) * prod_{s untouched} (1 - P_c(d_si))``
    (unnormalised: 1 when every touched sensor is exactly on particle ``i``'s surface and no
    untouched one is near it). ``contact_std`` and not ``model.noise_std`` sets the tolerance:
    ``noise_std`` is the (dimensionless) noise of the reading ``h`` used in Phi (Eq. 3), not a
    length. An untouched sensor inside particle ``i``'s object gives ``L_i = 0``.
    """
    opts = FilterOptions() if options is None else options
    d = np.asarray(distances_at_contact, dtype=float)
    t = np.asarray(touched)
    if d.ndim != 2:
        raise ValueError(f"distances_at_contact must have shape (S, K), got {d.shape}")
    if t.shape != (d.shape[0],):
        raise ValueError(f"touched must have shape ({d.shape[0]},), got {t.shape}")
    t = t.astype(bool)
    log_l = -0.5 * np.square(d[t] / opts.contact_std).sum(axis=0)
    if np.any(~t):
        log_l = log_l + _no_contact_log(d[~t], model, opts)
    return np.exp(log_l)


def no_contact_likelihood(distances_along_path: ArrayLike, model: Any,
                          options: FilterOptions | None = None) -> NDArray[np.float64]:
    """Probability (K,) that no sensor sensed a contact along the executed waypoints, if the
    object were at particle ``i``.

    ``L_i = prod_{w, s} (1 - P_c(d_wsi))`` with ``P_c`` of :func:`contact_probability`
    (``path_aggregation="closest"``: ``prod_s (1 - P_c(min_w d_wsi))``). A particle that the
    executed path passed through (some ``d <= 0``) gets exactly 0. The waypoints must be dense
    enough (spacing below the sensor diameter) for a pass-through to show up as ``d <= 0``.

    Args:
        distances_along_path: (W, S, K) signed distances [m]
            (``distances.sensor_object_distances`` of the executed waypoints).
    """
    opts = FilterOptions() if options is None else options
    d = np.asarray(distances_along_path, dtype=float)
    if d.ndim != 3:
        raise ValueError(f"distances_along_path must have shape (W, S, K), got {d.shape}")
    if d.shape[0] == 0 or d.shape[1] == 0:
        return np.ones(d.shape[2])
    if opts.path_aggregation == "closest":
        d = d.min(axis=0)
    return np.exp(_no_contact_log(d, model, opts))


def observation_likelihood(distances_along_path: ArrayLike, touched: ArrayLike | None,
                           model: Any, options: FilterOptions | None = None
                           ) -> NDArray[np.float64]:
    """Likelihood (K,) of an executed path segment, for the closed loop.

    ``touched is None``: no contact along the whole segment (:func:`no_contact_likelihood`).
    Otherwise the segment stopped at a contact: its last waypoint is the contact instant with
    the sensors ``touched`` (S,) (:func:`contact_likelihood`), and no contact was sensed at the
    waypoints before it. Includes both the contact and the absence of contact on the way.
    """
    d = np.asarray(distances_along_path, dtype=float)
    if d.ndim != 3 or d.shape[0] < 1:
        raise ValueError(f"distances_along_path must have shape (W >= 1, S, K), got {d.shape}")
    if touched is None:
        return no_contact_likelihood(d, model, options)
    return no_contact_likelihood(d[:-1], model, options) * \
        contact_likelihood(d[-1], touched, model, options)


def link_contact_likelihood(link_distances: ArrayLike, options: FilterOptions | None = None
                            ) -> NDArray[np.float64]:
    """Likelihood (K,) of a contact of a robot link that carries no tactile sensor.

    The robot knows which link touched (joint torques, a wrist force/torque sensor or a
    simulator's contact list), not where on it: the object's surface must pass through that
    link, ``L_i = exp(-d_i^2 / (2 contact_std^2))`` with ``d_i`` the signed distance from the
    link's geometry to the object at particle ``i``
    (:func:`~ompl_infograsp.model.collision.robot_object_distances`). Multiply by the
    untouched sensors' ``1 - P_c`` at that instant and the free path before it
    (:func:`observation_likelihood` with no sensor touched).

    Without it such a contact updated the belief only with the free path before it, and the
    re-plan on an unchanged belief drove the same link into the same object again: in the
    100 x-scenario trials of December 2026 that loop made 11 to 15 of the 18 trials with two
    or more updates end at the re-plan limit with the error of the first update unchanged.
    """
    opts = FilterOptions() if options is None else options
    d = np.asarray(link_distances, dtype=float)
    if d.ndim != 1:
        raise ValueError(f"link_distances must have shape (K,), got {d.shape}")
    return np.exp(-0.5 * np.square(d / opts.contact_std))


# --------------------------------------------------------------------------- filter step
def effective_sample_size(weights: ArrayLike) -> float:
    """Kish's effective sample size ``(sum w)^2 / sum w^2`` (1..K; K for uniform weights).

    Weights need not be normalised; they must be finite, >= 0 and not all zero.
    """
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("weights must be a non-empty, finite, non-negative 1-D array")
    total = float(w.sum())
    if total <= 0.0:
        raise ValueError("weights must have a positive sum")
    w = w / total
    return float(1.0 / np.dot(w, w))


@dataclass(frozen=True, eq=False)
class FilterStep:
    """What one :func:`update_with_report` did.

    Attributes:
        belief: the updated belief (index 0 = the new ``p^1``).
        ess_before_resampling: ESS of the reweighted particles.
        resampled: whether the particles were resampled (and roughened).
        collapsed: True if no particle explained the observation (every likelihood was 0 or not
            finite): the prior weights were kept, only the floor acted.
        floored: number of particles whose likelihood was raised to the floor.
    """

    belief: PoseBelief
    ess_before_resampling: float
    resampled: bool
    collapsed: bool
    floored: int


def yaw_of(rotations: ArrayLike) -> NDArray[np.float64]:
    """Yaw about world z (ZYX convention, ``atan2(R10, R00)``) of (3,3) or (K,3,3) rotations."""
    r = np.asarray(rotations, dtype=float)
    return np.arctan2(r[..., 1, 0], r[..., 0, 0])


def _wrap(a: NDArray[np.float64] | float) -> NDArray[np.float64]:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _weighted_mean_pose(rot: NDArray[np.float64], tr: NDArray[np.float64],
                        w: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    yaw = yaw_of(rot)
    return w @ tr, float(np.arctan2(w @ np.sin(yaw), w @ np.cos(yaw)))


def update_with_report(belief: PoseBelief, likelihoods: ArrayLike, rng: np.random.Generator,
                       options: FilterOptions | None = None) -> FilterStep:
    """:func:`update`, also reporting the ESS, whether it resampled and whether it collapsed."""
    opts = FilterOptions() if options is None else options
    lik = np.asarray(likelihoods, dtype=float)
    k = belief.k
    if lik.shape != (k,):
        raise ValueError(f"likelihoods must have shape ({k},), got {lik.shape}")
    if np.any(lik < 0.0) or np.any(np.isnan(lik)):
        raise ValueError("likelihoods must be >= 0")

    # Reweight, relative to the best particle, with a floor (log-free: likelihoods are <= 1).
    finite = np.isfinite(lik)
    best_lik = float(lik[finite].max()) if np.any(finite) else 0.0
    collapsed = not best_lik > 0.0
    if collapsed:
        rel = np.ones(k)
        floored = k
        _log.warning("particle filter: no particle explains the observation (all likelihoods "
                     "are 0); the prior weights are kept")
    else:
        rel = np.where(finite, lik, 0.0) / best_lik
        floored = int(np.count_nonzero(rel < opts.likelihood_floor))
        rel = np.maximum(rel, opts.likelihood_floor)
    w = np.asarray(belief.weights, dtype=float) * rel
    if not float(w.sum()) > 0.0:   # prior weights underflow against the floor: start uniform
        w = rel.copy()
    w = w / w.sum()
    ess = effective_sample_size(w)

    rot = np.array(belief.rotations)
    tr = np.array(belief.translations)
    resample = opts.resample_threshold >= 1.0 or ess < opts.resample_threshold * k
    best = int(np.argmax(w))
    supported = w >= opts.p1_support * w[best]
    if resample:
        cdf = np.cumsum(w)
        cdf[-1] = 1.0
        u = (rng.random() + np.arange(k)) / k          # systematic (low-variance) resampling
        idx = np.minimum(np.searchsorted(cdf, u, side="right"), k - 1)
        j = np.flatnonzero(idx == best)                 # a copy of the best particle at 0
        if j.size:
            idx[[0, j[0]]] = idx[[j[0], 0]]
        else:
            idx[0] = best
        rot, tr, supported = rot[idx], tr[idx], supported[idx]
        w = np.full(k, 1.0 / k)
        # Roughening: the same number of variates is drawn whatever the stds are.
        jitter = rng.standard_normal((k, 3)) * np.asarray(opts.roughening_std)
        dyaw = rng.standard_normal(k) * opts.roughening_yaw_std
        if opts.p1 == "best":   # keep the best particle itself, un-jittered, as p^1
            jitter[0] = 0.0
            dyaw[0] = 0.0
        tr = tr + jitter
        rot = rot_z(dyaw) @ rot
        best = 0

    if opts.p1 == "best":
        first = best
    else:
        mean_t, mean_yaw = _weighted_mean_pose(rot, tr, w)
        cost = np.linalg.norm(tr - mean_t, axis=1) + \
            opts.rotation_weight * np.abs(_wrap(yaw_of(rot) - mean_yaw))
        first = int(np.argmin(np.where(supported, cost, np.inf)))
        if opts.p1 == "mean":
            tr[first] = mean_t
            rot[first] = rot_z(mean_yaw - yaw_of(rot[first])) @ rot[first]
    order = np.concatenate(([first], np.delete(np.arange(k), first)))
    new = belief.with_particles(rot[order], tr[order], w[order])
    return FilterStep(new, ess, bool(resample), collapsed, floored)


def update(belief: PoseBelief, likelihoods: ArrayLike, rng: np.random.Generator,
           options: FilterOptions | None = None) -> PoseBelief:
    """One particle-filter step: the belief given the observation with these ``likelihoods``.

    1. Reweight: ``w_i <- w_i * max(L_i / max_j L_j, likelihood_floor)``, normalise. Only
       likelihood *ratios* matter, so dividing by the best likelihood costs nothing and makes
       the floor relative: a particle that explains the readings far worse than the best one is
       (nearly) eliminated, yet the weights can never all vanish. If every ``L_i`` is 0 (no
       particle explains the observation) the prior weights are kept (reported by
       :func:`update_with_report` and logged).
    2. Resample (systematic / low-variance, one uniform draw from ``rng``) when
       ``ESS < resample_threshold * K`` (always for a threshold of 1); weights become uniform.
    3. Roughen the resampled particles: Gaussian jitter ``roughening_std`` in x, y, z and
       ``roughening_yaw_std`` in yaw about world z.
    4. Put ``p^1`` at index 0 (the others follow in their order). ``p^1`` is the planner's grasp
       target (Sec. II.B: the goal is the maximum-likelihood hypothesis), so it must be a pose
       the observations allow. ``options.p1``:

       * ``"medoid"`` (default): among the supported particles (posterior weight >=
         ``p1_support`` x the largest), the one closest to the weighted mean pose (position,
         plus ``rotation_weight`` x the difference to the circular-mean yaw). The weighted
         mean is the minimum-expected-error estimate, the best single grasp target for a unimodal
         posterior, but after a *no-contact* observation the posterior is often cut in two and
         its mean can lie exactly where the executed path just proved the object is not. The
         medoid is always a supported particle (one the observation left plausible) and
         coincides with the mean for a unimodal, well-sampled posterior. It also does not
         depend on which copies roughening happened to produce with the highest weight, which
         is meaningless once the weights are uniform after resampling.
       * ``"best"``: the highest-weight particle (before resampling, kept un-roughened) -- the
         mode of the particle weights; unstable when many particles tie (uniform weights).
       * ``"mean"``: the medoid particle moved onto the weighted mean position and circular
         mean yaw (keeps its roll/pitch); may be an unsupported pose, see above.

    Draws only from ``rng`` (never numpy's global RNG): same seed, same result.
    """
    return update_with_report(belief, likelihoods, rng, options).belief


# --------------------------------------------------------------------------- evaluation
def pose_error(belief: PoseBelief, true_pose: pin.SE3 | tuple[ArrayLike, ArrayLike],
               estimate: Literal["p1", "mean"] = "p1") -> tuple[float, float]:
    """Error of the belief's estimate against the true object pose.

    Args:
        belief: the belief; ``estimate="p1"`` uses ``p^1`` (index 0, the planner's target),
            ``"mean"`` the weighted mean position and circular-mean yaw.
        true_pose: a ``pin.SE3`` or a ``(rotation (3,3), translation (3,))`` pair.

    Returns:
        ``(position error [m], yaw error [rad] in [0, pi])``. The yaw error is reported even for
        a cylinder, whose yaw is a symmetry (callers may ignore it).
    """
    if isinstance(true_pose, pin.SE3):
        r_true = np.asarray(true_pose.rotation, dtype=float)
        t_true = np.asarray(true_pose.translation, dtype=float)
    else:
        r_true = np.asarray(true_pose[0], dtype=float)
        t_true = np.asarray(true_pose[1], dtype=float)
    if estimate == "p1":
        t_est = np.asarray(belief.translations[0])
        yaw_est = float(yaw_of(belief.rotations[0]))
    elif estimate == "mean":
        t_est, yaw_est = _weighted_mean_pose(np.asarray(belief.rotations),
                                             np.asarray(belief.translations),
                                             np.asarray(belief.weights))
    else:
        raise ValueError(f"estimate must be 'p1' or 'mean', got {estimate!r}")
    pos = float(np.linalg.norm(t_est - t_true.reshape(3)))
    yaw = float(abs(_wrap(yaw_est - float(yaw_of(r_true)))))
    return pos, yaw
