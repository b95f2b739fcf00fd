"""The belief sampler: options checked, samples valid and where the grasp hypotheses are, a
roadmap denser around the goal than OMPL's uniform one, repeatable."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ompl import base as ob

from ompl_infograsp.run import pipeline
from ompl_infograsp.run.config import load_config
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import RoadmapSession
from ompl_infograsp.planning.sampler import HypothesisValidStateSampler, SamplerOptions, damped_pinv, install_hypothesis_sampler
from ompl_infograsp.planning.space import state_to_array

X = Path(__file__).resolve().parents[2] / "configs" / "x_uncertainty.yaml"


@pytest.fixture(scope="module")
def query():
    """The x scenario's set-up, belief, root and goal (pre-grasp by IK), the set-up's space
    replaced (in a copy) by a query's: the root-goal box, no sampler installed."""
    cfg = load_config(X)
    setup = pipeline.build_setup(cfg)
    q_root = pipeline.start_configuration(cfg, setup)
    belief = pipeline.sample_belief(cfg, setup.scene)
    q_goal = pipeline.pregrasp_goal(cfg, setup, q_root).q
    query = pipeline.prepare_query(replace(cfg, sampler=SamplerOptions(type="uniform")), setup, belief, q_root, q_goal)
    assert not query.samplers and query.space is not setup.space
    return cfg, replace(setup, space=query.space), belief, q_root, q_goal


def state_values(si, s) -> np.ndarray:
    return state_to_array(s, si.getStateDimension())


@pytest.mark.parametrize(
    "key,kwargs",
    [
        ("sampler.type", {"type": "gaussian"}),
        ("sampler.fraction", {"fraction": 1.01}),
        ("sampler.fraction", {"fraction": -0.1}),
        ("sampler.scale", {"scale": float("nan")}),
        ("sampler.position_std", {"position_std": -1.0}),
        ("sampler.rotation_std", {"rotation_std": True}),
        ("sampler.attempts", {"attempts": 0}),
        ("sampler.spread", {"spread": (0.04, 0.04)}),
        ("sampler.spread", {"spread": (0.04, -0.01, 0.0)}),
    ],
)
def test_bad_options_name_the_key(key, kwargs):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        SamplerOptions(**kwargs)


def test_damped_pinv_inverts_a_regular_jacobian():
    j = np.random.default_rng(0).normal(size=(6, 6))
    assert np.allclose(damped_pinv(j, 1e-9) @ j, np.eye(6), atol=1e-6)


def test_noise_free_hypothesis_moves_the_palm_by_the_particle_offset(query):
    """Scale 1, no noise: the palm lands on goal + offset to first order (a few mm for 5 cm)."""
    cfg, setup, belief, q_root, q_goal = query
    hand = setup.hand
    opts = SamplerOptions(type="belief", fraction=1.0, scale=1.0, position_std=0.0, rotation_std=0.0, joint_std=0.0)
    jac = hand.palm_jacobian(q_goal)
    p_goal, r_goal = hand.palm(q_goal)
    for offset in ([0.05, 0.0, 0.0], [0.0, -0.05, 0.0], [0.0, 0.0, 0.03]):
        offsets = np.array([[0.0, 0.0, 0.0], offset])
        s = HypothesisValidStateSampler(setup.si, q_goal, damped_pinv(jac), offsets, opts, np.random.default_rng(0))
        qs = [s.hypothesis() for _ in range(20)]
        moved = [q for q in qs if not np.allclose(q, q_goal)]
        assert moved, "with two particles some draws pick the displaced one"
        p, r = hand.palm(moved[0])
        assert np.linalg.norm(p - p_goal - np.array(offset)) < 0.005, (p - p_goal, offset)
        assert np.arccos(np.clip((np.trace(r_goal.T @ r) - 1) / 2, -1, 1)) < 0.05


def test_samples_are_valid_in_bounds_and_split_by_fraction(query):
    cfg, setup, belief, q_root, q_goal = query
    si = setup.si
    made = install_hypothesis_sampler(si, SamplerOptions(type="belief", fraction=0.5), q_goal,
                                  setup.hand.palm_jacobian(q_goal), belief.translations, np.random.default_rng(3))
    sampler = si.allocValidStateSampler()
    assert made and sampler.getName() == "belief"
    s = si.allocState()
    bounds = si.getStateSpace().getBounds()
    lo = np.array([bounds.low[i] for i in range(6)])
    hi = np.array([bounds.high[i] for i in range(6)])
    for _ in range(300):
        assert sampler.sample(s)
        q = state_values(si, s)
        assert setup.checker.is_valid_arm(q)
        assert np.all(q >= lo) and np.all(q <= hi)
    drawn = made[-1]
    n = drawn.hypothesis_samples + drawn.uniform_samples
    share = drawn.hypothesis_samples / n
    assert abs(share - 0.5) < 4 * np.sqrt(0.25 / n), share   # binomial, 4 sigma
    si.clearValidStateSamplerAllocator()


def near_goal_milestones(cfg, setup, belief, q_root, q_goal, sampler: SamplerOptions, n: int) -> int:
    """Milestones of an n-milestone PRM whose palm is within 10 cm of the goal palm."""
    cfg = replace(cfg, sampler=sampler)
    query = pipeline.prepare_query(cfg, setup, belief, q_root, q_goal)
    pdef = query.definition(make_objective("path_length", query.si, query.problem))
    session = RoadmapSession(query.si, pdef, replace(cfg.planner, max_milestones=n))
    session.grow(n, 60.0)
    data = ob.PlannerData(query.si)
    session.planner.getPlannerData(data)
    qs = np.array([state_values(query.si, data.getVertex(i).getState()) for i in range(data.numVertices())])
    pos, _ = setup.hand.palm_batch(qs)
    goal, _ = setup.hand.palm(q_goal)
    return int((np.linalg.norm(pos - goal, axis=1) < 0.10).sum())


def test_belief_roadmap_is_denser_near_the_goal_than_uniform(query):
    cfg, setup, belief, q_root, q_goal = query
    uniform = near_goal_milestones(cfg, setup, belief, q_root, q_goal, SamplerOptions(type="uniform"), 300)
    shaped = near_goal_milestones(cfg, setup, belief, q_root, q_goal, SamplerOptions(type="belief", fraction=0.5), 300)
    assert shaped >= 3 * max(uniform, 1), (shaped, uniform)
    assert shaped >= 0.2 * 300


def test_goal_sampler_ignores_the_belief(query):
    """``goal``: the same draws whatever the particles (the belief-blind ablation)."""
    cfg, setup, belief, q_root, q_goal = query
    opts = SamplerOptions(type="goal", fraction=1.0)
    jac = setup.hand.palm_jacobian(q_goal)
    spread_x = belief.translations
    spread_y = belief.translations[:, [1, 0, 2]]
    draws = []
    for positions in (spread_x, spread_y):
        made = install_hypothesis_sampler(setup.si, opts, q_goal, jac, positions, np.random.default_rng(5))
        sampler = setup.si.allocValidStateSampler()
        assert sampler.getName() == "goal"
        s = setup.si.allocState()
        vals = []
        for _ in range(50):
            assert sampler.sample(s)
            vals.append(state_values(setup.si, s))
        draws.append(np.array(vals))
        assert made[-1].uniform_samples == 0
    setup.si.clearValidStateSamplerAllocator()
    assert np.array_equal(draws[0], draws[1])
    # and the palm offsets spread along x and y (std 4 cm, scale 1.5), not along z (std 0)
    pos, _ = setup.hand.palm_batch(draws[0])
    goal, _ = setup.hand.palm(q_goal)
    std = (pos - goal).std(axis=0)
    assert std[0] > 0.03 and std[1] > 0.03 and std[2] < 0.03, std


def test_hypotheses_follow_the_grasp_point_of_an_off_centre_mesh(query, tmp_path):
    """A mesh whose centroid is 9 cm from its frame's origin (pybullet's teddy is) and a particle
    turned 0.3 rad about that origin, not moved: the object's grasp point moves by (Rz(0.3) - I)
    c, 2.7 cm, and the hypothesis samples move the palm with it. They used the particles'
    translations only, so this particle's hypotheses sat on the goal."""
    import sys
    import pinocchio as pin
    from ompl_infograsp.belief.particles import PoseBelief, rot_z
    from ompl_infograsp.model.shapes import load_mesh

    sys.path.insert(0, str(X.parents[1] / "objects"))
    import generate_objects as gen

    cfg, setup, belief, q_root, q_goal = query
    gen.write_obj(tmp_path / "cube.obj", [gen.box((0.05, 0.05, 0.05))], "5 cm cube")
    mesh = load_mesh(str(tmp_path / "cube.obj"), origin_xyz=(0.09, 0.0, 0.0))
    c = mesh.centroid
    assert np.allclose(c, [0.09, 0.0, 0.0], atol=1e-9)
    r0, t0 = belief.rotations[0], belief.translations[0]
    turned = PoseBelief(np.stack([r0, rot_z(0.3) @ r0]), np.stack([t0, t0]))
    off_centre = replace(setup, scene=replace(setup.scene, object_shape=mesh))
    opts = SamplerOptions(type="belief", fraction=1.0, scale=1.0, position_std=0.0, rotation_std=0.0, joint_std=0.0)
    q = pipeline.prepare_query(replace(cfg, sampler=opts), off_centre, turned, q_root, q_goal)
    q.space.si.allocValidStateSampler()
    expected = (rot_z(0.3) @ r0 - r0) @ c
    assert np.linalg.norm(expected) > 0.02
    assert np.allclose(q.samplers[-1].offsets, [np.zeros(3), expected], atol=1e-12)
    hand = setup.hand
    p_goal, _ = hand.palm(q_goal)
    moved = [s for s in (q.samplers[-1].hypothesis() for _ in range(20)) if not np.allclose(s, q_goal)]
    assert moved
    assert np.linalg.norm(hand.palm(moved[0])[0] - p_goal - expected) < 0.005
