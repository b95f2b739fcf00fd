"""Every example script runs as a user would run it and prints its result (examples/).

``plan_in_python.py`` (the README's example) is run by tests/run/test_leaks.py.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(script: str, *args: str, cwd: Path) -> str:
    """Run ``script`` from an empty working folder ``cwd``; it must write nothing there (OMPL's
    Benchmark writes a ``<host>_<date>.console`` file into the working folder unless told not to)."""
    cwd.mkdir(parents=True, exist_ok=True)
    before = sorted(cwd.iterdir())
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sorted(cwd.iterdir()) == before, "the example wrote into its working folder"
    return proc.stdout


def test_panda_simple_setup_plans_with_the_objective(tmp_path: Path) -> None:
    out = _run("panda_simple_setup.py", "--time", "2", cwd=tmp_path / "cwd")
    info = re.search(r"^information: Exact solution exact=True .*cost=([\d.]+) J_mean=([\d.]+) coverage=([\d.]+)", out, re.M)
    plen = re.search(r"^path_length: Exact solution exact=True .*coverage=([\d.]+)", out, re.M)
    assert info and plen, out
    assert float(info.group(1)) > 0 and 0 < float(info.group(2)) <= 1.0
    assert 0 < float(info.group(3)) <= 1.0
    assert "panda (7 joints)" in out


def test_compare_objectives_benchmark_writes_an_ompl_database(tmp_path: Path) -> None:
    out = _run("compare_objectives_benchmark.py", "--runs", "2", "--time", "2", "--out", str(tmp_path / "out"),
               cwd=tmp_path / "cwd")
    rows = re.findall(r"^x_uncertainty_(information|path_length)\s+(\d+)\s+([\d.]+)", out, re.M)
    assert sorted(r[0] for r in rows) == ["information", "path_length"], out
    assert all(int(r[1]) == 2 for r in rows)
    assert (tmp_path / "out" / "benchmark.db").stat().st_size > 0
    assert (tmp_path / "out" / "information.log").is_file()
