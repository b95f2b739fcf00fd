"""Seeding: OMPL's RNG once per process, numpy through explicit Generators (never global state)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from ompl import util as ou

_ompl_seed: int | None = None


def seed_ompl(seed: int) -> int:
    """Seed OMPL's process-global RNG, once per process.

    ``ompl.util.RNG.setSeed`` only takes effect before OMPL creates its first RNG, so a second,
    different seed in the same process cannot be honoured: that raises instead of silently
    planning with another seed. Returns the seed in force.
    """
    global _ompl_seed
    seed = int(seed)
    if _ompl_seed is None:
        # OMPL takes 0 as 1, printing a two-line "seed cannot be 0" warning: give it the 1 it uses
        # (the same streams, bit for bit; numpy's Generators still get 0)
        ou.RNG.setSeed(seed if seed != 0 else 1)
        _ompl_seed = seed
    elif _ompl_seed != seed:
        raise RuntimeError(
            f"OMPL's RNG was already seeded with {_ompl_seed} in this process; "
            f"run seed {seed} in a fresh process"
        )
    return _ompl_seed


class Stream(IntEnum):
    """Every numpy sub-stream of a run seed, named in one place (values fixed: they are part of
    what a seed reproduces)."""

    BELIEF = 1  # the particles p^1..p^k
    GRASP = 2  # the pre-grasp IK seeds
    SAMPLER = 3  # the roadmap sampler around the grasp hypotheses
    SMOOTHING = 4  # the shortcut positions of the cost-aware smoothing (planning/smoothing.py)
    TRUE_POSE = 11  # a trial's true object pose
    FILTER = 12  # a trial's particle filter
    REGRASP = 13  # a trial's pre-grasp IK after a belief update (with the re-plan index)
    TRIAL_SMOOTHING = 14  # a trial's path smoothing (with the re-plan index; trials.smooth)


def generator(seed: int, *stream: int) -> np.random.Generator:
    """A numpy Generator for ``seed`` and a named sub-stream (e.g. belief sampling, trials)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), *map(int, stream)]))


def quiet_ompl() -> None:
    """OMPL's console output down to warnings (planners are chatty at INFO)."""
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
