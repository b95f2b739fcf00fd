"""Validity-check benchmark: microseconds per check and states/s through OMPL's checkMotion.

Run: ``python benchmarks/bench_validity.py [--robot NAME] [--n 20000] [--pairs 2000] [--mesh]``.
The checker uses its sweep-and-prune broad phase; the last checkMotion line times the same motions
with coal on every pair (``CollisionChecker(..., broadphase=False)``), i.e. before / after.
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import default_scene
from ompl_infograsp.planning.space import arm_state, make_space_information


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="ur5_fivefinger")
    ap.add_argument("--n", type=int, default=20000, help="random configurations to check")
    ap.add_argument("--pairs", type=int, default=2000, help="random valid motions for checkMotion")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mesh", action="store_true",
                    help="also time checkMotion with the URDF meshes (a tenth of the pairs)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    robot = load_robot(args.robot)
    checker = CollisionChecker(robot, default_scene())
    print(robot)
    print(checker)
    lo, hi = np.clip(robot.arm_lower, -np.pi, np.pi), np.clip(robot.arm_upper, -np.pi, np.pi)
    qs = rng.uniform(lo, hi, size=(args.n, len(lo)))

    t = time.perf_counter()
    ok = np.array([checker.is_valid_arm(q) for q in qs])
    dt = time.perf_counter() - t
    print(f"is_valid_arm, random q:   {dt / args.n * 1e6:6.2f} us/check ({ok.mean():.1%} valid)")
    valid = qs[ok]
    t = time.perf_counter()
    for q in valid:
        checker.is_valid_arm(q)
    dt = time.perf_counter() - t
    print(f"is_valid_arm, valid q:    {dt / len(valid) * 1e6:6.2f} us/check")
    m, d, gm, gd = checker.model, checker.data, checker.geom_model_arm, checker.geom_data_arm
    fq = [robot.full_q(q) for q in valid[:5000]]
    t = time.perf_counter()
    for q in fq:
        pin.computeCollisions(m, d, gm, gd, q, True)
    dt = time.perf_counter() - t
    print(f"computeCollisions only (pairwise): {dt / len(fq) * 1e6:6.2f} us/check ({checker.n_pairs_arm} pairs)")
    fq = [robot.full_q(q) for q in qs[:5000]]
    t = time.perf_counter()
    for q in fq:
        checker.is_valid(q)
    dt = time.perf_counter() - t
    print(f"is_valid (21 DOF, all {checker.n_pairs} pairs), random q: {dt / len(fq) * 1e6:6.2f} us/check")

    arm = make_space_information(robot, checker)
    si = arm.si
    a, b = si.allocState(), si.allocState()
    arm2 = make_space_information(robot, checker)  # arm2.validity.calls counts the states checkMotion asks for
    si2 = arm2.si
    idx = rng.integers(0, len(valid), size=(args.pairs, 2))
    n_ok = 0
    t = time.perf_counter()
    for i, j in idx:
        a2, b2 = arm_state(si2, valid[i]), arm_state(si2, valid[j])
        n_ok += si2.checkMotion(a2, b2)
    dt = time.perf_counter() - t
    print(f"checkMotion: {args.pairs} random valid pairs, {n_ok} free, {arm2.validity.calls} states checked, "
          f"{arm2.validity.calls / dt:,.0f} states/s (state allocation included)")
    states = [(arm_state(si, valid[i]), arm_state(si, valid[j])) for i, j in idx]
    t = time.perf_counter()
    for sa, sb in states:
        si.checkMotion(sa, sb)
    dt = time.perf_counter() - t
    print(f"checkMotion, states allocated beforehand: {arm.validity.calls / dt:,.0f} states/s")
    fitted = arm.validity.calls / dt
    # The same motions with coal on every pair (no broad phase): before / after in one run.
    arm_pw = make_space_information(robot, CollisionChecker(robot, default_scene(), broadphase=False))
    states_pw = [(arm_state(arm_pw.si, valid[i]), arm_state(arm_pw.si, valid[j])) for i, j in idx]
    t = time.perf_counter()
    for sa, sb in states_pw:
        arm_pw.si.checkMotion(sa, sb)
    dt = time.perf_counter() - t
    print(f"checkMotion, pairwise (no broad phase), states allocated beforehand: {arm_pw.validity.calls / dt:,.0f} "
          f"states/s; broad phase / pairwise = {fitted / (arm_pw.validity.calls / dt):.2f}x")
    if args.mesh:
        # The same motions with the URDF's collision meshes (no fitted primitives).
        mesh_robot = load_robot(args.robot, use_overlay=False)
        mesh_checker = CollisionChecker(mesh_robot, default_scene())
        arm_m = make_space_information(mesh_robot, mesh_checker)
        n_m = max(1, args.pairs // 10)
        states_m = [(arm_state(arm_m.si, valid[i]), arm_state(arm_m.si, valid[j])) for i, j in idx[:n_m]]
        t = time.perf_counter()
        for sa, sb in states_m:
            arm_m.si.checkMotion(sa, sb)
        dt = time.perf_counter() - t
        rate = arm_m.validity.calls / dt
        print(f"checkMotion with the URDF meshes ({n_m} of the pairs, {mesh_checker.n_pairs_arm} pairs): "
              f"{rate:,.0f} states/s; fitted / mesh = {fitted / rate:.1f}x")
    del a, b


if __name__ == "__main__":
    main()
