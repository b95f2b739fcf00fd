"""Object-pose belief: the fixed-dimensional sampled representation ``p^1..p^k`` (Sec. I, II.B).

``p^1`` (index 0) is the most likely pose (the expected object location, the grasp target);
``p^2..p^k`` are samples from the pose distribution. ``Q``, the covariance matrix of the sampled
states used by the Mahalanobis distance ``d_Q`` of Eqs. 1-2, is :attr:`PoseBelief.covariance`.

Sampling model (Sec. III: zero-mean Gaussian noise with a major and a minor axis): for particles
``i >= 2``

    t_i = t_mean + Rz(axes_yaw) @ (std * n_i),      n_i ~ N(0, I_3)
    R_i = Rz(yaw_i) @ R_mean,                       yaw_i ~ N(0, yaw_std^2)

i.e. position noise with standard deviations ``std`` along principal axes rotated by
``axes_yaw`` about world z, and a yaw perturbation of the object about the world z axis through
its own origin. ``p^1`` is the mean pose itself, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .. import validate

__all__ = ["BeliefOptions", "PoseBelief", "rot_z"]


def rot_z(yaw: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices about z: scalar -> (3, 3), (N,) -> (N, 3, 3)."""
    a = np.asarray(yaw, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


@dataclass(frozen=True)
class BeliefOptions:
    """How to sample the particles ``p^1..p^k`` (config section ``belief``).

    Attributes:
        k: number of particles, int in [1, 100000] (k = 1: only the most likely pose, no uncertainty).
        std: (3,) standard deviations [m] >= 0 along the principal axes.
        axes_yaw: rotation [rad] of the principal axes about world z.
        yaw_std: standard deviation [rad] >= 0 of the object's yaw about world z.
        seed: optional int >= 0, used by :meth:`PoseBelief.sample` only when no generator is
            passed.
    """

    k: int = 32
    std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axes_yaw: float = 0.0
    yaw_std: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", validate.integer("belief.k", self.k, lo=1))

        object.__setattr__(self, "std", validate.vector("belief.std", self.std, 3, lo=0.0))
        object.__setattr__(self, "axes_yaw", validate.number("belief.axes_yaw", self.axes_yaw))
        object.__setattr__(self, "yaw_std", validate.number("belief.yaw_std", self.yaw_std, lo=0.0))
        if self.seed is not None:
            object.__setattr__(self, "seed", validate.integer("belief.seed", self.seed, lo=0))

    @property
    def principal_axes(self) -> NDArray[np.float64]:
        """(3, 3) world directions (columns) of the principal axes: ``Rz(axes_yaw)``."""
        return rot_z(self.axes_yaw)

    @property
    def model_covariance(self) -> NDArray[np.float64]:
        """The position covariance the samples are drawn from: ``A diag(std^2) A^T``."""
        a = self.principal_axes
        return a @ np.diag(np.square(self.std)) @ a.T


def _readonly(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, dtype=float, copy=True, order="C")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PoseBelief:
    """Weighted pose particles; index 0 is ``p^1``, the most likely pose.

    Attributes (read-only arrays):
        rotations: (K, 3, 3) world-from-object rotations.
        translations: (K, 3) object positions [m].
        weights: (K,) non-negative, summing to 1.
    """

    rotations: NDArray[np.float64]
    translations: NDArray[np.float64]
    weights: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        rot = np.asarray(self.rotations, dtype=float)
        tr = np.asarray(self.translations, dtype=float)
        if rot.ndim != 3 or rot.shape[1:] != (3, 3) or rot.shape[0] < 1:
            raise ValueError(f"rotations must have shape (K, 3, 3), K >= 1, got {rot.shape}")
        k = rot.shape[0]
        if tr.shape != (k, 3):
            raise ValueError(f"translations must have shape ({k}, 3), got {tr.shape}")
        w = np.full(k, 1.0 / k) if self.weights is None else np.asarray(self.weights, float)
        if w.shape != (k,):
            raise ValueError(f"weights must have shape ({k},), got {w.shape}")
        if not (np.all(np.isfinite(rot)) and np.all(np.isfinite(tr)) and np.all(np.isfinite(w))):
            raise ValueError("particles and weights must be finite")
        if np.any(w < 0.0) or abs(float(w.sum()) - 1.0) > 1e-9:
            raise ValueError(f"weights must be >= 0 and sum to 1, got sum {float(w.sum())!r}")
        ortho = np.einsum("kji,kjl->kil", rot, rot) - np.eye(3)
        if np.abs(ortho).max() > 1e-6 or np.any(np.linalg.det(rot) < 0.0):
            raise ValueError("rotations must be proper rotation matrices")
        object.__setattr__(self, "rotations", _readonly(rot))
        object.__setattr__(self, "translations", _readonly(tr))
        object.__setattr__(self, "weights", _readonly(w))

    # ------------------------------------------------------------------ construction
    @staticmethod
    def sample(mean: pin.SE3, options: BeliefOptions,
               rng: np.random.Generator | None = None) -> "PoseBelief":
        """Sample ``k`` particles about ``mean`` (see the module docstring), uniform weights.

        ``p^1`` (index 0) is ``mean`` exactly. Reproducible: the draws come only from ``rng``
        (or, if ``rng`` is None, from ``np.random.default_rng(options.seed)``; numpy's global RNG
        is never used). The same number of variates is drawn whatever ``std`` / ``yaw_std`` are.
        """
        if rng is None:
            if options.seed is None:
                raise ValueError("PoseBelief.sample needs an rng or options.seed")
            rng = np.random.default_rng(options.seed)
        k = options.k
        r0 = np.asarray(mean.rotation, dtype=float)
        t0 = np.asarray(mean.translation, dtype=float)
        n = rng.standard_normal((k - 1, 3))
        yaw = rng.standard_normal(k - 1) * options.yaw_std
        offsets = (n * np.asarray(options.std)) @ options.principal_axes.T
        translations = np.empty((k, 3))
        translations[0] = t0
        translations[1:] = t0 + offsets
        rotations = np.empty((k, 3, 3))
        rotations[0] = r0
        rotations[1:] = rot_z(yaw) @ r0
        return PoseBelief(rotations, translations, np.full(k, 1.0 / k))

    @staticmethod
    def from_pose(pose: pin.SE3) -> "PoseBelief":
        """A certain belief: one particle at ``pose`` (k = 1)."""
        return PoseBelief(np.asarray(pose.rotation)[None], np.asarray(pose.translation)[None],
                          np.ones(1))

    def with_particles(self, rotations: ArrayLike, translations: ArrayLike,
                       weights: ArrayLike | None = None) -> "PoseBelief":
        """A new belief with these particles; ``weights`` (>= 0, positive sum) are normalised
        (None: uniform). Index 0 stays ``p^1``: call :meth:`reordered_most_likely_first` if the
        new weights may have changed which particle is the most likely."""
        rot = np.asarray(rotations, dtype=float)
        k = rot.shape[0] if rot.ndim == 3 else 0
        w = np.full(k, 1.0 / max(k, 1)) if weights is None else _normalised(weights)
        return PoseBelief(rot, np.asarray(translations, dtype=float), w)

    def with_weights(self, weights: ArrayLike) -> "PoseBelief":
        """The same particles with new (normalised) weights."""
        return self.with_particles(self.rotations, self.translations, weights)

    def reordered_most_likely_first(self) -> "PoseBelief":
        """The highest-weight particle moved to index 0 (the others keep their order). Ties
        keep the current ``p^1`` if it is among the maxima (``argmax`` takes the first)."""
        i = int(np.argmax(self.weights))
        if i == 0:
            return self
        order = np.concatenate(([i], np.delete(np.arange(self.k), i)))
        return PoseBelief(self.rotations[order], self.translations[order], self.weights[order])

    def resampled(self, rng: np.random.Generator, k: int | None = None) -> "PoseBelief":
        """Systematic (low-variance) resampling to ``k`` (default: the same number) particles
        with uniform weights; the copy of the highest-weight particle is put at index 0."""
        k = self.k if k is None else int(k)
        if k < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        cdf = np.cumsum(self.weights)
        cdf[-1] = 1.0
        u = (rng.random() + np.arange(k)) / k
        idx = np.searchsorted(cdf, u, side="right")
        idx = np.minimum(idx, self.k - 1)
        best = int(np.argmax(self.weights))
        j = np.flatnonzero(idx == best)
        if j.size:  # move one copy of the best particle to the front
            idx[[0, j[0]]] = idx[[j[0], 0]]
        else:       # cannot happen for systematic resampling, keep p^1 defined regardless
            idx[0] = best
        return PoseBelief(self.rotations[idx], self.translations[idx], np.full(k, 1.0 / k))

    # ------------------------------------------------------------------ views
    @property
    def k(self) -> int:
        """Number of particles."""
        return int(self.weights.shape[0])

    @property
    def positions(self) -> NDArray[np.float64]:
        """Alias of :attr:`translations` (K, 3)."""
        return self.translations

    @property
    def most_likely(self) -> pin.SE3:
        """``p^1`` as a ``pin.SE3``."""
        return pin.SE3(np.array(self.rotations[0]), np.array(self.translations[0]))

    @property
    def mean_position(self) -> NDArray[np.float64]:
        """Weighted mean of the particle positions (3,)."""
        d = self.translations - self.translations[0]
        return self.translations[0] + self.weights @ d

    @property
    def covariance(self) -> NDArray[np.float64]:
        """``Q``: the weighted position covariance of the particles (3, 3), Eqs. 1-2.

        ``Q = sum_i w_i (t_i - t_bar)(t_i - t_bar)^T`` with ``t_bar = sum_i w_i t_i`` (the
        weighted maximum-likelihood estimate, no Bessel correction). Computed on offsets from
        ``p^1`` so coinciding particles give exactly zero. May be singular (zero std along an
        axis, k small): ``d_Q`` must regularise (``position_floor``), not this property.
        """
        d = self.translations - self.translations[0]
        e = d - self.weights @ d
        q = (self.weights[:, None] * e).T @ e
        return 0.5 * (q + q.T)

    def as_xyzquat(self) -> NDArray[np.float64]:
        """(K, 7) rows ``[x, y, z, qx, qy, qz, qw]`` (pinocchio's quaternion order)."""
        out = np.empty((self.k, 7))
        out[:, :3] = self.translations
        for i in range(self.k):
            out[i, 3:] = pin.Quaternion(np.array(self.rotations[i])).coeffs()
        return out

    def __len__(self) -> int:
        return self.k


def _normalised(weights: ArrayLike) -> NDArray[np.float64]:
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("weights must be a finite, non-negative 1-D array")
    total = float(w.sum())
    if total <= 0.0:
        raise ValueError("weights must have a positive sum")
    return w / total
