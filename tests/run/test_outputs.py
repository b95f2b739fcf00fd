"""Output folders: nothing the program did not write is ever replaced or deleted.

The rules (``ompl_infograsp/outputs.py``) unit by unit, then through ``ompl-infograsp plan``,
``trials`` and ``bench`` on real folders: a user's folder and a user's file survive ``--out``
(exit 2, one line naming the path), a config's ``name`` cannot climb out of ``out/``, an earlier
result is replaced only while it holds nothing but what it wrote.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ompl_infograsp.run.config import folder_name, load_config
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.storage.folders import MARKER, atomic_file, claim, publish, staging

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=env)


def error_lines(p: subprocess.CompletedProcess) -> list[str]:
    return [line for line in p.stderr.splitlines() if line.strip()]


def tiny_config(path: Path, **extra) -> Path:
    raw = {"planner": {"max_milestones": 40}, "output": {"figure": False, "html": False}, **extra}
    path.write_text(yaml.safe_dump(raw))
    return path


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -------------------------------------------------------------------------------- the rules
def test_new_and_empty_folders_are_free(tmp_path):
    assert claim(tmp_path / "new", "plan", "--out").existing is False
    (tmp_path / "empty").mkdir()
    assert claim(tmp_path / "empty", "plan", "--out").existing is False


@pytest.mark.parametrize("kind", ["plan", "trials", "bench"])
def test_a_users_folder_and_file_are_refused_naming_the_key(tmp_path, kind):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "thesis.tex").write_text("years of work")
    with pytest.raises(ConfigError) as e:
        claim(user, kind, "--out")
    assert e.value.key == "--out" and "did not make" in e.value.problem
    f = tmp_path / "notes.txt"
    f.write_text("keep me")
    with pytest.raises(ConfigError, match="not a folder"):
        claim(f, kind, "output.dir")
    assert (user / "thesis.tex").read_text() == "years of work" and f.read_text() == "keep me"


def test_symlinks_and_other_commands_folders_are_refused(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(ConfigError, match="symbolic link"):
        claim(tmp_path / "link", "plan", "--out")
    t = claim(tmp_path / "trials", "trials", "--out", "fp1")
    t.open()
    with pytest.raises(ConfigError, match="'ompl-infograsp trials'"):
        claim(tmp_path / "trials", "plan", "--out")
    with pytest.raises(ConfigError, match="another configuration"):
        claim(tmp_path / "trials", "trials", "--out", "fp2")
    assert claim(tmp_path / "trials", "trials", "--out", "fp1").existing


def test_publish_replaces_only_our_own_result(tmp_path):
    target = claim(tmp_path / "res", "plan", "--out")
    for text in ("first", "second"):
        with staging(target) as tmp:
            (tmp / "result.json").write_text(text)
            publish(tmp, target)
        target = claim(tmp_path / "res", "plan", "--out")
    assert (tmp_path / "res" / "result.json").read_text() == "second"
    assert json.loads((tmp_path / "res" / MARKER).read_text())["files"] == ["result.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporaries left
    (tmp_path / "res" / "my_notes.md").write_text("mine")
    with pytest.raises(ConfigError, match="my_notes.md"):
        claim(tmp_path / "res", "plan", "--out")


def test_a_failed_write_leaves_neither_the_folder_nor_a_temporary(tmp_path):
    target = claim(tmp_path / "res", "plan", "--out")
    with pytest.raises(RuntimeError):
        with staging(target) as tmp:
            (tmp / "result.json").write_text("half")
            raise RuntimeError("crash while writing")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_file(tmp_path / "keep.txt") as f:
            f.write("new")
            raise RuntimeError("crash")
    assert (tmp_path / "keep.txt").read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


@pytest.mark.parametrize("name,folder", [("../../../../tmp/x", "tmp_x"), ("/etc", "etc"), ("..", "run"),
                                         (".hidden", "hidden"), ("Fig. 1(b) x", "Fig._1_b_x"), ("a/b\\c", "a_b_c")])
def test_a_name_is_a_label_whose_folder_stays_in_out(name, folder, tmp_path):
    assert folder_name(name) == folder
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"name": name}))
    assert load_config(cfg).output.dir == f"out/{folder}"


# -------------------------------------------------------------------------------- the command
def test_plan_leaves_a_users_folder_and_file_alone(tmp_path):
    cfg = tiny_config(tmp_path / "c.yaml")
    user = tmp_path / "mine"
    user.mkdir()
    (user / "data.csv").write_text("1,2,3\n")
    before = snapshot(tmp_path)
    for out in (user, tmp_path / "c.yaml"):
        p = cli("plan", str(cfg), "--out", str(out))
        assert p.returncode == 2, p.stderr
        lines = error_lines(p)
        assert len(lines) == 1 and "--out" in lines[0] and str(out) in lines[0] and "Traceback" not in p.stderr
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "mine"]


def test_config_output_dir_obeys_the_same_rule(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "data.csv").write_text("1,2,3\n")
    cfg = tiny_config(tmp_path / "c.yaml", output={"dir": str(user), "figure": False, "html": False})
    p = cli("plan", str(cfg))
    assert p.returncode == 2 and "output.dir" in p.stderr
    assert snapshot(user) == {"data.csv": b"1,2,3\n"}


def test_a_climbing_name_writes_nothing_outside_out(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "precious.txt").write_text("do not delete")
    work = tmp_path / "work"
    work.mkdir()
    cfg = tiny_config(work / "c.yaml", name="../" * 6 + str(victim).lstrip("/"))
    p = cli("plan", str(cfg), cwd=work)
    assert p.returncode == 0, p.stderr[-2000:]
    assert snapshot(victim) == {"precious.txt": b"do not delete"}
    made = [q for q in (work / "out").iterdir()]
    assert len(made) == 1 and (made[0] / "result.json").is_file()
    assert sorted(q.name for q in tmp_path.iterdir()) == ["victim", "work"]


def test_rerun_replaces_its_own_result_but_not_a_users_file_in_it(tmp_path):
    cfg = tiny_config(tmp_path / "c.yaml")
    out = tmp_path / "res"
    assert cli("plan", str(cfg), "--out", str(out)).returncode == 0
    first = (out / "result.json").read_bytes()
    assert cli("plan", str(cfg), "--out", str(out), "--seed", "2").returncode == 0
    assert (out / "result.json").read_bytes() != first  # replaced: another seed, another result
    (out / "my_analysis.ipynb").write_text("{}")
    p = cli("plan", str(cfg), "--out", str(out))
    assert p.returncode == 2 and "my_analysis.ipynb" in p.stderr
    assert (out / "my_analysis.ipynb").read_text() == "{}"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["c.yaml", "res"]


def test_trials_and_bench_refuse_a_users_folder_before_any_work(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "x.txt").write_text("x")
    bench = tmp_path / "b.yaml"
    bench.write_text(yaml.safe_dump({"name": "b", "objectives": ["path_length"], "planners": ["PRM"],
                                     "scenarios": [{"name": "s", "config": {"planner": {"max_milestones": 20}}}]}))
    for args in (("trials", str(ROOT / "configs" / "x_uncertainty.yaml"), "--trials", "1"), ("bench", str(bench))):
        p = cli(*args, "--out", str(user))
        assert p.returncode == 2 and "--out" in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert snapshot(user) == {"x.txt": b"x"}


@pytest.mark.parametrize("where", ["under-a-file", "broken-link", "proc"])
def test_an_out_that_cannot_be_made_is_refused_before_any_work(tmp_path, where):
    """``--out`` under a file two levels up, through a dangling symbolic link, or in a place no
    one may write (/proc): exit 2 naming --out (plan: was an OSError traceback after the whole
    plan, at the write; trials: at the folder's creation)."""
    if where == "proc" and not Path("/proc/self").is_dir():
        pytest.skip("no /proc")
    cfg = tiny_config(tmp_path / "c.yaml")
    (tmp_path / "afile").write_text("mine")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    out = {"under-a-file": tmp_path / "afile" / "b" / "c", "broken-link": tmp_path / "dangling" / "x",
           "proc": Path("/proc/self/ompl-infograsp-out")}[where]
    before = snapshot(tmp_path)
    for args in (("plan", str(cfg)), ("trials", str(cfg), "--trials", "1")):
        p = cli(*args, "--out", str(out))
        lines = error_lines(p)
        assert p.returncode == 2 and len(lines) == 1 and "--out" in lines[0] and "Traceback" not in p.stderr, p.stderr
        assert p.stdout == ""
    assert snapshot(tmp_path) == before and sorted(q.name for q in tmp_path.iterdir()) == ["afile", "c.yaml", "dangling"]


def test_an_empty_out_is_named_as_the_flag(tmp_path):
    """``--out ''``: plan named output.dir (a key the user did not write); trials and bench
    took it as "." and called the working folder a non-empty folder ompl-infograsp did not make."""
    cfg = tiny_config(tmp_path / "c.yaml")
    bench = tmp_path / "b.yaml"
    bench.write_text(yaml.safe_dump({"name": "b", "objectives": ["path_length"], "planners": ["PRM"],
                                     "scenarios": [{"name": "s", "config": {"planner": {"max_milestones": 20}}}]}))
    before = snapshot(tmp_path)
    for args in (("plan", str(cfg)), ("trials", str(cfg), "--trials", "1"), ("bench", str(bench))):
        p = cli(*args, "--out", "", cwd=tmp_path)
        lines = error_lines(p)
        assert p.returncode == 2 and len(lines) == 1, p.stderr
        assert "error: --out: must be a folder path, got an empty string" in lines[0]
    assert snapshot(tmp_path) == before


def test_seed_0_plans_quietly_and_repeatably(tmp_path):
    """``seed: 0`` is valid (>= 0), but OMPL printed "Warning: Random generator seed cannot be 0.
    Using 1 instead." (two lines on stderr) on every such run; the run is unchanged."""
    cfg = tiny_config(tmp_path / "c.yaml", seed=0)
    runs = []
    for out in ("a", "b"):
        p = cli("plan", str(cfg), "--out", str(tmp_path / out))
        assert p.returncode == 0 and p.stderr == "", p.stderr
        res = json.loads((tmp_path / out / "result.json").read_text())
        runs.append((res["config"]["seed"], res["path"]))
    assert runs[0] == runs[1] and runs[0][0] == 0
