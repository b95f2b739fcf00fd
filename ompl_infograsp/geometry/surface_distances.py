"""coal's unsigned distances from many points to a triangle mesh, shared among processes when long.

A mesh's signed-distance grid (:mod:`.mesh_sdf`) asks coal for the distance from every node to
the mesh: about 1.5 million queries for the shipped mug (15 s in one process), and 25-46 us each
on a 40k-triangle scan, where a grid takes half a minute or more. coal holds Python's GIL during a
query (measured: two threads take as long as one), so the queries are shared among processes.

:func:`unsigned_distances` measures a first batch in this process. If the rest would take longer
than :data:`PARALLEL_AFTER_S` and more than one CPU is usable, it is split among fresh ``python``
processes, one per usable CPU (at most :data:`MAX_PROCESSES`): each rebuilds coal's BVH from the
triangles and answers every n-th point, so near and far nodes are shared evenly. The values are
those of one process, bit for bit (each is one exact coal query; tests/geometry/test_mesh.py).

Fresh interpreters (``subprocess``), not ``multiprocessing``: a ``spawn`` or ``forkserver`` worker
re-runs the top level of the caller's script (a user's script without a ``__main__`` guard would
plan again in every worker), and ``fork`` copies whatever threads the caller holds. The workers
run in their own session, so a terminal's Ctrl-C reaches only this process, which stops them
(:mod:`ompl_infograsp.interrupts`); a worker that fails leaves its share to this process.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import coal
import numpy as np
from numpy.typing import NDArray

__all__ = ["coal_unsigned_distances", "unsigned_distances", "usable_cpus", "bvh_of", "bvh_arrays", "PARALLEL_AFTER_S",
           "MAX_PROCESSES"]

_log = logging.getLogger(__name__)

#: A share of the queries predicted to take longer than this [s] in one process goes to workers
#: (starting one costs about half a second: the interpreter, numpy and coal).
PARALLEL_AFTER_S = 3.0
#: Worker processes at most, whatever the machine has.
MAX_PROCESSES = 32
#: Queries timed in this process first (their values are kept).
_PROBE = 4096


def coal_unsigned_distances(bvh: Any, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """coal's distance from each point (N, 3) to the mesh surface (unsigned), one call each."""
    sph = coal.Sphere(0.0)
    cd = coal.ComputeDistance(sph, bvh)
    req = coal.DistanceRequest()
    res = coal.DistanceResult()
    tf = coal.Transform3s()
    eye = coal.Transform3s()
    out = np.empty(len(points))
    for i, p in enumerate(points):
        tf.setTranslation(p)
        res.clear()
        out[i] = cd(tf, eye, req, res)
    return np.abs(out)


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:              # macOS, Windows
        return os.cpu_count() or 1


def bvh_arrays(bvh: Any) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The vertices (V, 3) and triangles (F, 3) of a coal BVH, as stored (scale applied at load)."""
    v = np.asarray(bvh.vertices(), dtype=float).reshape(-1, 3)
    f = np.array([[t[0], t[1], t[2]] for t in (bvh.tri_indices(i) for i in range(bvh.num_tris))],
                 dtype=np.int64).reshape(-1, 3)
    return v, f


def bvh_of(triangles: NDArray[np.float64]) -> Any:
    """coal's BVH of triangles (F, 3, 3), each with its own three vertices."""
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(triangles), 3 * len(triangles))
    m.addVertices(np.ascontiguousarray(triangles.reshape(-1, 3), dtype=float))
    m.addTriangles(np.arange(3 * len(triangles), dtype=np.int64).reshape(-1, 3))
    m.endModel()
    return m


def unsigned_distances(triangles: NDArray[np.float64], bvh: Any, points: NDArray[np.float64],
                       processes: int | None = None) -> NDArray[np.float64]:
    """coal's unsigned distance from each point (N, 3) to the mesh of ``triangles`` (F, 3, 3),
    whose BVH is ``bvh``: in this process, or shared among worker processes (module doc).

    ``processes``: None decides from a timed first batch and :func:`usable_cpus`; 1 keeps every
    query here; n > 1 always uses n workers for the rest (tests)."""
    pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
    n = len(pts)
    head = min(n, _PROBE)
    t0 = time.perf_counter()
    out = np.empty(n)
    out[:head] = coal_unsigned_distances(bvh, pts[:head])
    rest = n - head
    if processes is None:
        predicted = (time.perf_counter() - t0) / max(head, 1) * rest
        processes = min(usable_cpus(), MAX_PROCESSES) if predicted > PARALLEL_AFTER_S else 1
        if processes > 1:
            _log.info("%s distance queries (about %.0f s in one process) shared among %d processes",
                      f"{rest:,}", predicted, processes)
    processes = max(1, min(int(processes), rest))
    if processes == 1:
        out[head:] = coal_unsigned_distances(bvh, pts[head:])
    else:
        out[head:] = _in_workers(triangles, bvh, pts[head:], processes)
    return out


def _in_workers(triangles: NDArray[np.float64], bvh: Any, pts: NDArray[np.float64],
                processes: int) -> NDArray[np.float64]:
    """Worker ``i`` of ``processes`` answers ``pts[i::processes]``; a failed share is answered here."""
    out = np.empty(len(pts))
    try:
        tmp = tempfile.TemporaryDirectory(prefix="infograsp-sdf-")
    except OSError as exc:               # no writable temporary folder
        _log.warning("distance queries not shared (%s); computed here", exc)
        return coal_unsigned_distances(bvh, pts)
    with tmp as d:
        folder = Path(d)
        try:
            np.save(folder / "triangles.npy", np.ascontiguousarray(triangles, dtype=float))
            np.save(folder / "points.npy", pts)
        except OSError as exc:           # a full temporary folder (the points take 24 bytes each)
            _log.warning("distance queries not shared (%s); computed here", exc)
            return coal_unsigned_distances(bvh, pts)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(p if p else os.getcwd() for p in sys.path))
        code = "from ompl_infograsp.geometry.surface_distances import worker_entry; worker_entry()"
        procs: list[subprocess.Popen[bytes] | None] = []
        try:
            for i in range(processes):
                with open(folder / f"stderr{i}.txt", "wb") as err:
                    try:
                        procs.append(subprocess.Popen(
                            [sys.executable, "-c", code, d, str(i), str(processes)], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                            start_new_session=True))
                    except OSError as exc:      # no interpreter to start (an embedded Python)
                        err.write(f"{type(exc).__name__}: {exc}".encode())
                        procs.append(None)
            for proc in procs:
                if proc is not None:
                    proc.wait()
        except BaseException:           # an interrupt: stop every worker
            live = [p for p in procs if p is not None]
            for proc in live:
                with contextlib.suppress(OSError):
                    proc.kill()
            for proc in live:
                with contextlib.suppress(Exception):
                    proc.wait(timeout=5)
            raise
        for i, proc in enumerate(procs):
            share = folder / f"out{i}.npy"
            code_i = None if proc is None else proc.returncode
            values = np.load(share) if code_i == 0 and share.is_file() else None
            if values is None or values.shape != (len(range(i, len(pts), processes)),):
                why = (folder / f"stderr{i}.txt").read_text(errors="replace").strip().splitlines()
                _log.warning("a distance worker failed (%s: %s); its share is computed here",
                             "not started" if proc is None else f"exit {code_i}",
                             why[-1] if why else "no message")
                values = coal_unsigned_distances(bvh, pts[i::processes])
            out[i::processes] = values
    return out


def worker_entry() -> None:
    """A worker process (``argv``: folder, index i, count n): the distances of points i, i + n, ...
    written to ``out{i}.npy`` (renamed into place when complete)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent stops its workers
    folder, i, n = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    triangles = np.load(folder / "triangles.npy")
    points = np.load(folder / "points.npy", mmap_mode="r")
    values = coal_unsigned_distances(bvh_of(triangles), np.asarray(points[i::n]))
    tmp = folder / f"out{i}.part.npy"
    np.save(tmp, values)
    os.replace(tmp, folder / f"out{i}.npy")
