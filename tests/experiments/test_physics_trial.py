"""trials --simulator mujoco (experiments/physics_trial.py): MuJoCo executes, senses and lifts."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep
from ompl_infograsp.experiments.trials import run_trial_job, run_trials, trial_seed
from ompl_infograsp.run.config import load_config
from trial_records import strip_times

pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[2]
OBJECTIVES = ("information", "path_length")


@pytest.fixture(scope="module")
def records():
    """Two trials of the shipped x scenario, twice each, every run in a fresh process: MuJoCo is
    deterministic, so the records must repeat exactly."""
    cfg = load_config(ROOT / "configs" / "x_uncertainty.yaml")
    jobs = [dict(cfg=cfg, index=i, seed=trial_seed(cfg.seed, i), objectives=OBJECTIVES, simulator="mujoco")
            for i in (3, 28, 3, 28)]
    recs = run_sweep(run_trial_job, jobs, SweepOptions(backend="processes", workers=2, progress=False))
    assert all(r.ok for r in recs), [r.error for r in recs]
    return [r.value for r in recs]


def fresh_process_trial(**job):
    """One :func:`run_trial_job` in a fresh process: its seed is honoured (OMPL's RNG is seeded
    once per process, and under pytest-xdist a worker has run other modules' tests first)."""
    (rec,) = run_sweep(run_trial_job, [job], SweepOptions(backend="processes", workers=1, progress=False))
    assert rec.ok, rec.error
    return rec.value


def test_physics_records_are_consistent(records):
    for rec in records:
        assert rec["simulator"] == "mujoco"
        for name in OBJECTIVES:
            r = rec["results"][name]
            # one physics check per closing, and the trial's closings are the physics verdicts
            assert len(r["closing_checks"]) == r["closings"]
            assert r["success"] == (r["outcome"] == "success")
            if r["success"]:
                assert r["closing_checks"][-1]["physics"] and r["closing_checks"][-1]["object_rise"] >= 0.05
            assert len(r["observations"]) == len(r["pose_errors"])
            assert len(r["pushes"]) == r["contacts"]
            # a guarded touch stops before it pushes: under 1 cm at the stop and after the hold
            for p in r["pushes"]:
                assert 0.0 <= p["at_stop"] < 0.01 and p["after_hold"] < 0.01
            assert r["object_displacement"] < 0.01


def test_physics_trials_repeat_exactly(records):
    assert strip_times(records[0]) == strip_times(records[2])
    assert strip_times(records[1]) == strip_times(records[3])


def test_a_contact_is_observed_in_physics(records):
    """Trials 3 and 28 start with the true pose 4-5 cm from p^1: some reach touches the object,
    and every first update from a contact brings p^1 closer to the true pose."""
    firsts = [r for rec in records[:2] for r in rec["results"].values()
              if r["observations"] and r["observations"][0] in ("sensor", "link")]
    assert firsts
    for r in firsts:
        assert r["pose_errors"][0] < 0.5 * r["pose_error_initial"]


def test_bad_simulator_exits_2_and_writes_nothing(tmp_path):
    out = tmp_path / "t"
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp.cli", "trials", str(ROOT / "configs" / "default.yaml"),
                           "--trials", "1", "--out", str(out), "--simulator", "bullet"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "--simulator" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


def test_a_mujoco_folder_is_not_resumed_as_kinematic(tmp_path):
    """The simulator is part of a trials folder's fingerprint: the two never mix."""
    out = tmp_path / "t"
    cfg = str(ROOT / "configs" / "default.yaml")
    from ompl_infograsp.storage.folders import claim, fingerprint
    raw = load_config(cfg).to_dict()
    raw.pop("output")
    raw["simulator"] = "mujoco"
    claim(out, "trials", "--out", fingerprint(raw)).open()
    with pytest.raises(ConfigError, match="--out"):
        run_trials(cfg, 1, out, ("path_length",), simulator="kinematic")


def test_a_top_grasp_lifts_the_wide_box_in_physics():
    """configs/wide_box_top.yaml (grasp.approach: top), trial 0: MuJoCo executes the reach from
    above, the fingers close over the box's long sides, and the lift raises it >= 5 cm."""
    cfg = load_config(ROOT / "configs" / "wide_box_top.yaml")
    rec = fresh_process_trial(cfg=cfg, index=0, seed=trial_seed(cfg.seed, 0), objectives=("information",),
                              simulator="mujoco")
    r = rec["results"]["information"]
    assert r["success"], r["outcome"]
    assert r["closing_checks"][-1]["physics"] and r["closing_checks"][-1]["object_rise"] >= 0.05


def test_a_closing_that_knocks_the_object_over_is_not_observed():
    """configs/panda_x_uncertainty.yaml, trial 0 (the true pose 1.5 cm off p^1 along the 45-degree
    approach), with ``simulation.guarded_closing`` off: the closing fails, the cylinder is
    knocked over by the back-off after it, and the trial ends there with no pose error measured
    against the lying cylinder: before, the failed closing was observed and its pose error was measured against
    the lying cylinder's centre (15 cm), which entered the summary's mean error after the first
    update. (With the guarded closing this trial knocked the cylinder over only while the
    Panda's coupled jaws stalled against each other; since they close as one, the cylinder
    squeezes out upright: sim/execute.py's mimic coupling.)"""
    cfg = load_config(ROOT / "configs" / "panda_x_uncertainty.yaml")
    cfg = replace(cfg, planner=replace(cfg.planner, max_milestones=1000),
                  simulation=replace(cfg.simulation, guarded_closing=False))
    rec = fresh_process_trial(cfg=cfg, index=0, seed=trial_seed(cfg.seed, 0), objectives=("path_length",),
                              simulator="mujoco")
    r = rec["results"]["path_length"]
    assert r["outcome"] == "knocked_over" and r["closings"] == 1
    assert all(e < 0.05 for e in r["pose_errors"]), r["pose_errors"]     # none against the lying cylinder
