"""Job functions for the sweep tests (``tests/test_sweep.py``).

They live here, not in the package, because only the tests run them. A job function must be
importable by name in the job's process: the sweep passes this process's ``sys.path`` to it, and
pytest puts ``tests/`` on ``sys.path``, so ``sweep_jobs.rng_probe`` resolves there too.
"""

from __future__ import annotations

import os
from typing import Any


def rng_probe(seed: int, n: int = 3) -> dict[str, Any]:
    """A tiny real job: seed OMPL's RNG in this process, return ``n`` uniform draws and the pid.

    Used to check that a backend gives every job a fresh, reproducibly seeded OMPL RNG.
    """
    from ompl import util as ou

    ou.RNG.setSeed(int(seed))
    rng = ou.RNG()
    return {"seed": int(seed), "draws": [rng.uniform01() for _ in range(int(n))], "pid": os.getpid()}


def crash_probe(seed: int, mode: str = "ok") -> int:
    """``mode="raise"`` raises, ``"abort"`` kills the process, else returns ``seed``."""
    if mode == "raise":
        raise RuntimeError(f"job {seed} failed on purpose")
    if mode == "abort":
        os.abort()
    return int(seed)


def grandchild_probe(folder: str) -> int:
    """Like a mesh's convex parts: a temporary file, a child process run to completion
    (``subprocess.run``), the file removed in ``finally``. The grandchild writes its pid to
    ``folder/grandchild.pid`` and sleeps a minute."""
    import subprocess
    import sys
    from pathlib import Path

    tmp = Path(folder) / f"job-{os.getpid()}.tmp"
    tmp.write_text("in flight")
    try:
        code = ("import os, sys, time; open(sys.argv[1], 'w').write(str(os.getpid())); time.sleep(60)")
        subprocess.run([sys.executable, "-c", code, str(Path(folder) / "grandchild.pid")], check=True)
    finally:
        tmp.unlink(missing_ok=True)
    return 0
