"""Wall time of one MuJoCo reach + grasp + lift (ompl_infograsp/sim) on a config's scenario.

The hand goes from the config's start to the project's pre-grasp (``pipeline.pregrasp_goal``) on
a straight joint path (0.5 rad/s, guarded), reaches in (``reach_in``, 0.1 rad/s, guarded), closes
towards ``close_fingers``' configuration under the force limits, lifts ``simulation.lift_height``
in ``lift_time`` and holds ``hold_time``.

    .venv/bin/python benchmarks/bench_mujoco.py [--config configs/default.yaml] [--repeats 3]

Prints the build / reach / grasp wall times (median of the repeats), the simulated time, the
real-time factor and the grasp outcome.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.pregrasp import reach_in
from ompl_infograsp.planning.space import dense_path
from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.sim.execute import MujocoExecutor, linear_timing


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cfg = load_config(args.config)
    setup = pipeline.build_setup(cfg)
    robot = setup.robot
    q_root = pipeline.start_configuration(cfg, setup)
    q_goal = pipeline.pregrasp_goal(cfg, setup, q_root).q
    transit = dense_path(np.array([q_root, q_goal]), 0.02)
    approach = np.vstack([q_goal[None], reach_in(robot, q_goal, cfg.grasp.reach_in_distance, cfg.grasp)])
    rows = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        ex = MujocoExecutor(robot, setup.scene, options=cfg.simulation)
        t1 = time.perf_counter()
        ex.reset(robot.full_q(q_root))
        a = ex.follow(*linear_timing(transit, 0.5, 0.01))
        b = ex.follow(*linear_timing(approach, 0.1, 0.01))
        t2 = time.perf_counter()
        closure = close_fingers(robot, ex.object_pose(), setup.scene.object_shape, b.q[robot.arm_idx_q], cfg.grasp)
        t3 = time.perf_counter()
        g = ex.close_and_lift(closure.q[robot.hand_idx_q], cfg.grasp)
        t4 = time.perf_counter()
        o = cfg.simulation        # reset + 2 follows settle, closing settles, then lift and hold
        sim = a.time + b.time + 4 * o.settle_time + o.close_time + o.lift_time + o.hold_time
        rows.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0, sim, g))
    med = np.median(np.array([r[:6] for r in rows]), axis=0)
    g = rows[-1][6]
    print(f"{args.config}: build {med[0]:.3f} s, reach {med[1]:.3f} s, kinematic closing {med[2]:.3f} s, "
          f"close+lift+hold {med[3]:.3f} s; total {med[4]:.2f} s wall for ~{med[5]:.1f} s simulated "
          f"(x{med[5] / med[4]:.1f} real time)")
    print(f"grasp: {g.reason}, object rise {g.object_rise * 100:.1f} cm, slip {g.slip * 1000:.1f} mm "
          f"/ {np.degrees(g.slip_angle):.1f} deg, contacts {g.contacts_end}")


if __name__ == "__main__":
    main()
