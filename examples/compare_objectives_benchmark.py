"""Compare the information objective with OMPL's path length through ``ompl.tools.Benchmark``.

The shipped UR5 + five-finger hand, x-uncertainty scenario (configs/x_uncertainty.yaml): the
package builds the SpaceInformation, the belief and the goal; OMPL's own Benchmark runs RRT* with
each objective. OMPL's log (one file per objective, Planner Arena format, merged into an SQLite
database by ``ompl.tools.readBenchmarkLog``) holds time and cost; the particle coverage of each
run's path is recorded by a post-run callback in Python (properties set there never reach OMPL's
log in ompl 2.0.1) and printed next to OMPL's numbers.

    python examples/compare_objectives_benchmark.py [--runs 3] [--time 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import sqlite3
import tempfile
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import tools as ot

from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import path_to_array
from ompl_infograsp.planning.space import arm_state
from ompl_infograsp.model.resources import CONFIGS_DIR
from ompl_infograsp.run.plugin import path_information
from ompl_infograsp.seeding import quiet_ompl, seed_ompl


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs per objective")
    parser.add_argument("--time", type=float, default=3.0, help="RRT* budget per run [s]")
    parser.add_argument("--out", type=Path, default=None, help="folder for the logs and benchmark.db (default: a temporary one)")
    args = parser.parse_args()
    cfg = load_config(CONFIGS_DIR / "x_uncertainty.yaml")
    quiet_ompl()
    seed_ompl(cfg.seed)                                      # once per process

    setup = pipeline.build_setup(cfg)
    query, _ = pipeline.first_query(cfg, setup)      # start, belief, pre-grasp by IK, the query
    problem, q_root, q_goal = query.problem, query.problem.q_root, query.problem.q_goal
    si = query.si
    evaluator = make_objective("information", si, problem, cfg.weights)
    n = si.getStateDimension()

    out = args.out or Path(tempfile.mkdtemp(prefix="compare_objectives_"))
    out.mkdir(parents=True, exist_ok=True)
    logs, coverage = [], {}
    for name in ("information", "path_length"):
        ss = og.SimpleSetup(si)
        ss.setStartAndGoalStates(arm_state(si, q_root), arm_state(si, q_goal))
        ss.setOptimizationObjective(make_objective(name, si, problem, cfg.weights))
        bench = ot.Benchmark(ss, f"x_uncertainty_{name}")
        planner = og.RRTstar(si)
        planner.setGoalBias(0.2)         # the goal is a single state: bias the tree towards it
        planner.setRange(0.9 * cfg.planner.max_edge)   # the SpaceInformation rejects longer motions
        bench.addPlanner(planner)
        coverage[name] = []

        def post_run(planner, run, ss=ss, name=name) -> None:
            pdef = ss.getProblemDefinition()
            if pdef.hasExactSolution():
                path = pdef.getSolutionPath()
                q = path_to_array(path, n)
                coverage[name].append(path_information(evaluator, q)["coverage"])

        bench.setPostRunEvent(post_run)
        request = ot.Request()
        request.maxTime, request.runCount, request.displayProgress = args.time, args.runs, False
        request.saveConsoleOutput = False   # else OMPL writes <host>_<date>.console into the cwd
        bench.benchmark(request)
        log = out / f"{name}.log"
        bench.saveResultsToFile(str(log))
        logs.append(str(log))

    db = out / "benchmark.db"
    ot.readBenchmarkLog(str(db), logs, False)
    with sqlite3.connect(db) as con:
        rows = con.execute(
            "SELECT experiments.name, COUNT(*), AVG(runs.solved), AVG(runs.time), AVG(runs.best_cost) "
            "FROM runs JOIN experiments ON runs.experimentid = experiments.id GROUP BY experiments.name"
        ).fetchall()
    print(f"{'experiment':28s} runs solved  time[s]  cost(own objective)  coverage(mean)")
    for exp, count, solved, t, cost in rows:
        name = exp.replace("x_uncertainty_", "")
        cov = coverage.get(name) or [float("nan")]
        cost = float("nan") if cost is None else cost       # NULL: no run found an exact path
        print(f"{exp:28s} {count:4d} {solved:6.2f} {t:8.2f} {cost:20.4f} {np.mean(cov):15.3f}")
    print(f"OMPL benchmark database: {db}")


if __name__ == "__main__":
    main()
