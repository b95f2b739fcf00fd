"""Shipped robots made by `robot init` (robots/panda, robots/ur5_allegro) and the command itself."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.run import pipeline
from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.run.config import load_config
from ompl_infograsp.grasp.ik import solve_ik
from ompl_infograsp.grasp.pregrasp import find_pregrasp
from ompl_infograsp.model.resources import CONFIGS_DIR, example_robot_data_share
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.robot_init import fit_vertices
from ompl_infograsp.seeding import generator

ROBOTS = {"panda": "panda_x_uncertainty.yaml", "ur5_allegro": "ur5_allegro_x_uncertainty.yaml"}
ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_validity_accepts_start_and_pregrasp_rejects_collisions(name: str) -> None:
    cfg = load_config(CONFIGS_DIR / ROBOTS[name])
    setup = pipeline.build_setup(cfg)
    robot, checker = setup.robot, setup.checker
    q_root = pipeline.start_configuration(cfg, setup)
    assert len(q_root) == {"panda": 7, "ur5_allegro": 6}[name]
    goal = find_pregrasp(robot, setup.scene, checker, cfg.grasp, generator(cfg.seed, pipeline.STREAM_GRASP), q_root)[0]
    assert checker.is_valid_arm(q_root) and checker.is_valid_arm(goal.q_arm)
    # the palm frame at the object's axis (hand inside the object), and 5 cm under the table top
    for dz, at_axis in ((0.0, True), (-0.15, False)):
        t = goal.target
        p = np.array(setup.scene.object_pose.translation) if at_axis else t.translation + np.array([0, 0, dz])
        q, _, _, ok = solve_ik(robot, pin.SE3(t.rotation, p), goal.q_arm, rng=np.random.default_rng(0))
        assert ok
        assert not checker.is_valid_arm(q), (name, at_axis)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_fitted_primitives_are_conservative(name: str) -> None:
    """Never free with the fitted primitives where the URDF's meshes collide (2,000 configurations)."""
    cfg = load_config(CONFIGS_DIR / ROBOTS[name])
    scene = cfg.scene.build()
    fitted, mesh = load_robot(name), load_robot(name, use_overlay=False)
    assert "urdf" in mesh.collision_sources and fitted.collision_sources == ("overlay",)
    cf, cm = CollisionChecker(fitted, scene), CollisionChecker(mesh, scene)
    rng = np.random.default_rng(7)
    lo, hi = np.maximum(fitted.arm_lower, -np.pi), np.minimum(fitted.arm_upper, np.pi)
    mesh_hits = 0
    for _ in range(2000):
        q = rng.uniform(lo, hi)
        m = not cm.is_valid_arm(q)
        mesh_hits += m
        assert not (m and cf.is_valid_arm(q)), q
    assert mesh_hits > 100  # the sample does contain collisions


@pytest.mark.parametrize("name", ["panda", "ur5_allegro", "ur5_fivefinger"])
def test_broadphase_answers_as_the_pairwise_check(name: str) -> None:
    """The checker's sweep-and-prune broad phase gives the pairwise coal answer, arm-only and full,
    on random configurations and on configurations 1 cm-ish off them (near contact boundaries)."""
    robot = load_robot(name)
    from ompl_infograsp.model.scene import default_scene
    fast, slow = CollisionChecker(robot, default_scene()), CollisionChecker(robot, default_scene(), broadphase=False)
    rng = np.random.default_rng(3)
    lo, hi = np.clip(robot.arm_lower, -np.pi, np.pi), np.clip(robot.arm_upper, -np.pi, np.pi)
    qs = rng.uniform(lo, hi, size=(1500, len(lo)))
    qs = np.vstack([qs, np.clip(qs + rng.normal(0.0, 0.02, qs.shape), lo, hi)])
    arm = [fast.is_valid_arm(q) for q in qs]
    assert arm == [slow.is_valid_arm(q) for q in qs] and 0.1 < np.mean(arm) < 0.9
    full = []
    for q in qs[:1000]:
        f = robot.full_q(q)
        f[robot.hand_idx_q] = rng.uniform(robot.lower[robot.hand_idx_q], robot.upper[robot.hand_idx_q])
        full.append((fast.is_valid(f), slow.is_valid(f)))
    assert all(a == b for a, b in full) and 0 < sum(a for a, _ in full) < len(full)


def test_fit_vertices_encloses_every_vertex() -> None:
    rng = np.random.default_rng(0)
    v = rng.normal(size=(500, 3)) * [0.1, 0.02, 0.03] + [0.3, 0.0, 0.1]
    fit = fit_vertices(v, margin=0.0)
    local = (v - fit["centre"]) @ fit["rotation"]
    if fit["shape"] == "capsule":
        h = fit["length"] / 2
        z = np.clip(local[:, 2], -h, h)
        d = np.linalg.norm(local - np.column_stack([0 * z, 0 * z, z]), axis=1)
        assert d.max() <= fit["radius"] + 1e-9
    else:
        assert np.all(np.abs(local) <= np.asarray(fit["size"]) / 2 + 1e-9)


def test_robot_init_refuses_a_foreign_folder(tmp_path: Path) -> None:
    (tmp_path / "mine.txt").write_text("user file")
    share = example_robot_data_share() / "example-robot-data" / "robots"
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", "--arm-urdf",
                           str(share / "panda_description/urdf/panda.urdf"), "--hand-joints",
                           "panda_finger_joint1,panda_finger_joint2", "--palm-frame", "panda_hand",
                           "--sensors", "panda_hand:0.01", "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "--out" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


@pytest.mark.parametrize("name,out,problem", [
    (".", "r", "must not start with '.'"),                       # wrote '..yaml', a hidden file
    ("x" * 300, "r", "at most 100 characters"),                  # was OSError 'File name too long'
    (None, ".hidden", "the --out folder's name cannot name the description"),
])
def test_robot_init_refuses_a_name_that_cannot_name_its_files(tmp_path: Path, name, out, problem) -> None:
    args = [*PANDA, f"--start={PANDA_READY}"] + ([f"--name={name}"] if name is not None else [])
    proc = robot_init(tmp_path / out, *args)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("ompl-infograsp: error: --name: ") and problem in proc.stderr, proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_robot_init_on_an_unseen_robot_plans(tmp_path: Path) -> None:
    """UR10 + Allegro (not shipped): `robot init`, then the x-uncertainty scenario plans exact."""
    share = example_robot_data_share() / "example-robot-data" / "robots"
    out = tmp_path / "ur10_allegro"
    start = "-1.0399,-1.8071,2.3061,-0.499,0.9671,3.1415"
    cmd = [sys.executable, "-m", "ompl_infograsp", "robot", "init",
           "--arm-urdf", str(share / "ur_description/urdf/ur10_robot.urdf"),
           "--hand-urdf", str(share / "allegro_hand_description/urdf/allegro_right_hand.urdf"),
           "--mount-frame", "tool0", "--mount-xyz", "0,0,0.095", "--mount-rpy", "0,0,3.141592653589793",
           "--palm-frame", "palm_center=palm_link:0.0111,0,-0.03:3.141592653589793,-1.5707963267948966,0",
           "--sensors", r"link_(3|7|11|15)\.0_tip:0.012,palm_center:0.02", "--hand-open", "joint_12.0=0.263",
           "--hand-closed", "joint_0.0=0,joint_4.0=0,joint_8.0=0", f"--start={start}", "--samples", "3000",
           "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert {"ur10_allegro.yaml", "ur10_allegro.srdf", "ur10_allegro_collision.yaml"} <= {p.name for p in out.iterdir()}
    robot = load_robot(out / "ur10_allegro.yaml")
    assert robot.nq == 22 and robot.collision_sources == ("overlay",)
    # a start for the UR10 by IK: the hand 25 cm behind and 12 cm above the pre-grasp
    cfg_text = (CONFIGS_DIR / "ur5_allegro_x_uncertainty.yaml").read_text()
    cfg_text = cfg_text.replace("description: ur5_allegro", f"description: {out / 'ur10_allegro.yaml'}")
    cfg_text = cfg_text.replace("max_milestones: 2000", "max_milestones: 800")
    cfg_path = tmp_path / "ur10.yaml"
    lines = [l for l in cfg_text.splitlines() if not l.strip().startswith("start:")]
    cfg_path.write_text("\n".join(lines) + "\n")
    cfg = load_config(cfg_path)
    setup = pipeline.build_setup(cfg)
    from ompl_infograsp.grasp.pregrasp import pregrasp_pose
    t = pregrasp_pose(setup.scene.object_pose, setup.scene.object_shape, cfg.grasp.approach_yaw, cfg.grasp.standoff)
    q_goal, _, _, ok = solve_ik(robot, t, np.array([float(v) for v in start.split(",")]), rng=np.random.default_rng(0))
    assert ok and setup.checker.is_valid_arm(q_goal)
    yaw = cfg.grasp.approach_yaw
    q_start = None
    for back, up in ((0.25, 0.12), (0.15, 0.10), (0.10, 0.08), (0.05, 0.05)):
        b = pin.SE3(t.rotation, t.translation - back * np.array([np.cos(yaw), np.sin(yaw), 0.0]) + [0, 0, up])
        q, _, _, ok2 = solve_ik(robot, b, q_goal, rng=np.random.default_rng(0), n_seeds=1)
        if ok2 and setup.checker.is_valid_arm(q):
            q_start = q
            break
    assert q_start is not None
    cfg_path.write_text(cfg_path.read_text().replace("robot:\n", f"robot:\n  start: {np.round(q_start, 5).tolist()}\n"))
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(cfg_path), "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0 and proc.stdout.startswith("exact:"), proc.stdout + proc.stderr


Z1 = ["--arm-urdf", "z1_description/urdf/z1.urdf", "--hand-joints", "jointGripper"]
Z1_START = "0.5,1.5,-1.6,1.2,0,0"          # the Z1's zero pose is folded: link02 inside link06


def robot_init(out: Path, *args: str) -> subprocess.CompletedProcess:
    share = example_robot_data_share() / "example-robot-data" / "robots"
    args = tuple(str(share / a) if a.endswith(".urdf") else a for a in args)
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", *args, "--samples", "100",
                           "--out", str(out)], capture_output=True, text=True, cwd=ROOT)


def test_robot_init_frames_on_a_link_named_as_its_fixed_joint(tmp_path: Path) -> None:
    """The Z1's gripper link ``gripperStator`` hangs from a fixed joint of the same name (two
    pinocchio frames of one name): frames, palm frame and overlay attach to the link, no traceback."""
    out = tmp_path / "z1"
    proc = robot_init(out, *Z1, "--frame", "stator_pad=gripperStator:0.125,0,-0.018",
                      "--frame", "mover_pad=gripperMover:0.075,0,0",
                      "--palm-frame", "palm_center=gripperStator:0.085,0,0.023:3.141592653589793,-1.5707963267948966,0",
                      "--sensors", ".*_pad:0.009", "--hand-open", "jointGripper=-1", "--hand-closed", "jointGripper=0",
                      "--grasp-criterion", "gripper", f"--start={Z1_START}")
    assert proc.returncode == 0, proc.stderr
    robot = load_robot(out / "z1.yaml")
    assert robot.sensor_names == ("stator_pad", "mover_pad") and "gripperStator" in robot.geometry_link
    q = robot.q_start
    link = robot.model.getFrameId("gripperStator", pin.FrameType.BODY)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    expect = robot.data.oMf[link] * pin.SE3(np.eye(3), np.array([0.125, 0.0, -0.018]))
    assert np.allclose(robot.frame_placement(q, "stator_pad").translation, expect.translation)
    # the arm-only model the objective's FK runs on (pinocchio.buildReducedModel looks frames up by name)
    from ompl_infograsp.model.hand_kinematics import RigidHand
    hand = RigidHand(robot)
    pos, _ = hand.palm_batch(q[robot.arm_idx_q][None, :])
    assert np.allclose(pos[0], robot.frame_placement(q, "palm_center").translation)


def test_robot_init_keeps_checking_arm_links_that_collide_only_at_a_folded_start(tmp_path: Path) -> None:
    """MoveIt's *Default* rule would disable the Z1's link02-link06 (colliding at its zero pose,
    rarely elsewhere) for good. robot init refuses that start, naming --start, writes nothing;
    with a free start the pair stays checked, and the zero pose is rejected by the description."""
    args = ["--palm-frame", "link06", "--sensors", "link06:0.01", "--hand-open", "jointGripper=-1"]
    proc = robot_init(tmp_path / "z1", *Z1, *args)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "--start" in proc.stderr and "link02-link06" in proc.stderr and not (tmp_path / "z1").exists()
    proc = robot_init(tmp_path / "z1", *Z1, *args, f"--start={Z1_START}")
    assert proc.returncode == 0, proc.stderr
    srdf = (tmp_path / "z1" / "z1.srdf").read_text()
    assert 'link1="link02" link2="link06"' not in srdf
    robot = load_robot(tmp_path / "z1" / "z1.yaml")
    gd = pin.GeometryData(robot.collision_model)          # self pairs only (no scene)
    collides = lambda q: pin.computeCollisions(robot.model, robot.model.createData(), robot.collision_model, gd, q, True)  # noqa: E731
    assert not collides(robot.q_start)
    assert collides(robot.full_q(np.zeros(6)))


PANDA = ["--arm-urdf", "panda_description/urdf/panda.urdf", "--hand-joints", "panda_finger_joint1,panda_finger_joint2",
         "--palm-frame", "panda_hand", "--sensors", "panda_(left|right)finger:0.01"]
PANDA_READY = "0,-0.785,0,-2.356,0,1.571,0.785"


def test_robot_init_disables_a_start_pair_that_only_the_fitted_primitives_make_collide(tmp_path: Path) -> None:
    """The Panda's ready pose without its SRDF: the boxes fitted around link3 and link5 overlap
    there, their meshes do not and never collide on the samples (MoveIt's SRDF says *Never*), so
    the pair is *Never* and the description accepts the ready pose. Its zero pose, where the hand
    mesh is inside link5's, is refused saying that the meshes collide too."""
    proc = robot_init(tmp_path / "p", *PANDA, f"--start={PANDA_READY}")
    assert proc.returncode == 0, proc.stderr
    srdf = (tmp_path / "p" / "p.srdf").read_text()
    assert 'link1="panda_link3" link2="panda_link5" reason="Never"' in srdf
    robot = load_robot(tmp_path / "p" / "p.yaml")
    gd = pin.GeometryData(robot.collision_model)
    assert not pin.computeCollisions(robot.model, robot.model.createData(), robot.collision_model, gd,
                                     robot.q_start, True)
    # the overlap is real for the fitted boxes: with every self pair checked, the ready pose collides
    from ompl_infograsp.model.robot_init import _link_pairs
    fitted = load_robot(tmp_path / "p" / "p.yaml").collision_model
    full = pin.GeometryModel(fitted)
    full.addAllCollisionPairs()
    gd = pin.GeometryData(full)
    pin.computeCollisions(robot.model, robot.model.createData(), full, gd, robot.q_start, False)
    ks = _link_pairs(robot.model, full)[("panda_link3", "panda_link5")]
    assert any(gd.collisionResults[k].isCollision() for k in ks)
    proc = robot_init(tmp_path / "p0", *PANDA)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "panda_hand-panda_link5: their meshes collide there too" in proc.stderr


def test_robot_init_drop_links_leaves_their_geometry_out(tmp_path: Path) -> None:
    """``--drop-links REGEX``: the matching links' collision geometry is not in the overlay nor
    in the planning model (a safety volume around a hand); the others are fitted as before. A bad
    regex, one matching no link with geometry, or --no-fit exits 2 naming the flag, writing nothing."""
    import yaml

    proc = robot_init(tmp_path / "p", *PANDA, f"--start={PANDA_READY}", "--drop-links", "panda_link[67]")
    assert proc.returncode == 0, proc.stderr
    links = [e["link"] for e in yaml.safe_load((tmp_path / "p" / "p_collision.yaml").read_text())["geometries"]]
    assert "panda_link6" not in links and "panda_link7" not in links and "panda_link5" in links and "panda_hand" in links
    robot = load_robot(tmp_path / "p" / "p.yaml")
    assert not {"panda_link6", "panda_link7"} & set(robot.geometry_link) and "panda_link5" in robot.geometry_link
    for extra, says in ((["--drop-links", "panda_link["], "bad regex"), (["--drop-links", "no_such_link"], "no link"),
                        (["--drop-links", "panda_link6", "--no-fit"], "fitted primitives")):
        out = tmp_path / f"bad{len(says)}"
        proc = robot_init(out, *PANDA, f"--start={PANDA_READY}", *extra)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--drop-links" in proc.stderr, proc.stderr
        assert says in proc.stderr and not out.exists()


def _three_link_chain(spheres: dict[str, tuple[float, float]]):
    """Links a - m - b on revolute z joints 5 cm apart, a sphere (radius, z offset) on a and b:
    a and b are 0.1 |cos(q_m / 2)| apart in the plane."""
    import coal

    model, geoms, parent = pin.Model(), pin.GeometryModel(), 0
    for i, link in enumerate(("a", "m", "b")):
        j = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.05 if i else 0.0, 0, 0])), f"j_{link}")
        f = model.addBodyFrame(link, j, pin.SE3.Identity(), model.addJointFrame(j, -1))
        if link in spheres:
            r, z = spheres[link]
            geoms.addGeometryObject(pin.GeometryObject(f"{link}_0", j, f, pin.SE3(np.eye(3), np.array([0, 0, z])), coal.Sphere(r)))
        parent = j
    geoms.addAllCollisionPairs()
    return model, geoms


@pytest.mark.parametrize("mesh_spheres, reason, note", [
    ({"a": (0.01, 0.0), "b": (0.01, 0.05)}, "Never", None),                 # the "meshes" never meet
    ({"a": (0.01, 0.0), "b": (0.01, 0.0)}, None, "their meshes do not (but collide in 8.5%"),
    ({"a": (0.016, 0.0), "b": (0.016, 0.0)}, None, "their meshes collide there too"),
])
def test_disabled_pairs_looks_at_the_meshes_of_a_start_pair(mesh_spheres, reason, note) -> None:
    """At q_m = 2.53 a and b are 3 cm apart: their 2 cm "fitted" spheres overlap (and do in 26%
    of uniform q_m), the smaller "mesh" spheres decide: never meeting -> *Never*; meeting on
    some samples or at the start -> the start stays in collision, with the note saying which."""
    from ompl_infograsp.model.robot_init import disabled_pairs

    model, fits = _three_link_chain({"a": (0.02, 0.0), "b": (0.02, 0.0)})
    _, meshes = _three_link_chain(mesh_spheres)
    q0, lo, hi = np.array([0.0, 2.53, 0.0]), -np.pi * np.ones(3), np.pi * np.ones(3)
    at_start: list = []
    out = disabled_pairs(model, fits, q0, lo, hi, 200, np.random.default_rng(0), frozenset("amb"), at_start, meshes=meshes)
    without: list = []
    assert disabled_pairs(model, fits, q0, lo, hi, 200, np.random.default_rng(0), frozenset("amb"), without) == []
    assert without == [("a", "b", "")]
    if reason:
        assert out == [("a", "b", reason)] and at_start == []
    else:
        assert out == [] and len(at_start) == 1 and note in at_start[0][2]


Z1_TOP = """
name: z1_top
robot: {{description: {desc}, start: [0.5, 1.5, -1.6, 1.2, 0.0, 0.0]}}
scene:
  table: {{size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}}
  object: {{shape: cylinder, radius: 0.03, height: 0.1, position: [0.35, 0.0, 0.05]}}
grasp: {{approach: top, standoff: 0.05, grasp_standoff: 0.007, candidates: 2}}
"""


def test_mesh_links_keep_a_grippers_concave_jaw(tmp_path: Path) -> None:
    """The Z1's jaw links are L-shaped: their enclosing boxes fill the gap between the jaws, so no
    top grasp of a 6 cm cylinder is free. ``--mesh-links`` keeps those two meshes (coal BVH; the
    rest fitted) and the pre-grasp is found, the closed grasp holding by the gripper criterion."""
    common = ["--frame", "stator_pad=gripperStator:0.125,0,-0.018", "--frame", "mover_pad=gripperMover:0.075,0,0",
              "--palm-frame", "palm_center=gripperStator:0.085,0,0.023:3.141592653589793,-1.5707963267948966,0",
              "--sensors", ".*_pad:0.009", "--hand-open", "jointGripper=-1", "--hand-closed", "jointGripper=0",
              "--grasp-criterion", "gripper", f"--start={Z1_START}"]
    verdicts = {}
    for name, extra in (("boxes", []), ("meshes", ["--mesh-links", "gripper(Stator|Mover)"])):
        proc = robot_init(tmp_path / name, *Z1, *common, *extra)
        assert proc.returncode == 0, proc.stderr
        cfg_path = tmp_path / f"{name}.yaml"
        cfg_path.write_text(Z1_TOP.format(desc=tmp_path / name / f"{name}.yaml"))
        cfg = load_config(cfg_path)
        setup = pipeline.build_setup(cfg)
        robot = setup.robot
        kinds = {robot.geometry_link[i]: type(g.geometry).__name__ for i, g in enumerate(robot.collision_model.geometryObjects)}
        try:
            cands = find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, generator(1, pipeline.STREAM_GRASP),
                                  np.array(cfg.robot.start), cfg.grasp_quality)
            verdicts[name] = (kinds, cands[0].grasp_ok)
        except ConfigError as exc:
            verdicts[name] = (kinds, str(exc))
    boxes, meshes = verdicts["boxes"], verdicts["meshes"]
    assert "BVH" in meshes[0]["gripperStator"] and "BVH" in meshes[0]["gripperMover"]
    assert "BVH" not in boxes[0]["gripperStator"] and "BVH" not in meshes[0]["link02"]
    assert isinstance(boxes[1], str) and "collid" in boxes[1]                # no free pre-grasp with boxes
    assert meshes[1] is True


def test_mesh_links_must_match_a_meshed_link(tmp_path: Path) -> None:
    proc = robot_init(tmp_path / "z1", *Z1, "--palm-frame", "link06", "--sensors", "link06:0.01",
                      f"--start={Z1_START}", "--mesh-links", "nosuch")
    assert proc.returncode == 2 and "--mesh-links: " in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert not (tmp_path / "z1").exists()


BAD_INIT = [
    ("--frame", ["--frame", "link02=gripperStator:0,0,0", "--palm-frame", "gripperStator", "--sensors", "link02:0.01"]),
    ("--frame", ["--frame", "pad=nosuch:0,0,0", "--palm-frame", "gripperStator", "--sensors", "pad:0.01"]),
    ("--palm-frame", ["--palm-frame", "p=nosuch:0,0,0", "--sensors", "link02:0.01"]),
    ("--palm-frame", ["--palm-frame", "nosuch", "--sensors", "link02:0.01"]),
    ("--hand-open", ["--palm-frame", "link06", "--sensors", "link06:0.01", "--hand-open", "nosuch=1"]),
    ("--hand-open", ["--palm-frame", "link06", "--sensors", "link06:0.01", "--hand-open", "jointGripper=0.5"]),
    ("--hand-closed", ["--palm-frame", "link06", "--sensors", "link06:0.01", "--hand-closed", "jointGripper=5"]),
    ("--arm-joints", ["--palm-frame", "link06", "--sensors", "link06:0.01", "--arm-joints", "joint1,nosuch"]),
    ("--start", ["--palm-frame", "link06", "--sensors", "link06:0.01", "--start", "9,0,0,0,0,0"]),
]


@pytest.mark.parametrize("flag,args", BAD_INIT, ids=[f"{f}-{i}" for i, (f, _) in enumerate(BAD_INIT)])
def test_robot_init_bad_input_names_its_flag(tmp_path: Path, flag: str, args: list[str]) -> None:
    out = tmp_path / "z1"
    proc = robot_init(out, *Z1, *args)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and f"error: {flag}: " in lines[0], proc.stderr
    assert "/tmp" not in lines[0] and not out.exists()


def test_robot_init_unknown_hand_joint_of_one_urdf(tmp_path: Path) -> None:
    proc = robot_init(tmp_path / "z1", "--arm-urdf", "z1_description/urdf/z1.urdf", "--hand-joints", "nosuch",
                      "--palm-frame", "link06", "--sensors", "link06:0.01")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--hand-joints: unknown joint 'nosuch'" in proc.stderr


def test_continuous_joints_are_one_angle_each_and_a_robot_without_fingers_is_refused(tmp_path: Path) -> None:
    """The Kinova Jaco (j2s6s200): joints 1, 4, 6 are URDF 'continuous' (pinocchio: cos, sin), its
    fingers fixed joints. The model has one angle per joint (within +-2 pi); robot init refuses
    the robot in one line naming --hand-joints (nothing could close on the object)."""
    from ompl_infograsp.model.robot import RobotModel
    share = example_robot_data_share() / "example-robot-data" / "robots"
    spec = tmp_path / "jaco.yaml"
    spec.write_text(f"arm: {{urdf: {share / 'kinova_description/robots/kinova.urdf'}}}\n"
                    "palm_frame: j2s6s200_end_effector\nstart_arm: [0, 3.14, 3.14, 0, 0, 0]\nsensors: []\n")
    robot = RobotModel(spec)
    assert robot.nq == 6 and len(robot.arm_idx_q) == 6
    assert np.allclose(robot.arm_upper[[0, 3, 5]], 2 * np.pi)
    proc = robot_init(tmp_path / "jaco", "--arm-urdf", "kinova_description/robots/kinova.urdf",
                      "--palm-frame", "j2s6s200_end_effector", "--sensors", "j2s6s200_link_finger_tip_.*:0.01")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "--hand-joints: " in lines[0] and "finger" in lines[0], proc.stderr
    assert not (tmp_path / "jaco").exists()


def test_hand_joint_named_as_its_link(tmp_path: Path) -> None:
    """The SO-100's joint ``gripper`` moves its link ``gripper``: the arm-only FK model (hand joints
    locked by pinocchio.buildReducedModel, which refused the name twice) gives the palm pose."""
    from ompl_infograsp.model.hand_kinematics import RigidHand
    out = tmp_path / "so100"
    proc = robot_init(out, "--arm-urdf", "so_arm_description/urdf/so100.urdf", "--hand-joints", "gripper",
                      "--frame", "jaw_pad=jaw:0,0,0", "--frame", "fixed_pad=gripper:0,0,0",
                      "--palm-frame", "palm_center=gripper:0,0,0.05", "--sensors", ".*_pad:0.008",
                      "--start=0,1.5,-1.5,0,0")              # its zero pose rests the upper arm on the base
    assert proc.returncode == 0, proc.stderr
    robot = load_robot(out / "so100.yaml")
    q = robot.q_start
    pos, _ = RigidHand(robot).palm_batch(q[robot.arm_idx_q][None, :])
    assert np.allclose(pos[0], robot.frame_placement(q, "palm_center").translation)


def test_robot_init_warns_of_links_without_collision_geometry(tmp_path: Path) -> None:
    """The SO-100's URDF gives its two jaws (links ``gripper`` and ``jaw``) visual meshes only:
    the description is written, with a warning naming them (nothing there collides, in planning
    or in MuJoCo, but the sensor spheres); the Z1, whose links all collide, gets none."""
    so = robot_init(tmp_path / "so100", "--arm-urdf", "so_arm_description/urdf/so100.urdf", "--hand-joints", "gripper",
                    "--frame", "jaw_pad=jaw:-0.0043,-0.0606,0", "--palm-frame", "palm_center=gripper:0,-0.05,0",
                    "--sensors", "jaw_pad:0.008", "--start=0,1.5,-1.5,0,0")
    assert so.returncode == 0, so.stderr
    assert "warning: links with a visual but no collision geometry in the URDF: gripper, jaw;" in so.stderr
    z1 = robot_init(tmp_path / "z1", *Z1, "--palm-frame", "link06", "--sensors", "link06:0.01", f"--start={Z1_START}")
    assert z1.returncode == 0 and "visual but no collision" not in z1.stderr, z1.stderr


BAXTER_RIGHT = ["--arm-urdf", "baxter_description/urdf/baxter.urdf",
                "--arm-joints", "right_s0,right_s1,right_e0,right_e1,right_w0,right_w1,right_w2",
                "--hand-joints", "r_gripper_l_finger_joint,r_gripper_r_finger_joint",
                "--palm-frame", "palm_center=right_gripper_base_link:0,0,0.088:0,0,-1.5707963",
                # flush with the fingertip cylinder (y 4.75-20.75 mm), which stands 5.75 mm proud of
                # the finger box's face (y = 10.5 mm) towards the object
                "--frame", "left_pad=r_gripper_l_finger:0,0.01075,0.095",
                "--frame", "right_pad=r_gripper_r_finger:0,-0.01075,0.095",
                "--sensors", "left_pad:0.006,right_pad:0.006,palm_center:0.015",
                "--hand-open", "r_gripper_l_finger_joint=0.020833,r_gripper_r_finger_joint=-0.020833",
                "--hand-closed", "r_gripper_l_finger_joint=0,r_gripper_r_finger_joint=0",
                "--grasp-criterion", "gripper"]


def test_wrist_links_without_collision_are_not_called_fingers(tmp_path: Path) -> None:
    """The Baxter's right wrist carries a camera, a range finder and an accelerometer link with a
    visual and no collision geometry, fixed to the link the gripper hangs from. They are not
    fingers: robot init warns of nothing (it said 'the fingers pass through the object')."""
    proc = robot_init(tmp_path / "baxter", *BAXTER_RIGHT)
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in proc.stderr, proc.stderr
    robot = load_robot(tmp_path / "baxter" / "baxter.yaml")
    assert len(robot.arm_idx_q) == 7 and robot.nq == 19


def test_joints_neither_planned_nor_in_the_hand_are_held_when_sampling_pairs(tmp_path: Path) -> None:
    """The Baxter's right arm planned, its head and left arm held at 0: two links that no planned
    or hand joint moves never move relative to each other, so no such pair is left checked (the
    samples moved the held left arm, leaving its pairs checked, and the Tiago Pro's left arm
    resting on the torso at 0 made robot init ask for a --start, which cannot move it)."""
    proc = robot_init(tmp_path / "baxter", *BAXTER_RIGHT)
    assert proc.returncode == 0, proc.stderr
    robot = load_robot(tmp_path / "baxter" / "baxter.yaml")
    m, gm = robot.model, robot.collision_model
    moving = {int(m.getJointId(n)) for n in robot.arm_joint_names + robot.hand_joint_names}
    held = lambda g: not (set(int(j) for j in m.supports[int(gm.geometryObjects[g].parentJoint)]) & moving)  # noqa: E731
    both_held = [(gm.geometryObjects[cp.first].name, gm.geometryObjects[cp.second].name)
                 for cp in gm.collisionPairs if held(cp.first) and held(cp.second)]
    assert both_held == []
    assert any(held(k) for k in range(gm.ngeoms))          # the left arm, head and torso are there
    right = [cp for cp in gm.collisionPairs if not held(cp.first) and not held(cp.second)]
    assert len(right) > 0                                   # the right arm is still checked against itself


def test_robot_init_hold_writes_held_and_names_the_flag(tmp_path: Path) -> None:
    """``--hold joint=value``: the description's ``held``; a planned joint there exits 2 with one
    line naming --hold."""
    ok = robot_init(tmp_path / "baxter", *BAXTER_RIGHT, "--hold", "left_s1=-1.0")
    assert ok.returncode == 0, ok.stderr
    spec = yaml.safe_load((tmp_path / "baxter" / "baxter.yaml").read_text())
    assert spec["held"] == {"left_s1": -1.0}
    bad = robot_init(tmp_path / "bad", *BAXTER_RIGHT, "--hold", "right_s1=-1.0")
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 2 and len(lines) == 1 and lines[0].startswith("ompl-infograsp: error: --hold: "), bad.stderr
    assert "a planned arm joint" in lines[0] and not (tmp_path / "bad").exists()


PR2_RIGHT = ["--arm-urdf", "pr2_description/urdf/pr2.urdf",
             "--arm-joints", "r_shoulder_pan_joint,r_shoulder_lift_joint,r_upper_arm_roll_joint,r_elbow_flex_joint,"
                             "r_forearm_roll_joint,r_wrist_flex_joint,r_wrist_roll_joint",
             "--hand-joints", "r_gripper_l_finger_joint,r_gripper_r_finger_joint,r_gripper_l_finger_tip_joint,"
                              "r_gripper_r_finger_tip_joint",
             "--palm-frame", "palm_center=r_gripper_palm_link:0.117,0,0:1.5707963,0,1.5707963",
             "--frame", "left_pad=r_gripper_l_finger_tip_link:0.005,-0.0098,0",
             "--frame", "right_pad=r_gripper_r_finger_tip_link:0.005,0.0098,0",
             "--sensors", "left_pad:0.006,right_pad:0.006,palm_center:0.01",
             "--hand-open", "r_gripper_l_finger_joint=0.548,r_gripper_r_finger_joint=0.548,"
                            "r_gripper_l_finger_tip_joint=0.548,r_gripper_r_finger_tip_joint=0.548",
             "--hand-closed", "r_gripper_l_finger_joint=0,r_gripper_r_finger_joint=0,"
                              "r_gripper_l_finger_tip_joint=0,r_gripper_r_finger_tip_joint=0",
             "--grasp-criterion", "gripper"]


def test_robot_init_warns_of_pads_buried_in_their_fitted_box(tmp_path: Path) -> None:
    """The PR2's fingertip boxes (fitted to the mesh's principal axes, tilted 0.6 rad) hold the
    pad spheres 4.5 mm inside their nearest face and 19.6 mm inside along the pads' closing
    motion (the mesh's face is 7 mm from the pad's centre that way): the box meets the object first and the pads
    never touched (grasp criterion failed). robot init warns, naming the sensors, the links and
    the --mesh-links that keeps those meshes; with it there is no such warning. The Baxter's
    pads, flush with its URDF fingertip cylinders, are not reported (at the finger box's face,
    5.75 mm behind the cylinder's, they were not either, as long as only the nearest face counted)."""
    fitted = robot_init(tmp_path / "pr2", *PR2_RIGHT)
    assert fitted.returncode == 0, fitted.stderr
    line = next(l for l in fitted.stderr.splitlines() if "sensors inside their link's collision primitive" in l)
    depth = float(line.split("left_pad ")[1].split(" mm inside r_gripper_l_finger_tip_link")[0])
    assert 15.0 < depth < 25.0, line
    assert "--mesh-links 'r_gripper_l_finger_tip_link|r_gripper_r_finger_tip_link'" in line
    meshed = robot_init(tmp_path / "pr2m", *PR2_RIGHT, "--mesh-links", "r_gripper_._finger_tip_link")
    assert meshed.returncode == 0 and "sensors inside" not in meshed.stderr, meshed.stderr
    baxter = robot_init(tmp_path / "baxter", *BAXTER_RIGHT)
    assert baxter.returncode == 0 and "sensors inside" not in baxter.stderr, baxter.stderr
    # a 2 mm pad at the middle of the Baxter's finger, a URDF box (4.75 mm deep): reported, with no
    # --mesh-links to offer
    deep = [a.replace("r_gripper_l_finger:0,0.01075,0.095", "r_gripper_l_finger:0,0.01725,0.095")
            .replace("left_pad:0.006", "left_pad:0.002") for a in BAXTER_RIGHT]
    boxed = robot_init(tmp_path / "baxter_deep", *deep)
    line = next(l for l in boxed.stderr.splitlines() if "sensors inside" in l)
    assert "left_pad" in line and "r_gripper_l_finger" in line and "--mesh-links" not in line and "move the sensor" in line


def test_a_joint_listed_twice_exits_2_naming_the_flag(tmp_path: Path) -> None:
    """``--hand-joints a,a,b`` (easy to get from a grep that also matches the URDF's
    transmissions) was written into the description as is; now one line naming --hand-joints,
    exit 2, nothing written. The same for --arm-joints."""
    base = [a for a in BAXTER_RIGHT]
    k = base.index("--hand-joints")
    base[k + 1] = "r_gripper_l_finger_joint,r_gripper_l_finger_joint,r_gripper_r_finger_joint"
    proc = robot_init(tmp_path / "dup", *base)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("ompl-infograsp: error: --hand-joints: ") and "r_gripper_l_finger_joint listed more than once" in lines[0]
    assert not (tmp_path / "dup").exists()
    base = [a for a in BAXTER_RIGHT]
    k = base.index("--arm-joints")
    base[k + 1] = "right_s0,right_s0,right_s1,right_e0,right_e1,right_w0,right_w1,right_w2"
    proc = robot_init(tmp_path / "dup2", *base)
    assert proc.returncode == 2 and "--arm-joints: " in proc.stderr and "right_s0 listed more than once" in proc.stderr, proc.stderr
