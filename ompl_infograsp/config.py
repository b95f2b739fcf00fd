"""The YAML run config: parsed, validated and turned into the modules' own option objects.

Structure (unknown keys, types, missing sections) is checked here; value constraints are checked
by the option dataclasses themselves (``BeliefOptions``, ``ObservationModel``,
``ObjectiveWeights``, ``PlannerSpec``, ``GraspOptions``), whose ``ConfigError`` keys are the same
dotted config keys. Every key is documented in the README ("Configuration").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from .belief import BeliefOptions
from .errors import ConfigError
from .grasp import GraspOptions
from .objective import OBJECTIVE_NAMES, ObjectiveWeights
from .observation import ObservationModel
from .planner import PLANNER_TYPES, PlannerSpec, planner_parameters
from .sampling import SamplerOptions
from .scene import Box, Cylinder, Scene, pose_from_xyz_rpy

SECTIONS = ("name", "seed", "robot", "scene", "belief", "observation", "objective", "planner", "sampler", "grasp", "output")


# -- small typed readers ---------------------------------------------------------------------
def _mapping(raw: Any, key: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(key, f"must be a mapping, got {type(raw).__name__}")
    for k in raw:
        if k not in allowed:
            raise ConfigError(f"{key}.{k}" if key else str(k), f"unknown key; valid: {', '.join(allowed)}")
    return raw


def _number(raw: Any, key: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ConfigError(key, f"must be a number, got {raw!r}")
    if not math.isfinite(raw):
        raise ConfigError(key, f"must be finite, got {raw!r}")
    return float(raw)


def _integer(raw: Any, key: str, minimum: int) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise ConfigError(key, f"must be an integer, got {raw!r}")
    if raw < minimum:
        raise ConfigError(key, f"must be >= {minimum}, got {raw}")
    return raw


def _vector(raw: Any, key: str, n: int = 3) -> tuple[float, ...]:
    if not isinstance(raw, (list, tuple)) or len(raw) != n:
        raise ConfigError(key, f"must be a list of {n} numbers, got {raw!r}")
    return tuple(_number(v, f"{key}[{i}]") for i, v in enumerate(raw))


def _string(raw: Any, key: str) -> str:
    if not isinstance(raw, str) or not raw:
        raise ConfigError(key, f"must be a non-empty string, got {raw!r}")
    return raw


def _boolean(raw: Any, key: str) -> bool:
    if not isinstance(raw, bool):
        raise ConfigError(key, f"must be true or false, got {raw!r}")
    return raw


# -- sections ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotSection:
    """``robot``: which description (bundled name or path) and an optional arm start [rad]."""

    description: str = "ur5_fivefinger"
    start: tuple[float, ...] | None = None


@dataclass(frozen=True)
class SceneSection:
    """``scene``: table box and the object (cylinder) at its most likely pose."""

    table_size: tuple[float, float, float] = (1.0, 1.2, 0.05)
    table_position: tuple[float, float, float] = (0.7, 0.0, -0.025)
    object_shape: str = "cylinder"
    object_radius: float = 0.04
    object_height: float = 0.2
    object_position: tuple[float, float, float] = (0.5, 0.1, 0.1)
    object_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def build(self) -> Scene:
        if self.object_shape != "cylinder":
            raise ConfigError("scene.object.shape", f"unknown shape {self.object_shape!r}; valid: cylinder")
        try:
            table = Box(self.table_size)
        except ConfigError as e:
            raise ConfigError("scene.table.size", e.problem) from None
        try:
            obj = Cylinder(self.object_radius, self.object_height)
        except ConfigError as e:
            raise ConfigError(f"scene.object.{e.key.split('.')[-1]}", e.problem) from None
        return Scene(
            table,
            pin.SE3(np.eye(3), np.array(self.table_position)),
            obj,
            pose_from_xyz_rpy(self.object_position, self.object_rpy),
        )


@dataclass(frozen=True)
class OutputSection:
    """``output``: the folder and which pictures to make."""

    dir: str = "out/default"
    figure: bool = True
    html: bool = True


@dataclass(frozen=True)
class RunConfig:
    """A validated run: every section as the option object its module takes."""

    name: str = "default"
    seed: int = 1
    robot: RobotSection = field(default_factory=RobotSection)
    scene: SceneSection = field(default_factory=SceneSection)
    belief: BeliefOptions = field(default_factory=BeliefOptions)
    observation: ObservationModel = field(default_factory=ObservationModel)
    objective: str = "information"
    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    planner: PlannerSpec = field(default_factory=lambda: PlannerSpec(max_milestones=1000))
    sampler: SamplerOptions = field(default_factory=SamplerOptions)
    grasp: GraspOptions = field(default_factory=GraspOptions)
    output: OutputSection = field(default_factory=OutputSection)

    def to_dict(self) -> dict[str, Any]:
        """The validated config, defaults filled in, in the YAML's own shape (for result.json)."""
        s = self.scene
        return {
            "name": self.name,
            "seed": self.seed,
            "robot": {"description": self.robot.description, "start": list(self.robot.start) if self.robot.start else None},
            "scene": {
                "table": {"size": list(s.table_size), "position": list(s.table_position)},
                "object": {
                    "shape": s.object_shape,
                    "radius": s.object_radius,
                    "height": s.object_height,
                    "position": list(s.object_position),
                    "rpy": list(s.object_rpy),
                },
            },
            "belief": {
                "k": self.belief.k,
                "std": list(self.belief.std),
                "axes_yaw": self.belief.axes_yaw,
                "yaw_std": self.belief.yaw_std,
            },
            "observation": {
                "eta": self.observation.eta,
                "lambda": self.observation.lam,
                "d_max": self.observation.d_max,
                "noise_std": self.observation.noise_std,
            },
            "objective": {"name": self.objective, **self.weights.as_dict()},
            "planner": {
                "type": self.planner.type,
                "time": self.planner.time,
                "max_milestones": self.planner.max_milestones,
                "simplify": self.planner.simplify,
                "collision_step": self.planner.collision_step,
                "max_edge": self.planner.max_edge,
                "bounds_margin": self.planner.bounds_margin,
                **self.planner.params,
            },
            "sampler": dataclass_dict(self.sampler),
            "grasp": dataclass_dict(self.grasp),
            "output": {"dir": self.output.dir, "figure": self.output.figure, "html": self.output.html},
        }


def dataclass_dict(obj: Any) -> dict[str, Any]:
    """A dataclass's fields as JSON-ready values (tuples and numpy arrays become lists)."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = v.tolist() if isinstance(v, np.ndarray) else list(v) if isinstance(v, tuple) else v
    return out


def _options(cls: type, raw: dict[str, Any], key: str, rename: dict[str, str] | None = None) -> Any:
    """Build an option dataclass from a mapping, rejecting keys it does not have."""
    rename = rename or {}
    names = tuple(rename.get(f.name, f.name) for f in fields(cls))
    _mapping(raw, key, names)
    inverse = {v: k for k, v in rename.items()}
    kwargs = {inverse.get(k, k): (tuple(v) if isinstance(v, list) else v) for k, v in raw.items()}
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a dataclass check on a wrong type that slipped through
        raise ConfigError(key, str(exc)) from None


def parse_config(raw: Any) -> RunConfig:
    """Validate a loaded YAML document; raise ``ConfigError`` naming the first bad key."""
    raw = _mapping(raw, "", SECTIONS)
    name = _string(raw.get("name", "default"), "name")
    seed = _integer(raw.get("seed", 1), "seed", 0)

    r = _mapping(raw.get("robot"), "robot", ("description", "start"))
    robot = RobotSection(
        description=_string(r.get("description", "ur5_fivefinger"), "robot.description"),
        start=_vector(r["start"], "robot.start", 6) if r.get("start") is not None else None,
    )

    sc = _mapping(raw.get("scene"), "scene", ("table", "object"))
    t = _mapping(sc.get("table"), "scene.table", ("size", "position"))
    o = _mapping(sc.get("object"), "scene.object", ("shape", "radius", "height", "position", "rpy"))
    d = SceneSection()
    scene = SceneSection(
        table_size=_vector(t.get("size", list(d.table_size)), "scene.table.size"),
        table_position=_vector(t.get("position", list(d.table_position)), "scene.table.position"),
        object_shape=_string(o.get("shape", d.object_shape), "scene.object.shape"),
        object_radius=_number(o.get("radius", d.object_radius), "scene.object.radius"),
        object_height=_number(o.get("height", d.object_height), "scene.object.height"),
        object_position=_vector(o.get("position", list(d.object_position)), "scene.object.position"),
        object_rpy=_vector(o.get("rpy", list(d.object_rpy)), "scene.object.rpy"),
    )
    scene.build()  # value checks (positive sizes, known shape) with the scene's own rules

    b = _mapping(raw.get("belief"), "belief", ("k", "std", "axes_yaw", "yaw_std"))
    if "std" in b:
        _vector(b["std"], "belief.std")
    belief = _options(BeliefOptions, {**b, "seed": seed}, "belief")

    observation = _options(ObservationModel, _mapping(raw.get("observation"), "observation", ("eta", "lambda", "d_max", "noise_std")), "observation", {"lam": "lambda"})

    obj_raw = dict(_mapping(raw.get("objective"), "objective", ("name",) + tuple(f.name for f in fields(ObjectiveWeights))))
    objective = obj_raw.pop("name", "information")
    if objective not in OBJECTIVE_NAMES:
        raise ConfigError("objective.name", f"unknown objective {objective!r}; valid: {', '.join(OBJECTIVE_NAMES)}")
    weights = _options(ObjectiveWeights, obj_raw, "objective")

    p_raw = raw.get("planner") or {}
    if not isinstance(p_raw, dict):
        raise ConfigError("planner", f"must be a mapping, got {type(p_raw).__name__}")
    p_raw = dict(p_raw)
    ptype = p_raw.pop("type", "geometric::PRMstar")
    if not isinstance(ptype, str):
        raise ConfigError("planner.type", f"must be a string like geometric::PRMstar, got {ptype!r}")
    spec_kwargs = {k: p_raw.pop(k) for k in ("time", "max_milestones", "simplify", "collision_step", "max_edge", "bounds_margin") if k in p_raw}
    if "max_milestones" not in spec_kwargs:
        spec_kwargs["max_milestones"] = 1000
    planner = PlannerSpec(type=ptype, params=p_raw, **spec_kwargs)

    sampler = _options(SamplerOptions, _mapping(raw.get("sampler"), "sampler", tuple(f.name for f in fields(SamplerOptions))), "sampler")

    grasp = _options(GraspOptions, _mapping(raw.get("grasp"), "grasp", tuple(f.name for f in fields(GraspOptions))), "grasp")

    out = _mapping(raw.get("output"), "output", ("dir", "figure", "html"))
    output = OutputSection(
        dir=_string(out.get("dir", "out/" + name), "output.dir"),
        figure=_boolean(out.get("figure", True), "output.figure"),
        html=_boolean(out.get("html", True), "output.html"),
    )
    return RunConfig(name, seed, robot, scene, belief, observation, objective, weights, planner, sampler, grasp, output)


def apply_overrides(
    raw: dict[str, Any],
    seed: int | None = None,
    planner: str | None = None,
    objective: str | None = None,
    time: float | None = None,
    out: str | None = None,
) -> dict[str, Any]:
    """The command line's ``--seed/--planner/--objective/--time/--out`` applied to a raw config.

    ``--planner NAME`` (``PRMstar`` or ``geometric::PRMstar``) keeps only the flat parameters
    the new planner has.
    """
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in (raw or {}).items()}
    if seed is not None:
        raw["seed"] = seed
    if planner is not None:
        ptype = planner if planner.startswith("geometric::") else f"geometric::{planner}"
        p = dict(raw.get("planner") or {})
        p["type"] = ptype
        name = ptype.split("::", 1)[1]
        if name in PLANNER_TYPES:
            valid = set(planner_parameters(name)) | {"type", "time", "max_milestones", "simplify", "collision_step", "max_edge", "bounds_margin"}
            p = {k: v for k, v in p.items() if k in valid}
        raw["planner"] = p
    if objective is not None:
        raw["objective"] = {**(raw.get("objective") or {}), "name": objective}
    if time is not None:
        raw["planner"] = {**(raw.get("planner") or {}), "time": time}
    if out is not None:
        raw["output"] = {**(raw.get("output") or {}), "dir": out}
    return raw


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file; a missing file or bad YAML is a ConfigError naming it."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("config", f"file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError("config", f"not valid YAML{where}: {p}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("config", f"must be a mapping of sections, got {type(data).__name__}")
    return data


def load_config(path: str | Path, **overrides: Any) -> RunConfig:
    """Load, override (see :func:`apply_overrides`) and validate a run config."""
    return parse_config(apply_overrides(load_yaml(path), **overrides))
