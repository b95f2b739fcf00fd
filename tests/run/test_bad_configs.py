"""A mutation corpus of bad configs: each exits 2 with one line naming the key, no traceback, and
writes nothing (``ompl-infograsp plan`` in a subprocess, as a user runs it)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: (expected key in the message, the config file's text). YAML text, so .nan/.inf/strings/bools
#: reach the validators exactly as a user's file would deliver them.
CORPUS: list[tuple[str, str]] = [
    ("belief.k", "belief: {k: .nan}"),
    ("belief.k", "belief: {k: 2.5}"),
    ("belief.k", "belief: {k: true}"),
    ("belief.k", "belief: {k: '32'}"),
    ("belief.k", "belief: {k: -3}"),
    ("belief.k", "belief: {k: 20000000}"),
    ("belief.std", "belief: {std: 0.04}"),
    ("belief.std[1]", "belief: {std: [0.04, .inf, 0]}"),
    ("belief.std[0]", "belief: {std: [true, 0, 0]}"),
    ("belief.std[2]", "belief: {std: [0.04, 0, -0.01]}"),
    ("belief.yaw_std", "belief: {yaw_std: -1}"),
    ("belief.axes_yaw", "belief: {axes_yaw: .nan}"),
    ("observation.eta", "observation: {eta: .inf}"),
    ("observation.lambda", "observation: {lambda: '100'}"),
    ("observation.d_max", "observation: {d_max: [0.01]}"),
    ("observation.noise_std", "observation: {noise_std: false}"),
    ("objective.alpha", "objective: {alpha: -.inf}"),
    ("objective.j_floor", "objective: {j_floor: 1.0}"),
    ("objective.edge_step", "objective: {edge_step: 0}"),
    ("objective.edge_step", "objective: {edge_step: 1.0e-6}\nbelief: {k: 10000}"),
    ("objective.rotation_weight", "objective: {rotation_weight: '0.1'}"),
    ("objective.name", "objective: {name: 7}"),
    ("planner.time", "planner: {time: .nan}"),
    ("planner.time", "planner: {time: true}"),
    ("planner.max_milestones", "planner: {max_milestones: 1.0e+12}"),
    ("planner.max_milestones", "planner: {max_milestones: 100000000}"),
    ("planner.collision_step", "planner: {collision_step: -0.1}"),
    ("planner.max_edge", "planner: {max_edge: '0.4'}"),
    ("planner.type", "planner: {type: [PRM]}"),
    ("planner.nope", "planner: {nope: 1}"),
    # a planner parameter is checked against its OMPL setter's type (was: a 3-line pybind message,
    # or a bool taken as a count)
    ("planner.max_nearest_neighbors", "planner: {type: geometric::PRM, max_nearest_neighbors: -1}"),
    ("planner.max_nearest_neighbors", "planner: {type: geometric::PRM, max_nearest_neighbors: true}"),
    ("planner.problem_definition", "planner: {type: geometric::PRM, problem_definition: 1}"),
    ("planner.range", "planner: {type: geometric::RRTstar, range: -0.5}"),
    ("planner.goal_bias", "planner: {type: geometric::RRT, goal_bias: 1.5}"),
    ("planner.k_nearest", "planner: {type: geometric::RRTstar, k_nearest: 1}"),
    ("planner.num_samples", "planner: {type: geometric::FMT, num_samples: 1000000000}"),
    ("grasp_quality.finger_sensors", "grasp_quality: {finger_sensors: 3}"),
    ("grasp_quality.finger_sensors", "grasp_quality: {finger_sensors: {index_tip: 1}}"),
    ("grasp_quality.finger_sensors", "grasp_quality: {finger_sensors: []}"),
    # sizes in millimetres where metres are meant (was: "robot.start: ... in collision")
    ("scene.object.radius", "scene: {object: {radius: 40}}"),
    ("scene.object.size[2]", "scene: {object: {shape: box, size: [0.07, 0.05, 180]}}"),
    ("sampler.attempts", "sampler: {attempts: 10000000000}"),
    ("sampler.scale", "sampler: {scale: .nan}"),
    ("grasp.standoff", "grasp: {standoff: true}"),
    ("grasp.standoff", "grasp: {standoff: '0.02'}"),
    ("grasp.close_steps", "grasp: {close_steps: 1000000000}"),
    ("grasp.candidates", "grasp: {candidates: 0}"),
    ("grasp.approach_yaw", "grasp: {approach_yaw: .inf}"),
    ("grasp.approach", "grasp: {approach: bottom}"),
    ("grasp.approach", "grasp: {approach: [top]}"),
    ("grasp.ik_seeds", "grasp: {ik_seeds: 2.0}"),
    ("scene.table.size", "scene: {table: {size: [1, 1]}}"),
    ("scene.table.size", "scene: {table: {size: [1, -1, 0.05]}}"),
    ("scene.object.height", "scene: {object: {height: -0.2}}"),
    ("scene.object.position[2]", "scene: {object: {position: [0.5, 0.1, .nan]}}"),
    ("scene.object.rpy", "scene: {object: {rpy: 'flat'}}"),
    ("scene.colour", "scene: {colour: red}"),
    # a mesh's origin must be a mapping (0 / false / [] were taken as "no origin"); scale > 0
    ("scene.object.origin", "scene: {object: {shape: mesh, file: MESH, origin: 0}}"),
    ("scene.object.origin", "scene: {object: {shape: mesh, file: MESH, origin: []}}"),
    ("scene.object.scale[2]", "scene: {object: {shape: mesh, file: MESH, scale: [1, 1, 0]}}"),
    ("robot.start", "robot: {start: [0, 0, 0]}"),
    ("robot.description", "robot: {description: ''}"),
    ("smoothing.iterations", "smoothing: {iterations: -1}"),
    ("smoothing.enabled", "smoothing: {enabled: 'no'}"),
    ("smoothing.collision_step", "smoothing: {collision_step: .nan}"),
    ("timing.velocity_scale", "timing: {velocity_scale: 2}"),
    ("timing.acceleration", "timing: {acceleration: [1, 2]}"),   # the UR5 has 6 arm joints
    ("timing.dt", "timing: {dt: 0}"),
    ("output.figure", "output: {figure: 'yes'}"),
    ("output.html", "output: {html: 1}"),
    ("seed", "seed: -1"),
    ("seed", "seed: 1.5"),
    ("name", "name: [a, b]"),
    ("name", "name: \"two\\nlines\""),
    ("belief", "belief: [1, 2]"),
    ("bogus", "bogus: 1"),
    ("null", "null: 1"),                       # was named None
    ("belief.true", "belief: {yes: 1}"),       # YAML 1.1 reads the key yes as true; was named True
    ("config", ""),  # empty file
    ("config", "# only a comment\n\n"),
    ("config", "[1, 2, 3]"),
    ("config", "belief: {k: [unclosed"),
    ("config", "!!python/object/apply:os.system ['echo pwned']"),
    # a key written twice: YAML keeps the last silently (the first belief was dropped)
    ("belief", "belief: {k: 3}\nplanner: {max_milestones: 20}\nbelief: {k: 4}"),
    ("belief.k", "belief: {k: 3, k: 4}"),
    ("scene.object.radius", "scene:\n  object:\n    radius: 0.04\n    radius: 0.05"),
]

#: (key, config text, flags): a section that is not a mapping, with the flag that merges into it
#: (was a TypeError traceback in apply_overrides, exit 1)
OVERRIDDEN: list[tuple[str, str, tuple[str, ...]]] = [
    ("output", "output: [a]", ()),                 # --out, given by _run
    ("planner", "planner: [1]", ("--time", "3")),
    ("planner", "planner: [1]", ("--planner", "PRM")),
    ("objective", "objective: information", ("--objective", "nominal")),
]


def _run(tmp_path: Path, cfg: Path, *flags: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg), "--out", str(tmp_path / "out"),
                           *flags], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)


def _check(p: subprocess.CompletedProcess, key: str, tmp_path: Path, files_before: set[str]) -> None:
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert len(lines) == 1, p.stderr
    assert f": error: {key}" in lines[0] or f"error: {key}:" in lines[0], lines[0]
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert {q.name for q in tmp_path.iterdir()} == files_before, "nothing may be written"


def test_the_corpus_is_large_enough():
    assert len(CORPUS) + 3 >= 40


@pytest.mark.parametrize("key,text", CORPUS, ids=[f"{i}-{k}" for i, (k, _) in enumerate(CORPUS)])
def test_bad_config_exits_2_with_one_line_naming_the_key(tmp_path, key, text):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text.replace("MESH", str(ROOT / "objects" / "box.obj")))   # a valid mesh file
    _check(_run(tmp_path, cfg), key, tmp_path, {"bad.yaml"})


@pytest.mark.parametrize("key,text,flags", OVERRIDDEN, ids=[f"{k}-{' '.join(f) or '--out'}" for k, _, f in OVERRIDDEN])
def test_a_section_that_is_not_a_mapping_is_named_whatever_flag_overrides_it(tmp_path, key, text, flags):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    p = _run(tmp_path, cfg, *flags)
    _check(p, key, tmp_path, {"bad.yaml"})
    assert "must be a mapping" in p.stderr


def test_garbage_bytes(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_bytes(bytes(range(256)) * 4)
    _check(_run(tmp_path, cfg), "config", tmp_path, {"bad.yaml"})


def test_a_directory_a_missing_file_and_a_device(tmp_path):
    (tmp_path / "adir").mkdir()
    _check(_run(tmp_path, tmp_path / "adir"), "config", tmp_path, {"adir"})
    p = _run(tmp_path, tmp_path / "missing.yaml")
    _check(p, "config", tmp_path, {"adir"})
    assert "file not found" in p.stderr
    p = _run(tmp_path, Path(os.devnull))               # it exists: not "file not found"
    _check(p, "config", tmp_path, {"adir"})
    assert "not a regular file" in p.stderr, p.stderr


def test_an_unknown_choice_is_quoted_as_given(tmp_path):
    """A choice's message showed "unknown value the string 'nosuch'" (the wording for a number
    given as text)."""
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "trials", str(ROOT / "configs" / "default.yaml"),
                        "--out", str(tmp_path / "t"), "--simulator", "nosuch"], capture_output=True, text=True,
                       cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2 and p.stderr == ("ompl-infograsp: error: --simulator: unknown value 'nosuch'; "
                                              "valid: kinematic, mujoco\n"), p.stderr
    assert list(tmp_path.iterdir()) == []


def test_empty_mapping_still_means_every_default(tmp_path):
    """``{}`` is the way to ask for all defaults (only an empty file is refused)."""
    from ompl_infograsp.run.config import load_config, parse_config

    cfg = tmp_path / "c.yaml"
    cfg.write_text("{}\n")
    assert load_config(cfg) == parse_config({})


def test_huge_k_is_refused_before_anything_is_allocated(tmp_path):
    """``belief.k: 20000000`` used to allocate gigabytes and die in numpy; now it is one line and
    the process stays small (peak resident memory of the command measured by its parent)."""
    cfg = tmp_path / "huge.yaml"
    cfg.write_text("belief: {k: 20000000}\n")
    probe = ("import resource, subprocess, sys; "
             "p = subprocess.run([sys.executable, '-m', 'ompl_infograsp', 'plan', sys.argv[1], '--out', sys.argv[2]], "
             "capture_output=True, text=True); "
             "print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.stderr.write(p.stderr)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", probe, str(cfg), str(tmp_path / "out")], capture_output=True,
                       text=True, timeout=300, cwd=tmp_path, env=env)
    code, peak_kib = map(int, p.stdout.split())
    assert code == 2 and "belief.k" in p.stderr and "Traceback" not in p.stderr
    assert peak_kib < 600 * 1024, f"peak {peak_kib / 1024:.0f} MiB"
    assert not (tmp_path / "out").exists()


def test_a_robot_without_sensors_exits_2_naming_the_description(tmp_path):
    """A hand-written description with ``sensors: []`` (the Panda's, otherwise intact): one line
    naming robot.description and its sensors, exit 2; it crashed in RigidHand with a numpy
    AxisError traceback."""
    import yaml
    panda = ROOT / "robots" / "panda"
    spec = yaml.safe_load((panda / "panda.yaml").read_text())
    spec.update(sensors=[], collision=str(panda / "panda_collision.yaml"), srdf=str(panda / "panda.srdf"))
    spec.pop("grasp", None)
    (tmp_path / "nosens.yaml").write_text(yaml.safe_dump(spec))
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"robot: {{description: {tmp_path / 'nosens.yaml'}}}\nobjective: {{name: path_length}}\n")
    p = _run(tmp_path, cfg)
    _check(p, "robot.description", tmp_path, {"bad.yaml", "nosens.yaml"})
    assert "sensors: the robot has no tactile sensor" in p.stderr


def _panda_description(tmp_path: Path) -> dict:
    import yaml
    panda = ROOT / "robots" / "panda"
    spec = yaml.safe_load((panda / "panda.yaml").read_text())
    spec.update(collision=str(panda / "panda_collision.yaml"), srdf=str(panda / "panda.srdf"))
    spec["arm"] = {**spec["arm"], "urdf": str((panda / spec["arm"]["urdf"]).resolve())
                   if not str(spec["arm"]["urdf"]).startswith("package://") else spec["arm"]["urdf"]}
    return spec


#: (what is broken, file name, its bytes, the description key that points at it, the message)
BROKEN_FILES = [
    ("urdf-bad-xml", "bad.urdf", b"<robot name='x'><link name='a'>", ("arm", "urdf"), "not a valid URDF"),
    ("urdf-empty", "empty.urdf", b"", ("arm", "urdf"), "not a valid URDF"),
    ("urdf-binary", "bin.urdf", bytes(range(256)) * 8, ("arm", "urdf"), "not a text (UTF-8) file"),
    ("srdf-bad-xml", "bad.srdf", b"<robot name='x'><disable_collisions", ("srdf",), "not a valid SRDF"),
    ("description-list", None, b"[1, 2]\n", (), "must be a mapping"),
    ("description-binary", None, bytes(range(256)) * 4, (), "not a text (UTF-8) file"),
]


@pytest.mark.parametrize("what,name,data,key,says", BROKEN_FILES, ids=[b[0] for b in BROKEN_FILES])
def test_a_malformed_robot_file_exits_2_naming_the_description(tmp_path, what, name, data, key, says):
    """A malformed URDF or SRDF behind robot.description was a pinocchio ValueError traceback
    (urdfdom's own two lines first); a description that is not a mapping, an AttributeError."""
    import yaml
    desc = tmp_path / "desc.yaml"
    if name is None:
        desc.write_bytes(data)
    else:
        spec = _panda_description(tmp_path)
        (tmp_path / name).write_bytes(data)
        if len(key) == 2:
            spec[key[0]][key[1]] = str(tmp_path / name)
        else:
            spec[key[0]] = str(tmp_path / name)
        desc.write_text(yaml.safe_dump(spec))
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"robot: {{description: {desc}}}\nobjective: {{name: path_length}}\n")
    p = _run(tmp_path, cfg)
    _check(p, "robot.description", tmp_path, {p.name for p in tmp_path.iterdir()} - {"out"})
    assert says in p.stderr


@pytest.mark.parametrize("flag", ["--arm-urdf", "--hand-urdf", "--arm-srdf"])
def test_robot_init_with_a_malformed_urdf_or_srdf_names_the_flag(tmp_path, flag):
    from ompl_infograsp.model.resources import example_robot_data_share
    ur5 = example_robot_data_share() / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    bad = tmp_path / ("bad.srdf" if flag == "--arm-srdf" else "bad.urdf")
    bad.write_text("<robot name='x'><link name='a'>")
    args = {"--arm-urdf": str(ur5), "--palm-frame": "tool0", "--sensors": "tool0:0.01", "--out": str(tmp_path / "r"),
            flag: str(bad)}
    if flag == "--hand-urdf":
        args["--mount-frame"] = "tool0"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", *(x for kv in args.items() for x in kv)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    _check(p, flag, tmp_path, {bad.name})
    assert "not a valid" in p.stderr


#: (id, a change to the Panda's description, what the message says). Each was a Python traceback
#: (TypeError, ValueError, KeyError, AttributeError) or, for the NaN / negative radii, accepted.
BAD_DESCRIPTION_VALUES = [
    ("sensors-string", lambda s, d: s.update(sensors="abc"), "sensors: expected a list"),
    ("sensor-radius-string", lambda s, d: s["sensors"][0].update(radius="big"), "sensors[0].radius: must be a number"),
    ("sensor-radius-negative", lambda s, d: s["sensors"][0].update(radius=-1), "sensors[0].radius: must be > 0"),
    ("sensor-without-frame", lambda s, d: s["sensors"][0].pop("frame"), "sensors[0]: expected {name, frame, radius}"),
    ("start-string", lambda s, d: s.update(start_arm="abc"), "start_arm needs 7 values"),
    ("start-nan", lambda s, d: s.update(start_arm=[float("nan")] * 7), "start_arm[0]: must be finite"),
    ("hand-open-string", lambda s, d: s.update(hand_open={"panda_finger_joint1": "x"}), "hand_open.panda_finger_joint1"),
    ("hand-closed-list", lambda s, d: s.update(hand_closed=[0.0, 0.0]), "hand_closed: expected {joint: value"),
    ("overlay-entry-not-a-mapping", lambda s, d: (d / "o.yaml").write_text("geometries: [5]\n") and s.update(collision=str(d / "o.yaml")),
     "each geometries entry must be a mapping"),
    ("overlay-nan-radius", lambda s, d: (d / "o.yaml").write_text("geometries: [{link: panda_link0, shape: sphere, radius: .nan}]\n")
     and s.update(collision=str(d / "o.yaml")), "radius: must be finite"),
]


@pytest.mark.parametrize("what,change,says", BAD_DESCRIPTION_VALUES, ids=[b[0] for b in BAD_DESCRIPTION_VALUES])
def test_a_bad_value_in_a_robot_description_exits_2_naming_it(tmp_path, what, change, says):
    import yaml
    spec = _panda_description(tmp_path)
    change(spec, tmp_path)
    desc = tmp_path / "desc.yaml"
    desc.write_text(yaml.safe_dump(spec))
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"robot: {{description: {desc}}}\nobjective: {{name: path_length}}\n")
    before = {p.name for p in tmp_path.iterdir()}
    p = _run(tmp_path, cfg)
    _check(p, "robot.description", tmp_path, before)
    assert says in p.stderr, p.stderr


#: (key, extra bench YAML, flags): the bench file's keys and bench's flags are named as written
#: (were sweep.workers / sweep.backend / sweep.address; workers: 1000 ran past the --workers limit)
BAD_BENCH = [
    ("workers", "workers: 0", ()),
    ("workers", "workers: 1000", ()),
    ("backend", "backend: foo", ()),
    ("address", "address: 5", ()),
    ("--workers", "", ("--workers", "0")),
    ("--workers", "", ("--workers", "-3")),
]


@pytest.mark.parametrize("key,extra,flags", BAD_BENCH, ids=[f"{k}-{e or ' '.join(f)}" for k, e, f in BAD_BENCH])
def test_a_bad_bench_setting_names_its_own_key(tmp_path, key, extra, flags):
    bench = tmp_path / "b.yaml"
    bench.write_text("name: b\nobjectives: [path_length]\nplanners: [PRM]\n"
                     f"scenarios: [{{name: s, config: {{planner: {{max_milestones: 20}}}}}}]\n{extra}\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "bench", str(bench), "--out", str(tmp_path / "o"), *flags],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    _check(p, key, tmp_path, {"b.yaml"})


def test_a_mesh_with_nan_vertices_is_one_line(tmp_path):
    """coal's BVH fit printed six "eigen: too many iterations in Jacobi transform." lines ahead
    of the error naming scene.object.file."""
    (tmp_path / "nan.obj").write_text("v nan 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("scene: {object: {shape: mesh, file: nan.obj}}\n")
    p = _run(tmp_path, cfg)
    _check(p, "scene.object.file", tmp_path, {"bad.yaml", "nan.obj"})
    assert "non-finite" in p.stderr


@pytest.mark.parametrize("text,says", [
    ("planner: {time: 1e3}", "planner.time: must be a number, got the string '1e3' (YAML reads 1e3 as text: write 1.0e3)"),
    ("planner: {max_milestones: 1e4}", "(YAML reads 1e4 as text: write 10000)"),
    ("belief: {k: '32'}", "belief.k: must be an integer, got the string '32' (a number is written without quotes)"),
])
def test_a_number_yaml_reads_as_text_says_how_to_write_it(tmp_path, text, says):
    """PyYAML (YAML 1.1) reads ``1e3`` as the string '1e3': "must be a number, got the string
    '1e3'" left the user puzzled; the message now says what to write."""
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    p = _run(tmp_path, cfg)
    _check(p, text.split(":")[0], tmp_path, {"bad.yaml"})
    assert says in p.stderr, p.stderr


@pytest.mark.parametrize("flag,value,says", [("--seed", "-1", "must be >= 0"),
                                             ("--samples", "100000000000", "the documented limit")])
def test_robot_init_seed_and_samples_are_checked_before_any_work(tmp_path, flag, value, says):
    """--seed -1 reached numpy's default_rng (a ValueError traceback after the robot was built);
    --samples had no upper limit (10^11 random configurations: a day of work)."""
    from ompl_infograsp.model.resources import example_robot_data_share
    erd = example_robot_data_share() / "example-robot-data" / "robots"
    args = ["--arm-urdf", str(erd / "ur_description" / "urdf" / "ur5_robot.urdf"),
            "--hand-urdf", str(erd / "allegro_hand_description" / "urdf" / "allegro_right_hand.urdf"),
            "--mount-frame", "tool0", "--palm-frame", "palm_link", "--sensors", r"link_(3|7|11|15)\.0_tip:0.012",
            "--hand-open", "joint_12.0=0.263", "--start=-1.0779,-2.2587,2.524,-0.2653,1.2782,0.0", "--samples", "100", "--out", str(tmp_path / "r")]
    if flag in args:
        args[args.index(flag) + 1] = value
    else:
        args += [flag, value]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", *args],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    _check(p, flag, tmp_path, set())
    assert says in p.stderr
