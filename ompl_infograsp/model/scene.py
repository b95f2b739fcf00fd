"""Scene: a table (box) and the object to grasp (cylinder, ...) at an SE(3) pose.

Shapes are frozen dataclasses validated on construction (``ConfigError`` naming the field); each
has ``to_coal()`` for the coal geometry. Add a shape by giving it ``to_coal()`` and, if it is to
be an object, a closed-form distance in ``distances.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Union

import coal
import numpy as np
import pinocchio as pin

from .. import validate
from ..errors import ConfigError


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder, axis = local z, centred on its frame origin."""

    kind: ClassVar[str] = "cylinder"

    radius: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", validate.number("radius", self.radius, lo=0.0, lo_open=True))
        object.__setattr__(self, "height", validate.number("height", self.height, lo=0.0, lo_open=True))

    def to_coal(self) -> coal.Cylinder:
        """The coal geometry (coal.Cylinder takes radius and full length)."""
        return coal.Cylinder(self.radius, self.height)


@dataclass(frozen=True)
class Box:
    """A box of full side lengths ``size`` (x, y, z), centred on its frame origin."""

    kind: ClassVar[str] = "box"

    size: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "size", validate.vector("size", self.size, 3, lo=0.0, lo_open=True))

    def to_coal(self) -> coal.Box:
        return coal.Box(*self.size)


@dataclass(frozen=True)
class Sphere:
    """A solid sphere centred on its frame origin."""

    kind: ClassVar[str] = "sphere"

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", validate.number("radius", self.radius, lo=0.0, lo_open=True))

    def to_coal(self) -> coal.Sphere:
        return coal.Sphere(self.radius)


Shape = Union[Cylinder, Box, Sphere]


def _check_pose(key: str, pose: pin.SE3) -> pin.SE3:
    if not isinstance(pose, pin.SE3):
        raise ConfigError(key, f"must be a pinocchio.SE3, got {type(pose).__name__}")
    if not (np.all(np.isfinite(pose.translation)) and np.all(np.isfinite(pose.rotation))):
        raise ConfigError(key, "must have finite translation and rotation")
    r = pose.rotation
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0.0:
        raise ConfigError(key, "rotation must be a proper rotation matrix")
    return pose


def coal_transform(pose: pin.SE3) -> coal.Transform3s:
    """The coal transform of a pinocchio placement (its rotation and translation, contiguous)."""
    return coal.Transform3s(np.ascontiguousarray(pose.rotation), np.ascontiguousarray(pose.translation))


def pose_from_xyz_rpy(xyz: tuple[float, float, float] | np.ndarray,
                      rpy: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
                      key: str = "position") -> pin.SE3:
    """An SE3 from a position and roll-pitch-yaw [rad]; ConfigError naming ``key`` (``rpy``) if
    either is not 3 finite numbers."""
    p = np.array(validate.vector(key, xyz, 3))
    a = validate.vector("rpy", rpy, 3)
    return pin.SE3(pin.rpy.rpyToMatrix(*a), p)


@dataclass(frozen=True)
class Scene:
    """The table and the object at its most likely pose p^1."""

    table_shape: Box
    table_pose: pin.SE3
    object_shape: Cylinder          # or Box, Sphere, shapes.Capsule, shapes.Mesh
    object_pose: pin.SE3
    extra: tuple[tuple[Shape, pin.SE3], ...] = field(default=())   # further static obstacles

    def __post_init__(self) -> None:
        if not isinstance(self.table_shape, Box):
            raise ConfigError("table_shape", f"must be a Box, got {type(self.table_shape).__name__}")
        from .shapes import Capsule, Mesh
        if not isinstance(self.object_shape, (Cylinder, Box, Sphere, Capsule, Mesh)):
            raise ConfigError("object_shape", f"must be a Cylinder, Box, Sphere, Capsule or Mesh, "
                              f"got {type(self.object_shape).__name__}")
        _check_pose("table_pose", self.table_pose)
        _check_pose("object_pose", self.object_pose)
        for i, (shape, pose) in enumerate(self.extra):
            if not hasattr(shape, "to_coal"):
                raise ConfigError(f"extra[{i}]", "shape must have to_coal()")
            _check_pose(f"extra[{i}].pose", pose)

    @property
    def table_top_z(self) -> float:
        """World z of the table's top face (for an axis-aligned table)."""
        return float(self.table_pose.translation[2] + self.table_shape.size[2] / 2.0)

    def with_object_pose(self, pose: pin.SE3) -> "Scene":
        """A copy with the object at another pose."""
        return Scene(self.table_shape, self.table_pose, self.object_shape, pose, self.extra)


def default_scene(table_top_z: float = 0.0) -> Scene:
    """Table top at z = ``table_top_z``: a 1.0 x 1.2 x 0.05 m box in front of the robot (x from
    0.2 to 1.2 m, not under its base); a cylinder r = 0.04, h = 0.2 standing on it at
    (0.5, 0.1, top + 0.1)."""
    table = Box((1.0, 1.2, 0.05))
    table_pose = pin.SE3(np.eye(3), np.array([0.7, 0.0, table_top_z - 0.025]))
    obj = Cylinder(0.04, 0.2)
    obj_pose = pin.SE3(np.eye(3), np.array([0.5, 0.1, table_top_z + 0.1]))
    return Scene(table, table_pose, obj, obj_pose)
