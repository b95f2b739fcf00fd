"""The YAML run config: parsed, validated and turned into the modules' own option objects.

Structure (unknown keys, types, missing sections) is checked here; value constraints are checked
by the option dataclasses themselves (``BeliefOptions``, ``ObservationModel``,
``ObjectiveWeights``, ``PlannerSpec``, ``GraspOptions``, ...), all with the rules of
:mod:`ompl_infograsp.validate`, whose ``ConfigError`` keys are the same dotted config keys. Every key is documented in the README ("Configuration").
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from ..belief.particles import BeliefOptions
from .. import validate
from ..errors import ConfigError
from ..belief.filter import FilterOptions
from ..grasp.options import GraspOptions
from ..grasp.quality import GraspCriterion
from ..planning.objective import OBJECTIVE_NAMES, ObjectiveWeights
from ..belief.observation import ObservationModel
from ..planning.planner import PLANNER_TYPES, PlannerSpec, planner_parameters
from ..planning.roadmap import ReplanOptions
from ..planning.sampler import SamplerOptions
from ..planning.smoothing import SmoothingOptions
from ..planning.timing import TimingOptions
from ..model.scene import Box, Cylinder, Scene, coal_transform, pose_from_xyz_rpy
from .trial_options import TrialOptions
from ..sim.options import SimOptions
from ..model.shapes import COMMON_KEYS, object_record, object_shape

SECTIONS = ("name", "seed", "robot", "scene", "belief", "observation", "objective", "planner", "sampler", "grasp",
            "trials", "replan", "filter", "grasp_quality", "smoothing", "timing", "simulation", "output")
#: ReplanOptions fields set from the config's ``replan`` section (``max_edge`` is the planner's).
REPLAN_KEYS = ("connect_k", "check_step", "max_lazy_rounds")


# -- small typed readers ---------------------------------------------------------------------
def _mapping(raw: Any, key: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(key, f"must be a mapping, got {type(raw).__name__}")
    for k in raw:
        if k not in allowed:
            # as the file spells it: a YAML `null:` / `yes:` key was named None / True
            name = "null" if k is None else "true" if k is True else "false" if k is False else k
            raise ConfigError(f"{key}.{name}" if key else str(name), f"unknown key; valid: {', '.join(allowed)}")
    return raw


# -- sections ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotSection:
    """``robot``: which description (bundled name or path) and an optional arm start [rad]."""

    description: str = "ur5_fivefinger"
    start: tuple[float, ...] | None = None


@dataclass(frozen=True)
class SceneSection:
    """``scene``: table box and the object at its most likely pose.

    ``object_spec`` is the ``scene.object`` mapping without position/rpy (shape and its keys,
    :func:`ompl_infograsp.model.shapes.object_shape`); ``base_dir`` the folder a mesh ``file`` is
    relative to (the config file's). The shape is built once and kept (a mesh is read once).
    """

    table_size: tuple[float, float, float] = (1.0, 1.2, 0.05)
    table_position: tuple[float, float, float] = (0.7, 0.0, -0.025)
    object_shape: str = "cylinder"
    object_radius: float = 0.04
    object_height: float = 0.2
    object_position: tuple[float, float, float] = (0.5, 0.1, 0.1)
    object_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    object_spec: dict[str, Any] | None = field(default=None, compare=False)
    base_dir: str | None = field(default=None, compare=False)
    _built: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def shape(self) -> Any:
        """The object's shape (built and validated on first use)."""
        if "shape" not in self._built:
            spec = self.object_spec if self.object_spec is not None else {
                "shape": self.object_shape, "radius": self.object_radius, "height": self.object_height}
            try:
                self._built["shape"] = object_shape(spec, Path(self.base_dir) if self.base_dir else None)
            except ConfigError as e:
                key = e.key if e.key.startswith("scene.") else f"scene.object.{e.key.split('.')[-1]}"
                raise ConfigError(key, e.problem) from None
        return self._built["shape"]

    def build(self) -> Scene:
        try:
            table = Box(self.table_size)
        except ConfigError as e:
            raise ConfigError("scene.table.size", e.problem) from None
        obj = self.shape()
        scene = Scene(
            table,
            pin.SE3(np.eye(3), np.array(self.table_position)),
            obj,
            pose_from_xyz_rpy(self.object_position, self.object_rpy),
        )
        _check_not_in_table(scene)
        return scene


#: How far [m] the object may reach into the table (a mesh's float32 vertices, rounding in a config)
TABLE_PENETRATION_TOL = 1e-3


def _check_not_in_table(scene: Scene) -> None:
    """The object at p^1 must rest on or above the table, not in it: an object placed with its
    bottom below the table top (its centre given as its base, say) made the pre-grasp search fail
    with 'every IK solution collides ... the table' and a hint to grasp from the top.
    ``ConfigError("scene.object.position")`` with the depth and the z that sets it on the table."""
    import coal

    from ..model.shapes import support

    R, t = scene.object_pose.rotation, scene.object_pose.translation
    lowest = -support(scene.object_shape, R, t, np.array([0.0, 0.0, -1.0]))
    top = scene.table_top_z
    depth = top - lowest
    if depth <= TABLE_PENETRATION_TOL:
        return
    res = coal.CollisionResult()
    if not coal.collide(scene.table_shape.to_coal(), coal_transform(scene.table_pose), scene.object_shape.to_coal(),
                        coal_transform(scene.object_pose), coal.CollisionRequest(), res):
        return                                       # beside or under the table, not in it
    raise ConfigError("scene.object.position",
                      f"the object reaches {depth * 100:.1f} cm into the table (its lowest point at z = "
                      f"{lowest:.3f}, the table top at z = {top:.3f}); z = {float(t[2]) + depth:.4g} sets it on the table")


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
    trials: TrialOptions = field(default_factory=TrialOptions)
    replan: ReplanOptions = field(default_factory=ReplanOptions)
    filter: FilterOptions = field(default_factory=FilterOptions)
    grasp_quality: GraspCriterion = field(default_factory=GraspCriterion)
    output: OutputSection = field(default_factory=OutputSection)
    simulation: SimOptions = field(default_factory=SimOptions)
    smoothing: SmoothingOptions = field(default_factory=SmoothingOptions)
    timing: TimingOptions = field(default_factory=TimingOptions)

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
                    **{k: v for k, v in object_record(s.shape()).items() if k not in ("uri", "vertices", "faces")},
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
            "trials": dataclass_dict(self.trials),
            "replan": {k: getattr(self.replan, k) for k in REPLAN_KEYS},
            "filter": dataclass_dict(self.filter),
            "grasp_quality": dataclass_dict(self.grasp_quality),
            "simulation": dataclass_dict(self.simulation),
            "smoothing": dataclass_dict(self.smoothing),
            "timing": dataclass_dict(self.timing),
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


def parse_config(raw: Any, base_dir: str | Path | None = None) -> RunConfig:
    """Validate a loaded YAML document; raise ``ConfigError`` naming the first bad key.
    ``base_dir``: the folder relative mesh files are read from (the config file's; default the
    working directory)."""
    raw = _mapping(raw, "", SECTIONS)
    name = validate.string("name", raw.get("name", "default"))
    if any(not c.isprintable() for c in name):
        raise ConfigError("name", f"must be a one-line printable label, got {name!r}")
    seed = validate.integer("seed", raw.get("seed", 1), lo=0, hi=2**32 - 1)

    r = _mapping(raw.get("robot"), "robot", ("description", "start"))
    robot = RobotSection(
        description=validate.string("robot.description", r.get("description", "ur5_fivefinger")),
        start=validate.vector("robot.start", r["start"], len(r["start"]) if isinstance(r["start"], (list, tuple)) and r["start"] else 6) if r.get("start") is not None else None,  # length: checked against the robot
    )

    sc = _mapping(raw.get("scene"), "scene", ("table", "object"))
    t = _mapping(sc.get("table"), "scene.table", ("size", "position"))
    o = _mapping(sc.get("object"), "scene.object",
                 tuple(dict.fromkeys(("radius", "height", "size", "file", "scale", "origin", "sdf_resolution",
                                      "sdf_margin", "sha256") + COMMON_KEYS)))
    d = SceneSection()
    spec = {k: v for k, v in o.items() if k not in ("position", "rpy")}
    scene = SceneSection(
        table_size=validate.vector("scene.table.size", t.get("size", list(d.table_size)), 3),
        table_position=validate.vector("scene.table.position", t.get("position", list(d.table_position)), 3),
        object_shape=validate.string("scene.object.shape", o.get("shape", d.object_shape)),
        object_radius=validate.number("scene.object.radius", o.get("radius", d.object_radius)),
        object_height=validate.number("scene.object.height", o.get("height", d.object_height)),
        object_position=validate.vector("scene.object.position", o.get("position", list(d.object_position)), 3),
        object_rpy=validate.vector("scene.object.rpy", o.get("rpy", list(d.object_rpy)), 3),
        object_spec=spec,
        base_dir=str(base_dir) if base_dir is not None else None,
    )
    scene.build()  # value checks (positive sizes, known shape, a readable closed mesh)

    b = _mapping(raw.get("belief"), "belief", ("k", "std", "axes_yaw", "yaw_std"))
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

    trials = _options(TrialOptions, _mapping(raw.get("trials"), "trials", tuple(f.name for f in fields(TrialOptions))), "trials")
    replan = _options(ReplanOptions, _mapping(raw.get("replan"), "replan", REPLAN_KEYS), "replan")
    filter_options = _options(FilterOptions, _mapping(raw.get("filter"), "filter", tuple(f.name for f in fields(FilterOptions))), "filter")
    quality = _options(GraspCriterion, _mapping(raw.get("grasp_quality"), "grasp_quality",
                                                tuple(f.name for f in fields(GraspCriterion))), "grasp_quality")

    simulation = _options(SimOptions, _mapping(raw.get("simulation"), "simulation",
                                               tuple(f.name for f in fields(SimOptions))), "simulation")
    smoothing = _options(SmoothingOptions, _mapping(raw.get("smoothing"), "smoothing",
                                                    tuple(f.name for f in fields(SmoothingOptions))), "smoothing")
    timing = _options(TimingOptions, _mapping(raw.get("timing"), "timing", tuple(f.name for f in fields(TimingOptions))), "timing")

    out = _mapping(raw.get("output"), "output", ("dir", "figure", "html"))
    output = OutputSection(
        dir=validate.string("output.dir", out.get("dir", "out/" + folder_name(name))),
        figure=validate.boolean("output.figure", out.get("figure", True)),
        html=validate.boolean("output.html", out.get("html", True)),
    )
    return RunConfig(name, seed, robot, scene, belief, observation, objective, weights, planner, sampler, grasp,
                     trials, replan, filter_options, quality, output, simulation, smoothing, timing)


def folder_name(name: str) -> str:
    """The default output folder's name for the label ``name``: one path component, never ``..``
    or hidden (``"../../tmp/x"`` -> ``"tmp_x"``), so ``out/<name>`` stays inside ``out/``."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")
    return safe or "run"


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

    def section(name: str) -> dict[str, Any] | None:
        """The section to merge a flag into; ``None`` if it is not a mapping (left as it is, for
        :func:`parse_config` to refuse naming it: a list there was a TypeError traceback)."""
        value = raw.get(name)
        return dict(value or {}) if value is None or isinstance(value, dict) else None

    if seed is not None:
        raw["seed"] = seed
    if planner is not None and section("planner") is not None:
        ptype = planner if planner.startswith("geometric::") else f"geometric::{planner}"
        p = section("planner") or {}
        p["type"] = ptype
        name = ptype.split("::", 1)[1]
        if name in PLANNER_TYPES:
            valid = set(planner_parameters(name)) | {"type", "time", "max_milestones", "simplify", "collision_step", "max_edge", "bounds_margin"}
            p = {k: v for k, v in p.items() if k in valid}
        raw["planner"] = p
    for name, key, value in (("objective", "name", objective), ("planner", "time", time), ("output", "dir", out)):
        merged = section(name)
        if value is not None and merged is not None:
            raw[name] = {**merged, key: value}
    return raw


def _refuse_duplicate_keys(node: Any) -> None:
    """A key written twice in one mapping is a ConfigError naming it (YAML loaders keep the last
    silently: ``belief: {k: 32}`` further down a file undid an earlier ``belief:``). Each node is
    visited once, so aliases cost nothing (no billion laughs)."""
    seen: set[int] = set()
    stack: list[tuple[Any, str]] = [(node, "")]
    while stack:
        n, where = stack.pop()
        if n is None or id(n) in seen:
            continue
        seen.add(id(n))
        if isinstance(n, yaml.MappingNode):
            lines: dict[tuple[str, str], int] = {}
            for k, v in n.value:
                if k.tag == "tag:yaml.org,2002:merge":
                    stack.append((v, where))
                    continue
                name = str(k.value) if isinstance(k, yaml.ScalarNode) else "?"
                key = f"{where}.{name}" if where else name
                ident = (k.tag, k.value) if isinstance(k, yaml.ScalarNode) else (k.tag, str(id(k)))
                if ident in lines:
                    raise ConfigError(key, f"given twice (lines {lines[ident]} and {k.start_mark.line + 1}); "
                                           "YAML would keep only the last: remove one")
                lines[ident] = k.start_mark.line + 1
                stack.append((v, key))
        elif isinstance(n, yaml.SequenceNode):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(n.value))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file; a missing file or bad YAML is a ConfigError naming it."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError("config", f"{p} is a folder, not a config file")
    if not p.is_file():
        raise ConfigError("config", f"not a regular file (a device or a pipe): {p}" if p.exists()
                          else f"file not found: {p}")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError("config", f"not a text (UTF-8) file: {p}") from None
    except OSError as exc:
        raise ConfigError("config", f"cannot read {p}: {exc.strerror}") from None
    if "\x00" in text:
        raise ConfigError("config", f"not a text file (NUL bytes): {p}")
    try:
        _refuse_duplicate_keys(yaml.compose(text, Loader=yaml.SafeLoader))
        data = yaml.safe_load(text)
    except RecursionError:
        raise ConfigError("config", f"nested too deeply: {p}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError("config", f"not valid YAML{where}: {p}") from None
    if data is None:  # 0 bytes, or only comments: almost always the wrong file; `{}` means defaults
        raise ConfigError("config", f"config file is empty: {p} (write {{}} to run every default)")
    if not isinstance(data, dict):
        raise ConfigError("config", f"must be a mapping of sections, got {type(data).__name__}")
    return data


def absolute_files(raw: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``raw`` with a relative ``scene.object.file`` made absolute against ``folder`` (the config
    file's), so the raw config reads the same mesh from anywhere (a benchmark job, result.json)."""
    scene = raw.get("scene")
    obj = scene.get("object") if isinstance(scene, dict) else None
    f = obj.get("file") if isinstance(obj, dict) else None
    if not isinstance(f, str) or not f or f.startswith("package://"):
        return raw
    p = Path(f).expanduser()                   # "~/parts/x.stl": the home folder's, not the config's
    if p.is_absolute() and str(p) == f:
        return raw
    return {**raw, "scene": {**scene, "object": {**obj, "file": str(p if p.is_absolute() else (Path(folder) / p).resolve())}}}


def load_raw(path: str | Path) -> dict[str, Any]:
    """A config file's mapping with its relative files made absolute (:func:`absolute_files`)."""
    return absolute_files(load_yaml(path), Path(path).resolve().parent)


def load_config(path: str | Path, **overrides: Any) -> RunConfig:
    """Load, override (see :func:`apply_overrides`) and validate a run config."""
    return parse_config(apply_overrides(load_raw(path), **overrides), Path(path).resolve().parent)
