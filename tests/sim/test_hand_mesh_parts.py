"""A concave hand mesh in MuJoCo (sim/mjcf.py): MuJoCo collides a mesh geom as its convex hull, so
a jaw kept as a mesh for its notch (``robot init --mesh-links``, the Unitree Z1's L-shaped jaws)
had the notch filled in again, and every simulated reach stopped on it before the pre-grasp the
planner (coal, the real mesh) found free. Such a mesh is now split into convex parts (CoACD), one
geom each; its self-collision pairs and the executor's robot / finger geoms cover every part."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("coacd")

from ompl_infograsp.model.robot import RobotModel  # noqa: E402
from ompl_infograsp.model.scene import Box, Scene  # noqa: E402
from ompl_infograsp.sim.execute import MujocoExecutor  # noqa: E402
from ompl_infograsp.sim.mjcf import HULL_GAP, build_mjcf, hull_gap  # noqa: E402
from ompl_infograsp.sim.options import SimOptions  # noqa: E402

#: the jaw's L in its xz-plane [m], extruded 2 cm along y: a 6 cm foot and a 5 cm upright, 1 cm thick
L = [(0.0, 0.0), (0.06, 0.0), (0.06, 0.01), (0.01, 0.01), (0.01, 0.05), (0.0, 0.05)]
#: a point of the notch (inside the L's hull, 1.5 cm from the mesh) and one inside the foot
NOTCH, FOOT = np.array([0.035, 0.0, 0.03]), np.array([0.04, 0.0, 0.005])
#: no settling: the cube would fall into the foot before the contacts are read
STILL = SimOptions(settle_time=0.0)

URDF = """<?xml version="1.0"?>
<robot name="ljaw">
  <link name="base"><collision><origin xyz="0.03 0 -0.06"/><geometry><box size="0.04 0.04 0.02"/></geometry></collision></link>
  <joint name="j_arm" type="revolute"><parent link="base"/><child link="palm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="palm"><inertial><mass value="0.3"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.02"/><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
  <joint name="jaw_joint" type="prismatic"><parent link="palm"/><child link="jaw"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.02" effort="10" velocity="1"/></joint>
  <link name="jaw"><inertial><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>
</robot>
"""


def prism_obj(path: Path, polygon: list[tuple[float, float]], width: float) -> Path:
    """A closed prism: ``polygon`` (x, z), counter-clockwise seen from -y, fanned from its first
    vertex (which must see every other), extruded from y = -width/2 to +width/2."""
    n = len(polygon)
    v = [(x, -width / 2, z) for x, z in polygon] + [(x, width / 2, z) for x, z in polygon]
    f = []
    for i in range(1, n - 1):
        f += [(0, i + 1, i), (n, n + i, n + i + 1)]               # the two caps
    for i in range(n):
        j = (i + 1) % n
        f += [(i, j, n + j), (i, n + j, n + i)]                   # the sides
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def ljaw_robot(tmp_path: Path) -> RobotModel:
    mesh = prism_obj(tmp_path / "ljaw.obj", L, 0.02)
    (tmp_path / "ljaw.urdf").write_text(URDF.format(mesh=mesh))
    (tmp_path / "ljaw.yaml").write_text(
        "arm: {urdf: ljaw.urdf}\nhand: {joints: [jaw_joint]}\n"
        "frames:\n- {name: jaw_pad, parent: jaw, xyz: [0.055, 0.0, 0.015]}\n"
        "palm_frame: palm\nstart_arm: [0.0]\nhand_open: {}\nhand_closed: {jaw_joint: 0.02}\n"
        "sensors:\n- {name: jaw_pad, frame: jaw_pad, radius: 0.004}\n")
    return RobotModel(tmp_path / "ljaw.yaml")


def jaw_geom(robot: RobotModel) -> int:
    return next(g for g, o in enumerate(robot.collision_model.geometryObjects)
                if robot.model.names[o.parentJoint] == "jaw_joint")


def cube_at(robot: RobotModel, point_in_jaw: np.ndarray, size: float = 0.006) -> Scene:
    """A table far away and a small cube centred on a point given in the jaw's frame (q = 0)."""
    q = robot.full_q(np.zeros(1))
    pin.forwardKinematics(robot.model, robot.data, q)
    jaw = robot.data.oMi[robot.model.getJointId("jaw_joint")]
    centre = jaw.act(point_in_jaw)
    return Scene(Box((0.2, 0.2, 0.02)), pin.SE3(np.eye(3), np.array([1.0, 0.0, -0.5])), Box((size,) * 3),
                 pin.SE3(np.eye(3), centre))


def robot_object_contacts(ex: MujocoExecutor) -> list[int]:
    """The robot geoms in contact with the object after one mj_forward (nothing has moved)."""
    mujoco.mj_forward(ex.model, ex.data)
    out = []
    for c in ex.data.contact[: ex.data.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if ex.object_geom[b] and not ex.object_geom[a] and c.dist < 0:
                out.append(int(a))
    return out


def test_the_hull_gap_of_an_l_and_of_a_box(tmp_path: Path) -> None:
    l_obj = prism_obj(tmp_path / "l.obj", L, 0.02)
    box = prism_obj(tmp_path / "b.obj", [(0, 0), (0.06, 0), (0.06, 0.05), (0, 0.05)], 0.02)
    import coal

    def arrays(path: Path):
        bvh = coal.MeshLoader().load(str(path), np.ones(3))
        v = np.array([np.asarray(bvh.vertex(i)) for i in range(bvh.num_vertices)])
        t = [bvh.tri_indices(i) for i in range(bvh.num_tris)]
        return v, np.array([[x[0], x[1], x[2]] for x in t])

    # the hull's slanted face runs from P2 = (0.06, 0.01) to P4 = (0.01, 0.05) (xz); its two
    # triangles' centres are at (2 P4 + P2) / 3 and (2 P2 + P4) / 3, and each is nearest to the
    # upright (x = 0.01) or the foot (z = 0.01): 16.7 and 13.3 mm, by hand
    gap = hull_gap(*arrays(l_obj))
    p2, p4 = np.array([0.06, 0.01]), np.array([0.01, 0.05])
    expect = max(min(c - 0.01) for c in ((2 * p4 + p2) / 3, (2 * p2 + p4) / 3))
    assert gap == pytest.approx(expect, abs=1e-6) and expect == pytest.approx(0.05 / 3)
    assert gap > HULL_GAP
    assert hull_gap(*arrays(box)) < 1e-9


def test_a_concave_jaw_is_split_and_its_notch_stays_open_in_mujoco(tmp_path: Path) -> None:
    robot = ljaw_robot(tmp_path)
    g = jaw_geom(robot)
    split = build_mjcf(robot, cube_at(robot, NOTCH))
    assert len(split.geoms_of(g)) > 1 and split.geoms_of(g)[0] == split.geom_names[g]
    palm = next(i for i, o in enumerate(robot.collision_model.geometryObjects) if o.parentJoint == 1)
    assert len(split.geoms_of(palm)) == 1                        # a box stays a box
    # the cube in the notch: free against the parts; inside MuJoCo's one hull (mesh_parts 0)
    ex = MujocoExecutor(robot, cube_at(robot, NOTCH), options=STILL, self_collision=False)
    ex.reset(robot.full_q(np.zeros(1)))
    assert robot_object_contacts(ex) == []
    hull = MujocoExecutor(robot, cube_at(robot, NOTCH), options=SimOptions(mesh_parts=0, settle_time=0.0),
                          self_collision=False)
    hull.reset(robot.full_q(np.zeros(1)))
    assert len(robot_object_contacts(hull)) >= 1
    # in the foot it touches the parts, which are the executor's robot geoms and the jaw's finger
    ex = MujocoExecutor(robot, cube_at(robot, FOOT), options=STILL, self_collision=False)
    ex.reset(robot.full_q(np.zeros(1)))
    touching = robot_object_contacts(ex)
    names = {mujoco.mj_id2name(ex.model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in touching}
    assert touching and names <= set(ex.mjcf.geoms_of(g)), names
    assert all(ex.robot_geom[i] for i in touching)
    ex._finger_joint_masks()                      # fills the geom -> finger table
    assert all(ex._geom_finger[i] == 0 for i in touching), [ex._geom_finger[i] for i in touching]


def test_self_collision_pairs_cover_every_part(tmp_path: Path) -> None:
    robot = ljaw_robot(tmp_path)
    g = jaw_geom(robot)
    mj = build_mjcf(robot, None, self_collision=True)
    names = mj.geoms_of(g)
    pairs_with_jaw = [cp for cp in robot.collision_model.collisionPairs if g in (int(cp.first), int(cp.second))]
    lines = [line for line in mj.xml.splitlines() if "<pair " in line and any(f'"{n}"' in line for n in names)]
    assert pairs_with_jaw and len(lines) == len(pairs_with_jaw) * len(names)


def test_what_presses_on_the_object_is_named_and_an_arm_link_is_told_apart(tmp_path: Path) -> None:
    """GraspResult.held_by / arm_holds (a UR10's wrist wedged a mug's rim against the fingers and
    MuJoCo lifted it): a cube pressed into the jaw's foot is held by the hand (the jaw's link); one
    pressed into the base box, which no hand joint moves, is held by the arm."""
    robot = ljaw_robot(tmp_path)
    ex = MujocoExecutor(robot, cube_at(robot, FOOT), options=STILL, self_collision=False)
    ex.reset(robot.full_q(np.zeros(1)))
    assert ex.holders() == (("jaw",), False)
    base = np.array([0.03, 0.0, -0.06 + 0.01])                  # the base box's top face (q = 0: jaw frame = palm frame)
    ex = MujocoExecutor(robot, cube_at(robot, base), options=STILL, self_collision=False)
    ex.reset(robot.full_q(np.zeros(1)))
    held_by, arm = ex.holders()
    assert held_by == ("base",) and arm, held_by


@pytest.mark.parametrize("name,hand,arm", [
    ("ur5_allegro", {"palm_link", "link_15.0_tip", "link_3.0"}, {"wrist_3_link", "ee_link", "forearm_link"}),
    ("ur5_fivefinger", {"palm", "thumb_tip", "index_phalanx1"}, {"wrist_3_link", "upper_arm_link"}),
    ("panda", {"panda_hand", "panda_leftfinger", "panda_rightfinger"}, {"panda_link7", "panda_link0"}),
])
def test_the_hand_ends_where_the_arm_it_is_mounted_on_begins(name, hand, arm) -> None:
    """A mounted hand is rigidly joined to the arm's last link (the Allegro's palm to the UR's wrist
    3: one body for the kinematics), but the wrist is the arm's: an object wedged against it is
    not held by the hand."""
    from ompl_infograsp.model.robot import load_robot
    from ompl_infograsp.sim.execute import _hand_links

    links = _hand_links(load_robot(name))
    assert hand <= links and not (arm & links), (hand - links, arm & links)


def test_the_hull_gap_is_kept_per_mesh(tmp_path: Path) -> None:
    """An MJCF built again reads each kept mesh's hull gap from memory (the same arrays, or a
    copy of them: one entry, and what is kept is what is returned); another mesh (the same
    vertices scaled) gets an entry of its own."""
    from ompl_infograsp.sim import mjcf

    v = np.array([[0, 0, 0], [0.06, 0, 0], [0.06, 0.01, 0], [0.01, 0.01, 0], [0.01, 0.05, 0], [0, 0.05, 0]], float)
    v = np.vstack([v, v + [0, 0, 0.02]])        # an L prism (6 + 6 vertices), triangulated by its hull
    from scipy.spatial import ConvexHull
    f = ConvexHull(v).simplices                # the hull's own faces: a convex mesh, gap 0
    mjcf._HULL_GAPS.clear()
    assert hull_gap(v, f) < 1e-9 and len(mjcf._HULL_GAPS) == 1
    assert hull_gap(v.copy(), f.copy()) < 1e-9 and len(mjcf._HULL_GAPS) == 1    # same bytes: kept
    key = next(iter(mjcf._HULL_GAPS))
    mjcf._HULL_GAPS[key] = 0.5                 # the kept value is what is returned
    assert hull_gap(v, f) == 0.5
    mjcf._HULL_GAPS.clear()
    assert hull_gap(2 * v, f) < 1e-9 and len(mjcf._HULL_GAPS) == 1
    assert hull_gap(v, f) < 1e-9 and len(mjcf._HULL_GAPS) == 2
