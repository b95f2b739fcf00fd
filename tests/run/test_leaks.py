"""Scripts that use the Python API, and trial job processes, exit without nanobind's "leaked
instances" report: the reference cycles through C++ that caused it are gone
(``sampling.HypothesisValidStateSampler`` no longer holds its SpaceInformation), and job processes
end with ``os._exit`` once their result is written (``sweep.child_entry``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

TRIAL = """
import dataclasses
from ompl_infograsp.run.config import load_config
from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep
from ompl_infograsp.experiments.trials import run_trial, run_trial_job, trial_seed
cfg = load_config("benchmarks/trials_x_uncertainty/config.yaml")
cfg = dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, max_milestones=120),
                          trials=dataclasses.replace(cfg.trials, max_replans=1))
job = dict(cfg=cfg, index=0, seed=trial_seed(cfg.seed, 0), objectives=("information",))
rec = run_sweep(run_trial_job, [job], SweepOptions(workers=1, progress=False))[0]   # in a job process
assert rec.ok, rec.error
here = run_trial(**job)                                                            # and in this one
print("outcome", here["results"]["information"]["outcome"])
"""


def _run(args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600, cwd=ROOT, env=env)


def test_the_python_api_example_exits_quietly():
    p = _run(["examples/plan_in_python.py"])
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.startswith("exact:"), p.stdout
    assert "leaked" not in p.stderr and "nanobind" not in p.stderr, p.stderr[-2000:]


def test_trials_in_a_script_and_in_job_processes_exit_quietly():
    p = _run(["-c", TRIAL])
    assert p.returncode == 0, p.stderr[-2000:]
    assert "outcome" in p.stdout
    assert "leaked" not in p.stderr and "nanobind" not in p.stderr, p.stderr[-2000:]
