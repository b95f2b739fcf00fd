"""The shipped scenarios plan bit-identical paths: ``path.q`` of ``configs/{no,x,y}_uncertainty.yaml``
at seeds 1-4 hashes to what main gave (first at 510ca5a, before the restructure and the fast
kernels; regenerated on 2026-12-17, when the same commit, ccb972c, planned other bits with the
libraries then installed).

Bits are only defined for one set of library builds: the data file records the versions it was
made with. With those installed the hashes must match; with others the test checks what still
holds, that each plan is repeatable (the same hash from two processes), and says so.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
_DATA = (ROOT / "tests" / "data" / "path_hashes.txt").read_text().splitlines()
EXPECTED = {(c, int(s)): h for c, s, h in (line.split() for line in _DATA if line and not line.startswith("#"))}
#: the library versions the hashes were made with (the data file's ``# versions:`` line)
VERSIONS = dict(kv.split("=") for line in _DATA if line.startswith("# versions:") for kv in line.split(":", 1)[1].split())


def _installed() -> dict[str, str]:
    from importlib.metadata import version
    return {name: version(name) for name in VERSIONS}

pytestmark = pytest.mark.slow  # 12 plans, about a minute on 2 cores


def _plan(tmp: Path, scenario: str, seed: int) -> str:
    raw = yaml.safe_load((ROOT / "configs" / f"{scenario}.yaml").read_text())
    raw["output"] = {"figure": False, "html": False}
    raw["smoothing"] = {"enabled": False}     # path.q is the planner's raw path either way
    cfg = tmp / f"{scenario}_{seed}.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    tmp.mkdir(parents=True, exist_ok=True)
    out = tmp / f"{scenario}_{seed}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--seed", str(seed), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    q = json.loads((out / "result.json").read_text())["path"]["q"]
    return hashlib.sha256(json.dumps(q).encode()).hexdigest()


def test_shipped_scenarios_give_the_stored_paths(tmp_path):
    assert len(EXPECTED) == 12 and VERSIONS
    with ThreadPoolExecutor(2) as pool:
        got = dict(zip(EXPECTED, pool.map(lambda k: _plan(tmp_path, *k), EXPECTED)))
    installed = _installed()
    if installed == VERSIONS:
        diff = [k for k in EXPECTED if got[k] != EXPECTED[k]]
        assert diff == [], f"paths changed for {diff}: {got}"
        return
    again = [("no_uncertainty", 1), ("y_uncertainty", 4)]
    with ThreadPoolExecutor(2) as pool:
        repeat = dict(zip(again, pool.map(lambda k: _plan(tmp_path / "again", *k), again)))
    assert all(repeat[k] == got[k] for k in again), "a plan did not repeat"
    changed = {k: v for k, v in installed.items() if VERSIONS[k] != v}
    warnings.warn(f"stored path hashes not compared: made with {VERSIONS}, installed differ: {changed}; "
                  f"plans were repeatable")
