"""Tests of the geometric grasp criterion (ompl_infograsp.grasp.quality) on the real
scene.Cylinder and distances modules."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ompl_infograsp.belief.particles import rot_z
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.quality import GraspCriterion, GraspVerdict, judge_grasp
from ompl_infograsp.model.scene import Cylinder

CYL = Cylinder(radius=0.03, height=0.12)
RHO = 0.008
NAMES = ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip", "palm")
RADII = np.full(len(NAMES), RHO)
R_TRUE = rot_z(0.4)
T_TRUE = np.array([0.5, 0.1, 0.06])
FAR = (0.0, 0.0, 0.2)   # (azimuth deg, z, gap): 20 cm off the surface


def _place(azimuth_deg: float, z: float, gap: float) -> np.ndarray:
    """World centre of a sensor sphere whose surface is ``gap`` off the lateral surface at
    ``azimuth_deg`` about the axis and height ``z`` (object frame)."""
    r = CYL.radius + RHO + gap
    a = math.radians(azimuth_deg)
    return R_TRUE @ np.array([r * math.cos(a), r * math.sin(a), z]) + T_TRUE


def _judge(spec: dict[str, tuple[float, float, float]],
           options: GraspCriterion | None = None) -> GraspVerdict:
    pos = np.array([_place(*spec.get(n, FAR)) for n in NAMES])
    return judge_grasp(pos, NAMES, RADII, R_TRUE, T_TRUE, CYL, options)


GOOD = {"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (170.0, 0.02, 0.001),
        "middle_tip": (190.0, -0.01, -0.002)}


def test_good_grasp_thumb_opposing_two_fingers() -> None:
    v = _judge(GOOD)
    assert v.success, v.reason
    assert v.reason == "ok"
    assert set(v.lateral_contacts) == {"thumb_tip", "index_tip", "middle_tip"}
    assert v.touching == v.lateral_contacts and v.cap_contacts == ()
    assert v.opposition_angle == pytest.approx(math.pi, abs=1e-9)
    assert v.max_penetration == pytest.approx(0.002, abs=1e-9)
    assert v.deepest_sensor == "middle_tip"


def test_good_grasp_with_four_fingers_and_small_penetration() -> None:
    spec = dict(GOOD, ring_tip=(150.0, -0.03, -0.004), little_tip=(210.0, -0.05, 0.004))
    v = _judge(spec)
    assert v.success, v.reason
    assert len(v.lateral_contacts) == 5


def test_all_on_one_side_fails_opposition() -> None:
    v = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (30.0, 0.0, 0.0),
                "middle_tip": (-30.0, 0.0, 0.0)})
    assert not v.success
    assert "opposition" in v.reason
    assert v.opposition_angle == pytest.approx(0.0, abs=1e-9)


def test_opposition_threshold_is_120_degrees() -> None:
    ok = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (115.0, 0.0, 0.0),
                 "middle_tip": (135.0, 0.0, 0.0)})               # mean at 125 deg
    bad = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (105.0, 0.0, 0.0),
                  "middle_tip": (125.0, 0.0, 0.0)})              # mean at 115 deg
    assert ok.success, ok.reason
    assert math.degrees(ok.opposition_angle) == pytest.approx(125.0)
    assert not bad.success and "opposition" in bad.reason
    assert math.degrees(bad.opposition_angle) == pytest.approx(115.0)
    loose = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (105.0, 0.0, 0.0),
                    "middle_tip": (125.0, 0.0, 0.0)},
                   GraspCriterion(min_opposition=math.radians(110.0)))
    assert loose.success


def test_finger_directions_that_cancel_have_no_opposition() -> None:
    v = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (90.0, 0.0, 0.0),
                "middle_tip": (270.0, 0.0, 0.0)})
    assert not v.success
    assert math.isnan(v.opposition_angle)
    assert "undefined" in v.reason


def test_too_few_contacts() -> None:
    one_finger = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (180.0, 0.0, 0.0)})
    assert not one_finger.success and "1 finger(s)" in one_finger.reason
    no_thumb = _judge({"index_tip": (180.0, 0.0, 0.0), "middle_tip": (170.0, 0.0, 0.0),
                       "ring_tip": (190.0, 0.0, 0.0)})
    assert not no_thumb.success and "thumb" in no_thumb.reason
    # The palm is not a fingertip: thumb + one finger + palm is still too few fingers.
    palm = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (180.0, 0.0, 0.0),
                   "palm": (180.0, 0.03, 0.0)})
    assert not palm.success and "palm" in palm.touching


def test_deep_penetration_fails() -> None:
    v = _judge(dict(GOOD, index_tip=(170.0, 0.0, -0.008)))
    assert not v.success
    assert v.max_penetration == pytest.approx(0.008, abs=1e-9)
    assert v.deepest_sensor == "index_tip"
    assert "penetration" in v.reason
    # Any sensor counts, not only the contacts the criterion needs.
    palm = _judge(dict(GOOD, palm=(90.0, 0.0, -0.02)))
    assert not palm.success and palm.deepest_sensor == "palm"
    # At the tolerance it still passes; a stricter tolerance rejects it.
    edge = dict(GOOD, index_tip=(170.0, 0.0, -0.005))
    assert _judge(edge).success
    assert not _judge(edge, GraspCriterion(penetration_tol=0.003)).success


def test_contacts_on_the_cap_do_not_count() -> None:
    top = 0.5 * CYL.height + RHO
    cap = {}
    for name, az in (("thumb_tip", 0.0), ("index_tip", 170.0), ("middle_tip", 190.0)):
        a = math.radians(az)
        local = np.array([0.02 * math.cos(a), 0.02 * math.sin(a), top])   # sitting on the cap
        cap[name] = local
    pos = np.array([R_TRUE @ cap[n] + T_TRUE if n in cap else _place(*FAR) for n in NAMES])
    v = judge_grasp(pos, NAMES, RADII, R_TRUE, T_TRUE, CYL)
    assert not v.success
    assert set(v.cap_contacts) == {"thumb_tip", "index_tip", "middle_tip"}
    assert v.lateral_contacts == ()
    assert "cap" in v.reason
    # Same azimuths on the lateral surface but above the top: not lateral either.
    above = {n: (az, 0.5 * CYL.height + 0.003, 0.0) for n, (az, _, _) in GOOD.items()}
    assert not _judge(above).success
    # cap_margin: lateral contacts 1 cm below the rim pass by default, fail with a 2 cm margin.
    near_rim = {n: (az, 0.5 * CYL.height - 0.01, 0.0) for n, (az, _, _) in GOOD.items()}
    assert _judge(near_rim).success
    assert not _judge(near_rim, GraspCriterion(cap_margin=0.02)).success


def test_fingers_far_away_fail() -> None:
    v = _judge({"thumb_tip": (0.0, 0.0, 0.0), "index_tip": (170.0, 0.0, 0.03),
                "middle_tip": (190.0, 0.0, 0.03)})
    assert not v.success
    assert v.touching == ("thumb_tip",)
    far = _judge({})
    assert not far.success and far.touching == () and far.max_penetration == 0.0
    assert far.deepest_sensor is None and math.isnan(far.opposition_angle)
    # Just outside the contact tolerance (6 mm > 5 mm) is not touching.
    gap = _judge(dict(GOOD, index_tip=(170.0, 0.0, 0.006)))
    assert not gap.success and "index_tip" not in gap.touching


def test_judged_on_the_true_pose_not_a_shifted_one() -> None:
    pos = np.array([_place(*GOOD.get(n, FAR)) for n in NAMES])
    assert judge_grasp(pos, NAMES, RADII, R_TRUE, T_TRUE, CYL).success
    # The same hand posture against an object 2 cm off along x fails.
    shifted = judge_grasp(pos, NAMES, RADII, R_TRUE, T_TRUE + [0.02, 0.0, 0.0], CYL)
    assert not shifted.success


def test_custom_sensor_names() -> None:
    pos = np.array([_place(*GOOD.get(n, FAR)) for n in NAMES])
    names = ("t", "i", "m", "r", "l", "palm")
    with pytest.raises(ConfigError) as err:
        judge_grasp(pos, names, RADII, R_TRUE, T_TRUE, CYL)
    assert err.value.key == "grasp_quality.thumb_sensor"
    opts = GraspCriterion(thumb_sensor="t", finger_sensors=("i", "m", "r", "l"))
    assert judge_grasp(pos, names, RADII, R_TRUE, T_TRUE, CYL, opts).success
    with pytest.raises(ConfigError):
        judge_grasp(pos, names, RADII, R_TRUE, T_TRUE, CYL,
                    GraspCriterion(thumb_sensor="t", finger_sensors=("x",)))
    with pytest.raises(ValueError):
        judge_grasp(pos[:3], names, RADII, R_TRUE, T_TRUE, CYL)


@pytest.mark.parametrize("kwargs, key", [
    ({"contact_tol": -0.001}, "grasp_quality.contact_tol"),
    ({"penetration_tol": float("inf")}, "grasp_quality.penetration_tol"),
    ({"min_fingers": 0}, "grasp_quality.min_fingers"),
    ({"min_fingers": 2.5}, "grasp_quality.min_fingers"),
    ({"min_opposition": 4.0}, "grasp_quality.min_opposition"),
    ({"cap_margin": -1.0}, "grasp_quality.cap_margin"),
    ({"thumb_sensor": ""}, "grasp_quality.thumb_sensor"),
    ({"finger_sensors": "index_tip"}, "grasp_quality.finger_sensors"),
    ({"finger_sensors": ("thumb_tip", "index_tip")}, "grasp_quality.finger_sensors"),
])
def test_options_validated(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        GraspCriterion(**kwargs)
    assert err.value.key == key


def test_tactile_grasp_check_hand_and_gripper():
    """Thumb + min_fingers fingertips for the hand; both jaw pads for a gripper (the robot's own
    readings, no true pose)."""
    from ompl_infograsp.grasp.quality import GraspCriterion, tactile_grasp_check
    from ompl_infograsp.model.robot import load_robot

    hand = load_robot("ur5_fivefinger")
    names = list(hand.sensor_names)

    def touched(*on):
        return np.array([n in on for n in names])

    tips = [n for n in names if n.endswith("_tip") and n != "thumb_tip"]
    assert tactile_grasp_check(hand, touched("thumb_tip", tips[0], tips[1]))
    assert not tactile_grasp_check(hand, touched(tips[0], tips[1], tips[2]))        # no thumb
    assert not tactile_grasp_check(hand, touched("thumb_tip", tips[0]))             # one finger
    assert tactile_grasp_check(hand, touched("thumb_tip", tips[0]), GraspCriterion(min_fingers=1))
    with pytest.raises(ValueError):
        tactile_grasp_check(hand, np.ones(len(names) + 1, bool))
    panda = load_robot(str(Path(__file__).resolve().parents[2] / "robots" / "panda" / "panda.yaml"))
    pads = [n for n in panda.sensor_names if n.endswith("_pad")]
    on = np.array([n in pads for n in panda.sensor_names])
    assert len(pads) == 2 and tactile_grasp_check(panda, on)
    assert not tactile_grasp_check(panda, np.array([n == pads[0] for n in panda.sensor_names]))
