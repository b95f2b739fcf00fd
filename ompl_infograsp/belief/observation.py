"""The tactile observation model of Sec. II.A and the information factor J of Eq. 3.

Sec. II.A models the likelihood of reading a contact on a sensor at configuration ``x`` if the
object is at pose ``p^i`` as

    h(x, p^i) = eta * exp(-lambda * |x - p^i|)   if 0 < |x - p^i| <= d_max,   0 otherwise.

Reading used here: the paper's ``|x - p^i|`` (a Euclidean norm, always > 0 in practice) is
taken to be ``d``, the signed distance from the sensor sphere to the object surface
(:mod:`ompl_infograsp.geometry.distances`). For ``d <= 0`` (touching or penetrating) the contact is
certain and ``h = eta``; so ``h(d) = eta * exp(-lambda * max(d, 0))`` for ``d <= d_max`` and
``h(d) = 0`` for ``d > d_max``.

The expected observation sequence ``h_t(x, u_{1:t-1}, p^i)`` stacks ``h`` over the waypoints of
an edge and over the sensors. ``Phi_i = ||h_t(p^i) - h_t(p^1)||^2_Q`` with ``Q`` the block
diagonal of measurement noise covariances, here ``noise_std^2 * I``, so
``Phi_i = sum_{waypoints, sensors} (h_i - h_1)^2 / noise_std^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import validate

__all__ = ["ObservationModel", "J_MIN"]

#: Smallest value :meth:`ObservationModel.information_factor` returns (J stays in (0, 1] even
#: when every ``exp(-Phi_i)`` underflows to 0.0).
J_MIN: float = float(np.finfo(float).tiny)


@dataclass(frozen=True)
class ObservationModel:
    """Parameters of ``h`` (Sec. II.A) and of the noise covariance in ``Phi`` (Eq. 3).

    Attributes:
        eta: normaliser ``eta`` > 0 (``h`` at contact).
        lam: decay rate ``lambda`` > 0 [1/m] (config key ``observation.lambda``).
        d_max: range ``d_max`` > 0 [m] beyond which ``h`` is 0.
        noise_std: measurement noise standard deviation > 0; ``Q = noise_std^2 I``.
    """

    eta: float = 1.0
    lam: float = 50.0
    d_max: float = 0.05
    noise_std: float = 0.1

    def __post_init__(self) -> None:
        for name, key in (("eta", "eta"), ("lam", "lambda"), ("d_max", "d_max"), ("noise_std", "noise_std")):
            object.__setattr__(self, name, validate.number(f"observation.{key}", getattr(self, name),
                                                           lo=0.0, lo_open=True))

    # ---------------------------------------------------------------- Sec. II.A
    def likelihood(self, d: ArrayLike) -> NDArray[np.float64] | float:
        """``h`` of Sec. II.A on signed distances ``d`` [m] (any shape; a scalar gives a float).

        ``eta * exp(-lambda * max(d, 0))`` for ``d <= d_max`` (so ``h = eta`` when touching or
        penetrating, our reading of the paper's ``0 < |x - p|``), 0 for ``d > d_max``.
        """
        a = np.asarray(d, dtype=float)
        h = self.eta * np.exp(-self.lam * np.maximum(a, 0.0))
        h = np.where(a <= self.d_max, h, 0.0)
        if h.ndim == 0:
            return float(h)
        return h

    def expected_observations(self, distances: ArrayLike) -> NDArray[np.float64]:
        """``h_t`` for every particle: (W, S, K) distances -> (K, W*S).

        Row ``i`` is ``h_t(x, u, p^{i+1})``: waypoint-major (all sensors of waypoint 1, then of
        waypoint 2, ...), as in the stacked vector of Sec. II.A.
        """
        d = _as_wsk(distances)
        w, s, k = d.shape
        return np.asarray(self.likelihood(d)).transpose(2, 0, 1).reshape(k, w * s)

    # ---------------------------------------------------------------- Eq. 3
    def phi(self, distances: ArrayLike) -> NDArray[np.float64]:
        """``Phi_i = ||h_t(p^i) - h_t(p^1)||^2_Q`` for ``i = 2..k`` (Eq. 3): (W, S, K) -> (K-1,).

        ``Q = noise_std^2 I`` (block diagonal of the per-sensor measurement noise), so
        ``Phi_i = sum_{w, s} (h(d[w,s,i]) - h(d[w,s,0]))^2 / noise_std^2``. Index 0 of the result
        is ``Phi_2``. Empty for k = 1.
        """
        d = _as_wsk(distances)
        h = np.asarray(self.likelihood(d))
        diff = h[:, :, 1:] - h[:, :, :1]
        return np.einsum("wsk,wsk->k", diff, diff) / (self.noise_std ** 2)

    def information_factor(self, distances: ArrayLike, n_far: int = 0,
                           weights: ArrayLike | None = None) -> float:
        """``J`` of Eq. 3 from the (W, S, K) sensor-object distances along one edge.

        Eq. 3 prints ``J = 1/k * sum_{i=2..k} exp(-Phi_i)``, which is at most ``(k-1)/k`` and so
        can never be 1, yet the text says ``J = 1`` when no contact can be observed (all
        distances beyond ``d_max``). We normalise by the number of terms instead:

            J = 1/(k-1) * sum_{i=2..k} exp(-Phi_i),     J = 1 for k = 1,

        so ``J = 1`` exactly when every ``Phi_i = 0`` (no sensor distinguishes any particle from
        ``p^1``) and ``J`` falls towards 0 as expected observations differ. ``J`` is in (0, 1]:
        if every ``exp(-Phi_i)`` underflows to 0.0 the result is clamped to :data:`J_MIN`
        (the smallest positive double). The objective's ``j_floor`` is applied there, not here.

        ``n_far`` further particles may be left out of ``distances`` when they are known to be
        beyond ``d_max`` of every sensor at every waypoint: their h is 0 throughout, so each has
        ``Phi = sum h(p^1)^2 / noise_std^2`` and the result is the same as with them included.

        ``weights`` (K,), the belief's (``objective.j_weighted``): the weighted mean
        ``J = sum_{i>=2} w_i exp(-Phi_i) / sum_{i>=2} w_i`` instead (1 if those weights are all
        0); equal to the plain mean for equal weights. Not with ``n_far``.
        """
        d = _as_wsk(distances)
        k = d.shape[2] + n_far
        if weights is not None:
            w = np.asarray(weights, dtype=float)
            if n_far:
                raise ValueError("weights need every particle's distances: not with n_far")
            if w.shape != (d.shape[2],) or not np.all(np.isfinite(w)) or (w < 0).any():
                raise ValueError(f"weights must be {d.shape[2]} finite values >= 0, got shape {w.shape}")
        if k <= 1:
            return 1.0
        if weights is None:
            total = float(np.sum(np.exp(-self.phi(d))))
            if n_far:
                h1 = np.asarray(self.likelihood(d[:, :, 0]))
                total += n_far * math.exp(-float(np.sum(h1 * h1)) / self.noise_std**2)
            j = total / (k - 1)
        else:
            rest = float(w[1:].sum())
            j = float(np.dot(w[1:], np.exp(-self.phi(d)))) / rest if rest > 0.0 else 1.0
        return max(min(j, 1.0), J_MIN)


def _as_wsk(distances: ArrayLike) -> NDArray[np.float64]:
    d = np.asarray(distances, dtype=float)
    if d.ndim != 3 or d.shape[2] < 1:
        raise ValueError(f"distances must have shape (W, S, K) with K >= 1, got {d.shape}")
    return d
