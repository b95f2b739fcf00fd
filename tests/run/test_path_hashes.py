"""The shipped scenarios plan bit-identical paths: ``path.q`` of ``configs/{no,x,y}_uncertainty.yaml``
at seeds 1-4 hashes to what main at 510ca5a (before the restructure and the fast kernels) gave."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
EXPECTED = {(c, int(s)): h for c, s, h in (line.split() for line in (ROOT / "tests" / "data" / "path_hashes.txt").read_text().splitlines() if line and not line.startswith("#"))}

pytestmark = pytest.mark.slow  # 12 plans, about a minute on 2 cores


def _plan(tmp: Path, scenario: str, seed: int) -> str:
    raw = yaml.safe_load((ROOT / "configs" / f"{scenario}.yaml").read_text())
    raw["output"] = {"figure": False, "html": False}
    cfg = tmp / f"{scenario}_{seed}.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp / f"{scenario}_{seed}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--seed", str(seed), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    q = json.loads((out / "result.json").read_text())["path"]["q"]
    return hashlib.sha256(json.dumps(q).encode()).hexdigest()


def test_shipped_scenarios_give_the_stored_paths(tmp_path):
    assert len(EXPECTED) == 12
    with ThreadPoolExecutor(2) as pool:
        got = dict(zip(EXPECTED, pool.map(lambda k: _plan(tmp_path, *k), EXPECTED)))
    diff = [k for k in EXPECTED if got[k] != EXPECTED[k]]
    assert diff == [], f"paths changed for {diff}"
