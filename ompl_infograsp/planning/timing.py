"""Time parameterisation of a joint path with TOPP-RA (``toppra``): the fastest timing along the
geometric path within joint velocity and acceleration limits, sampled every ``dt``.

**Geometric path.** The waypoints (N, n) are first cleared of repeated consecutive points, then
resampled along each straight edge at most ``knot_step`` [rad] apart (vertices kept) and
interpolated by a natural cubic spline in the chord-length parameter s (joint arc length). The
spline passes through every knot -- every waypoint -- exactly; between knots on a straight edge
it stays on the edge up to the spline's ringing near a corner, which decays within a few knots
(the deviation at a corner is a small fraction of ``knot_step``; ``max_deviation`` reports it).
TOPP-RA slows the motion where the spline bends sharply (the corners), as the acceleration limit
requires. A single waypoint (or all waypoints equal) gives a trajectory of duration 0.

**Limits.** Velocity: the URDF's ``velocity`` of each arm joint (``robot.model.velocityLimit``
at the joint's ``idx_v``) times ``velocity_scale``; a URDF value of 0, negative or not finite
(URDFs often leave it out) is replaced by ``default_velocity`` and named in ``fallbacks``.
Acceleration: ``acceleration`` (one number for every joint, or one per arm joint).

**Jerk measure.** From the samples at ``dt``: jerk ``j_k = (a_{k+1} - a_k) / dt`` (finite
difference of the sampled joint accelerations, one row per sample interval), reported as the
integrated squared jerk ``sum_k ||j_k||^2 dt`` [rad^2/s^5] and the RMS jerk ``sqrt(mean_k
||j_k||^2)`` [rad/s^3]. TOPP-RA's accelerations are piecewise constant between its gridpoints,
so the measure grows as ``dt`` shrinks: compare trajectories at the same ``dt``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Callable
from numbers import Real

import numpy as np

from .. import validate
from ..errors import ConfigError
from .space import dense_path


@dataclass(frozen=True)
class TimingOptions:
    """Config section ``timing``.

    acceleration: [rad/s^2] > 0, every arm joint's limit, or a list with one per arm joint
        (checked against the arm when the robot is known).
    velocity_scale: (0, 1], the share of the URDF velocity limits used.
    default_velocity: [rad/s] > 0, the limit of a joint whose URDF gives 0 or no finite limit.
    dt: [s] >= 1e-4, <= 1, the sample period of ``trajectory.csv``.
    knot_step: [rad] >= 1e-4, <= 1, the spacing of the spline knots along each edge.
    """

    acceleration: float | tuple[float, ...] = 2.0
    velocity_scale: float = 0.5
    default_velocity: float = 1.0
    dt: float = 0.01
    knot_step: float = 0.02

    def __post_init__(self) -> None:
        a = self.acceleration
        if isinstance(a, (Sequence, np.ndarray)) and not isinstance(a, (str, bytes)):
            if len(a) < 2:
                raise ConfigError("timing.acceleration", f"must be a number or a list with one per arm joint, got {a!r}")
            a = validate.vector("timing.acceleration", a, len(a), lo=0.0, lo_open=True)
        else:
            a = validate.number("timing.acceleration", a, lo=0.0, lo_open=True)
        object.__setattr__(self, "acceleration", a)
        object.__setattr__(self, "velocity_scale", validate.number("timing.velocity_scale", self.velocity_scale,
                                                                   lo=0.0, lo_open=True, hi=1.0))
        object.__setattr__(self, "default_velocity", validate.number("timing.default_velocity", self.default_velocity,
                                                                     lo=0.0, lo_open=True))
        object.__setattr__(self, "dt", validate.number("timing.dt", self.dt, lo=validate.MIN_STEPS["timing.dt"], hi=1.0))
        object.__setattr__(self, "knot_step", validate.number("timing.knot_step", self.knot_step, lo=validate.MIN_STEPS["timing.knot_step"], hi=1.0))

    def acceleration_limits(self, n: int) -> np.ndarray:
        """(n,) acceleration limits; a per-joint list must have n values (``timing.acceleration``)."""
        if isinstance(self.acceleration, Real):
            return np.full(n, float(self.acceleration))
        if len(self.acceleration) != n:
            raise ConfigError("timing.acceleration", f"must be a number or a list of {n} numbers (one per arm joint), "
                                                     f"got {len(self.acceleration)}")
        return np.array(self.acceleration, dtype=float)


@dataclass(frozen=True)
class VelocityLimits:
    """(n,) joint velocity limits [rad/s] used, and the joints whose URDF limit was replaced."""

    limits: np.ndarray
    fallbacks: tuple[str, ...]


def velocity_limits(robot, options: TimingOptions) -> VelocityLimits:
    """The arm joints' URDF velocity limits (``robot.model.velocityLimit`` at their ``idx_v``),
    0 / non-finite ones replaced by ``default_velocity``, times ``velocity_scale``."""
    model = robot.model
    lim, fell = [], []
    for name in robot.arm_joint_names:
        j = model.joints[model.getJointId(name)]
        v = float(model.velocityLimit[j.idx_v])
        if not math.isfinite(v) or v <= 0.0:
            fell.append(name)
            v = options.default_velocity
        lim.append(v)
    return VelocityLimits(np.array(lim) * options.velocity_scale, tuple(fell))


@dataclass(frozen=True)
class TimedTrajectory:
    """Samples every ``dt`` from 0 to ``duration`` (the last sample at ``duration``): ``t`` (T,),
    ``q``, ``qd``, ``qdd`` (T, n); ``knot_times`` the time at which the trajectory passes each
    (deduplicated) waypoint; the limits used."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    duration: float
    waypoints: np.ndarray
    knot_times: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    fallbacks: tuple[str, ...] = ()
    evaluate: Callable[..., np.ndarray] | None = field(default=None, repr=False, compare=False)
    """``evaluate(times, order=0)``: positions (order 1, 2: velocities, accelerations) at any times."""

    def jerk(self) -> dict[str, float]:
        """The jerk measure of the module docstring: ``integrated_squared_jerk``, ``rms_jerk``."""
        if len(self.t) < 3:
            return {"integrated_squared_jerk": 0.0, "rms_jerk": 0.0}
        dt = np.diff(self.t)
        j = np.diff(self.qdd, axis=0) / dt[:, None]
        sq = np.einsum("ij,ij->i", j, j)
        return {"integrated_squared_jerk": float((sq * dt).sum()), "rms_jerk": float(math.sqrt(sq.mean()))}

    def summary(self) -> dict[str, float]:
        """Duration, peak |qd| / v_max and |qdd| / a_max ratios, jerk (for result.json)."""
        peak_v = float((np.abs(self.qd) / self.v_max).max()) if len(self.t) else 0.0
        peak_a = float((np.abs(self.qdd) / self.a_max).max()) if len(self.t) else 0.0
        return {"duration": float(self.duration), "samples": int(len(self.t)),
                "peak_velocity_ratio": peak_v, "peak_acceleration_ratio": peak_a, **self.jerk()}


#: relative excess over a limit tolerated at the samples (rounding at the gridpoints)
LIMIT_SLACK = 1e-3


def _limits_text(x: np.ndarray) -> str:
    """A limit vector for a message: one number when all are equal, else the range."""
    lo, hi = float(np.min(x)), float(np.max(x))
    return f"{lo:.3g}" if lo == hi else f"{lo:.3g}-{hi:.3g}"


def _dedupe(path: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(path)) if np.abs(path[i] - path[i - 1]).max() > tol]
    return path[keep]


def time_path(path: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, options: TimingOptions,
              fallbacks: tuple[str, ...] = ()) -> TimedTrajectory:
    """Time ``path`` (N, n) with TOPP-RA within ``v_max`` / ``a_max`` (n,), sampled every
    ``options.dt`` (the module docstring)."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    path = np.atleast_2d(np.asarray(path, dtype=float))
    n = path.shape[1]
    v_max, a_max = np.asarray(v_max, float), np.asarray(a_max, float)
    wp = _dedupe(path)
    if len(wp) < 2:
        z = np.zeros((1, n))
        q0 = wp[:1].copy()

        def still(times, order=0):
            times = np.atleast_1d(np.asarray(times, float))
            return np.repeat(q0 if order == 0 else np.zeros((1, n)), len(times), axis=0)

        return TimedTrajectory(np.zeros(1), q0, z, z.copy(), 0.0, q0.copy(), np.zeros(1), v_max, a_max, fallbacks, still)
    # knots: every edge at most knot_step apart, the waypoints among them
    knots = dense_path(wp, options.knot_step)
    is_vertex = np.zeros(len(knots), bool)
    idx = [0]
    for a, b in zip(wp[:-1], wp[1:]):
        steps = max(1, math.ceil(float(np.abs(b - a).max()) / options.knot_step))
        idx.append(idx[-1] + steps)
    is_vertex[idx] = True
    knots[idx] = wp                         # exactly the waypoints
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))])
    geo = ta.SplineInterpolator(s, knots, bc_type="natural")
    # gridpoints: every knot and two points between neighbouring knots
    grid = np.unique(np.concatenate([s, (2 * s[:-1] + s[1:]) / 3, (s[:-1] + 2 * s[1:]) / 3]))
    # TOPP-RA enforces the limits at its gridpoints; between them (constant path acceleration) a
    # sharp corner can overshoot a little. Re-solve with the limits tightened by the overshoot
    # found at the samples until the samples respect them (LIMIT_SLACK).
    v_use, a_use = v_max.copy(), a_max.copy()
    for _ in range(6):
        pc_vel = constraint.JointVelocityConstraint(np.column_stack([-v_use, v_use]))
        pc_acc = constraint.JointAccelerationConstraint(np.column_stack([-a_use, a_use]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            inst = algo.TOPPRA([pc_vel, pc_acc], geo, gridpoints=grid, parametrizer="ParametrizeConstAccel")
            traj = inst.compute_trajectory(0.0, 0.0)
        if traj is None:
            raise ConfigError("timing", f"TOPP-RA found no timing of the path within the limits (acceleration "
                                        f"{_limits_text(a_use)} rad/s^2, velocity {_limits_text(v_use)} rad/s): "
                                        f"raise timing.acceleration or timing.velocity_scale")
        duration = float(traj.duration)
        steps = max(1, math.ceil(duration / options.dt - 1e-9))
        if steps + 1 > validate.MAX_TRAJECTORY_SAMPLES:
            raise ConfigError("timing", f"the timed path lasts {duration:.3g} s, {steps + 1:.3g} samples at dt = "
                                        f"{options.dt:g} s (at most {validate.MAX_TRAJECTORY_SAMPLES:,}); raise "
                                        f"timing.velocity_scale ({options.velocity_scale:g}), timing.acceleration "
                                        f"or timing.default_velocity, or timing.dt")
        t = np.minimum(np.arange(steps + 1) * options.dt, duration)
        q, qd, qdd = traj(t), traj(t, 1), traj(t, 2)
        rv = float((np.abs(qd) / v_max).max())
        ra = float((np.abs(qdd) / a_max).max())
        if rv <= 1.0 + LIMIT_SLACK and ra <= 1.0 + LIMIT_SLACK:
            break
        v_use = v_use / max(1.0, rv * (1.0 + LIMIT_SLACK))
        a_use = a_use / max(1.0, ra * (1.0 + LIMIT_SLACK))
    q[0], q[-1] = wp[0], wp[-1]
    qd[0] = qd[-1] = 0.0
    knot_times = _times_at(inst, s[is_vertex])
    return TimedTrajectory(t, q, qd, qdd, duration, wp, knot_times, v_max, a_max, fallbacks, traj)


def _times_at(inst, s_query: np.ndarray) -> np.ndarray:
    """Times at which the timed trajectory reaches the path parameters ``s_query``: TOPP-RA's
    path velocities ``sd`` at its gridpoints, constant path acceleration between them (as
    ``ParametrizeConstAccel``), so ``dt = 2 ds / (sd_i + sd_{i+1})`` per interval."""
    gp = np.asarray(inst.problem_data.gridpoints, float)
    sd = np.maximum(np.asarray(inst.problem_data.sd_vec, float), 0.0)
    den = sd[:-1] + sd[1:]
    dt = np.where(den > 0, 2.0 * np.diff(gp) / np.where(den > 0, den, 1.0), 0.0)
    return np.interp(s_query, gp, np.concatenate([[0.0], np.cumsum(dt)]))
