"""Roadmap sampling around the grasp hypotheses: where the hand would be to grasp each particle.

PRM's milestones come from the SpaceInformation's valid state sampler (OMPL's
``ValidStateSampler``; by default uniform in the joint box). The information objective can only
choose an exploratory sweep that the roadmap contains, and the sweeps that tell particles apart
pass where the hand would be if the object were at another particle: near the goal, displaced
along the belief's spread. In a 6-D joint box a 2000-milestone uniform roadmap has few vertices
there, so paths into the goal take whichever few neighbours the goal has, whatever the belief
(measured: the same path under x and under y uncertainty for most seeds; README, "Fig. 1 in
numbers").

``HypothesisValidStateSampler`` draws a share ``fraction`` of the milestones around the *grasp
hypotheses*: the goal configuration moved so the palm follows the object to particle ``p^i``,
through the palm Jacobian at the goal (a first-order IK step),

    q = q_goal + J^+ [scale * (t^i - t^1) + n_p ; n_r] + n_q,

with ``t^i`` particle i's position, ``n_p ~ N(0, position_std^2 I)`` [m], ``n_r ~ N(0,
rotation_std^2 I)`` [rad] (world-frame rotation vector) and ``n_q ~ N(0, joint_std^2 I)``
[rad]; the rest are OMPL's uniform samples. Every sample is collision-checked (OMPL's validity
checker) and clipped to the bounds. It samples where the hand *might grasp*; it does not know
which path is informative: the objective still decides, and every objective compared plans on
the same kind of roadmap. With no uncertainty the offsets are zero and the sampler densifies
the roadmap around the goal.

``goal`` is the same sampler with belief-blind offsets, ``N(0, diag(spread^2))`` [m] in world
axes instead of the particles: an ablation whose roadmap is the same whatever the belief, so that
any change of the path with the belief is the objective's doing (tests/run/test_scenarios.py).

PRM and PRM* draw their milestones from the valid state sampler, so they use it; the tree
planners of :data:`~ompl_infograsp.planning.planner.PLANNER_TYPES` (RRT*, BIT*, ...) draw plain states
from the state space's sampler and do not.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from .. import validate
from ..errors import ConfigError
from .space import set_state

SAMPLER_TYPES: tuple[str, ...] = ("uniform", "belief", "goal")


@dataclass(frozen=True)
class SamplerOptions:
    """Config section ``sampler``: how PRM's milestones are drawn.

    ``type``: ``uniform`` (OMPL's own valid state sampler), ``belief`` or ``goal`` (see the
    module docstring). ``fraction`` in [0, 1]: share of samples drawn around the grasp
    hypotheses. ``scale`` >= 0 stretches the offsets (1.5: a little beyond the particles, where a
    contact is still informative). ``position_std`` [m], ``rotation_std`` [rad], ``joint_std``
    [rad] >= 0: the noise terms. ``spread`` [m]: per-axis std of ``goal``'s offsets.
    ``attempts`` >= 1: draws per sample before it reports failure to the planner.
    """

    type: str = "uniform"
    fraction: float = 0.5
    scale: float = 1.5
    position_std: float = 0.02
    rotation_std: float = 0.1
    joint_std: float = 0.05
    spread: tuple[float, float, float] = (0.04, 0.04, 0.0)
    attempts: int = 100

    def __post_init__(self) -> None:
        validate.choice("sampler.type", self.type, SAMPLER_TYPES)
        for f in fields(self):
            if f.name in ("type", "attempts", "spread"):
                continue
            hi = 1.0 if f.name == "fraction" else None
            object.__setattr__(self, f.name, validate.number(f"sampler.{f.name}", getattr(self, f.name), lo=0.0, hi=hi))
        object.__setattr__(self, "spread", validate.vector("sampler.spread", self.spread, 3, lo=0.0))
        object.__setattr__(self, "attempts", validate.integer("sampler.attempts", self.attempts, lo=1))


def damped_pinv(jac: NDArray[np.float64], damping: float = 1e-3) -> NDArray[np.float64]:
    """``J^T (J J^T + damping^2 I)^-1``: the pseudo-inverse, bounded near singularities."""
    j = np.asarray(jac, dtype=float)
    return j.T @ np.linalg.inv(j @ j.T + damping**2 * np.eye(j.shape[0]))


class HypothesisValidStateSampler(ob.ValidStateSampler):
    """OMPL valid state sampler around the grasp hypotheses (module docstring)."""

    def __init__(
        self,
        si: ob.SpaceInformation,
        q_goal: NDArray[np.float64],
        jac_pinv: NDArray[np.float64],
        offsets: NDArray[np.float64] | None,
        options: SamplerOptions,
        rng: np.random.Generator,
    ) -> None:
        """``offsets`` (K, 3): the particles' offsets from p^1; ``None``: draw ``N(0,
        diag(options.spread^2))`` offsets instead (the ``goal`` sampler)."""
        super().__init__(si)
        self.setName("goal" if offsets is None else "belief")
        # the validity checker, not ``si``: a Python reference to ``si`` from an object that ``si``
        # itself holds (through this sampler's allocator) is a cycle through C++ that no garbage
        # collector sees; both would then outlive the script (nanobind's "leaked instances")
        self.validity = si.getStateValidityChecker()
        self.q_goal = np.asarray(q_goal, dtype=float)
        self.jac_pinv = np.asarray(jac_pinv, dtype=float)
        self.offsets = None if offsets is None else np.asarray(offsets, dtype=float).reshape(-1, 3)
        self.spread = np.asarray(options.spread, dtype=float)
        self.options = options
        self.rng = rng
        self.n = len(self.q_goal)
        self.uniform = si.allocStateSampler()
        bounds = si.getStateSpace().getBounds()
        self.lower = np.array([bounds.low[i] for i in range(self.n)])
        self.upper = np.array([bounds.high[i] for i in range(self.n)])
        self.hypothesis_samples = 0
        self.uniform_samples = 0

    def hypothesis(self) -> NDArray[np.float64]:
        """One configuration near a randomly chosen grasp hypothesis (not yet checked)."""
        o, rng = self.options, self.rng
        if self.offsets is None:
            offset = self.spread * rng.standard_normal(3)
        else:
            offset = self.offsets[rng.integers(len(self.offsets))]
        twist = np.concatenate([o.scale * offset + o.position_std * rng.standard_normal(3),
                                o.rotation_std * rng.standard_normal(3)])
        q = self.q_goal + self.jac_pinv @ twist + o.joint_std * rng.standard_normal(self.n)
        return np.clip(q, self.lower, self.upper)

    def sample(self, state) -> bool:  # OMPL's name
        for _ in range(self.options.attempts):
            if self.rng.random() < self.options.fraction:
                set_state(state, self.hypothesis())
                self.hypothesis_samples += 1
            else:
                self.uniform.sampleUniform(state)
                self.uniform_samples += 1
            if self.validity.isValid(state):
                return True
        return False

    def sampleNear(self, state, near, distance) -> bool:  # noqa: N802 (OMPL's name)
        for _ in range(self.options.attempts):
            self.uniform.sampleUniformNear(state, near, distance)
            if self.validity.isValid(state):
                return True
        return False


def install_hypothesis_sampler(
    si: ob.SpaceInformation,
    options: SamplerOptions,
    q_goal: NDArray[np.float64],
    palm_jacobian: NDArray[np.float64],
    particle_positions: NDArray[np.float64],
    rng: np.random.Generator,
    particle_rotations: NDArray[np.float64] | None = None,
    grasp_point: NDArray[np.float64] | None = None,
) -> list[HypothesisValidStateSampler]:
    """Make ``si`` hand out :class:`HypothesisValidStateSampler` s of ``options.type`` (``belief``
    or ``goal``), before the planner's setup.

    ``palm_jacobian`` (6, n): the palm's world-aligned [linear; angular] Jacobian at ``q_goal``.
    ``particle_positions`` (K, 3), index 0 the most likely (used by ``belief``; ``goal`` ignores
    them). ``particle_rotations`` (K, 3, 3) and ``grasp_point`` (3,), the point the grasp aims at
    in the object frame (``shapes.grasp_centre``): the offsets are those of that point,
    ``(t^i - t^1) + (R^i - R^1) c``, so that with yaw noise the palm follows a mesh whose centroid
    lies off its frame's origin (pybullet's teddy: 9 cm) instead of the origin (before: ``t^i -
    t^1`` only, up to 2.7 cm off at 0.3 rad); with equal rotations, or c = 0, the term is exactly 0.
    Returns the list the allocator appends each sampler to (they share ``rng``, so a run
    stays repeatable); the allocator, which ``si`` holds, keeps it (and the samplers in it) alive.
    """
    pinv = damped_pinv(palm_jacobian)
    positions = np.asarray(particle_positions, dtype=float).reshape(-1, 3)
    offsets = positions - positions[0] if options.type == "belief" else None
    if offsets is not None and particle_rotations is not None and grasp_point is not None:
        rot = np.asarray(particle_rotations, dtype=float).reshape(-1, 3, 3)
        offsets = offsets + (rot - rot[0]) @ np.asarray(grasp_point, dtype=float)
    made: list[HypothesisValidStateSampler] = []

    def allocate(space_information):
        sampler = HypothesisValidStateSampler(space_information, q_goal, pinv, offsets, options, rng)
        made.append(sampler)  # nanobind: keep the Python object alive while OMPL holds it
        return sampler

    si.setValidStateSamplerAllocator(allocate)
    return made
