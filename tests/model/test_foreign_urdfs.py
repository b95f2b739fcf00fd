"""`robot init` on robot descriptions laid out as outside example-robot-data (pybullet_data's
robots, a ROS workspace): mesh paths relative to the URDF or ``package://`` of a package that lies
beside it. The URDFs are small ones written here (pybullet is not a dependency)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ompl_infograsp.model.robot import load_robot

ROOT = Path(__file__).resolve().parents[2]


def box_obj(path: Path, size: tuple[float, float, float], centre=(0.0, 0.0, 0.0), *more) -> None:
    """A closed box mesh (OBJ) of ``size`` [file units] centred at ``centre``; ``more``: further
    (size, centre) boxes, separate closed parts of the same file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    for k, (sz, ce) in enumerate([(size, centre), *more]):
        h, c = np.asarray(sz) / 2, np.asarray(ce)
        v = [c + h * np.array([sx, sy, sz_]) for sx in (-1, 1) for sy in (-1, 1) for sz_ in (-1, 1)]
        faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
        lines += [f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in v]
        for a, b, cc, d in faces:
            lines += [f"f {a + 8 * k} {b + 8 * k} {cc + 8 * k}", f"f {a + 8 * k} {cc + 8 * k} {d + 8 * k}"]
    path.write_text("\n".join(lines) + "\n")


#: two prismatic jaws (links ``{l}``, ``{r}``, joints ``{l}_joint``, ``{r}_joint``) on link ``{parent}``
JAWS = """  <joint name="{l}_joint" type="prismatic"><parent link="{parent}"/><child link="{l}"/>
    <origin xyz="0 0.02 0.05"/><axis xyz="0 1 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/></joint>
  <link name="{l}"><collision><origin xyz="0 0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></collision></link>
  <joint name="{r}_joint" type="prismatic"><parent link="{parent}"/><child link="{r}"/>
    <origin xyz="0 -0.02 0.05"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/></joint>
  <link name="{r}"><collision><origin xyz="0 -0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></collision></link>
"""

ARM = """<?xml version="1.0"?>
<robot name="little">
  <link name="base"><collision><geometry><mesh filename="{base_mesh}"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="1" velocity="1"/></joint>
  <link name="upper"><collision><origin xyz="0 0 0.15"/>
    <geometry><mesh filename="{upper_mesh}" scale="0.5 0.5 0.5"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="wrist"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="wrist"><collision><geometry><box size="0.04 0.08 0.04"/></geometry></collision></link>
""" + JAWS.format(parent="wrist", l="left_jaw", r="right_jaw") + """</robot>
"""

INIT = ["--hand-joints", "left_jaw_joint,right_jaw_joint", "--palm-frame", "palm=wrist:0,0,0.06",
        "--frame", "left_pad=left_jaw:0,0,0.05", "--frame", "right_pad=right_jaw:0,0,0.05",
        "--sensors", ".*_pad:0.005", "--hand-open", "left_jaw_joint=0.03,right_jaw_joint=0.03",
        "--hand-closed", "left_jaw_joint=0,right_jaw_joint=0", "--grasp-criterion", "gripper",
        "--start=0,0.5", "--samples", "100"]


def robot_init(urdf: Path, out: Path, cwd: Path, *extra: str, base: list[str] = INIT) -> subprocess.CompletedProcess:
    """The command (flags ``base`` + ``extra``) run in ``cwd`` (this checkout's package on the path)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", "--arm-urdf", str(urdf),
                           *base, *extra, "--out", str(out)], capture_output=True, text=True, cwd=cwd, env=env)


def test_relative_and_beside_the_urdf_package_mesh_paths(tmp_path: Path) -> None:
    """pybullet's iiwa names its meshes ``meshes/link_0.stl`` (relative to the URDF), its xArm
    ``package://xarm_description/...`` with ``xarm_description/`` beside the URDF, its Panda
    ``package://meshes/...``: robot init refused all three ('Mesh meshes/link_0.stl could not be
    found', pinocchio being given the URDF's text, not its folder). Now they resolve, from any
    working folder, and the fitted boxes have the meshes' sizes, ``scale`` applied."""
    robot_dir = tmp_path / "pb" / "little"
    box_obj(robot_dir / "meshes" / "base.obj", (0.2, 0.2, 0.1), (0.0, 0.0, 0.05))
    box_obj(robot_dir / "little_description" / "meshes" / "upper.obj", (0.12, 0.12, 0.6))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for i, upper in enumerate(("package://little_description/meshes/upper.obj",
                               "little_description/meshes/upper.obj")):
        urdf = robot_dir / f"little{i}.urdf"
        urdf.write_text(ARM.format(base_mesh="meshes/base.obj", upper_mesh=upper))
        out = tmp_path / f"init{i}"
        proc = robot_init(urdf, out, elsewhere)
        assert proc.returncode == 0, proc.stderr
        entries = yaml.safe_load((out / f"init{i}_collision.yaml").read_text())["geometries"]
        by_link = {e["link"]: e for e in entries}
        assert by_link["base"]["shape"] == "box"
        assert np.allclose(sorted(by_link["base"]["size"]), sorted([0.201, 0.201, 0.101]), atol=1e-4)
        assert np.allclose(by_link["base"]["xyz"], [0.0, 0.0, 0.05], atol=1e-6)
        # the upper link's 0.12 x 0.12 x 0.6 box at scale 0.5, 0.15 m up its link
        up = by_link["upper"]
        size = sorted(up["size"]) if up["shape"] == "box" else None
        assert size is not None and np.allclose(size, [0.061, 0.061, 0.301], atol=1e-4), up
        assert np.allclose(up["xyz"], [0.0, 0.0, 0.15], atol=1e-6)
        robot = load_robot(out / f"init{i}.yaml", use_overlay=False)      # the meshes themselves
        assert robot.collision_model.ngeoms == 5


def test_a_collision_mesh_found_nowhere_is_one_line_naming_the_flag(tmp_path: Path) -> None:
    robot_dir = tmp_path / "little"
    box_obj(robot_dir / "meshes" / "base.obj", (0.2, 0.2, 0.1))
    for missing, says in (("meshes/nosuch.obj", "looked at"), ("package://nosuch_pkg/meshes/a.obj", "'nosuch_pkg'")):
        urdf = robot_dir / "little.urdf"
        urdf.write_text(ARM.format(base_mesh="meshes/base.obj", upper_mesh=missing))
        proc = robot_init(urdf, tmp_path / "out", tmp_path)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert "error: --arm-urdf: " in lines[0] and missing in lines[0] and says in lines[0], lines[0]
        assert not (tmp_path / "out").exists()


def test_gripper_criterion_without_two_pads_is_refused_by_robot_init(tmp_path: Path) -> None:
    """``--grasp-criterion gripper`` with jaw sensors not named ``*_pad`` (pybullet's kuka
    gripper: ``left_finger_tip``) wrote a description every ``plan`` then refused ('grasp.jaws:
    need exactly two jaw-pad sensors'). robot init now says so itself: one line naming the flag,
    exit 2, nothing written; with the pads named ``*_pad`` it writes the description."""
    robot_dir = tmp_path / "little"
    box_obj(robot_dir / "meshes" / "base.obj", (0.2, 0.2, 0.1))
    box_obj(robot_dir / "meshes" / "upper.obj", (0.12, 0.12, 0.6))
    urdf = robot_dir / "little.urdf"
    urdf.write_text(ARM.format(base_mesh="meshes/base.obj", upper_mesh="meshes/upper.obj"))
    renamed = [a.replace("_pad", "_tip") for a in INIT]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", "--arm-urdf", str(urdf),
                           *renamed, "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          cwd=tmp_path, env=env)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "error: --grasp-criterion: " in lines[0] and "_pad" in lines[0] and "left_tip" in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
    assert robot_init(urdf, tmp_path / "ok", tmp_path).returncode == 0


def test_a_pad_the_fitted_box_stands_proud_of_towards_the_object_is_reported(tmp_path: Path) -> None:
    """pybullet's xArm fingers: the fitted box encloses a hook at the fingertip and so stands
    11.7 mm proud of the pad on the side facing the object, but the pad's centre is 9.5 mm from
    the box's nearest (back) face, 1.5 mm deeper than its radius: no warning, and every plan's
    jaws stopped on the box 12 mm short of the object (criterion failed). Here a jaw slab 8 mm
    thick with a 12 mm hook: the pad (4 mm, flush with both faces of the slab) is 0.5 mm inside
    the box's back face and 12.5 mm inside it along its closing motion. robot init warns of
    it, offering --mesh-links, and with that flag does not."""
    urdf, pad = _hooked_jaw(tmp_path, 0.004)
    proc = robot_init(urdf, tmp_path / "fitted", tmp_path, base=pad)
    assert proc.returncode == 0, proc.stderr
    line = next((l for l in proc.stderr.splitlines() if "sensors inside their link's collision primitive" in l), "")
    assert "left_pad" in line and "--mesh-links 'left_jaw'" in line and "right_pad" not in line, proc.stderr
    depth = float(line.split("left_pad ")[1].split(" mm inside left_jaw")[0])
    assert 11.0 < depth < 14.0, line
    meshed = robot_init(urdf, tmp_path / "meshed", tmp_path, "--mesh-links", "left_jaw", base=pad)
    assert meshed.returncode == 0 and "sensors inside" not in meshed.stderr, meshed.stderr


def _hooked_jaw(tmp_path: Path, pad_radius: float) -> tuple[Path, list[str]]:
    """The little arm with its left jaw a mesh: a slab y in [0, 8] mm (its face towards the object
    at y = 0: the left jaw closes along -y) and a hook y in [-12, 0] mm at the tip; the left pad
    at the slab's middle (y = 4 mm) with ``pad_radius``. Returns the URDF and the init flags."""
    robot_dir = tmp_path / "little"
    box_obj(robot_dir / "meshes" / "base.obj", (0.2, 0.2, 0.1))
    box_obj(robot_dir / "meshes" / "upper.obj", (0.12, 0.12, 0.6))
    box_obj(robot_dir / "meshes" / "jaw.obj", (0.02, 0.008, 0.06), (0.0, 0.004, 0.03),
            ((0.02, 0.012, 0.005), (0.0, -0.006, 0.0575)))
    text = ARM.format(base_mesh="meshes/base.obj", upper_mesh="meshes/upper.obj")
    left = '<link name="left_jaw"><collision><origin xyz="0 0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></collision></link>'
    assert left in text
    text = text.replace(left, '<link name="left_jaw"><collision><geometry><mesh filename="meshes/jaw.obj"/></geometry></collision></link>')
    urdf = robot_dir / "hooked.urdf"
    urdf.write_text(text)
    pad = [{"left_pad=left_jaw:0,0,0.05": "left_pad=left_jaw:0,0.004,0.03", ".*_pad:0.005": f".*_pad:{pad_radius}"}.get(a, a)
           for a in INIT]
    return urdf, pad


def test_a_pad_buried_in_a_kept_jaw_mesh_is_reported(tmp_path: Path) -> None:
    """The same slab kept as a mesh (--mesh-links) with a 1 mm pad at its middle: the mesh reaches
    4 mm beyond the pad's centre along its closing motion, 3 mm beyond its sphere (the march's step
    is 0.25 mm), so the mesh meets the object first. Only fitted primitives were checked; now the
    kept meshes are too (winding number, concave parts included)."""
    urdf, pad = _hooked_jaw(tmp_path, 0.001)
    proc = robot_init(urdf, tmp_path / "meshed", tmp_path, "--mesh-links", "left_jaw", base=pad)
    assert proc.returncode == 0, proc.stderr
    line = next((l for l in proc.stderr.splitlines() if "sensors inside their link's collision mesh" in l), "")
    assert "left_pad" in line and "right_pad" not in line and "--frame" in line, proc.stderr
    depth = float(line.split("left_pad ")[1].split(" mm inside left_jaw")[0])
    assert depth == pytest.approx(3.0, abs=0.3), line


FLOATING_ROOT = '<link name="world"/>\n  <joint name="float" type="{kind}"><parent link="world"/><child link="{child}"/></joint>\n  '


def _little_arm(robot_dir: Path, with_jaws: bool = True, root_joint: str | None = None) -> Path:
    box_obj(robot_dir / "meshes" / "base.obj", (0.2, 0.2, 0.1))
    box_obj(robot_dir / "meshes" / "upper.obj", (0.12, 0.12, 0.6))
    text = ARM.format(base_mesh="meshes/base.obj", upper_mesh="meshes/upper.obj")
    if not with_jaws:
        text = text[:text.index('  <joint name="left_jaw_joint"')] + "</robot>\n"
    if root_joint:
        text = text.replace('<link name="base">', FLOATING_ROOT.format(kind=root_joint, child="base") + '<link name="base">', 1)
    urdf = robot_dir / ("little.urdf" if with_jaws else "little_arm.urdf")
    urdf.write_text(text)
    return urdf


HAND = """<?xml version="1.0"?>
<robot name="jaws">
  {root}<link name="{base}"><collision><geometry><box size="0.04 0.08 0.04"/></geometry></collision></link>
""" + JAWS.format(parent="{base}", l="hl", r="hr") + """</robot>
"""

MOUNTED = ["--mount-frame", "wrist", "--palm-frame", "palm=hand_base:0,0,0.06",
           "--frame", "left_pad=hl:0,0,0.05", "--frame", "right_pad=hr:0,0,0.05", "--sensors", ".*_pad:0.005",
           "--hand-open", "hl_joint=0.03,hr_joint=0.03", "--hand-closed", "hl_joint=0,hr_joint=0",
           "--start=0,0.5", "--samples", "100"]


def _refused(proc: subprocess.CompletedProcess, flag: str, *says: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert f"error: {flag}: " in lines[0] and all(s in lines[0] for s in says), lines[0]
    assert "Traceback" not in proc.stderr


def test_a_floating_or_planar_joint_is_refused_in_one_line(tmp_path: Path) -> None:
    """A URDF with a free-flying root (``floating``: a standalone hand's, a mobile base's) or a
    ``planar`` joint: the arm's was taken as one planned "joint" of 7 coordinates; the hand's
    ended in pinocchio's 'conflicting frame names' traceback. Now exit 2 naming the joint."""
    for kind, dof in (("floating", 6), ("planar", 3)):
        urdf = _little_arm(tmp_path / kind, root_joint=kind)
        proc = robot_init(urdf, tmp_path / kind / "out", tmp_path)
        _refused(proc, "--arm-urdf", "joint 'float'", f"is {kind} ({dof} DOF)")
        assert not (tmp_path / kind / "out").exists()
    arm = _little_arm(tmp_path / "mounted", with_jaws=False)
    hand = tmp_path / "mounted" / "jaws.urdf"
    hand.write_text(HAND.format(root=FLOATING_ROOT.format(kind="floating", child="hand_base"), base="hand_base"))
    proc = robot_init(arm, tmp_path / "mounted" / "out", tmp_path, "--hand-urdf", str(hand), base=MOUNTED)
    _refused(proc, "--hand-urdf", "jaws.urdf: joint 'float' is floating (6 DOF)")
    assert not (tmp_path / "mounted" / "out").exists()
    hand.write_text(HAND.format(root="", base="hand_base"))            # the same hand fixed: it plans
    proc = robot_init(arm, tmp_path / "mounted" / "ok", tmp_path, "--hand-urdf", str(hand), base=MOUNTED)
    assert proc.returncode == 0, proc.stderr
    robot = load_robot(str(tmp_path / "mounted" / "ok" / "ok.yaml"))
    assert robot.arm_joint_names == ("j1", "j2") and robot.hand_joint_names == ("hl_joint", "hr_joint")


def test_a_hand_whose_names_the_arm_also_has_is_refused_in_one_line(tmp_path: Path) -> None:
    """A hand URDF whose root link is named as an arm link (``wrist``; two URDFs that both call
    their root ``base_link`` are common): pinocchio's appendModel raised 'The two models have
    conflicting frame names' as a traceback. Now exit 2 naming them."""
    arm = _little_arm(tmp_path, with_jaws=False)
    hand = tmp_path / "jaws.urdf"
    hand.write_text(HAND.format(root="", base="wrist"))
    flags = [a.replace("hand_base", "wrist") for a in MOUNTED]
    proc = robot_init(arm, tmp_path / "out", tmp_path, "--hand-urdf", str(hand), base=flags)
    _refused(proc, "--hand-urdf", "jaws.urdf names links, joints or frames that little_arm.urdf also has (wrist)")
    assert not (tmp_path / "out").exists()
