"""The two mesh distance benchmarks run and print their tables (figures are not asserted: speed
lives in the scripts, never in a test). The planning one records what the objective's distance
step is really handed, through the objective's ``distance_step`` plug-in."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))


def _run(script: str, *args: str, cwd: Path) -> str:
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_planning_benchmark_prints_a_ratio_per_object_and_k(tmp_path: Path) -> None:
    out = _run("bench_mesh_distances_planning.py", "--objects", "box", "--seeds", "1", "--milestones", "60",
               "--ks", "16", "64", "--repeats", "1", cwd=tmp_path)
    row = re.search(r"^\| box \| 1 \| (\d+), ([\d.]+) \| ([\d.]+) / ([\d.]+) \| ([\d.]+) \| (\d+), ([\d.]+) \|", out, re.M)
    assert row, out
    assert int(row.group(1)) > 0 and int(row.group(6)) > 0            # rows reached the distance step
    assert 0.0 <= float(row.group(2)) <= 1.0 and float(row.group(5)) > 0
    assert list(tmp_path.iterdir()) == []                               # nothing written


def test_planning_benchmark_takes_a_users_config(tmp_path: Path) -> None:
    """``--configs``: any run config with a mesh of the user's own (here the shipped box OBJ,
    scaled, from a config outside the repository); a bad one exits 2 in one line."""
    import shutil

    shutil.copy(ROOT / "objects" / "box.obj", tmp_path / "part.obj")
    cfg = yaml.safe_load((ROOT / "configs" / "box.yaml").read_text())
    cfg["scene"]["object"].update(file="part.obj", scale=0.9)
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(cfg))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = _run("bench_mesh_distances_planning.py", "--configs", str(tmp_path / "mine.yaml"), "--seeds", "1",
               "--milestones", "60", "--ks", "16", "--repeats", "1", cwd=cwd)
    assert re.search(r"^\| mine \| 1 \| \d+, [\d.]+ \| [\d.]+ / [\d.]+ \| [\d.]+ \|$", out, re.M), out
    (tmp_path / "bad.yaml").write_text("belief: {k: 0}\n")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_mesh_distances_planning.py"),
                           "--configs", str(tmp_path / "bad.yaml")], cwd=cwd, capture_output=True, text=True)
    assert proc.returncode == 2 and "belief.k" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert list(cwd.iterdir()) == []


def test_recorded_rows_are_the_rows_the_objective_computed() -> None:
    """Replaying the recorded rows through the frames gives the values J was computed from: the
    wrapper only copies."""
    from bench_mesh_distances_planning import RecordingStep, cylinder_at
    from ompl_infograsp.geometry.distances import ParticleFrames
    from ompl_infograsp.model.scene import Cylinder

    rng = np.random.default_rng(3)
    rot = np.stack([np.eye(3)] * 5)
    tr = rng.normal(0, 0.02, (5, 3))
    inner = ParticleFrames(rot, tr, Cylinder(0.03, 0.1))
    step = RecordingStep(inner)
    pts, prad = rng.normal(0, 0.05, (8, 3)), np.full(8, 0.01)
    out = np.empty((8, 5))
    step.distances(pts, prad, 6, out)
    assert step.k == 5 and len(step.pts) == 1 and step.pts[0].shape == (6, 3)
    again = np.empty((6, 5))
    inner.distances(step.pts[0], step.prad[0], 6, again)
    assert np.array_equal(again, out[:6])
    # the cylinder at the same particle poses: translations recovered from b = R^T t
    cyl = cylinder_at(inner, Cylinder(0.03, 0.1))
    assert np.allclose(cyl.b, inner.b) and np.allclose(cyl.a, inner.a)


def test_synthetic_benchmark_prints_every_mesh(tmp_path: Path) -> None:
    out = _run("bench_mesh_distances.py", "--waypoints", "4", "--repeats", "1", "--cutoffs", "0.015", cwd=tmp_path)
    for name in ("cylinder (closed form)", "bottle", "mug", "box", "bracket"):
        assert re.search(rf"^\| {re.escape(name)} \| [^|]+ \| [\d.]+ \| [\d.]+ \| [\d.]+ \| [\d.]+ \|$", out, re.M), out
    assert list(tmp_path.iterdir()) == []
