"""coal's point-to-mesh distances shared among worker processes (geometry/surface_distances.py):
the same values as one process, bit for bit; a worker that fails or cannot start leaves its share
to the caller; the decision to share is taken from a timed first batch."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np
import pytest

from ompl_infograsp.geometry import surface_distances as sd
from ompl_infograsp.geometry.mesh_sdf import MeshSDF
from ompl_infograsp.model.shapes import load_mesh

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def mug():
    return load_mesh(str(ROOT / "objects" / "mug.obj"))


def points(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.12, 0.12, (n, 3))


def test_workers_give_the_values_of_one_process_bit_for_bit(mug) -> None:
    pts = points(sd._PROBE + 3001)                  # the probe here, 3,001 left for 3 workers
    one = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=1)
    three = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=3)
    assert np.array_equal(one, three)
    # and they are coal's distances: the centre of a face is on the surface
    on_face = sd.coal_unsigned_distances(mug.to_coal(), mug.triangles[:50].mean(axis=1))
    assert np.all(on_face < 1e-9)
    assert np.all(one >= 0.0)


@pytest.mark.parametrize("executable", ["/bin/false", "/no/such/python"])
def test_a_failed_worker_leaves_its_share_to_the_caller(mug, monkeypatch, caplog, executable) -> None:
    """A worker that exits non-zero (or an interpreter that cannot be started): a warning names
    it, and the values are still every point's, as one process computes them."""
    if executable == "/bin/false" and not Path(executable).exists():
        pytest.skip("no /bin/false")
    pts = points(sd._PROBE + 500, seed=1)
    one = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=1)
    monkeypatch.setattr(sys, "executable", executable)
    with caplog.at_level(logging.WARNING, logger="ompl_infograsp"):
        got = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=2)
    assert np.array_equal(one, got)
    failed = [r.getMessage() for r in caplog.records if "distance worker failed" in r.getMessage()]
    assert len(failed) == 2, failed
    assert ("exit 1" if executable == "/bin/false" else "not started") in failed[0]


def test_the_queries_are_shared_only_when_one_process_would_take_long(mug, monkeypatch, caplog) -> None:
    pts = points(sd._PROBE + 200, seed=2)
    monkeypatch.setattr(sd, "usable_cpus", lambda: 2)
    started = []
    real = sd._in_workers
    monkeypatch.setattr(sd, "_in_workers", lambda *a: started.append(a[-1]) or real(*a))
    with caplog.at_level(logging.INFO, logger="ompl_infograsp"):
        monkeypatch.setattr(sd, "PARALLEL_AFTER_S", 1e6)
        sd.unsigned_distances(mug.triangles, mug.to_coal(), pts)
        assert started == [] and not caplog.records
        monkeypatch.setattr(sd, "PARALLEL_AFTER_S", 0.0)
        sd.unsigned_distances(mug.triangles, mug.to_coal(), pts)
    assert started == [2]
    assert "200 distance queries" in caplog.records[0].getMessage()
    assert "shared among 2 processes" in caplog.records[0].getMessage()
    monkeypatch.setattr(sd, "usable_cpus", lambda: 1)             # one CPU: never
    started.clear()
    sd.unsigned_distances(mug.triangles, mug.to_coal(), pts)
    assert started == []


def test_a_grid_built_with_workers_is_the_grid_built_in_one_process(tmp_path, monkeypatch) -> None:
    box = load_mesh(str(ROOT / "objects" / "box.obj"), sdf_resolution=0.008)
    monkeypatch.setattr(sd, "PARALLEL_AFTER_S", 1e6)
    serial = MeshSDF.build(box.triangles, box.to_coal(), box.sdf_resolution, box.sdf_margin)
    monkeypatch.setattr(sd, "PARALLEL_AFTER_S", 0.0)
    monkeypatch.setattr(sd, "usable_cpus", lambda: 2)
    shared = MeshSDF.build(box.triangles, box.to_coal(), box.sdf_resolution, box.sdf_margin)
    assert serial.values.size > sd._PROBE
    assert np.array_equal(serial.values, shared.values) and np.array_equal(serial.lo, shared.lo)


def test_a_temporary_folder_that_cannot_take_the_points_keeps_the_queries_here(mug, monkeypatch, caplog) -> None:
    """A full or unwritable temporary folder (seen here: 287 MB free): the inputs cannot be handed
    to workers, so the queries are answered in this process, with a warning, not a traceback."""
    pts = points(sd._PROBE + 300, seed=3)
    one = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=1)

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sd.np, "save", full)
    with caplog.at_level(logging.WARNING, logger="ompl_infograsp"):
        got = sd.unsigned_distances(mug.triangles, mug.to_coal(), pts, processes=2)
    assert np.array_equal(one, got)
    assert any("not shared" in r.getMessage() and "No space left" in r.getMessage() for r in caplog.records)
