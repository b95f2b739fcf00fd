"""Damped least-squares closed-loop IK (CLIK) of the arm joints to a palm target, from several seeds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.robot import RobotModel
from .options import GraspOptions

__all__ = ["solve_ik", "ik_solutions", "nearest_equivalent"]


def _wrap(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Equivalent angles (mod 2 pi) in [-pi, pi] where the limits allow it."""
    w = (q + np.pi) % (2 * np.pi) - np.pi
    ok = (w >= lo) & (w <= hi)
    return np.where(ok, w, q)


def nearest_equivalent(q: np.ndarray, q_ref: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``q`` with each angle moved by a multiple of 2 pi to the equivalent nearest ``q_ref`` that
    the limits ``[lo, hi]`` allow (the same pose: a joint of range > 2 pi, e.g. a UR arm's
    +-2 pi, has several). A goal one full turn away from the start would make the planner
    unwind that turn."""
    q = np.asarray(q, float)
    turns = np.round((np.asarray(q_ref, float) - q) / (2 * np.pi))
    best = q.copy()
    for extra in (0.0, -1.0, 1.0):            # nearest first, then the neighbours within limits
        c = q + (turns + extra) * 2 * np.pi
        ok = (c >= lo) & (c <= hi) & (np.abs(c - q_ref) < np.abs(best - q_ref))
        best = np.where(ok, c, best)
    return best


def _clik(robot: RobotModel, data: pin.Data, q: np.ndarray, target: pin.SE3, qa: np.ndarray,
          opt: GraspOptions) -> tuple[np.ndarray, float, float, bool]:
    """One damped least-squares CLIK run from ``qa``; q (21,) is a scratch full configuration."""
    model, fid, idx = robot.model, robot.palm_frame_id, robot.arm_idx_q
    lo, hi = robot.arm_lower, robot.arm_upper
    eye6 = np.eye(6)
    qa = np.clip(np.asarray(qa, float).copy(), lo, hi)
    for _ in range(opt.ik_max_iter):
        q[idx] = qa
        pin.forwardKinematics(model, data, q)
        oMf = pin.updateFramePlacement(model, data, fid)
        fMd = oMf.actInv(target)
        err = pin.log6(fMd).vector
        if np.linalg.norm(err[:3]) < 0.5 * opt.ik_pos_tol and np.linalg.norm(err[3:]) < 0.5 * opt.ik_rot_tol:
            break
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, idx]
        J = pin.Jlog6(fMd.inverse()) @ J
        dq = J.T @ np.linalg.solve(J @ J.T + opt.ik_damping * eye6, err)
        n = float(np.linalg.norm(dq))
        if n > 0.5:
            dq *= 0.5 / n
        qa = np.clip(qa + dq, lo, hi)
    qa = _wrap(qa, lo, hi)
    q[idx] = qa
    pin.forwardKinematics(model, data, q)
    M = pin.updateFramePlacement(model, data, fid)
    pe = float(np.linalg.norm(M.translation - target.translation))
    re = float(np.linalg.norm(pin.log3(M.rotation.T @ target.rotation)))
    return qa, pe, re, bool(pe < opt.ik_pos_tol and re < opt.ik_rot_tol)


def _seeds(robot: RobotModel, q_seed_arm: np.ndarray, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    lo, hi = robot.arm_lower, robot.arm_upper
    out = [np.clip(np.asarray(q_seed_arm, float), lo, hi)]
    for _ in range(max(0, n - 1)):
        out.append(rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi)))
    return out


def ik_solutions(robot: RobotModel, target: pin.SE3, q_seed_arm: np.ndarray,
                 options: GraspOptions | None = None, rng: np.random.Generator | None = None,
                 q_hand: np.ndarray | None = None, n_seeds: int | None = None,
                 ) -> list[tuple[np.ndarray, float, float]]:
    """Every distinct converged IK solution (q_arm, pos_err, rot_err) from the start seed and
    ``n_seeds - 1`` random seeds (see :func:`solve_ik`); duplicates (< 1e-3 rad) dropped."""
    opt = options or GraspOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    n = opt.ik_seeds if n_seeds is None else int(n_seeds)
    data = robot.model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)), q_hand)
    sols: list[tuple[np.ndarray, float, float]] = []
    for seed in _seeds(robot, q_seed_arm, n, rng):
        qa, pe, re, conv = _clik(robot, data, q, target, seed, opt)
        if conv and all(np.max(np.abs(qa - s[0])) > 1e-3 for s in sols):
            sols.append((qa, pe, re))
    return sols


def solve_ik(robot: RobotModel, target: pin.SE3, q_seed_arm: np.ndarray,
             options: GraspOptions | None = None, rng: np.random.Generator | None = None,
             q_hand: np.ndarray | None = None, n_seeds: int | None = None,
             ) -> tuple[np.ndarray, float, float, bool]:
    """Damped least-squares CLIK of the 6 arm joints for the palm frame to reach ``target``.

    Error ``e = log6(oMf^-1 * target)`` (local frame); step ``dq = J^T (J J^T + lambda I)^-1 e``
    with ``J = Jlog6(.) @ J_local`` (``pin.computeFrameJacobian`` in the LOCAL frame, arm
    columns), clipped to the arm's joint limits, capped at 0.5 rad per iteration. Converged
    angles are wrapped into [-pi, pi] where the limits allow (same pose). Seeds: ``q_seed_arm``
    first, then ``n_seeds - 1`` (default ``options.ik_seeds - 1``) uniform random seeds in
    [-pi, pi] from ``rng`` (a ``np.random.Generator``; default ``default_rng(0)``). Returns the
    first converged solution, else the one with the smallest error.

    Returns:
        (q_arm (6,), position error [m], rotation error [rad], converged)
    """
    opt = options or GraspOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    n = opt.ik_seeds if n_seeds is None else int(n_seeds)
    data = robot.model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)), q_hand)
    best: tuple[float, np.ndarray, float, float] | None = None
    for seed in _seeds(robot, q_seed_arm, n, rng):
        qa, pe, re, conv = _clik(robot, data, q, target, seed, opt)
        if conv:
            return qa, pe, re, True
        if best is None or pe + 0.1 * re < best[0]:
            best = (pe + 0.1 * re, qa, pe, re)
    assert best is not None
    return best[1], best[2], best[3], False
