"""Plan one exploratory reach from Python, step by step (the README's example, complete).

    .venv/bin/python examples/plan_in_python.py      (from the repository root)

The steps are the pipeline's own (``ompl_infograsp.run.pipeline.run`` does the same in one call):
belief p^1..p^k, pre-grasp goal by IK, the OMPL problem with the information objective (c2-bar,
Eq. 2), OMPL's PRM* on its deadlock-free route.
"""

from __future__ import annotations

import numpy as np

from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.grasp.pregrasp import find_pregrasp
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import PlannerSpec, solve
from ompl_infograsp.seeding import generator, seed_ompl
from ompl_infograsp.seeding import quiet_ompl


def main() -> None:
    cfg = load_config("configs/x_uncertainty.yaml")
    quiet_ompl()  # OMPL's INFO lines off
    seed_ompl(cfg.seed)  # once per process, before any OMPL object
    setup = pipeline.build_setup(cfg)  # robot, scene, collision checker, SpaceInformation
    belief = pipeline.sample_belief(cfg, setup.scene)  # p^1..p^k
    q_root = pipeline.start_configuration(cfg, setup)
    q_goal = np.asarray(find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp,
                                      generator(cfg.seed, pipeline.STREAM_GRASP), q_root)[0].q_arm)
    problem = pipeline.prepare_query(cfg, setup, belief, q_root, q_goal)  # sampling box, sampler
    objective = make_objective("information", setup.si, problem, cfg.weights)  # an ob.OptimizationObjective
    pdef = pipeline.problem_definition(setup.si, q_root, q_goal, objective)
    spec = PlannerSpec(type="geometric::PRMstar", max_milestones=1000, max_edge=cfg.planner.max_edge)
    result = solve(setup.si, pdef, spec, "information")
    print(f"{result.status}: {len(result.path)} waypoints, cost {result.cost:.4f}, "
          f"{result.milestones} milestones, {result.planning_time:.2f} s")


if __name__ == "__main__":
    main()
