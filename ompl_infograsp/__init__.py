"""ompl_infograsp: exploratory reach-to-grasp planning under object-pose uncertainty.

Implements the planner of "Exploratory reach-to-grasp trajectories for uncertain object poses":
an information-gain cost (Eqs. 1-3) as an OMPL ``OptimizationObjective``, searched by OMPL's own
PRM / PRM*, with pinocchio kinematics and coal geometry.

The package, bottom layer first (a module imports only from its own layer or the ones above it
in this list)::

    errors, validate, seeding, interrupts   user errors, value rules, RNG streams, signals
    kernels       compiled (numba) FK, distances, h/Phi/J and edge costs, shared by the layers below
    storage/      output folders that never clobber, append-only JSON logs
    geometry/     signed distances sensor -> object (closed forms, compiled), SE(3) metrics
    model/        robot (pinocchio), scene, collision (coal), hand kinematics, robot files
    belief/       particles p^1..p^k, observation model h / Phi / J (Eq. 3), particle filter
    planning/     problem, OMPL space, the objective c2-bar (Eq. 2), sampler, planners, roadmap
    grasp/        options, IK, pre-grasp goal, finger closing, grasp criterion
    viz/          figure.png and view.html from a result
    run/          config -> pipeline -> result folder
    experiments/  paired closed-loop trials, OMPL-format benchmarks, parallel sweeps
    cli           the ompl-infograsp command (console: its entry point, signals handled first)

The names below are the public API (imported lazily, so ``import ompl_infograsp`` stays cheap).
"""

from __future__ import annotations

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy reads it the same)

if TYPE_CHECKING:  # kept out of the import: the console script's first module is this one
    from typing import Any

__version__ = "0.1.0"

_API: dict[str, str] = {
    "ConfigError": "errors",
    "ModelError": "errors",
    "seed_ompl": "seeding",
    "generator": "seeding",
    "Stream": "seeding",
    "load_config": "run.config",
    "parse_config": "run.config",
    "RunConfig": "run.config",
    "build_setup": "run.pipeline",
    "run": "run.pipeline",
    "load_robot": "model.robot",
    "RobotModel": "model.robot",
    "Scene": "model.scene",
    "CollisionChecker": "model.collision",
    "RigidHand": "model.hand_kinematics",
    "PoseBelief": "belief.particles",
    "BeliefOptions": "belief.particles",
    "ObservationModel": "belief.observation",
    "PlanningProblem": "planning.problem",
    "InformationGainObjective": "planning.objective",
    "ObjectiveWeights": "planning.objective",
    "make_objective": "planning.objective",
    "PlannerSpec": "planning.planner",
    "RoadmapSession": "planning.planner",
    "solve": "planning.planner",
    "find_pregrasp": "grasp.pregrasp",
    "close_fingers": "grasp.closing",
    "solve_ik": "grasp.ik",
    "GraspOptions": "grasp.options",
    "judge_grasp": "grasp.quality",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(f"{__name__}.{_API[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
