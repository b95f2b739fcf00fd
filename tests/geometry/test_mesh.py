"""Object shapes beyond the cylinder (issue 13): mesh loading and validation, the coal-built
signed-distance grid against direct coal distances, primitives given as meshes, the capsule's
closed form, yaw uncertainty, the grasp's stand-off to the real surface."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.geometry.distances import (point_cylinder_signed_distance, point_box_signed_distance,
                                      sensor_object_distances, sensor_object_distances_coal)
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.model.scene import Box, Cylinder
from ompl_infograsp.model.shapes import Capsule, load_mesh, mesh_edges_ok, object_record, object_shape

ROOT = Path(__file__).resolve().parents[2]
OBJECTS = ROOT / "objects"
sys.path.insert(0, str(OBJECTS))
import generate_objects as gen  # noqa: E402

#: the grid spacing each shipped object is configured with (configs/<object>.yaml)
RESOLUTION = {"bottle": 0.0025, "mug": 0.002, "box": 0.0025, "bracket": 0.0025}


def _write_obj(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    gen.write_obj(path, [(v, f)], "test")
    return path


def _yaw(a: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(0.0, 0.0, a)


def _pairs_near_surface(mesh, n: int, rng: np.random.Generator):
    """Random (sensor sphere, particle pose) pairs: particle poses around the origin with yaw;
    sensor centres sampled near the object; keep pairs whose reference distance is within 5 cm."""
    lo, hi = mesh.aabb
    k = 8
    rot = np.stack([_yaw(a) for a in rng.uniform(-math.pi, math.pi, k)])
    tr = rng.normal(0.0, 0.02, (k, 3))
    local = rng.uniform(lo - 0.055, hi + 0.055, (n, 3))
    which = rng.integers(0, k, n)
    centres = np.einsum("nij,nj->ni", rot[which], local) + tr[which]
    radii = rng.uniform(0.004, 0.01, n)
    return centres, radii, rot[which], tr[which]


@pytest.mark.parametrize("name", ["bottle", "mug", "box", "bracket"])
def test_mesh_sdf_matches_coal(name: str) -> None:
    """>= 2,000 (sensor sphere, particle) pairs within 5 cm of the surface: the grid's signed
    distance is within 1 mm of coal's (magnitude by coal, sign by the winding number), and the
    sign is right for every centre inside by more than the grid's error."""
    mesh = load_mesh(str(OBJECTS / f"{name}.obj"), sdf_resolution=RESOLUTION[name])
    rng = np.random.default_rng(13)
    c, r, rot, tr = _pairs_near_surface(mesh, 4000, rng)
    ref = np.array([sensor_object_distances_coal(c[i][None, None], r[i:i + 1], rot[i][None],
                                                 tr[i][None], mesh)[0, 0, 0] for i in range(len(c))])
    got = np.array([sensor_object_distances(c[i][None, None], r[i:i + 1], rot[i][None],
                                            tr[i][None], mesh)[0, 0, 0] for i in range(len(c))])
    near = np.abs(ref) <= 0.05
    assert near.sum() >= 2000
    err = np.abs(got - ref)[near]
    assert err.max() < 1e-3, f"{name}: max error {err.max() * 1e3:.3f} mm"
    centre_ref = ref + r
    deep = centre_ref < -1e-3
    assert deep.sum() >= 20                       # enough pairs whose centre is inside
    assert np.all(got[deep] + r[deep] < 0)
    assert np.all(got[centre_ref > 1e-3] + r[centre_ref > 1e-3] > 0)


def test_cylinder_and_box_as_meshes_match_closed_forms(tmp_path: Path) -> None:
    """A 96-gon cylinder OBJ (r 4 cm, h 20 cm; its polygon is within r(1 - cos(pi/96)) = 0.02 mm
    of the circle) and a box OBJ: the grid agrees with the closed forms within 1 mm."""
    v, f = gen.revolve([(0.0, -0.1), (0.04, -0.1), (0.04, 0.1), (0.0, 0.1)], n=96)
    cyl = load_mesh(str(_write_obj(tmp_path / "cyl.obj", v, gen.orient_outward(v, f))))
    bv, bf = gen.box((0.07, 0.05, 0.18))
    box = load_mesh(str(_write_obj(tmp_path / "box.obj", bv, bf)))
    rng = np.random.default_rng(2)
    for mesh, exact in ((cyl, lambda p: point_cylinder_signed_distance(p, 0.04, 0.2)),
                        (box, lambda p: point_box_signed_distance(p, (0.07, 0.05, 0.18)))):
        lo, hi = mesh.aabb
        p = rng.uniform(lo - 0.05, hi + 0.05, (5000, 3))
        e = exact(p)
        keep = np.abs(e) <= 0.05
        d = mesh.sdf().distance(p[keep])
        assert keep.sum() >= 2000
        assert np.max(np.abs(d - e[keep])) < 1e-3


def test_capsule_closed_form_matches_coal() -> None:
    cap = Capsule(0.03, 0.1)
    rng = np.random.default_rng(3)
    c = rng.uniform(-0.12, 0.12, (1, 300, 3))
    r = np.full(300, 0.005)
    rot = np.stack([_yaw(0.3), pin.rpy.rpyToMatrix(0.4, -0.2, 1.0)])
    tr = np.array([[0.0, 0.01, 0.0], [0.02, 0.0, -0.01]])
    got = sensor_object_distances(c, r, rot, tr, cap)
    ref = sensor_object_distances_coal(c, r, rot, tr, cap)
    assert np.max(np.abs(got - ref)) < 1e-6


def test_yaw_matters_for_a_box_not_for_a_cylinder(tmp_path: Path) -> None:
    """Two particles differing only by yaw: a box (primitive and mesh) gives different distances,
    a cylinder the same (the distance code uses the particles' rotations)."""
    rot = np.stack([_yaw(0.0), _yaw(0.6)])
    tr = np.zeros((2, 3))
    centres = np.array([[[0.06, 0.03, 0.0], [0.0, 0.07, 0.02], [0.05, -0.05, 0.05]]])
    radii = np.full(3, 0.005)
    bv, bf = gen.box((0.07, 0.05, 0.18))
    mesh_box = load_mesh(str(_write_obj(tmp_path / "box.obj", bv, bf)))
    for shape in (Box((0.07, 0.05, 0.18)), mesh_box):
        d = sensor_object_distances(centres, radii, rot, tr, shape)[0]
        assert np.max(np.abs(d[:, 0] - d[:, 1])) > 5e-3
    d = sensor_object_distances(centres, radii, rot, tr, Cylinder(0.04, 0.2))[0]
    assert np.max(np.abs(d[:, 0] - d[:, 1])) < 1e-12


def test_watertight_check() -> None:
    v, f = gen.box((0.1, 0.1, 0.1))
    assert mesh_edges_ok(f) == (True, "")
    ok, why = mesh_edges_ok(f[:-1])
    assert not ok and "watertight" in why
    ok, why = mesh_edges_ok(np.concatenate([f[:-1], f[-1:, [0, 2, 1]]]))
    assert not ok and "oriented" in why
    # closed parts touching along an edge: that edge is in 4 triangles, 2 each way; closed
    v2 = np.concatenate([v, v + [0.1, 0.1, 0.0]])          # the second box shares a vertical edge
    f2 = np.concatenate([f, f + len(v)])
    key = np.round(v2 / 1e-9).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    touching = inv.ravel()[f2]
    assert mesh_edges_ok(touching) == (True, "")
    ok, why = mesh_edges_ok(np.concatenate([touching, touching[:1]]))     # a 5th triangle: open
    assert not ok and "watertight" in why and "odd" in why


def _two_boxes_touching_along_an_edge(tmp_path: Path, degenerate: bool = False) -> Path:
    """An OBJ of two 4 cm cubes whose vertical edges at x = y = 0 coincide (V-HACD writes such
    touching convex parts), with a sliver triangle (two equal corners) if ``degenerate``."""
    v, f = gen.box((0.04, 0.04, 0.04))
    parts = [(v + [0.02, 0.02, 0.0], f), (v - [0.02, 0.02, 0.0], f)]
    if degenerate:
        parts.append((v[[0, 0, 1]] + [0.02, 0.02, 0.0], np.array([[0, 1, 2]])))
    path = tmp_path / "touching.obj"
    gen.write_obj(path, parts, "test")
    return path


@pytest.mark.parametrize("degenerate", [False, True])
def test_closed_parts_touching_along_an_edge(tmp_path: Path, degenerate: bool) -> None:
    """A mesh whose closed parts share an edge (non-manifold there, as pybullet's mug_col.obj
    and many V-HACD files are) loads, a degenerate triangle is dropped, and the grid's sign is
    the winding number's (the independent reference) at random points."""
    from ompl_infograsp.geometry.mesh_sdf import winding_number

    m = load_mesh(str(_two_boxes_touching_along_an_edge(tmp_path, degenerate)), sdf_resolution=0.004)
    assert len(m.faces) == 24
    assert m.volume == pytest.approx(2 * 0.04 ** 3, rel=1e-6)
    p = np.random.default_rng(3).uniform(-0.05, 0.05, (3000, 3))
    d = m.sdf().distance(p)
    w = winding_number(p, m.triangles)
    clear = np.abs(d) > 0.004
    assert np.sum(w[clear] > 0.5) > 100
    assert np.array_equal(d[clear] < 0, w[clear] > 0.5)


def test_mesh_scale_origin_and_record(tmp_path: Path) -> None:
    bv, bf = gen.box((0.1, 0.2, 0.3))
    path = _write_obj(tmp_path / "b.obj", bv, bf)
    m = object_shape({"shape": "mesh", "file": "b.obj", "scale": [1.0, 0.5, 2.0],
                      "origin": {"xyz": [0.0, 0.0, 0.01], "rpy": [0.0, 0.0, math.pi / 2]}}, tmp_path)
    lo, hi = m.aabb
    assert np.allclose(hi - lo, [0.1, 0.1, 0.6], atol=1e-7)       # y scaled, then turned
    assert np.allclose((lo + hi) / 2, [0.0, 0.0, 0.01], atol=1e-7)
    assert math.isclose(m.volume, 0.1 * 0.1 * 0.6, rel_tol=1e-6)   # assimp reads float32
    rec = object_record(m)
    import hashlib
    assert rec["shape"] == "mesh" and rec["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert len(rec["faces"]) == 12


def test_sdf_disk_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path / "cache"))
    bv, bf = gen.box((0.05, 0.05, 0.05))
    path = _write_obj(tmp_path / "b.obj", bv, bf)
    a = load_mesh(str(path), sdf_resolution=0.005, sdf_margin=0.02).sdf()
    files = list((tmp_path / "cache" / "sdf").glob("*.npz"))
    assert len(files) == 1
    b = load_mesh(str(path), sdf_resolution=0.005, sdf_margin=0.02).sdf()
    assert np.array_equal(a.values, b.values)
    c = load_mesh(str(path), sdf_resolution=0.004, sdf_margin=0.02).sdf()   # other grid: new key
    assert c.values.shape != a.values.shape
    assert len(list((tmp_path / "cache" / "sdf").glob("*.npz"))) == 2


def test_sdf_cache_is_keyed_by_the_triangles_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The same file read into different triangles (here: one part's faces turned, as the
    loader before the per-part orientation left a mirrored part) gets another cache key, so a
    grid cached from the older reading is never reused; the same reading keeps its key."""
    import dataclasses

    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path / "cache"))
    a, fa = gen.box((0.05, 0.05, 0.16))
    b, fb = gen.box((0.05, 0.05, 0.10))
    v = np.concatenate([a + [0.0, -0.04, 0.0], b + [0.0, 0.04, -0.03]])
    path = _write_obj(tmp_path / "pair.obj", v, np.concatenate([fa, fb + 8]))
    m = load_mesh(str(path), sdf_resolution=0.004, sdf_margin=0.02)
    inward = np.array(m.faces)
    part = np.isin(inward, np.unique(inward[-12:])).all(axis=1)    # the second box's triangles
    inward[part] = inward[part][:, [0, 2, 1]]
    old = dataclasses.replace(m, faces=inward, _cache={})
    assert old.sha256 == m.sha256 and old.cache_key() != m.cache_key()
    assert load_mesh(str(path), sdf_resolution=0.004, sdf_margin=0.02).cache_key() == m.cache_key()
    stale = old.sdf()                                     # cached under the old reading's key
    assert stale.distance(np.array([0.0, 0.04, -0.03])) > 0      # that grid: the part is hollow
    fresh = load_mesh(str(path), sdf_resolution=0.004, sdf_margin=0.02).sdf()
    assert fresh.distance(np.array([0.0, 0.04, -0.03])) < -0.02
    assert len(list((tmp_path / "cache" / "sdf").glob("*.npz"))) == 2


def test_pregrasp_standoff_to_the_real_surface() -> None:
    """For a mesh, the palm centre of the pre-grasp is ``standoff`` from the real surface (coal),
    on the horizontal line through the centroid's vertical axis; a cylinder keeps radius +
    standoff."""
    from ompl_infograsp.grasp.pregrasp import pregrasp_pose
    mug = load_mesh(str(OBJECTS / "mug.obj"))
    pose = pin.SE3(_yaw(0.7854), np.array([0.5, 0.1, 0.06]))
    M = pregrasp_pose(pose, mug, 0.7854, 0.05)
    req = coal.DistanceRequest()
    res = coal.DistanceResult()
    d = coal.distance(coal.Sphere(0.0), coal.Transform3s(np.eye(3), M.translation), mug.to_coal(),
                      coal.Transform3s(pose.rotation, pose.translation), req, res)
    assert abs(d - 0.05) < 1e-4
    centre = pose.act(mug.centroid)
    assert abs(M.translation[2] - centre[2]) < 1e-9
    cyl = pregrasp_pose(pin.SE3(np.eye(3), np.array([0.5, 0.1, 0.1])), Cylinder(0.04, 0.2), 0.3, 0.02)
    assert abs(np.linalg.norm(cyl.translation[:2] - [0.5, 0.1]) - 0.06) < 1e-12


# ------------------------------------------------------------------------- bad mesh files
def _plan(tmp_path: Path, obj: dict) -> subprocess.CompletedProcess:
    import yaml
    cfg = {"scene": {"object": obj}, "output": {"dir": str(tmp_path / "out")}}
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(p)],
                          capture_output=True, text=True, cwd=tmp_path)


@pytest.mark.parametrize("case", ["missing", "empty", "text", "open", "folder", "no_file", "bad_scale",
                                  "millimetres", "nan"])
def test_bad_mesh_exits_2_naming_the_key(tmp_path: Path, case: str) -> None:
    bv, bf = gen.box((0.05, 0.05, 0.05))
    obj: dict = {"shape": "mesh", "file": "m.obj"}
    key = "scene.object.file"
    if case == "empty":
        (tmp_path / "m.obj").write_text("")
    elif case == "text":
        (tmp_path / "m.obj").write_text("hello, not a mesh\n")
        obj["file"] = "m.txt"
        (tmp_path / "m.txt").write_text("hello, not a mesh\n")
    elif case == "open":
        _write_obj(tmp_path / "m.obj", bv, bf[:-1])
    elif case == "folder":
        (tmp_path / "m.obj").mkdir()
    elif case == "no_file":
        del obj["file"]
    elif case == "bad_scale":
        _write_obj(tmp_path / "m.obj", bv, bf)
        obj["scale"] = -1.0
        key = "scene.object.scale"
    elif case == "millimetres":   # a CAD file in mm without scale: 50 m, was "robot.start: in collision"
        _write_obj(tmp_path / "m.obj", bv * 1000.0, bf)
        key = "scene.object.scale"
    elif case == "nan":           # coal's BVH build printed Eigen's Jacobi warning 6 times before the line
        (tmp_path / "m.obj").write_text("\n".join([f"v {x} {y} {z}" for x, y, z in bv[:2]] + ["v -0.025 nan -0.025"]
                                                  + [f"v {x} {y} {z}" for x, y, z in bv[3:]]
                                                  + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in bf]) + "\n")
    proc = _plan(tmp_path, obj)
    assert proc.returncode == 2, proc.stderr
    lines = [l for l in proc.stderr.strip().splitlines() if "leaked" not in l]
    assert len(lines) == 1 and lines[0].startswith(f"ompl-infograsp: error: {key}:"), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_mesh_size_and_grid_size_are_checked_when_read(tmp_path: Path) -> None:
    """A mesh must be 5 mm to 2 m after ``scale`` (else: scale named, with the size), and its
    signed-distance grid at most ``MAX_NODES`` nodes (else: sdf_resolution named, with a spacing
    that fits): refused when the file is read, before a grid of 90 million nodes is built."""
    from ompl_infograsp.geometry.mesh_sdf import MAX_NODES, grid_layout
    bv, bf = gen.box((0.3, 0.2, 0.25))
    path = str(_write_obj(tmp_path / "b.obj", bv, bf))
    for scale, word in ((1000.0, "larger"), (0.01, "smaller")):
        with pytest.raises(ConfigError) as e:
            load_mesh(path, scale=scale)
        assert e.value.key == "scene.object.scale" and word in e.value.problem
    assert load_mesh(path, scale=[0.02, 0.02, 0.02]).aabb[1][0] == pytest.approx(0.003)
    with pytest.raises(ConfigError) as e:
        load_mesh(path, sdf_resolution=0.001)
    assert e.value.key == "scene.object.sdf_resolution"
    fit = float(e.value.problem.split("use ")[1].split(" m")[0])
    m = load_mesh(path, sdf_resolution=fit)
    assert np.prod(grid_layout(*m.aabb, fit, m.sdf_margin)[1]) <= MAX_NODES
    for spec, key in (({"shape": "cylinder", "radius": 40}, "scene.object.radius"),
                      ({"shape": "box", "size": [60, 50, 160]}, "scene.object.size[0]")):
        with pytest.raises(ConfigError) as e:
            object_shape(spec)
        assert e.value.key == key


def test_mesh_far_from_its_frame_says_where_it_is(tmp_path: Path) -> None:
    """A file whose vertices sit 2.3 m from its origin (a part exported in assembly coordinates):
    the pre-grasp error said only 'object out of reach' at the configured position; it now says
    where the mesh is and the ``origin`` that centres it."""
    bv, bf = gen.box((0.06, 0.05, 0.16))
    v = bv + [1.0, 2.0, 0.5]
    (tmp_path / "far.obj").write_text("\n".join([f"v {x} {y} {z}" for x, y, z in v]
                                                + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in bf]) + "\n")
    proc = _plan(tmp_path, {"shape": "mesh", "file": "far.obj", "position": [0.5, 0.1, 0.08]})
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    line = proc.stderr.strip()
    assert line.startswith("ompl-infograsp: error: scene.object:") and "\n" not in line, line
    assert "[1.5, 2.1, 0.58]" in line and "origin: {xyz: [-1.0, -2.0, -0.5]}" in line, line
    assert not (tmp_path / "out").exists()


def test_unknown_key_for_shape() -> None:
    with pytest.raises(ConfigError) as e:
        object_shape({"shape": "box", "radius": 0.1})
    assert e.value.key == "scene.object.radius"
    with pytest.raises(ConfigError) as e:
        object_shape({"shape": "teapot"})
    assert e.value.key == "scene.object.shape"


def test_config_records_the_mesh(tmp_path: Path) -> None:
    from ompl_infograsp.run.config import load_config
    cfg = load_config(ROOT / "configs" / "box.yaml")
    d = cfg.to_dict()["scene"]["object"]
    assert d["shape"] == "mesh" and d["file"].endswith("objects/box.obj") and len(d["sha256"]) == 64
    json.dumps(d)


def test_mesh_file_under_the_home_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``file: ~/parts/box.obj`` in a config file is the home folder's file: the config's folder
    was put in front of it ("file not found: <config folder>/~/parts/box.obj")."""
    from ompl_infograsp.run.config import load_config
    import yaml

    home = tmp_path / "home"
    (home / "parts").mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    bv, bf = gen.box((0.05, 0.05, 0.1))
    _write_obj(home / "parts" / "box.obj", bv, bf)
    (tmp_path / "cfgs").mkdir()
    cfg_path = tmp_path / "cfgs" / "c.yaml"
    cfg_path.write_text(yaml.safe_dump({"scene": {"object": {"shape": "mesh", "file": "~/parts/box.obj"}}}))
    cfg = load_config(cfg_path)
    assert cfg.to_dict()["scene"]["object"]["file"] == str(home / "parts" / "box.obj")
    assert cfg.scene.shape().volume == pytest.approx(0.05 * 0.05 * 0.1, rel=1e-6)


def test_recorded_mesh_config_reads_back_with_its_grid(tmp_path: Path) -> None:
    """result.json's ``config`` of a mesh run is a config again: the same grid spacing and margin
    (they were left out, so a re-run or a resumed trials folder used the default 2.5 mm grid on
    the mug's 2 mm), the file checked against the recorded sha256; the grid keys are a mesh's only."""
    from ompl_infograsp.run.config import load_config, parse_config
    cfg = load_config(ROOT / "configs" / "mug.yaml")
    d = json.loads(json.dumps(cfg.to_dict()))
    assert d["scene"]["object"]["sdf_resolution"] == 0.002
    again = parse_config(d)
    assert again == cfg and again.scene.shape().sdf_resolution == 0.002 and again.to_dict() == d
    d["scene"]["object"]["sha256"] = "0" * 64
    with pytest.raises(ConfigError) as e:
        parse_config(d)
    assert e.value.key == "scene.object.sha256" and "changed" in e.value.problem
    with pytest.raises(ConfigError) as e:
        parse_config({"scene": {"object": {"shape": "cylinder", "sdf_resolution": 0.001}}})
    assert e.value.key == "scene.object.sdf_resolution"


def test_judge_grasp_on_a_mesh_uses_coal_normals(tmp_path: Path) -> None:
    """Thumb on one side face of a box mesh, two fingertips on the opposite face: success; all on
    one face: no opposition; a fingertip on the top face is not lateral."""
    from ompl_infograsp.grasp.quality import judge_grasp
    bv, bf = gen.box((0.06, 0.05, 0.18))
    box = load_mesh(str(_write_obj(tmp_path / "box.obj", bv, bf)))
    r = 0.008
    names = ["thumb_tip", "index_tip", "middle_tip", "palm"]
    radii = np.full(4, r)
    R, t = _yaw(0.4), np.array([0.5, 0.1, 0.09])

    def world(local):
        return np.asarray(local) @ R.T + t

    far = [0.0, -0.2, 0.0]
    good = world([[-0.03 - r, 0.0, 0.0], [0.03 + r, 0.01, 0.02], [0.03 + r, -0.01, -0.02], far])
    v = judge_grasp(good, names, radii, R, t, box)
    assert v.success, v.reason
    assert abs(v.opposition_angle - math.pi) < 1e-3
    same = world([[0.03 + r, 0.0, 0.0], [0.03 + r, 0.01, 0.02], [0.03 + r, -0.01, -0.02], far])
    v = judge_grasp(same, names, radii, R, t, box)
    assert not v.success and "opposition" in v.reason
    top = world([[-0.03 - r, 0.0, 0.0], [0.0, 0.0, 0.09 + r], [0.03 + r, -0.01, -0.02], far])
    v = judge_grasp(top, names, radii, R, t, box)
    assert not v.success and "index_tip" in v.cap_contacts


def test_stl_file_loads_and_merges_vertices(tmp_path: Path) -> None:
    """An ASCII STL (every triangle with its own corners) reads as the same closed box."""
    bv, bf = gen.box((0.04, 0.06, 0.08))
    lines = ["solid b"]
    for a, b, c in bf:
        n = np.cross(bv[b] - bv[a], bv[c] - bv[a])
        n /= np.linalg.norm(n)
        lines += [f"facet normal {n[0]:.6f} {n[1]:.6f} {n[2]:.6f}", "outer loop"]
        lines += [f"vertex {x:.6f} {y:.6f} {z:.6f}" for x, y, z in bv[[a, b, c]]]
        lines += ["endloop", "endfacet"]
    (tmp_path / "b.stl").write_text("\n".join(lines + ["endsolid b"]) + "\n")
    m = load_mesh(str(tmp_path / "b.stl"))
    assert len(m.vertices) == 8 and len(m.faces) == 12
    assert math.isclose(m.volume, 0.04 * 0.06 * 0.08, rel_tol=1e-6)


def test_a_surface_written_twice_reads_once(tmp_path: Path) -> None:
    """Every triangle twice in the same order (MeshLab's export of example-robot-data's
    laikago calf.obj does this) was 'not watertight: N edges in more than two'; the repeats are
    dropped. The same triangle the other way round (a double-sided sheet: every edge in 4
    triangles, 2 each way, as where closed parts touch) is still refused: it encloses nothing."""
    bv, bf = gen.box((0.04, 0.06, 0.08))
    m = load_mesh(str(_write_obj(tmp_path / "twice.obj", bv, np.concatenate([bf, bf[:, [1, 2, 0]]]))))
    assert len(m.faces) == 12 and math.isclose(m.volume, 0.04 * 0.06 * 0.08, rel_tol=1e-6)
    with pytest.raises(ConfigError) as e:
        load_mesh(str(_write_obj(tmp_path / "both.obj", bv, np.concatenate([bf, bf[:, [0, 2, 1]]]))))
    assert e.value.key == "scene.object.file" and "encloses no volume" in e.value.problem


def test_an_inside_out_part_is_turned_outwards(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two separate boxes, the second written inside out (a mirrored part of a CAD assembly): the
    file's total volume is still positive, so only the whole mesh used to be checked and the part
    stayed inward: volume 400 - 250 cm^3, the centroid 17 cm off (outside both boxes, where the
    grasp aimed), and the grid read the inside of the second box as outside (+25 mm at its
    centre). Each free-standing part is now turned outwards; a cavity (a part inside another,
    written inwards, or the whole file inverted) stays a cavity."""
    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path / "cache"))
    a, fa = gen.box((0.05, 0.05, 0.16))
    b, fb = gen.box((0.05, 0.05, 0.10))
    ca, cb = np.array([0.0, -0.04, 0.0]), np.array([0.0, 0.04, -0.03])
    v = np.concatenate([a + ca, b + cb])
    path = tmp_path / "pair.obj"
    path.write_text("\n".join([f"v {x} {y} {z}" for x, y, z in v]
                              + [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in np.concatenate([fa, (fb + 8)[:, [0, 2, 1]]])]) + "\n")
    m = load_mesh(str(path), sdf_resolution=0.004, sdf_margin=0.02)
    va, vb = 0.05 * 0.05 * 0.16, 0.05 * 0.05 * 0.10
    assert m.volume == pytest.approx(va + vb, rel=1e-6)
    assert np.allclose(m.centroid, (va * ca + vb * cb) / (va + vb), atol=1e-6)
    assert m.sdf().distance(cb) < -0.02 and m.sdf().distance(ca) < -0.02   # -25 mm (the grid's kink there)
    assert m.sdf().distance(cb + [0.0, 0.0, 0.045]) == pytest.approx(-0.005, abs=1e-3)   # 5 mm under its top
    # a box with a box-shaped cavity: as written (inner part inwards) and with the whole file inverted
    o, fo = gen.box((0.08, 0.08, 0.08))
    i, fi = gen.box((0.06, 0.06, 0.06))
    for name, faces in (("hollow", np.concatenate([fo, (fi + 8)[:, [0, 2, 1]]])),
                        ("inverted", np.concatenate([fo[:, [0, 2, 1]], fi + 8]))):
        p = tmp_path / f"{name}.obj"
        p.write_text("\n".join([f"v {x} {y} {z}" for x, y, z in np.concatenate([o, i])]
                               + [f"f {q + 1} {r + 1} {s + 1}" for q, r, s in faces]) + "\n")
        h = load_mesh(str(p), sdf_resolution=0.004, sdf_margin=0.02)
        assert h.volume == pytest.approx(0.08 ** 3 - 0.06 ** 3, rel=1e-6), name
        assert h.sdf().distance(np.zeros(3)) > 0.025, name          # the cavity is empty (30 mm to its walls)
        assert h.sdf().distance(np.array([0.035, 0.0, 0.0])) < -0.003, name   # in the 1 cm wall (-5 mm)


@pytest.mark.parametrize("name", ["mug", "bracket"])
def test_compiled_grid_step_equals_the_numpy_grid(name: str) -> None:
    """The objective's compiled distance step for a mesh (``kernels.grid_distances`` through
    ``ParticleFrames``) gives the grid's own numpy trilinear values, inside and outside the grid."""
    from ompl_infograsp.geometry.distances import ParticleFrames

    mesh = object_shape({"shape": "mesh", "file": str(OBJECTS / f"{name}.obj"), "sdf_resolution": RESOLUTION[name]},
                        OBJECTS)
    rng = np.random.default_rng(3)
    k = 33
    rot = np.stack([_yaw(a) for a in rng.uniform(-math.pi, math.pi, k)])
    tr = rng.normal(0.0, 0.03, (k, 3))
    centres = rng.uniform(-0.25, 0.25, (40, 6, 3))  # many outside the grid (far field)
    radii = rng.uniform(0.0, 0.02, 6)
    ref = sensor_object_distances(centres, radii, rot, tr, mesh)
    frames = ParticleFrames(rot, tr, mesh)
    pts = centres.reshape(-1, 3).copy()
    out = np.empty((len(pts), k))
    frames.distances(pts, np.tile(radii, 40), len(pts), out)
    assert np.allclose(out.reshape(40, 6, k), ref, rtol=0, atol=1e-12)
    assert (ref > 0.1).any() and (ref < 0.01).any()  # far-field and near-surface points both checked


@pytest.mark.parametrize("cutoff", [0.0, 0.015, 0.05])
def test_grid_step_cutoff_keeps_every_value_up_to_it(cutoff: float) -> None:
    """``ParticleFrames(cutoff=...)`` (what the objective passes: d_max) returns the grid's value
    wherever that is <= cutoff, and a value > cutoff (never below the true distance) elsewhere;
    so h and J (Eq. 3), which read distances only up to d_max, are unchanged."""
    from ompl_infograsp import kernels
    from ompl_infograsp.geometry.distances import ParticleFrames

    mesh = object_shape({"shape": "mesh", "file": str(OBJECTS / "bracket.obj"),
                         "sdf_resolution": RESOLUTION["bracket"]}, OBJECTS)
    rng = np.random.default_rng(11)
    k = 24
    rot = np.stack([_yaw(a) for a in rng.uniform(-0.5, 0.5, k)])
    tr = np.column_stack([rng.normal(0.0, 0.04, k), rng.normal(0.0, 0.003, k), np.zeros(k)])
    pts = rng.uniform(-0.12, 0.12, (300, 3))
    prad = rng.uniform(0.0, 0.012, 300)
    exact, cut = np.empty((300, k)), np.empty((300, k))
    ParticleFrames(rot, tr, mesh).distances(pts, prad, 300, exact)
    ParticleFrames(rot, tr, mesh, cutoff=cutoff).distances(pts, prad, 300, cut)
    near = exact <= cutoff
    assert near.any() and (~near).mean() > 0.3 and (cut != exact).any()   # both cases exercised
    assert np.array_equal(cut[near], exact[near])
    assert np.all(cut[~near] > cutoff)
    assert np.all(cut <= exact + 1e-3)             # a lower bound of the true distance (grid error < 1 mm)
    if cutoff > 0:
        j_exact, j_cut = np.empty(1), np.empty(1)
        starts = np.zeros(1, dtype=np.int64)
        kernels.information_factors(exact, starts, 300, 1.0, 100.0, cutoff, 0.01, 0.0, np.empty(0), j_exact)
        kernels.information_factors(cut, starts, 300, 1.0, 100.0, cutoff, 0.01, 0.0, np.empty(0), j_cut)
        assert j_exact[0] == j_cut[0] and j_exact[0] < 1.0


@pytest.mark.parametrize("cutoff", [0.015, math.inf])
def test_grid_step_rows_with_none_some_or_all_pairs_within_the_cutoff(cutoff: float) -> None:
    """The compiled step takes a different path for a sensor row with no pair within the cutoff
    (bounds only), with every pair within (no compaction) and with some; rows of the three kinds
    in any order give the numpy grid's values (``sensor_object_distances``) wherever those are
    <= cutoff. (A row with every pair within once wrote to the columns of the row before it.)"""
    from ompl_infograsp.geometry.distances import ParticleFrames

    mesh = object_shape({"shape": "mesh", "file": str(OBJECTS / "mug.obj"), "sdf_resolution": RESOLUTION["mug"]},
                        OBJECTS)
    rng = np.random.default_rng(5)
    k = 20
    rot = np.stack([_yaw(a) for a in rng.normal(0.0, 0.2, k)])
    tr = np.column_stack([rng.normal(0.0, 0.03, k), rng.normal(0.0, 0.002, k), np.zeros(k)])
    lo, hi = (np.asarray(v, dtype=float) for v in mesh.aabb)
    centre = 0.5 * (lo + hi)
    kinds = {"all": centre, "none": centre + np.array([0.0, 0.0, 0.5]),
             "some": np.array([hi[0] + 0.01, centre[1], centre[2]])}
    order = rng.permutation(["all", "none", "some"] * 20)
    pts = np.array([kinds[o] for o in order]) + rng.normal(0.0, 0.001, (len(order), 3))
    prad = np.full(len(pts), 0.002)
    ref = sensor_object_distances(pts[:, None, :], prad[:1], rot, tr, mesh)[:, 0, :]
    out = np.full((len(pts), k), np.nan)
    ParticleFrames(rot, tr, mesh, cutoff=cutoff).distances(pts, prad, len(pts), out)
    # which pairs the kernel sends to the grid: bounding-box distance - radius <= cutoff
    local = np.einsum("kji,pj->pki", rot, pts) - np.einsum("kji,kj->ki", rot, tr)[None]
    box = np.linalg.norm(np.maximum(np.abs(local - centre) - 0.5 * (hi - lo), 0.0), axis=2) - prad[:, None]
    to_grid = box <= cutoff
    if math.isfinite(cutoff):
        share = {o: to_grid[order == o].mean(axis=1) for o in kinds}
        assert (share["all"] == 1).all() and (share["none"] == 0).all()
        assert ((share["some"] > 0) & (share["some"] < 1)).mean() > 0.5    # most "some" rows are mixed
    within = ref <= cutoff
    assert np.allclose(out[within], ref[within], rtol=0, atol=1e-12)
    assert np.allclose(out[to_grid], ref[to_grid], rtol=0, atol=1e-12)
    assert np.all(out[~within] > cutoff)


def test_compiled_capsule_step_equals_the_closed_form() -> None:
    from ompl_infograsp.geometry.distances import ParticleFrames

    cap = Capsule(0.03, 0.1)
    rng = np.random.default_rng(4)
    rot = np.stack([_yaw(a) for a in rng.uniform(-math.pi, math.pi, 9)])
    tr = rng.normal(0.0, 0.02, (9, 3))
    centres = rng.uniform(-0.1, 0.1, (20, 3, 3))
    radii = np.array([0.0, 0.01, 0.02])
    ref = sensor_object_distances(centres, radii, rot, tr, cap)
    out = np.empty((60, 9))
    ParticleFrames(rot, tr, cap).distances(centres.reshape(-1, 3).copy(), np.tile(radii, 20), 60, out)
    assert np.allclose(out.reshape(20, 3, 9), ref, rtol=0, atol=1e-12) and (ref < 0).any()


def test_a_grid_build_says_so_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   caplog: pytest.LogCaptureFixture) -> None:
    """A first grid takes up to a minute on a big mesh, silently before: it is logged (INFO,
    with the file, its triangles and nodes, and the cache folder); a cached grid is not. The
    command shows the package's INFO records on stderr, one line each."""
    import logging

    from ompl_infograsp.geometry.mesh_sdf import MeshSDF, grid_layout

    monkeypatch.setenv("OMPL_INFOGRASP_CACHE", str(tmp_path / "cache"))
    bv, bf = gen.box((0.03, 0.04, 0.05))
    m = load_mesh(str(_write_obj(tmp_path / "small.obj", bv, bf)), sdf_resolution=0.005)
    nodes = int(np.prod(grid_layout(m.vertices.min(0), m.vertices.max(0), 0.005, m.sdf_margin)[1]))
    with caplog.at_level(logging.INFO, logger="ompl_infograsp"):
        MeshSDF.for_mesh(m)
        MeshSDF.for_mesh(m)                            # the cache's
    built = [r.getMessage() for r in caplog.records if "signed-distance grid" in r.getMessage()]
    assert len(built) == 1
    assert "small.obj" in built[0] and "12 triangles" in built[0] and f"{nodes:,} nodes" in built[0]
    assert str(tmp_path / "cache") in built[0]
    code = ("import logging; from ompl_infograsp import cli; cli._show_progress(); cli._show_progress(); "
            "logging.getLogger('ompl_infograsp.geometry.mesh_sdf').info('building %s', 'x'); "
            "logging.getLogger('ompl_infograsp.x').debug('not shown')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "ompl-infograsp: building x\n", proc.stderr
