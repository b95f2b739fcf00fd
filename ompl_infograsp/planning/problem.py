"""A reach-to-grasp planning problem: robot, scene, belief, observation model, root and goal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..belief.particles import PoseBelief
from ..belief.observation import ObservationModel
from ..model.robot import RobotModel
from ..model.scene import Scene


@dataclass(frozen=True)
class PlanningProblem:
    """Everything the objective and the planner need, fixed for one query.

    ``q_root`` and ``q_goal`` are arm configurations (6,): x_root and the reachable goal
    configuration x-hat_goal of Sec. II.B. ``q_hand`` is the hand posture held during the reach.
    """

    robot: RobotModel
    scene: Scene
    belief: PoseBelief
    observation: ObservationModel
    q_root: np.ndarray
    q_goal: np.ndarray
    q_hand: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.robot.arm_idx_q)
        for name in ("q_root", "q_goal"):
            q = np.asarray(getattr(self, name), dtype=float)
            if q.shape != (n,) or not np.all(np.isfinite(q)):
                raise ValueError(f"{name}: expected {n} finite arm joint values, got {q!r}")
            object.__setattr__(self, name, q)
        object.__setattr__(self, "q_hand", np.asarray(self.q_hand, dtype=float))
