"""A mesh object as convex parts for MuJoCo, which collides every mesh geom as its convex hull.

Without this, a mug's opening and handle loop are closed and an L-bracket's notch is filled, so
a finger meant to reach into them meets the hull instead. CoACD (Wei, Liu, Zhou, Tian, Ye, Zhu:
*Approximate convex decomposition for 3D meshes with collision-aware concavity and tree search*,
SIGGRAPH 2022; pip ``coacd``, in the ``sim`` extra) splits the mesh into convex hulls whose
concavity (CoACD's measure, relative to the mesh's size) is at most ``concavity``, merged down to
at most ``max_parts``. The object geom is then one MuJoCo geom per part (:mod:`.mjcf`).

It runs once per (mesh file, scale, origin, options), in a child process: CoACD's C++ call holds
the interpreter for up to a minute (the mug: 10-60 s), and a child dies with the command's
Ctrl-C where an in-process call would finish first. The parts are cached on disk beside the SDF
grids (:func:`ompl_infograsp.geometry.mesh_sdf.cache_dir`), written atomically.
"""

from __future__ import annotations

import hashlib
import logging
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ModelError
from ..geometry.mesh_sdf import cache_dir, read_cache
from ..model.shapes import Mesh
from ..storage.folders import atomic_file

__all__ = ["convex_parts", "convex_parts_of", "closed_volume"]

_log = logging.getLogger(__name__)

#: CoACD's own random seed (its tree search samples): fixed, so the parts are reproducible
COACD_SEED = 0
#: CoACD's search effort, below its defaults (150 iterations, 2000 samples), which took 97-116 s
#: on the mug (2 busy cores); these took 17-32 s there, with the mesh's inside covered and 0.2 % of
#: the outside points 5 mm or more from the mesh inside a part (benchmarks/README.md)
COACD_SEARCH = {"mcts_iterations": 60, "resolution": 1000}

Part = tuple[NDArray[np.float64], NDArray[np.int64]]


def closed_volume(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> float:
    """Volume of a closed triangle mesh (divergence theorem; the absolute value, so the faces'
    winding need only be consistent)."""
    t = np.asarray(vertices, dtype=float)[np.asarray(faces, dtype=int)]
    return float(abs(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()) / 6.0)


def _key(mesh: Mesh, max_parts: int, concavity: float) -> str:
    import coacd

    blob = repr((mesh.sha256, mesh.geometry_hash(), mesh.scale, mesh.origin_xyz, mesh.origin_rpy, int(max_parts), float(concavity),
                 COACD_SEED, sorted(COACD_SEARCH.items()), getattr(coacd, "__version__", "?"))).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def _require_coacd() -> None:
    try:
        import coacd  # noqa: F401
    except ImportError:
        raise ModelError("simulation.mesh_parts: the convex decomposition of a mesh needs the "
                         "'coacd' package (pip install 'ompl_infograsp[sim]'), or set it to 0 "
                         "(MuJoCo's convex hull)") from None


def convex_parts(mesh: Mesh, max_parts: int = 16, concavity: float = 0.08) -> list[Part]:
    """The convex parts (vertices (V, 3), faces (F, 3)) of ``mesh`` in its frame, at least one.

    ``max_parts`` >= 1 bounds their number (CoACD merges the closest); ``concavity`` in (0, 1)
    is CoACD's threshold (smaller: more, tighter parts)."""
    _require_coacd()
    return _parts(mesh.vertices, mesh.faces, Path(mesh.file).name, _key(mesh, max_parts, concavity),
                  max_parts, concavity)


def convex_parts_of(vertices: NDArray[np.float64], faces: NDArray[np.int64], label: str,
                    max_parts: int = 16, concavity: float = 0.08) -> list[Part]:
    """:func:`convex_parts` of a triangle mesh given as arrays (a robot link's collision mesh,
    ``label`` names it in the log); cached by the arrays' bytes and the options."""
    _require_coacd()
    import coacd

    v, f, blob = mesh_arrays_key(vertices, faces, int(max_parts), float(concavity), COACD_SEED,
                                 sorted(COACD_SEARCH.items()), getattr(coacd, "__version__", "?"))
    return _parts(v, f, label, blob, max_parts, concavity)


def mesh_arrays_key(vertices: NDArray[np.float64], faces: NDArray[np.int64],
                    *extra: object) -> tuple[NDArray[np.float64], NDArray[np.int64], str]:
    """A triangle mesh's arrays made contiguous (float64 vertices, int64 faces) and a key of
    their bytes, their shapes and ``extra`` (the options a cached result depends on)."""
    v = np.ascontiguousarray(vertices, dtype=float)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    key = hashlib.sha256(v.tobytes() + f.tobytes() + repr((v.shape, f.shape, *extra)).encode()).hexdigest()[:24]
    return v, f, key


def _parts(vertices: NDArray[np.float64], faces: NDArray[np.int64], label: str, key: str,
           max_parts: int, concavity: float) -> list[Part]:
    """The cached parts of key ``key``, else CoACD's (logged once, naming ``label``)."""
    path = cache_dir() / f"parts-{key}.npz"
    cached = _read_parts(path)
    if cached is not None:
        return cached
    # a miss, or a damaged file: computed again (the child replaces the file atomically)
    _log.info("decomposing %s into convex parts for MuJoCo (CoACD, up to a minute); once, then read "
              "from %s", label, path.parent)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        writable = os.access(path.parent, os.W_OK | os.X_OK)
    except OSError:
        writable = False
    if not writable:   # a read-only cache (as the SDF grids: kept in memory), was a FileNotFoundError
        with tempfile.TemporaryDirectory(prefix="ompl_infograsp-parts-") as d:
            return _compute(vertices, faces, label, Path(d) / path.name, max_parts, concavity)
    return _compute(vertices, faces, label, path, max_parts, concavity)


def _compute(vertices: NDArray[np.float64], faces: NDArray[np.int64], label: str, path: Path,
             max_parts: int, concavity: float) -> list[Part]:
    """CoACD in a child process (Ctrl-C stops it), its parts written to ``path`` and read back."""
    inp = path.with_name(f"{path.stem}.{os.getpid()}.in.npz")    # this process's (workers may race)
    with atomic_file(inp, "wb") as f:
        np.savez(f, vertices=np.asarray(vertices, dtype=float), faces=np.asarray(faces, dtype=np.int64))
    try:
        proc = subprocess.run([sys.executable, "-m", __name__, str(inp), str(path),
                               str(int(max_parts)), repr(float(concavity))],
                              capture_output=True, text=True)
    finally:
        inp.unlink(missing_ok=True)
    if proc.returncode != 0 or not path.is_file():
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise ModelError(f"simulation.mesh_parts: CoACD failed on {label}: {last}")
    parts = _read_parts(path)
    if parts is None:
        raise ModelError(f"simulation.mesh_parts: CoACD wrote no readable parts for {label} ({path})")
    return parts


def _read_parts(path: Path) -> list[Part] | None:
    """The cached parts, or ``None`` if the file is absent, damaged (``mesh_sdf.read_cache``) or
    not a list of parts."""
    z = read_cache(path)
    if z is None:
        return None
    try:
        n = int(z["n"])
        parts = [(np.asarray(z[f"v{i}"], float), np.asarray(z[f"f{i}"], np.int64)) for i in range(n)]
    except (KeyError, TypeError, ValueError):     # a field missing or of the wrong shape
        return None
    ok = n >= 1 and all(v.ndim == 2 and v.shape[1] == 3 and f.ndim == 2 and f.shape[1] == 3 for v, f in parts)
    return parts if ok else None


def _run(inp: Path, out: Path, max_parts: int, concavity: float) -> None:
    """The child process: CoACD on the mesh in ``inp``, the parts into ``out``."""
    import coacd

    coacd.set_log_level("error")
    with np.load(inp) as z:
        v, f = z["vertices"], z["faces"]
    parts = coacd.run_coacd(coacd.Mesh(v, f), threshold=concavity, max_convex_hull=max_parts,
                            seed=COACD_SEED, **COACD_SEARCH)
    arrays: dict[str, NDArray] = {"n": np.array(len(parts))}
    for i, (pv, pf) in enumerate(parts):
        arrays[f"v{i}"] = np.asarray(pv, dtype=float)
        arrays[f"f{i}"] = np.asarray(pf, dtype=np.int64)
    with atomic_file(out, "wb") as fh:
        np.savez(fh, **arrays)


if __name__ == "__main__":
    _run(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]))
