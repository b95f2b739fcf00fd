"""Options of the closed-loop trials (config section ``trials``)."""

from __future__ import annotations

from dataclasses import dataclass

from .. import validate


@dataclass(frozen=True)
class TrialOptions:
    """Config section ``trials``: how one closed-loop trial executes and re-plans.

    max_replans: re-plans allowed after the first plan (after a contact or a failed closing);
        the command line's ``--replans`` overrides it.
    exec_step: [rad] >= 1e-4, largest joint step of the kinematic execution (contact detection).
    retreat: [rad] >= 0, joint-path length the hand backs off along the executed path after a
        contact.
    close_radius: [m] >= 0, a contact with the palm this close to its pre-grasp position counts
        as the pre-grasp reached (guarded approach): the fingers close there instead of
        re-planning.
    smooth: each planned path is smoothed under its own objective before it is executed (the
        ``smoothing`` section, as ``plan`` does; streams ``Stream.TRIAL_SMOOTHING``). Off by
        default: the committed trial results execute the raw roadmap path.
    """

    max_replans: int = 3
    exec_step: float = 0.01
    retreat: float = 0.1
    close_radius: float = 0.02
    smooth: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_replans", validate.integer("trials.max_replans", self.max_replans, lo=0,
                                                                 hi=validate.LIMITS["--replans"]))
        object.__setattr__(self, "exec_step", validate.number("trials.exec_step", self.exec_step,
                                                                           lo=validate.MIN_STEPS["trials.exec_step"]))
        object.__setattr__(self, "retreat", validate.number("trials.retreat", self.retreat, lo=0.0))
        object.__setattr__(self, "close_radius", validate.number("trials.close_radius", self.close_radius, lo=0.0))
        object.__setattr__(self, "smooth", validate.boolean("trials.smooth", self.smooth))
