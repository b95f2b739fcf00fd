#!/usr/bin/env python3
"""The scenario start of a config: the hand ``--back`` m behind (against the palm normal; for a
top grasp, horizontally towards the robot base) and ``--up`` m above the pre-grasp, same
orientation, found by IK continuation (README "The scenario configs fix what the paper leaves
open").

    python robots/scenario_start.py configs/panda_x_uncertainty.yaml [--back 0.25] [--up 0.12]

The pre-grasp IK is seeded with the start (``find_pregrasp``), so the two are iterated to a
fixed point: pre-grasp from the current start, start from that pre-grasp, until the pre-grasp
no longer moves (``--iterations``; a redundant arm such as the Panda drifts along its self-motion
by about 0.008 rad per iteration and never settles: the pose is the same, so one is enough). Prints the start (arm joints) for ``robot.start``, its clearance, and the
palm's offset from the pre-grasp.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

from ompl_infograsp.errors import InfograspError
from ompl_infograsp.grasp.ik import solve_ik
from ompl_infograsp.grasp.pregrasp import find_pregrasp, nominal_approach_yaw
from ompl_infograsp.run.config import load_config
from ompl_infograsp.run.pipeline import build_setup
from ompl_infograsp.seeding import Stream, generator


def back_direction(setup, M: pin.SE3) -> np.ndarray:
    """The unit direction "behind" a pre-grasp palm pose ``M``: against the palm normal, or for a
    top grasp (normal pointing down) horizontally from the object towards the robot base."""
    n = M.rotation[:, 2]
    if abs(n[2]) < 0.9:
        return -n
    yaw = nominal_approach_yaw(setup.robot, M.translation)          # base -> palm
    return -np.array([np.cos(yaw), np.sin(yaw), 0.0])


def continuation(setup, q_goal: np.ndarray, back: float, up: float, step: float = 0.005,
                 failure: list | None = None) -> np.ndarray | None:
    """Arm configuration with the palm moved from its pre-grasp pose by ``back`` along
    :func:`back_direction` and ``+up`` along world z, in ``step`` m increments, each IK seeded by
    the last. None if a step does not converge; ``failure`` then receives (the distance reached
    [m], the names of the joints at a limit there)."""
    robot, opt = setup.robot, None
    M = robot.frame_placement(robot.full_q(q_goal), robot.palm_frame)
    offset = back * back_direction(setup, M) + np.array([0.0, 0.0, up])
    n = max(1, int(np.ceil(np.linalg.norm(offset) / step)))
    q = np.asarray(q_goal, dtype=float)
    for s in np.linspace(0.0, 1.0, n + 1)[1:]:
        target = pin.SE3(M.rotation, M.translation + s * offset)
        qi, pe, re, conv = solve_ik(robot, target, q, opt, n_seeds=1)
        if not conv:
            if failure is not None:
                at = np.isclose(qi, robot.arm_lower, atol=1e-3) | np.isclose(qi, robot.arm_upper, atol=1e-3)
                failure += [float((s - 1.0 / n) * np.linalg.norm(offset)),
                            [robot.arm_joint_names[j] for j in np.flatnonzero(at)]]
            return None
        q = q + (qi - q + np.pi) % (2 * np.pi) - np.pi
        q = np.clip(q, robot.arm_lower, robot.arm_upper)
    return q


def printed(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, digits: int = 4) -> np.ndarray:
    """``q`` rounded to ``digits`` decimals, rounded inwards where plain rounding would leave the
    joint limits (a start the continuation clipped to the Talos's arm_right_1 limit -0.785398
    printed as -0.7854, which the config then refused)."""
    k = 10.0 ** digits
    r = np.round(np.asarray(q, float), digits)
    r = np.where(r < lower, np.ceil(lower * k) / k, r)
    return np.where(r > upper, np.floor(upper * k) / k, r)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--back", type=float, default=0.25)
    ap.add_argument("--up", type=float, default=0.12)
    ap.add_argument("--iterations", type=int, default=1)
    a = ap.parse_args()
    try:
        _run(a)
    except InfograspError as exc:            # bad input (config, robot, no pre-grasp): one line, exit 2
        sys.stderr.write(f"scenario_start: error: {exc}\n")
        raise SystemExit(2) from None


def _run(a: argparse.Namespace) -> None:
    cfg = load_config(a.config)
    setup = build_setup(cfg)
    robot = setup.robot
    q_start = np.array(cfg.robot.start) if cfg.robot.start is not None else robot.q_start[robot.arm_idx_q]
    q_goal_prev = None
    for it in range(a.iterations):
        cands = find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, generator(cfg.seed, Stream.GRASP), q_start,
                              cfg.grasp_quality)
        q_goal = np.asarray(cands[0].q_arm, dtype=float)
        why: list = []
        q_new = continuation(setup, q_goal, a.back, a.up, failure=why)
        if q_new is None:
            reached, limited = why
            at = f"; at a joint limit there: {', '.join(limited)}" if limited else ""
            raise SystemExit(f"iteration {it}: IK continuation did not converge {reached * 100:.1f} cm of the "
                             f"{np.hypot(a.back, a.up) * 100:.1f} cm from the pre-grasp{at} "
                             f"(a smaller --back / --up may be within reach)")
        moved = None if q_goal_prev is None else float(np.max(np.abs(q_goal - q_goal_prev)))
        print(f"iteration {it}: goal {np.round(q_goal, 4).tolist()} moved {moved}")
        q_start, q_goal_prev = q_new, q_goal
        if moved is not None and moved < 1e-3:
            break
    q_start = printed(q_start, robot.arm_lower, robot.arm_upper)   # what robot.start will hold
    free = setup.checker.is_valid_arm(q_start)
    Mg = robot.frame_placement(robot.full_q(q_goal), robot.palm_frame)
    Ms = robot.frame_placement(robot.full_q(q_start), robot.palm_frame)
    d = Ms.translation - Mg.translation
    print(f"start: {q_start.tolist()}")
    print(f"valid: {free}; palm offset: back {float(d @ back_direction(setup, Mg)):.3f} m, up {d[2]:.3f} m, "
          f"rotation error {float(np.linalg.norm(pin.log3(Ms.rotation.T @ Mg.rotation))):.2e} rad; "
          f"joint distance to the goal {float(np.linalg.norm(q_start - q_goal)):.3f} rad")


if __name__ == "__main__":
    main()
