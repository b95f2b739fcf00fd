"""Re-plan on the cached roadmap vs a fresh plan, after a belief update.

Fresh plan: what ``pipeline.run`` does for the information objective -- a new PRM* roadmap of
``--milestones`` milestones grown with the Python objective (every edge collision-checked and
weighted by ``motionCost``), then PRM's own A* (``planner.solve``).
Re-plan: ``replan.Roadmap.query`` on the roadmap cached from the first build, after a contact
moved the belief: new belief-dependent weights (J, d_Q) in numpy, the new root (a configuration
on the first path) and the new goal (pre-grasp of the new p^1) joined by collision-checked edges,
lazy fine-resolution checks of the found path against the new p^1.

    .venv/bin/python benchmarks/bench_replan.py [--milestones 300] [--repeats 5]

Prints the times and the ratio re-plan / fresh (goal <= 0.05).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from ompl_infograsp.run import pipeline
from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.run.config import load_config
from ompl_infograsp.geometry.distances import sensor_object_distances
from ompl_infograsp.belief.filter import observation_likelihood, update
from ompl_infograsp.grasp.pregrasp import find_pregrasp
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import RoadmapSession, solve
from ompl_infograsp.planning.roadmap import Roadmap, ReplanOptions
from ompl_infograsp.planning.space import dense_path
from ompl_infograsp.seeding import generator, quiet_ompl, seed_ompl

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "benchmarks/trials_x_uncertainty/config.yaml"))
    ap.add_argument("--milestones", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    cfg = load_config(a.config)
    cfg = dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, max_milestones=a.milestones))
    quiet_ompl()
    seed_ompl(cfg.seed)
    setup = pipeline.build_setup(cfg)
    robot = setup.robot
    query, _ = pipeline.first_query(cfg, setup)  # sampling box and sampler, as a run does
    problem = query.problem
    belief = problem.belief
    replan_options = ReplanOptions(max_edge=cfg.planner.max_edge)

    # fresh plan, information objective (as pipeline.run)
    obj = make_objective("information", query.si, problem, cfg.weights)
    t = time.perf_counter()
    fresh = solve(query.si, query.definition(obj), cfg.planner, "information")
    t_fresh = time.perf_counter() - t
    print(f"fresh plan ({fresh.planner}, information objective, {fresh.milestones} milestones, {fresh.edges} edges): "
          f"{t_fresh:.3f} s, status {fresh.status}, cost {fresh.cost:.4f}")

    # the trial's roadmap build: PRM* with the C++ path-length objective, then the FK cache
    pl = make_objective("path_length", query.si, problem, cfg.weights)
    t = time.perf_counter()
    session = RoadmapSession(query.si, query.definition(pl), cfg.planner)
    session.grow(cfg.planner.max_milestones, cfg.planner.time)
    t_grow = time.perf_counter() - t
    rm = Roadmap.from_planner(session.planner, query.si, setup.hand, cfg.weights, robot.arm_lower, robot.arm_upper)
    print(f"roadmap build for trials: grow {t_grow:.3f} s + cache {rm.cache_seconds:.3f} s "
          f"({len(rm.vertices)} vertices, {len(rm.edges)} edges)")
    first = rm.query("information", problem, obj, setup.checker, replan_options)
    print(f"first query on the cache: {first.seconds:.3f} s, cost {first.cost:.4f} (OMPL A* on its own roadmap: {fresh.cost:.4f})")

    # a belief update: contact with an object offset 2 cm along x from p^1
    true = pin.SE3(setup.scene.object_pose.rotation, setup.scene.object_pose.translation + np.array([0.02, 0.0, 0.0]))
    dense = dense_path(first.path, 0.01)
    pos, rot = setup.hand.palm_batch(dense)
    centres = setup.hand.sensor_centres(pos, rot)
    shape = setup.scene.object_shape
    d_true = sensor_object_distances(centres, setup.hand.sensor_radii, true.rotation[None], true.translation[None], shape)[:, :, 0]
    hit = np.flatnonzero((d_true <= 0).any(axis=1))
    c = int(hit[0]) if len(hit) else len(dense) - 1
    touched = d_true[c] <= 0 if len(hit) else None
    d = sensor_object_distances(centres[: c + 1], setup.hand.sensor_radii, belief.rotations, belief.translations, shape)
    new_belief = update(belief, observation_likelihood(d, touched, cfg.observation), generator(cfg.seed, 9))
    scene = setup.scene.with_object_pose(new_belief.most_likely)
    root = dense[max(0, c - 10)]
    times = []
    for i in range(a.repeats):
        t = time.perf_counter()
        checker = CollisionChecker(robot, scene)
        goal = np.asarray(find_pregrasp(robot, scene, checker, cfg.grasp, generator(cfg.seed, 3), root)[0].q_arm)
        t_goal = time.perf_counter() - t
        prob2 = pipeline.make_problem(cfg, setup, new_belief, root, goal)
        obj2 = make_objective("information", setup.si, prob2, cfg.weights)
        res = rm.query("information", prob2, obj2, checker, replan_options)
        times.append((time.perf_counter() - t, t_goal, res.seconds))
    tot = np.median([x[0] for x in times])
    q_only = np.median([x[2] for x in times])
    print(f"re-plan after the update (median of {a.repeats}): {tot:.3f} s in all "
          f"(checker + pre-grasp IK {np.median([x[1] for x in times]):.3f} s, roadmap query {q_only:.3f} s), "
          f"status {res.status}, cost {res.cost:.4f}, lazy-rejected edges {res.lazy_rejected}")
    print(f"ratio re-plan / fresh plan: {tot / t_fresh:.4f} (query only {q_only / t_fresh:.4f}); goal <= 0.05")


if __name__ == "__main__":
    main()
