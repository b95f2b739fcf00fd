"""Ctrl-C and SIGTERM stop the commands promptly and leave nothing half-written; torn logs resume.

Each test runs the real command in a subprocess and signals it the way a terminal or a job
scheduler would.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
TRIAL_CONFIG = ROOT / "benchmarks" / "trials_x_uncertainty" / "config.yaml"


def start(*args: str, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "ompl_infograsp", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def long_plan_config(tmp_path: Path, planner: str) -> Path:
    cfg = tmp_path / "long.yaml"
    cfg.write_text(yaml.safe_dump({"planner": {"type": planner, "time": 30.0, "max_milestones": None},
                                   "output": {"figure": False, "html": False}}))
    return cfg


@pytest.mark.parametrize("planner,sig,code", [("geometric::PRMstar", signal.SIGINT, 130),
                                              ("geometric::PRMstar", signal.SIGTERM, 143),
                                              ("geometric::RRTstar", signal.SIGINT, 130)])
def test_a_signal_stops_a_30s_plan_within_3s_leaving_no_folder(tmp_path, planner, sig, code):
    cfg = long_plan_config(tmp_path, planner)
    proc = start("plan", str(cfg), "--out", str(tmp_path / "res"), cwd=tmp_path)
    time.sleep(6.0)  # imports, robot, goal IK: planning is under way by now
    assert proc.poll() is None, proc.communicate()
    t0 = time.monotonic()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    elapsed = time.monotonic() - t0
    assert proc.returncode == code, err[-2000:]
    assert elapsed < 3.0, f"took {elapsed:.1f} s to stop"
    assert "Traceback" not in err and "interrupted" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"], "no output folder, no temporaries"


def test_sigint_ignored_by_the_parent_shell_still_stops_the_command(tmp_path):
    """A shell starts background jobs with SIGINT ignored; the command still obeys ``kill -INT``."""
    cfg = long_plan_config(tmp_path, "geometric::PRMstar")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--out", str(tmp_path / "r")],
                            cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=30)
    assert proc.returncode == 130


SIGNAL_WHILE_IMPORTING = r"""
import importlib.abc, os, signal, sys

MODULE, SIG = sys.argv[1], getattr(signal, sys.argv[2])

class SignalOnImport(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == MODULE:
            os.kill(os.getpid(), SIG)
        return None

sys.meta_path.insert(0, SignalOnImport())
sys.argv = ["ompl-infograsp", "plan", sys.argv[3], "--out", sys.argv[4]]
from ompl_infograsp.console import entry
entry()
"""


@pytest.mark.parametrize("module,sig,code", [("ompl_infograsp.cli", "SIGINT", 130),
                                             ("ompl_infograsp.run.config", "SIGTERM", 143)])
def test_a_signal_while_the_command_line_imports_stops_it_in_one_line(tmp_path, module, sig, code):
    """The console script installs the handlers before importing the command line: a Ctrl-C while
    :mod:`ompl_infograsp.cli` (or, later, the config loader) is being imported printed a
    KeyboardInterrupt traceback and exited 1; a background job's (SIGINT ignored) was lost and the
    run wrote its outputs and exited 0."""
    cfg = long_plan_config(tmp_path, "geometric::PRMstar")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", SIGNAL_WHILE_IMPORTING, module, sig, str(cfg), str(tmp_path / "r")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert proc.returncode == code, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "interrupted" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]


def test_the_console_script_is_the_signal_safe_entry() -> None:
    import re

    script = re.search(r'^ompl-infograsp = "(.*)"$', (ROOT / "pyproject.toml").read_text(), re.M)
    assert script and script.group(1) == "ompl_infograsp.console:entry"
    assert "from .console import entry" in (ROOT / "ompl_infograsp" / "__main__.py").read_text()


def _trial_config(tmp_path: Path) -> Path:
    raw = yaml.safe_load(TRIAL_CONFIG.read_text())
    raw["planner"]["max_milestones"] = 150
    cfg = tmp_path / "trials.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    return cfg


def _records(jsonl: Path) -> list[dict]:
    text = jsonl.read_text()
    assert text == "" or text.endswith("\n"), "the log must end on a whole line"
    return [json.loads(line) for line in text.splitlines()]


def test_interrupted_trials_keep_a_valid_log_and_resume_without_loss_or_duplicates(tmp_path):
    cfg = _trial_config(tmp_path)
    out = tmp_path / "t"
    args = ("trials", str(cfg), "--trials", "3", "--out", str(out), "--objectives", "information,path_length",
            "--replans", "1")
    proc = start(*args, cwd=tmp_path)
    jsonl = out / "trials.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (jsonl.is_file() and jsonl.read_text().count("\n") >= 1):
        time.sleep(0.2)
    assert jsonl.is_file(), proc.communicate()
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - t0 < 5.0, err[-2000:]
    assert "Traceback" not in err
    first = _records(jsonl)
    assert 1 <= len(first) < 3
    p = start(*args, cwd=tmp_path)
    stdout, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-2000:]
    recs = _records(jsonl)
    assert sorted(r["trial"] for r in recs) == [0, 1, 2], "every trial once"
    assert recs[: len(first)] == first, "the finished trials were kept as they were"
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["requested"], summary["completed"], summary["failed"]) == (3, 3, 0)
    assert "3 requested, 3 completed" in stdout


def test_a_torn_log_line_is_cut_reported_and_the_trial_run_again(tmp_path):
    cfg = _trial_config(tmp_path)
    out = tmp_path / "t"
    args = ("trials", str(cfg), "--trials", "1", "--out", str(out), "--objectives", "path_length", "--replans", "0")
    p = start(*args, cwd=tmp_path)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-2000:]
    jsonl = out / "trials.jsonl"
    whole = jsonl.read_text()
    jsonl.write_text(whole + whole[: len(whole) // 2])  # a second record, killed mid-write
    args = ("trials", str(cfg), "--trials", "2", "--out", str(out), "--objectives", "path_length", "--replans", "0")
    p = start(*args, cwd=tmp_path)
    stdout, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-2000:]
    assert "torn last line" in stdout
    recs = _records(jsonl)  # every line readable
    assert sorted(r["trial"] for r in recs) == [0, 1]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["requested"] == summary["completed"] == summary["trials"] == 2


def test_a_damaged_line_inside_the_log_is_refused_not_dropped(tmp_path):
    cfg = _trial_config(tmp_path)
    out = tmp_path / "t"
    out.mkdir()
    (out / "trials.jsonl").write_text('{"trial": 0, "results": {}}\nnot json\n{"trial": 1, "results": {}}\n')
    before = (out / "trials.jsonl").read_bytes()
    p = start("trials", str(cfg), "--trials", "2", "--out", str(out), cwd=tmp_path)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "line 2" in err and "Traceback" not in err
    assert (out / "trials.jsonl").read_bytes() == before


def test_an_interrupted_bench_resumes_with_the_runs_it_had(tmp_path):
    bench = tmp_path / "b.yaml"
    bench.write_text(yaml.safe_dump({
        "name": "b", "objectives": ["path_length", "information"], "planners": ["PRM"], "runs": 2,
        "scenarios": [{"name": "s", "config": {"planner": {"max_milestones": 60}}}]}))
    out = tmp_path / "bench"
    proc = start("bench", str(bench), "--out", str(out), cwd=tmp_path)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (runs.is_file() and runs.read_text().count("\n") >= 1):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, err[-2000:]
    first = _records(runs)
    assert 1 <= len(first) < 4
    p = start("bench", str(bench), "--out", str(out), cwd=tmp_path)
    stdout, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-2000:]
    keys = [tuple(r["key"]) for r in _records(runs)]
    assert sorted(keys) == sorted({(s, "PRM", o, r) for s in ["s"] for o in ["path_length", "information"] for r in (0, 1)})
    assert _records(runs)[: len(first)] == first
    jobs = json.loads((out / "jobs.json").read_text())
    assert len(jobs) == 4 and all(j["ok"] for j in jobs)
    assert (out / "benchmark.db").stat().st_size > 0


# ------------------------------------------------------------------ damaged cache files
def _box_mesh(tmp_path: Path, monkeypatch):
    from ompl_infograsp.model.shapes import object_shape

    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path / "cache"))
    return object_shape({"shape": "mesh", "file": str(ROOT / "objects" / "box.obj"), "sdf_resolution": 0.01})


def _damage(path: Path, how: str, whole: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes({"empty": b"", "truncated": whole[: len(whole) // 3], "garbage": b"\x93NUMPY" + bytes(range(256)) * 8}[how])


@pytest.mark.parametrize("how", ["empty", "truncated", "garbage"])
def test_a_damaged_sdf_cache_file_is_rebuilt_not_a_traceback(tmp_path, monkeypatch, how):
    """A cache file cut short (killed copy, full disk) raised EOFError / BadZipFile from
    np.load on every later run; it is a cache miss: rebuilt and replaced."""
    import numpy as np

    from ompl_infograsp.geometry.mesh_sdf import MeshSDF, cache_dir

    mesh = _box_mesh(tmp_path, monkeypatch)
    good = MeshSDF.for_mesh(mesh)
    path = cache_dir() / "sdf" / f"{mesh.cache_key()}.npz"
    _damage(path, how, path.read_bytes())
    again = MeshSDF.for_mesh(mesh)
    assert np.array_equal(again.values, good.values) and np.array_equal(again.lo, good.lo)
    with np.load(path) as f:                       # replaced by a whole grid
        assert np.array_equal(f["values"], good.values)


@pytest.mark.parametrize("how", ["empty", "truncated"])
def test_a_damaged_convex_parts_cache_file_is_recomputed(tmp_path, monkeypatch, how):
    pytest.importorskip("coacd")
    import numpy as np

    from ompl_infograsp.sim import convex_parts as cp

    mesh = _box_mesh(tmp_path, monkeypatch)
    good = cp.convex_parts(mesh, max_parts=4)
    path = next((tmp_path / "cache").glob("parts-*.npz"))
    _damage(path, how, path.read_bytes())
    again = cp.convex_parts(mesh, max_parts=4)
    assert len(again) == len(good) and all(np.array_equal(a[0], b[0]) for a, b in zip(again, good))


def _live_processes_mentioning(text: str) -> list[str]:
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if text in cmd:
                found.append(cmd)
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc for the workers")
def test_ctrl_c_during_a_shared_grid_build_stops_its_workers_and_writes_nothing(tmp_path):
    """A first grid of a fine mesh is shared among worker processes (geometry/surface_distances):
    Ctrl-C then stops the command in one line with 130, no worker lives on, no temporary, no
    cache file and no output folder is left."""
    from ompl_infograsp.geometry.surface_distances import usable_cpus

    if usable_cpus() < 2:
        pytest.skip("one CPU: the grid is built in the command's own process")
    cfg = yaml.safe_load((ROOT / "configs" / "mug.yaml").read_text())
    cfg["scene"]["object"].update(file=str(ROOT / "objects" / "mug.obj"), sdf_resolution=0.0015)
    cfg["output"] = {"figure": False, "html": False}
    (tmp_path / "mug.yaml").write_text(yaml.safe_dump(cfg))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMPL_INFOGRASP_CACHE": str(tmp_path / "cache"),
           "TMPDIR": str(tmp)}
    proc = subprocess.Popen([sys.executable, "-m", "ompl_infograsp", "plan", "mug.yaml", "--out", "res"],
                            cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:                       # until the queries are shared
        lines.append(line)
        if "shared among" in line:
            break
    assert "shared among" in lines[-1], "".join(lines)
    time.sleep(1.0)
    assert _live_processes_mentioning(str(tmp)), "the workers run"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    proc.wait(timeout=30)
    assert proc.returncode == 130, rest
    assert time.monotonic() - t0 < 5.0
    assert rest.splitlines() == ["ompl-infograsp: interrupted (SIGINT); nothing half-written was left"], rest
    assert _live_processes_mentioning(str(tmp)) == []
    assert list(tmp.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mug.yaml", "tmp"], "no cache file, no output"


@pytest.mark.parametrize("backend", ["processes", "sequential"])
def test_an_interrupted_sweep_stops_its_jobs_children_and_their_temporaries(tmp_path, backend):
    """``kill -INT`` of the parent alone: the job process was SIGKILLed at once, which orphaned
    its own child (a mesh's CoACD run kept a core busy for up to a minute) and left the job's
    temporary file (the CoACD input in the cache). Now the job unwinds first (SIGTERM)."""
    driver = ("import sys; sys.path.insert(0, sys.argv[3]); from ompl_infograsp import interrupts; interrupts.install(); "
              "from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep; from sweep_jobs import grandchild_probe; "
              "run_sweep(grandchild_probe, [dict(folder=sys.argv[1])], SweepOptions(backend=sys.argv[2], workers=1, "
              "isolate=True, progress=False, seed_key=None))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", driver, str(tmp_path), backend, str(ROOT / "tests" / "helpers")],
                            env=env, stderr=subprocess.PIPE, text=True)
    pid_file = tmp_path / "grandchild.pid"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (pid_file.is_file() and pid_file.read_text()) and proc.poll() is None:
        time.sleep(0.1)
    assert pid_file.is_file() and proc.poll() is None, proc.communicate(timeout=30)
    grandchild = int(pid_file.read_text())
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 3.0
    time.sleep(0.5)
    alive = os.path.exists(f"/proc/{grandchild}") and "Z" not in Path(f"/proc/{grandchild}/stat").read_text().split()[2]
    if alive:
        os.kill(grandchild, signal.SIGKILL)
    assert not alive, "the job's own child outlived the interrupted sweep"
    assert not list(tmp_path.glob("job-*.tmp")), "the job's temporary file was left"


def test_trials_interrupted_before_the_first_trial_leave_no_folder(tmp_path):
    """The folder (marker only) was left, and the same --out with an edited config was then
    refused as "trials of another configuration"."""
    cfg = _trial_config(tmp_path)
    out = tmp_path / "t"
    proc = start("trials", str(cfg), "--trials", "2", "--out", str(out), "--objectives", "path_length", cwd=tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / ".ompl-infograsp.json").is_file():
        time.sleep(0.05)
    assert (out / ".ompl-infograsp.json").is_file(), proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trials.yaml"]


def test_an_unused_resumable_folder_is_discarded_but_never_what_is_in_it(tmp_path):
    from ompl_infograsp.storage.folders import claim

    t = claim(tmp_path / "new", "trials", "--out", "fp")
    t.open()
    (tmp_path / "new" / "trials.jsonl").write_text("")
    t.discard_if_unused(("trials.jsonl",))
    assert not (tmp_path / "new").exists()
    t = claim(tmp_path / "new", "trials", "--out", "fp")
    t.open()
    (tmp_path / "new" / "trials.jsonl").write_text('{"trial": 0}\n')      # a finished trial: kept
    t.discard_if_unused(("trials.jsonl",))
    assert (tmp_path / "new" / "trials.jsonl").read_text() == '{"trial": 0}\n'
    resumed = claim(tmp_path / "new", "trials", "--out", "fp")            # an earlier run's folder
    (tmp_path / "new" / "trials.jsonl").write_text("")
    resumed.discard_if_unused(("trials.jsonl",))
    assert (tmp_path / "new").is_dir(), "a folder this run did not make stays"


SWALLOWED = r"""
import gc, os, signal, sys
from pathlib import Path
from ompl_infograsp import interrupts
from ompl_infograsp.storage.folders import claim, publish, staging

interrupts.install()

class Collected:
    def __del__(self):                  # as a weakref callback during GC: Python swallows what this raises
        os.kill(os.getpid(), signal.SIGINT)
        sum(range(1000))                # the handler runs here, inside __del__

target = claim(Path(sys.argv[1]) / "res", "plan", "--out")
try:
    with staging(target) as tmp:
        (tmp / "result.json").write_text("{}")
        Collected()
        gc.collect()
        print("went on after the signal", flush=True)
        publish(tmp, target)
    print("published")
except KeyboardInterrupt as exc:
    print("interrupted", type(exc).__name__, exc)
"""


def test_a_signal_swallowed_in_a_destructor_still_stops_before_publishing(tmp_path):
    """Ctrl-C during the result writing of ``plan`` sometimes landed in a weakref callback of a
    garbage collection: Python printed "Exception ignored in ... Interrupted: SIGINT", the run went
    on, published its folder and exited 0. The pending signal is now raised again before publish."""
    script = tmp_path / "swallow.py"
    script.write_text(SWALLOWED)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, timeout=120, env=env)
    assert "went on after the signal" in p.stdout          # the swallowed case was reproduced
    assert "interrupted Interrupted SIGINT" in p.stdout and "published" not in p.stdout, p.stdout + p.stderr
    assert "Exception ignored" not in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert sorted(q.name for q in tmp_path.iterdir()) == ["swallow.py"], "no result folder, no staging folder"


def test_convex_parts_with_a_cache_folder_that_cannot_be_made(tmp_path, monkeypatch):
    """The SDF grids are kept in memory when the cache cannot be written; the convex parts
    raised FileNotFoundError from mkdir (each MuJoCo trial of a mesh failed). Now they are
    computed in a temporary folder, removed afterwards."""
    pytest.importorskip("coacd")
    if not Path("/proc/self").is_dir():
        pytest.skip("no /proc")
    from ompl_infograsp.model.shapes import object_shape
    from ompl_infograsp.sim import convex_parts as cp

    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", "/proc/self/ompl-infograsp-cache")
    mesh = object_shape({"shape": "mesh", "file": str(ROOT / "objects" / "box.obj"), "sdf_resolution": 0.01})
    parts = cp.convex_parts(mesh, max_parts=4)
    assert len(parts) >= 1 and all(v.shape[1] == 3 for v, _ in parts)
