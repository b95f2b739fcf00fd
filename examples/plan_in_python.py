"""Plan one exploratory reach from Python, step by step (the README's example, complete).

    .venv/bin/python examples/plan_in_python.py      (from the repository root)

The steps are the pipeline's own (``ompl_infograsp.run.pipeline.run`` does the same in one call):
belief p^1..p^k, pre-grasp goal by IK, the OMPL problem with the information objective (c2-bar,
Eq. 2), OMPL's PRM* on its deadlock-free route.
"""

from __future__ import annotations

from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import PlannerSpec, solve
from ompl_infograsp.seeding import quiet_ompl, seed_ompl


def main() -> None:
    cfg = load_config("configs/x_uncertainty.yaml")
    quiet_ompl()  # OMPL's INFO lines off
    seed_ompl(cfg.seed)  # once per process, before any OMPL object
    setup = pipeline.build_setup(cfg)  # robot, scene, collision checker, hand (frozen)
    belief = pipeline.sample_belief(cfg, setup.scene)  # p^1..p^k
    q_root = pipeline.start_configuration(cfg, setup)
    goal = pipeline.pregrasp_goal(cfg, setup, q_root)  # pre-grasp by IK: goal.q, goal.candidates
    query = pipeline.prepare_query(cfg, setup, belief, q_root, goal.q)  # own SpaceInformation: box, sampler
    objective = make_objective("information", query.si, query.problem, cfg.weights)  # an ob.OptimizationObjective
    pdef = query.definition(objective)  # ob.ProblemDefinition root -> goal
    spec = PlannerSpec(type="geometric::PRMstar", max_milestones=1000, max_edge=cfg.planner.max_edge)
    result = solve(query.si, pdef, spec, "information")
    print(f"{result.status}: {len(result.path)} waypoints, cost {result.cost:.4f}, "
          f"{result.milestones} milestones, {result.planning_time:.2f} s")


if __name__ == "__main__":
    main()
