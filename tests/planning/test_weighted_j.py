"""``objective.j_weighted``: J (Eq. 3) as the belief's weighted mean over p^2..p^k.

Eq. 3 averages exp(-Phi_i) over the particles with equal weight; after a filter update that did
not resample, the belief's weights differ, and the weighted mean stops rewarding particles the
filter has (nearly) ruled out. Off by default (the paper's J).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from ompl_infograsp import kernels  # noqa: E402
from ompl_infograsp.belief.observation import J_MIN, ObservationModel  # noqa: E402
from ompl_infograsp.planning.objective import InformationGainObjective, ObjectiveWeights  # noqa: E402
from reference_objective import ReferenceObjective  # noqa: E402
from test_fast_path import edges, make_problem, world  # noqa: E402,F401 (fixture)

ROOT = Path(__file__).resolve().parents[2]
FAR = 1.0


def test_weighted_j_by_hand() -> None:
    """k = 3, one waypoint, one sensor: Phi_i = (h(d_i) - h(d_1))^2 / sigma^2 and
    J = (w_2 exp(-Phi_2) + w_3 exp(-Phi_3)) / (w_2 + w_3)."""
    m = ObservationModel(eta=1.0, lam=50.0, d_max=0.05, noise_std=0.1)
    d = np.array([[[FAR, 0.01, 0.03]]])
    phi2, phi3 = math.exp(-0.5) ** 2 / 0.01, math.exp(-1.5) ** 2 / 0.01
    w = np.array([0.5, 0.4, 0.1])
    expected = (0.4 * math.exp(-phi2) + 0.1 * math.exp(-phi3)) / 0.5
    assert m.information_factor(d, weights=w) == pytest.approx(expected, rel=1e-12)
    assert m.information_factor(d) == pytest.approx(0.5 * (math.exp(-phi2) + math.exp(-phi3)), rel=1e-12)
    # equal weights: Eq. 3's plain mean; all weight on p^1: nothing to tell apart, J = 1
    assert m.information_factor(d, weights=np.full(3, 1 / 3)) == pytest.approx(m.information_factor(d), rel=1e-12)
    assert m.information_factor(d, weights=np.array([1.0, 0.0, 0.0])) == 1.0
    # a particle of weight 0 counts for nothing: the same J as without it
    w0 = np.array([0.5, 0.0, 0.5])
    assert m.information_factor(d, weights=w0) == pytest.approx(m.information_factor(d[:, :, [0, 2]]), rel=1e-12)
    with pytest.raises(ValueError, match="n_far"):
        m.information_factor(d, n_far=2, weights=w)
    with pytest.raises(ValueError, match="weights"):
        m.information_factor(d, weights=np.array([0.5, -0.5, 1.0]))


def test_compiled_weighted_j_equals_numpy() -> None:
    m = ObservationModel(d_max=0.05, noise_std=0.1)
    rng = np.random.default_rng(7)
    for k in (2, 5, 33):
        d = rng.uniform(-0.01, 0.08, (12, k))
        w = rng.dirichlet(np.ones(k))
        if k > 2:
            w[rng.integers(1, k)] = 0.0                   # a ruled-out particle
        out = np.empty(1)
        kernels.information_factors(d, np.zeros(1, dtype=np.int64), 12, m.eta, m.lam, m.d_max,
                                    m.noise_std ** 2, J_MIN, w, out)
        assert out[0] == pytest.approx(m.information_factor(d[:, None, :], weights=w), rel=1e-12)
        assert out[0] < 1.0


def test_objective_weighted_j_equal_weights_change_nothing(world) -> None:  # noqa: F811
    _, _, si = world
    prob = make_problem(world, 16)
    plain = InformationGainObjective(si, prob)
    weighted = InformationGainObjective(si, prob, ObjectiveWeights(j_weighted=True))
    js = []
    for a, b in edges(world, prob, 60, 20, seed=3):
        f, g = plain.edge_terms(a, b), weighted.edge_terms(a, b)
        assert g.J == pytest.approx(f.J, rel=1e-12, abs=1e-15) and g.cost == pytest.approx(f.cost, rel=1e-12)
        js.append(f.J)
    assert min(js) < 0.9                                  # J was exercised


def test_objective_weighted_j_follows_the_weights(world) -> None:  # noqa: F811
    """Non-uniform weights: the compiled objective equals the numpy reference edge by edge, and
    J differs from Eq. 3's plain mean on the edges that reach the particles."""
    _, _, si = world
    prob = make_problem(world, 16)
    w = np.random.default_rng(2).dirichlet(np.full(16, 0.5))
    prob_w = dataclasses.replace(prob, belief=prob.belief.with_weights(w))
    weighted = InformationGainObjective(si, prob_w, ObjectiveWeights(j_weighted=True))
    plain = InformationGainObjective(si, prob_w)
    ref = ReferenceObjective(weighted)
    differs = 0
    for a, b in edges(world, prob, 80, 20, seed=5):
        f, r, p = weighted.edge_terms(a, b), ref.edge_terms(a, b), plain.edge_terms(a, b)
        assert f.J == pytest.approx(r.J, rel=1e-9, abs=1e-12)
        assert f.cost == pytest.approx(r.cost, rel=1e-9)
        differs += abs(f.J - p.J) > 1e-6
    assert differs > 10


def _plan(tmp_path: Path, objective: dict) -> subprocess.CompletedProcess:
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"objective": objective, "planner": {"max_milestones": 150},
                                   "output": {"figure": False, "html": False}}))
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--out", str(tmp_path / "r")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def test_config_key_is_checked_and_recorded(tmp_path: Path) -> None:
    bad = _plan(tmp_path, {"j_weighted": "yes"})
    assert bad.returncode == 2 and "objective.j_weighted" in bad.stderr and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
    good = _plan(tmp_path, {"j_weighted": True})
    assert good.returncode == 0, good.stderr[-2000:]
    result = json.loads(next((tmp_path / "r").rglob("result.json")).read_text())
    assert result["config"]["objective"]["j_weighted"] is True
