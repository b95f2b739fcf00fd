"""The two-jaw criterion (grasp/quality.py judge_gripper_grasp) on hand-made contact configurations."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.quality import GripperCriterion, gripper_criterion, judge_gripper_grasp
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Box, Cylinder

R0 = 0.009                    # pad sensor radius (the Panda's)
CYL = Cylinder(0.03, 0.2)
T = np.array([0.5, 0.0, 0.1])
NAMES = ("left_pad", "right_pad", "palm_center")
RADII = np.array([R0, R0, 0.015])


def pads(angle_l: float, angle_r: float, gap: float = 0.0, z: float = 0.0, rot=np.eye(3),
         radius: float = 0.03) -> np.ndarray:
    """Pad centres at ``radius + R0 + gap`` from the axis at the given azimuths, palm well away."""
    r = radius + R0 + gap
    pts = [[r * math.cos(a), r * math.sin(a), z] for a in (angle_l, angle_r)] + [[-0.2, 0.0, 0.0]]
    return np.asarray(pts) @ np.asarray(rot).T + T


def judge(pos, shape=CYL, rot=np.eye(3), **kw):
    return judge_gripper_grasp(pos, NAMES, RADII, rot, T, shape, GripperCriterion(("left_pad", "right_pad"), **kw))


def test_antipodal_pads_on_a_cylinder_pass() -> None:
    v = judge(pads(math.pi / 2, -math.pi / 2))
    assert v.success, v.reason
    assert v.lateral_contacts == ("left_pad", "right_pad")
    assert v.opposition_angle == pytest.approx(math.pi, abs=1e-3)
    assert v.max_penetration == pytest.approx(0.0, abs=1e-6)


def test_pads_off_the_diameter_fail_beyond_the_cone() -> None:
    # 130 deg apart on the circle: the chord makes 25 deg with each normal (< 30); 100 deg apart: 40 deg
    ok = judge(pads(math.radians(65), math.radians(-65)))
    assert ok.success, ok.reason
    bad = judge(pads(math.radians(50), math.radians(-50)))
    assert not bad.success and "not antipodal" in bad.reason
    assert math.degrees(bad.opposition_angle) == pytest.approx(100.0, abs=0.5)
    # a narrower cone rejects what 30 deg accepts
    assert not judge(pads(math.radians(70), math.radians(-70)), max_cone_angle=math.radians(10)).success


def test_a_cone_just_past_the_limit_reads_past_it() -> None:
    # pads 59.6 deg either side: the squeeze line is 30.4 deg off each normal, past the 30 deg cone;
    # shown to whole degrees it read "30 deg ... > 30 deg"
    v = judge(pads(math.radians(59.6), math.radians(-59.6)))
    assert not v.success
    assert "squeeze line 30.4 deg from a contact normal > 30.0 deg" in v.reason
    far = judge(pads(math.radians(50), math.radians(-50)))
    assert "squeeze line 40 deg from a contact normal > 30 deg" in far.reason


def test_one_jaw_away_fails() -> None:
    v = judge(pads(math.pi / 2, -math.pi / 2) + np.array([[0, 0, 0], [0, -0.02, 0], [0, 0, 0]]))
    assert not v.success and "jaw right_pad not in lateral contact" in v.reason
    assert v.lateral_contacts == ("left_pad",)


def test_pads_on_the_cap_fail() -> None:
    # both pads above the top face (normal = the axis), touching it
    pos = np.array([[0.01, 0.0, 0.1 + R0], [-0.01, 0.0, 0.1 + R0], [-0.2, 0.0, 0.0]]) + T
    v = judge(pos)
    assert not v.success and "on the cap/rim" in v.reason
    assert set(v.cap_contacts) == {"left_pad", "right_pad"}


def test_deep_penetration_fails_shallow_passes() -> None:
    assert judge(pads(math.pi / 2, -math.pi / 2, gap=-0.004)).success
    v = judge(pads(math.pi / 2, -math.pi / 2, gap=-0.008))
    assert not v.success and "penetration 8.0 mm by left_pad" in v.reason
    # the palm sphere may overlap the object (a detection zone), its centre may not enter it
    ok = pads(math.pi / 2, -math.pi / 2)
    ok[2] = T + [0.03 + 0.007, 0.0, 0.0]          # palm centre 7 mm off the surface, sphere 8 mm in
    assert judge(ok).success
    ok[2] = T + [0.03 - 0.007, 0.0, 0.0]          # palm centre 7 mm inside
    v = judge(ok)
    assert not v.success and "penetration 7.0 mm by palm_center" in v.reason


def test_box_faces_and_a_rotated_object() -> None:
    box = Box((0.06, 0.04, 0.18))
    # pads on the two +-y faces (half width 0.02): antipodal
    on_y = np.array([[0.01, 0.02 + R0, 0.0], [0.01, -0.02 - R0, 0.0], [-0.2, 0.0, 0.0]]) + T
    assert judge(on_y, box).success
    # pads on adjacent faces (+y and +x): normals 90 deg apart -> fail
    adj = np.array([[0.0, 0.02 + R0, 0.0], [0.03 + R0, 0.0, 0.0], [-0.2, 0.0, 0.0]]) + T
    v = judge(adj, box)
    assert not v.success and "not antipodal" in v.reason
    # the object tilted 90 deg about x: the cylinder axis is world y; pads on world +-z are lateral
    c, s = 0.0, 1.0
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)
    assert judge(pads(math.pi / 2, -math.pi / 2, rot=rot), rot=rot).success
    # ... and pads on world +-y (its caps now) are not
    capped = np.array([[0.0, 0.1 + R0, 0.0], [0.0, -0.1 - R0, 0.0], [-0.2, 0.0, 0.0]]) + T
    assert not judge(capped, rot=rot).success


def test_the_panda_description_selects_the_gripper_criterion(tmp_path: Path) -> None:
    panda = load_robot("panda")
    crit = gripper_criterion(panda)
    assert crit is not None and crit.jaw_sensors == ("left_pad", "right_pad")
    assert gripper_criterion(load_robot("ur5_fivefinger")) is None
    bad = tmp_path / "panda.yaml"
    text = panda.spec_path.read_text().replace("criterion: gripper", "criterion: pinch")
    bad.write_text(text.replace("collision: panda_collision.yaml", f"collision: {panda.spec_path.parent}/panda_collision.yaml")
                   .replace("srdf: panda.srdf", f"srdf: {panda.spec_path.parent}/panda.srdf"))
    with pytest.raises(ConfigError, match="grasp.criterion"):
        gripper_criterion(load_robot(bad))
    with pytest.raises(ConfigError, match="grasp.jaws"):
        judge_gripper_grasp(pads(0, math.pi), ("a", "b", "c"), RADII, np.eye(3), T, CYL)
