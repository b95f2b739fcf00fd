"""The MJCF generated from the project's models (ompl_infograsp/sim/mjcf.py) is the same robot:
MuJoCo's forward kinematics of bodies, sensor sites and collision geoms equals pinocchio's, for
every shipped robot, and the geoms have the collision model's shapes and sizes."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from ompl_infograsp.model.robot import load_robot  # noqa: E402
from ompl_infograsp.model.scene import Box, Sphere, default_scene  # noqa: E402
from ompl_infograsp.model.shapes import Capsule  # noqa: E402
from ompl_infograsp.sim.mjcf import OBJECT_GEOM, TOUCH_MARGIN, build_mjcf, compile_model  # noqa: E402
from ompl_infograsp.sim.options import SimOptions  # noqa: E402

ROBOTS = ["ur5_fivefinger", "panda", "ur5_allegro"]


@pytest.fixture(scope="module", params=ROBOTS)
def compiled(request):
    robot = load_robot(request.param)
    mj = build_mjcf(robot, default_scene())
    m = compile_model(mj)
    return robot, mj, m, mujoco.MjData(m)


def _set_q(robot, mj, m, d, q):
    for i, jn in enumerate(mj.joint_names):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)
        d.qpos[m.jnt_qposadr[jid]] = q[robot.model.joints[i + 1].idx_q]
    mujoco.mj_forward(m, d)


def _random_qs(robot, n=6, seed=3):
    rng = np.random.default_rng(seed)
    return [rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)) for _ in range(n)]


def test_bodies_and_sensor_sites_match_pinocchio(compiled):
    robot, mj, m, d = compiled
    assert m.nq == robot.model.nq + 7 and m.nu == robot.model.nv      # + the object's free joint
    for q in _random_qs(robot):
        _set_q(robot, mj, m, d, q)
        pin.forwardKinematics(robot.model, robot.data, q)
        for j in range(1, robot.model.njoints):
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mj.body_names[j])
            M = robot.data.oMi[j]
            np.testing.assert_allclose(d.xpos[bid], M.translation, atol=1e-9)
            np.testing.assert_allclose(d.xmat[bid].reshape(3, 3), M.rotation, atol=1e-9)
        sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in mj.sensor_sites]
        np.testing.assert_allclose(d.site_xpos[sites], robot.sensor_positions(q), atol=1e-9)
    for k, s in enumerate(robot.sensors):
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, mj.sensor_sites[k])
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, mj.sensor_geoms[k])
        assert m.site_size[sid][0] == pytest.approx(s.radius + TOUCH_MARGIN)
        assert m.geom_size[gid][0] == pytest.approx(s.radius)


def _coal_size(geom) -> tuple[int, np.ndarray]:
    if isinstance(geom, coal.Box):
        return mujoco.mjtGeom.mjGEOM_BOX, np.asarray(geom.halfSide)
    if isinstance(geom, coal.Cylinder):
        return mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([geom.radius, geom.halfLength])
    if isinstance(geom, coal.Capsule):
        return mujoco.mjtGeom.mjGEOM_CAPSULE, np.array([geom.radius, geom.halfLength])
    if isinstance(geom, coal.Sphere):
        return mujoco.mjtGeom.mjGEOM_SPHERE, np.array([geom.radius])
    raise AssertionError(type(geom))


def test_geoms_have_the_collision_models_shapes_and_placements(compiled):
    robot, mj, m, d = compiled
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    for q in _random_qs(robot, 3, seed=5):
        _set_q(robot, mj, m, d, q)
        pin.forwardKinematics(robot.model, robot.data, q)
        pin.updateGeometryPlacements(robot.model, robot.data, gm, gd)
        for g, obj in enumerate(gm.geometryObjects):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, mj.geom_names[g])
            kind, size = _coal_size(obj.geometry)
            assert m.geom_type[gid] == kind
            np.testing.assert_allclose(m.geom_size[gid][: len(size)], size, atol=1e-12)
            M = gd.oMg[g]
            np.testing.assert_allclose(d.geom_xpos[gid], M.translation, atol=1e-9)
            R = d.geom_xmat[gid].reshape(3, 3)
            if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                continue
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                np.testing.assert_allclose(R, M.rotation, atol=1e-9)
            else:                       # cylinders and capsules: the axis is what matters
                np.testing.assert_allclose(R[:, 2], M.rotation[:, 2], atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_point_distances_to_the_geoms_match_coal(name):
    """Distances of points near each geom agree: MuJoCo's ``mj_geomDistance`` from the geom to a
    0.1 mm probe sphere (the scene's free object, moved to the point) vs coal's distance."""
    robot = load_robot(name)
    scene = default_scene()
    probe = type(scene)(scene.table_shape, scene.table_pose, Sphere(1e-4), scene.object_pose)
    mj = build_mjcf(robot, probe)
    m = compile_model(mj)
    d = mujoco.MjData(m)
    q = _random_qs(robot, 1, seed=11)[0]
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateGeometryPlacements(robot.model, robot.data, gm, gd)
    obj_gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM)
    fj = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object_free")]
    rng = np.random.default_rng(0)
    req = coal.DistanceRequest()
    checked = 0
    for g, obj in enumerate(gm.geometryObjects):
        M = gd.oMg[g]
        tf = coal.Transform3s(np.ascontiguousarray(M.rotation), np.ascontiguousarray(M.translation))
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, mj.geom_names[g])
        for _ in range(2):
            p = M.translation + rng.normal(scale=0.05, size=3)
            d_coal = coal.distance(obj.geometry, tf, coal.Sphere(1e-4), coal.Transform3s(np.eye(3), p), req,
                                   coal.DistanceResult())
            if d_coal <= 1e-3:
                continue                          # outside points only (penetration depths differ)
            _set_q(robot, mj, m, d, q)
            d.qpos[fj:fj + 3] = p
            d.qpos[fj + 3:fj + 7] = [1, 0, 0, 0]
            mujoco.mj_forward(m, d)
            d_mj = mujoco.mj_geomDistance(m, d, gid, obj_gid, 1.0, None)
            assert d_mj == pytest.approx(d_coal, abs=2e-4), (mj.geom_names[g], p)
            checked += 1
    assert checked >= gm.ngeoms // 2


def test_collision_filter_is_the_projects(compiled):
    robot, mj, m, d = compiled
    assert m.npair == len(robot.collision_model.collisionPairs)
    _set_q(robot, mj, m, d, robot.q_start)
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2)}
    robot_names = set(mj.geom_names) | set(mj.sensor_geoms)
    # at the start configuration: no robot contact at all (not self, not the table)
    assert not (names & robot_names), names


def test_actuators_are_force_limited_and_the_hand_weakly():
    robot = load_robot("ur5_fivefinger")
    opt = SimOptions(hand_torque_limit=0.25)
    mj = build_mjcf(robot, default_scene(), options=opt)
    m = compile_model(mj)
    hand = set(robot.hand_joint_names)
    for a, jn in zip(mj.actuators, mj.joint_names):
        aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        assert m.actuator_forcelimited[aid]
        lim = m.actuator_forcerange[aid][1]
        assert lim == pytest.approx(0.25 if jn in hand else robot.model.effortLimit[robot.joint_q_index(jn)])


def test_the_pandas_jaws_are_coupled_and_have_a_jaws_armature():
    """The URDF's <mimic> joint follows its leader in MuJoCo (a joint equality), and a prismatic
    hand joint's armature is in kg (0.1), not the revolute joints' 0.002 kg m^2."""
    robot = load_robot("panda")
    assert robot.mimic == {"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)}
    m = compile_model(build_mjcf(robot, default_scene()))
    j1, j2 = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"panda_finger_joint{i}") for i in (1, 2))
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert (m.eq_obj1id[0], m.eq_obj2id[0]) == (j2, j1)
    np.testing.assert_allclose(m.eq_data[0][:5], [0.0, 1.0, 0.0, 0.0, 0.0])
    assert m.dof_armature[m.jnt_dofadr[j1]] == pytest.approx(0.1)
    assert compile_model(build_mjcf(load_robot("ur5_fivefinger"), default_scene())).neq == 0


@pytest.mark.parametrize("shape", [Box((0.05, 0.06, 0.2)), Sphere(0.04), Capsule(0.03, 0.1)], ids=repr)
def test_object_shapes_and_mass(shape):
    robot = load_robot("ur5_fivefinger")
    scene = default_scene()
    scene = type(scene)(scene.table_shape, scene.table_pose, shape, scene.object_pose)
    m = compile_model(build_mjcf(robot, scene, options=SimOptions(object_mass=0.45)))
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM)
    assert m.body_mass[m.geom_bodyid[gid]] == pytest.approx(0.45)
    want = {"box": np.asarray(shape.size) / 2 if hasattr(shape, "size") else None}.get(shape.kind)
    if want is not None:
        np.testing.assert_allclose(m.geom_size[gid], want)
    if shape.kind == "capsule":
        np.testing.assert_allclose(m.geom_size[gid][:2], [0.03, 0.05])


def test_mesh_object_compiles():
    from ompl_infograsp.run.config import load_config
    cfg = load_config("configs/mug.yaml")
    robot = load_robot("ur5_fivefinger")
    scene = cfg.scene.build()
    m = compile_model(build_mjcf(robot, scene, options=SimOptions(mesh_parts=0)))   # the one hull
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM)
    assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_MESH


def _bracket_scene(probe_in_notch: np.ndarray, radius: float):
    from pathlib import Path

    from ompl_infograsp.model.shapes import load_mesh

    scene = default_scene()
    bracket = load_mesh(str(Path(__file__).resolve().parents[2] / "objects" / "bracket.obj"))
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3), np.array([0.5, 0.1, 0.09]))
    probe = pose * pin.SE3(np.eye(3), probe_in_notch)
    return type(scene)(scene.table_shape, scene.table_pose, bracket, pose, ((Sphere(radius), probe),)), bracket


@pytest.mark.parametrize("parts", [0, 16])
def test_mesh_object_is_its_convex_parts_so_a_notch_stays_open(parts):
    """The L-bracket's notch (post 4 cm thick, foot 3 cm) lies inside its convex hull: a 5 mm
    probe sphere 1.5 cm from the post and 2 cm above the foot overlaps MuJoCo's hull
    (``mesh_parts: 0``) but clears the CoACD parts by its true 1 cm; the parts share the
    object's mass by volume, and together hold the bracket's volume."""
    from ompl_infograsp.sim.convex_parts import closed_volume

    scene, bracket = _bracket_scene(np.array([0.01, 0.0, -0.04]), 0.005)
    mj = build_mjcf(load_robot("ur5_fivefinger"), scene, options=SimOptions(object_mass=0.4, mesh_parts=parts))
    m = compile_model(mj)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in mj.object_geoms]
    probe = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "extra:0")
    gap = min(mujoco.mj_geomDistance(m, d, probe, g, 0.05, None) for g in ids)
    assert m.body_mass[m.geom_bodyid[ids[0]]] == pytest.approx(0.4)
    if parts == 0:
        assert len(ids) == 1 and gap < 0
    else:
        assert len(ids) >= 2 and gap == pytest.approx(0.01, abs=1e-3)
        vol = sum(closed_volume(m.mesh_vert[m.mesh_vertadr[k]:m.mesh_vertadr[k] + m.mesh_vertnum[k]],
                                m.mesh_face[m.mesh_faceadr[k]:m.mesh_faceadr[k] + m.mesh_facenum[k]])
                  for k in (m.geom_dataid[g] for g in ids))
        assert vol == pytest.approx(bracket.volume, rel=0.05)


def test_urdf_mesh_collision_geometry_becomes_mesh_assets():
    """Without the primitive overlay the URDF's STL meshes (coal BVHs) become MJCF meshes; the
    kinematics is unchanged (MuJoCo collides a mesh as its convex hull)."""
    robot = load_robot("ur5_fivefinger", use_overlay=False)
    mj = build_mjcf(robot, default_scene())
    m = compile_model(mj)
    d = mujoco.MjData(m)
    meshes = [i for i, g in enumerate(robot.collision_model.geometryObjects)
              if not isinstance(g.geometry, (coal.Box, coal.Cylinder, coal.Capsule, coal.Sphere))]
    # one asset per mesh, or per convex part of a concave one on the hand (the UR5's wrist 3,
    # which holds the palm frame: its hull stands 5.9 mm off it)
    assert meshes and m.nmesh == sum(len(mj.geoms_of(i)) for i in meshes) > len(meshes)
    q = _random_qs(robot, 1)[0]
    _set_q(robot, mj, m, d, q)
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in mj.sensor_sites]
    np.testing.assert_allclose(d.site_xpos[sites], robot.sensor_positions(q), atol=1e-9)


def test_mesh_parts_without_coacd_names_the_key(monkeypatch, tmp_path):
    """Without the ``coacd`` package a mesh object's decomposition fails in one line naming
    ``simulation.mesh_parts`` (and how to do without); nothing is cached."""
    import sys

    from ompl_infograsp.errors import ModelError
    from ompl_infograsp.sim.convex_parts import convex_parts

    monkeypatch.setitem(sys.modules, "coacd", None)        # import coacd -> ImportError
    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path))
    _, bracket = _bracket_scene(np.zeros(3), 0.005)
    with pytest.raises(ModelError, match="simulation.mesh_parts: .*coacd.*or set it to 0"):
        convex_parts(bracket)
    assert not any(tmp_path.iterdir())
