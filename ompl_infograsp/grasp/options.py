"""Options of the pre-grasp search and the finger closing (config section ``grasp``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import validate
from ..errors import ConfigError

__all__ = ["GraspOptions", "APPROACHES"]

#: Pre-grasp approach families (``grasp.approach``).
APPROACHES: tuple[str, ...] = ("side", "top")

@dataclass(frozen=True)
class GraspOptions:
    """Options of the pre-grasp search and the finger closing (YAML section ``grasp``).

    Attributes:
        standoff: gap [m] between the palm's contact face and the cylinder's lateral surface at
            the pre-grasp (>= 0).
        approach: ``side`` (the paper's: the palm normal horizontal, towards the object's
            vertical axis) or ``top`` (the palm normal pointing down onto the object, for
            objects too wide for a side grasp; :func:`~ompl_infograsp.grasp.pregrasp.pregrasp_pose`).
        approach_yaw: side: world yaw [rad] of the approach direction (palm normal); top:
            world yaw of the palm's x (the closing direction across the object). None: side,
            the horizontal direction from the robot base to the object; top, across the
            object's narrowest horizontal width, the sign facing away from the base.
        candidates: number of (approach yaw, finger direction) variants tried (>= 1): yaws
            nominal, +step, -step, +2 step, ... each with both finger directions.
        yaw_step: spacing [rad] of the candidate approach yaws (> 0).
        ik_pos_tol / ik_rot_tol: IK convergence tolerances [m] / [rad] (> 0).
        ik_max_iter: CLIK iterations per seed (>= 1).
        ik_damping: damped least-squares damping (> 0).
        ik_seeds: seeds per IK target: the start configuration + (ik_seeds - 1) random (>= 1).
        limit_margin: joint-limit margin [rad] below which the ranking adds a penalty (>= 0).
        limit_weight: weight of that penalty in the ranking score (>= 0).
        contact_tolerance: a fingertip within this distance [m] of the object counts as
            touching, and the closing bisection stops this close to contact (> 0).
        max_penetration: largest penetration [m] any hand link may have after closing (>= 0).
        close_steps: coarse steps of the closing scan before bisection (>= 4).
        grasp_standoff: gap [m] at which the fingers close (0 <= grasp_standoff <= standoff):
            after the planned reach ends at the pre-grasp, the palm moves straight in along its
            normal to this gap (:func:`reach_in`). None: close at the pre-grasp itself.
    """

    @property
    def reach_in_distance(self) -> float:
        """How far [m] the palm moves in from the pre-grasp before the fingers close."""
        return 0.0 if self.grasp_standoff is None else self.standoff - self.grasp_standoff

    standoff: float = 0.02
    approach: str = "side"
    approach_yaw: float | None = None
    candidates: int = 8
    yaw_step: float = math.radians(20.0)
    ik_pos_tol: float = 1e-4
    ik_rot_tol: float = 1e-3
    ik_max_iter: int = 300
    ik_damping: float = 1e-6
    ik_seeds: int = 8
    limit_margin: float = 0.3
    limit_weight: float = 1.0
    contact_tolerance: float = 5e-4
    max_penetration: float = 1e-3
    close_steps: int = 40
    grasp_standoff: float | None = None

    def __post_init__(self) -> None:
        num, integer = validate.number, validate.integer
        s = num("grasp.standoff", self.standoff, lo=0.0)
        object.__setattr__(self, "standoff", s)
        if self.grasp_standoff is not None:
            g = num("grasp.grasp_standoff", self.grasp_standoff, lo=0.0)
            if g > s:
                raise ConfigError("grasp.grasp_standoff", f"must be in [0, standoff = {s}], got {g}")
            object.__setattr__(self, "grasp_standoff", g)
        if self.approach not in APPROACHES:
            raise ConfigError("grasp.approach", f"must be one of {', '.join(APPROACHES)}, got {self.approach!r}")
        if self.approach_yaw is not None:
            object.__setattr__(self, "approach_yaw", num("grasp.approach_yaw", self.approach_yaw))
        for name, lo in (("candidates", 1), ("ik_max_iter", 1), ("ik_seeds", 1), ("close_steps", 4)):
            object.__setattr__(self, name, integer(f"grasp.{name}", getattr(self, name), lo=lo))
        for name in ("yaw_step", "ik_pos_tol", "ik_rot_tol", "ik_damping", "contact_tolerance"):
            object.__setattr__(self, name, num(f"grasp.{name}", getattr(self, name), lo=0.0, lo_open=True))
        for name in ("limit_margin", "limit_weight", "max_penetration"):
            object.__setattr__(self, name, num(f"grasp.{name}", getattr(self, name), lo=0.0))
