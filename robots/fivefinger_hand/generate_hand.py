"""Generate ``hand.urdf`` and ``hand_collision.yaml`` for the 15-DOF five-finger hand.

Run ``python robots/fivefinger_hand/generate_hand.py`` after changing a dimension; both files are
written next to this script and committed, so the package never runs this at load time.

Conventions (the hand frame ``hand_base`` is mounted on UR5 ``tool0`` with identity rotation):
  * z: along the fingers (out of the flange); x: palm normal (the side the fingers close to);
  * palm: a box 3 x 9 x 9 cm (x, y, z) from z = 0 to z = 0.09, inner surface at x = +0.015;
  * fingers: 3 flexion joints each about the local +y axis (positive angle curls the finger
    towards +x, i.e. towards the palm side); the four fingers start at the top of the palm with a
    fixed fan ("spread") about the palm normal;
  * thumb: opposed (see THUMB_* below): its CMC joint is low on the index side of the palm; at 0
    the thumb lies abducted sideways in the palm plane, flexing the CMC swings it across the
    palm's inner side (+x) towards the wrist end, MCP/IP flexion then curls it towards the
    fingers, so it closes opposite the finger tips around an object held across the palm;
  * every phalanx is a capsule along its local z from its joint (z = 0) to the next joint (z = L);
    the fingertip frame ``<finger>_tip`` is at z = L of the distal phalanx: the centre of the
    fingertip's end hemisphere, so a tactile sphere of the capsule radius there is the fingertip;
  * ``palm_center``: on the palm's inner surface, z = palm normal (+x of hand_base), x = along the
    fingers (+z of hand_base).

Collision geometry lives in ``hand_collision.yaml`` (coal primitives: URDF has no capsule and
pinocchio's URDF parser does not read one); the URDF's visual tags are cylinders and a box.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

HERE = Path(__file__).resolve().parent
PALM = (0.03, 0.09, 0.09)          # box size x (thickness), y (width), z (length) [m]
FLEX_LIMIT = (0.0, 1.6)            # flexion limits [rad]

FLEX_AXIS = (0.0, 1.0, 0.0)         # flexion axis of the four fingers (local y)


def _fan(angle: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(angle, 0.0, 0.0)  # rotation about the palm normal (x)


# ---------------------------------------------------------------------------------------- thumb
# An opposed thumb (three joints, like a human / Shadow-hand thumb reduced to CMC, MCP, IP):
#   * CMC (thumb_joint1) low on the palm's index side. At 0 the straight thumb lies in the palm
#     plane, abducted sideways (hand_base +y, past the index edge, tilted THUMB_ABDUCTION towards
#     the fingers): out of the way of an object in front of the palm. Flexing it swings the whole
#     thumb out of the palm plane across the palm's inner side (hand_base +x = palm_center +z,
#     tilted THUMB_SWING_TILT towards the wrist), about an axis close to the palm's length (the
#     opposition motion); THUMB_CMC_CONE tilts that axis so the swing is a shallow cone.
#   * MCP, IP (thumb_joint2/3): flexion about local x turned THUMB_FLEX_ANGLE about the bone; once
#     opposed they curl the thumb towards the palm's inner side and the fingers.
# In a side grasp of a cylinder held across the palm (axis along the palm's width) the fingers
# wrap it from the finger side and the opposed thumb from the wrist side: the thumb tip presses on
# the lateral surface opposite the finger tips. grasp.close_fingers detects the opposition joint
# (axis not parallel to the MCP's) and swings it first, then flexes MCP/IP.
# Dimensions chosen by a search (CMC position, directions, limits) on the default scene's
# pre-grasp: thumb contact ~176 deg about the axis from the mean finger contact, > 5 mm clear of
# the UR5 wrist_2/wrist_3 primitives over the whole thumb joint range.
THUMB_BASE = (0.005, 0.025, 0.037)   # CMC joint: low on the palm, index side, mid-thickness
THUMB_ABDUCTION = 0.08               # [rad] open thumb: +y tilted by this towards +z (fingers)
THUMB_SWING_TILT = 0.92              # [rad] CMC swing direction: +x tilted by this towards -z
THUMB_CMC_CONE = 0.09                # [rad] CMC axis tilted out of the plane normal to the bone
THUMB_FLEX_ANGLE = 0.74              # [rad] MCP/IP axis: local x turned by this towards local y
THUMB_LENGTHS = (0.040, 0.028, 0.024)
THUMB_RADIUS = 0.0095
THUMB_LIMITS = ((0.0, 1.0), (0.0, 1.4), (0.0, 1.0))


def _thumb_rotation() -> np.ndarray:
    """Frame of thumb_phalanx1 at q = 0: z along the straight open thumb (in the palm plane),
    x = +x of hand_base (the palm's inner side, where the CMC swings the thumb), y = z x x."""
    t, a = THUMB_ABDUCTION, THUMB_SWING_TILT
    z = np.array([0.0, math.cos(t), math.sin(t)])
    x = np.array([math.cos(a), 0.0, -math.sin(a)])
    x -= z * (x @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _thumb_axes() -> tuple[tuple[float, float, float], ...]:
    """CMC axis (local): y tilted by THUMB_CMC_CONE towards the bone; in hand_base it lies in the
    palm plane. MCP and IP axes: x turned by THUMB_FLEX_ANGLE about the bone."""
    g, b = THUMB_CMC_CONE, THUMB_FLEX_ANGLE
    cmc = (0.0, math.cos(g), math.sin(g))
    flex = (math.cos(b), math.sin(b), 0.0)
    return (cmc, flex, flex)


# name: (base xyz in hand_base, base rotation (3x3), lengths (3,), radius, joint axes (local),
#        joint limits)
FINGERS: dict[str, tuple] = {
    "thumb": (THUMB_BASE, None, THUMB_LENGTHS, THUMB_RADIUS, None, THUMB_LIMITS),
    "index": ((0.0, 0.0285, PALM[2]), _fan(-0.08), (0.045, 0.030, 0.025), 0.009, (FLEX_AXIS,) * 3, (FLEX_LIMIT,) * 3),
    "middle": ((0.0, 0.0095, PALM[2]), _fan(0.0), (0.050, 0.032, 0.026), 0.009, (FLEX_AXIS,) * 3, (FLEX_LIMIT,) * 3),
    "ring": ((0.0, -0.0095, PALM[2]), _fan(0.08), (0.047, 0.030, 0.025), 0.009, (FLEX_AXIS,) * 3, (FLEX_LIMIT,) * 3),
    "little": ((0.0, -0.0285, PALM[2]), _fan(0.16), (0.038, 0.025, 0.022), 0.0085, (FLEX_AXIS,) * 3, (FLEX_LIMIT,) * 3),
}
PALM_CENTER = ((PALM[0] / 2, 0.0, PALM[2] / 2), np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]))


def _f(v) -> str:
    return " ".join(f"{float(x):.12g}" for x in v)


def _inertial(mass: float) -> str:
    i = mass * 1e-4
    return (f'    <inertial><mass value="{mass}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>\n')


def generate() -> tuple[str, dict]:
    """Return the URDF text and the collision overlay (a dict for YAML)."""
    out = ['<?xml version="1.0"?>\n<!-- Generated by generate_hand.py: edit that, not this. -->\n',
           '<robot name="fivefinger_hand">\n', '  <link name="hand_base">\n', _inertial(0.01), '  </link>\n']
    coll: list[dict] = []
    out += ['  <link name="palm">\n', _inertial(0.3),
            f'    <visual><origin xyz="0 0 {PALM[2] / 2}" rpy="0 0 0"/><geometry><box size="{_f(PALM)}"/></geometry></visual>\n',
            '  </link>\n',
            '  <joint name="palm_fixed" type="fixed"><parent link="hand_base"/><child link="palm"/>'
            '<origin xyz="0 0 0" rpy="0 0 0"/></joint>\n']
    coll.append({"link": "palm", "shape": "box", "size": list(PALM), "xyz": [0.0, 0.0, PALM[2] / 2], "rpy": [0.0, 0.0, 0.0]})
    xyz, rot = PALM_CENTER
    out += ['  <link name="palm_center"/>\n',
            f'  <joint name="palm_center_fixed" type="fixed"><parent link="palm"/><child link="palm_center"/>'
            f'<origin xyz="{_f(xyz)}" rpy="{_f(pin.rpy.matrixToRpy(rot))}"/></joint>\n']
    fingers = dict(FINGERS)
    fingers["thumb"] = (THUMB_BASE, _thumb_rotation(), THUMB_LENGTHS, THUMB_RADIUS, _thumb_axes(), THUMB_LIMITS)
    for name, (base, rot, lengths, radius, axes, limits) in fingers.items():
        parent, origin_xyz, origin_rpy = "palm", base, pin.rpy.matrixToRpy(rot)
        for k, (length, axis, (lo, hi)) in enumerate(zip(lengths, axes, limits), start=1):
            link = f"{name}_phalanx{k}"
            out += [f'  <link name="{link}">\n', _inertial(0.02),
                    f'    <visual><origin xyz="0 0 {length / 2:.6g}" rpy="0 0 0"/><geometry>'
                    f'<cylinder radius="{radius}" length="{length}"/></geometry></visual>\n', '  </link>\n',
                    f'  <joint name="{name}_joint{k}" type="revolute"><parent link="{parent}"/><child link="{link}"/>'
                    f'<origin xyz="{_f(origin_xyz)}" rpy="{_f(origin_rpy)}"/><axis xyz="{_f(axis)}"/>'
                    f'<limit lower="{lo}" upper="{hi}" effort="5" velocity="3"/></joint>\n']
            coll.append({"link": link, "shape": "capsule", "radius": radius, "length": length,
                         "xyz": [0.0, 0.0, length / 2], "rpy": [0.0, 0.0, 0.0]})
            parent, origin_xyz, origin_rpy = link, (0.0, 0.0, length), (0.0, 0.0, 0.0)
        out += [f'  <link name="{name}_tip"/>\n',
                f'  <joint name="{name}_tip_fixed" type="fixed"><parent link="{parent}"/><child link="{name}_tip"/>'
                f'<origin xyz="{_f(origin_xyz)}" rpy="0 0 0"/></joint>\n']
    out.append('</robot>\n')
    overlay = {"description": "Collision primitives of the five-finger hand (coal shapes, link frames). "
                              "Generated by generate_hand.py.", "geometries": coll}
    return "".join(out), overlay


def write(folder: Path) -> None:
    """Write ``hand.urdf`` and ``hand_collision.yaml`` into ``folder``."""
    urdf, overlay = generate()
    (folder / "hand.urdf").write_text(urdf)
    (folder / "hand_collision.yaml").write_text(yaml.safe_dump(overlay, sort_keys=False, default_flow_style=None))


if __name__ == "__main__":
    write(HERE)
    print("wrote", HERE / "hand.urdf", "and", HERE / "hand_collision.yaml")
