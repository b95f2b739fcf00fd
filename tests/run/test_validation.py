"""One set of rules for every option class (``ompl_infograsp.validate``), and every documented
config section accepted, in ``result.json``'s config and read back unchanged.

The fields a test covers are derived from ``dataclasses.fields`` and their annotations, so a new
numeric, vector or boolean field of an option class is checked without editing this file.
"""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from ompl_infograsp import validate
from ompl_infograsp.belief.filter import FilterOptions
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.belief.particles import BeliefOptions
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.experiments.sweep import SweepOptions
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.grasp.quality import GraspCriterion
from ompl_infograsp.model.scene import Box, Cylinder, Sphere
from ompl_infograsp.model.shapes import Capsule
from ompl_infograsp.planning.objective import ObjectiveWeights
from ompl_infograsp.planning.planner import PlannerSpec
from ompl_infograsp.planning.roadmap import ReplanOptions
from ompl_infograsp.planning.sampler import SamplerOptions
from ompl_infograsp.planning.smoothing import SmoothingOptions
from ompl_infograsp.planning.timing import TimingOptions
from ompl_infograsp.run.config import SECTIONS, RunConfig, parse_config
from ompl_infograsp.run.trial_options import TrialOptions
from ompl_infograsp.sim.options import SimOptions

README = Path(__file__).resolve().parents[2] / "README.md"


class Spec:
    """An option class, its config section and how its field names map to config keys."""

    def __init__(self, cls: type, section: str | None, *, required: dict[str, Any] | None = None,
                 keys: dict[str, str] | None = None, signed: tuple[str, ...] = ()) -> None:
        self.cls = cls
        self.section = section            # None: the key is the bare field name (scene shapes)
        self.required = required or {}
        self.keys = keys or {}            # field -> full config key where it is not section.field
        self.signed = signed              # numeric fields where a negative value is valid

    def key(self, name: str) -> str:
        if name in self.keys:
            return self.keys[name]
        return name if self.section is None else f"{self.section}.{name}"

    def build(self, **kwargs: Any) -> Any:
        return self.cls(**{**self.required, **kwargs})

    def __repr__(self) -> str:
        return self.cls.__name__


SPECS = [
    Spec(BeliefOptions, "belief", signed=("axes_yaw",)),
    Spec(ObservationModel, "observation", keys={"lam": "observation.lambda"}),
    Spec(ObjectiveWeights, "objective"),
    Spec(PlannerSpec, "planner"),
    Spec(SamplerOptions, "sampler"),
    Spec(GraspOptions, "grasp", signed=("approach_yaw",)),
    Spec(TrialOptions, "trials"),
    Spec(ReplanOptions, "replan", keys={"max_edge": "planner.max_edge"}),
    Spec(FilterOptions, "filter"),
    Spec(GraspCriterion, "grasp_quality"),
    Spec(SweepOptions, "sweep"),
    Spec(SimOptions, "simulation"),
    Spec(Cylinder, None, required=dict(radius=0.04, height=0.2)),
    Spec(Box, None, required=dict(size=(0.1, 0.1, 0.1))),
    Spec(Sphere, None, required=dict(radius=0.04)),
    Spec(Capsule, None, required=dict(radius=0.04, height=0.1)),
    Spec(SmoothingOptions, "smoothing"),
    Spec(TimingOptions, "timing"),
]


def _kind(annotation: str) -> str | None:
    """What an annotation says a field holds: ``number``, ``integer``, ``vector``, ``boolean``."""
    a = annotation.replace(" ", "")
    if a.startswith("bool"):
        return "boolean"
    if a.startswith("tuple[float"):
        return "vector"
    if a.startswith("int"):
        return "integer"
    if a.startswith("float"):
        return "number"
    return None


def _fields(kind: str) -> list[tuple[Spec, str]]:
    out = [(s, f.name) for s in SPECS for f in fields(s.cls) if _kind(str(f.type)) == kind]
    assert out, f"no {kind} fields found: the annotation reader is broken"
    return out


def _ids(cases: list[tuple[Spec, str]]) -> list[str]:
    return [f"{s.cls.__name__}.{name}" for s, name in cases]


def _rejects(spec: Spec, name: str, value: Any, key: str | None = None) -> ConfigError:
    with pytest.raises(ConfigError) as err:
        spec.build(**{name: value})
    assert err.value.key == (key or spec.key(name)), str(err.value)
    assert str(err.value).startswith(f"{err.value.key}: ")
    return err.value


NUMBERS = _fields("number")
INTEGERS = _fields("integer")
VECTORS = _fields("vector")
BOOLEANS = _fields("boolean")
NOT_NUMBERS = [True, False, "0.02", "1", None, [0.1], np.bool_(True)]


# ------------------------------------------------------------------------- every option class
def test_every_option_class_has_checked_fields():
    covered = {s.cls for s, _ in NUMBERS + INTEGERS + VECTORS}
    assert covered == {s.cls for s in SPECS}


@pytest.mark.parametrize("spec,name", NUMBERS + INTEGERS, ids=_ids(NUMBERS + INTEGERS))
@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
def test_booleans_strings_and_non_numbers_are_not_numbers(spec, name, value):
    if value is None and any(f.name == name and "None" in str(f.type) for f in fields(spec.cls)):
        return                                   # an optional field: None means "not set"
    _rejects(spec, name, value)


@pytest.mark.parametrize("spec,name", NUMBERS, ids=_ids(NUMBERS))
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")], ids=repr)
def test_non_finite_numbers_are_rejected(spec, name, value):
    assert "finite" in _rejects(spec, name, value).problem


@pytest.mark.parametrize("spec,name", [(s, n) for s, n in NUMBERS + INTEGERS if n not in s.signed],
                         ids=_ids([(s, n) for s, n in NUMBERS + INTEGERS if n not in s.signed]))
def test_negative_values_are_out_of_range(spec, name):
    value = -1 if (spec, name) in INTEGERS else -1.0
    assert ">" in _rejects(spec, name, value).problem


@pytest.mark.parametrize("spec,name", INTEGERS, ids=_ids(INTEGERS))
def test_integers_are_whole_numbers(spec, name):
    _rejects(spec, name, 2.5)
    _rejects(spec, name, 3.0)                    # a float is not an integer, even a whole one


@pytest.mark.parametrize("spec,name", NUMBERS, ids=_ids(NUMBERS))
def test_valid_numbers_come_back_as_float(spec, name):
    default = getattr(spec.build(), name)
    value = 0.01 if default is None or default == 0 else default
    got = getattr(spec.build(**{name: np.float64(value)}), name)
    assert type(got) is float and got == value


@pytest.mark.parametrize("spec,name", VECTORS, ids=_ids(VECTORS))
def test_vectors_name_the_bad_element(spec, name):
    n = len(getattr(spec.build(), name))
    key = spec.key(name)
    good = [0.01] * n
    for i, bad in ((0, True), (n - 1, "0.02"), (1, math.nan), (n - 1, -0.01)):
        _rejects(spec, name, good[:i] + [bad] + good[i + 1:], f"{key}[{i}]")
    for bad in (good[:-1], good + [0.01], "0.1 0.1 0.1", {"x": 0.1}):
        assert f"list of {n} numbers" in _rejects(spec, name, bad).problem
    assert getattr(spec.build(**{name: np.array(good)}), name) == tuple(good)


@pytest.mark.parametrize("spec,name", BOOLEANS, ids=_ids(BOOLEANS))
@pytest.mark.parametrize("value", [0, 1, "true", "false", None], ids=repr)
def test_booleans_are_only_true_or_false(spec, name, value):
    _rejects(spec, name, value)


@pytest.mark.parametrize("spec,kwargs,key", [
    (SPECS[0], dict(k=100_001), "belief.k"),
    (SPECS[2], dict(j_floor=1.0), "objective.j_floor"),
    (SPECS[2], dict(edge_step=0.0), "objective.edge_step"),
    (SPECS[3], dict(time=0.0), "planner.time"),
    (SPECS[3], dict(collision_step=0.51), "planner.collision_step"),
    (SPECS[3], dict(max_milestones=200_001), "planner.max_milestones"),
    (SPECS[3], dict(max_edge=0.0), "planner.max_edge"),
    (SPECS[4], dict(fraction=1.01), "sampler.fraction"),
    (SPECS[4], dict(attempts=0), "sampler.attempts"),
    (SPECS[5], dict(close_steps=3), "grasp.close_steps"),
    (SPECS[5], dict(grasp_standoff=0.03), "grasp.grasp_standoff"),   # > standoff 0.02
    (SPECS[5], dict(candidates=1001), "grasp.candidates"),
    (SPECS[6], dict(exec_step=0.0), "trials.exec_step"),
    (SPECS[6], dict(max_replans=1001), "trials.max_replans"),
    (SPECS[7], dict(connect_k=0), "replan.connect_k"),
    (SPECS[8], dict(likelihood_floor=1.0), "filter.likelihood_floor"),
    (SPECS[8], dict(p1_support=0.0), "filter.p1_support"),
    (SPECS[8], dict(resample_threshold=1.5), "filter.resample_threshold"),
    (SPECS[8], dict(p1="mode"), "filter.p1"),
    (SPECS[9], dict(min_opposition=3.2), "grasp_quality.min_opposition"),
    (SPECS[9], dict(min_fingers=0), "grasp_quality.min_fingers"),
    (SPECS[9], dict(thumb_sensor=""), "grasp_quality.thumb_sensor"),
    (SPECS[10], dict(workers=0), "sweep.workers"),
    (SPECS[10], dict(backend="threads"), "sweep.backend"),
    (SPECS[11], dict(timestep=0.0), "simulation.timestep"),
    (SPECS[11], dict(timestep=0.1), "simulation.timestep"),
    (SPECS[6], dict(exec_step=1e-9), "trials.exec_step"),               # 1e9 samples per radian
    (SPECS[11], dict(timestep=1e-9), "simulation.timestep"),            # 3e8 steps to settle: a hang
    (SPECS[11], dict(hold_time=1e12), "simulation.hold_time"),
    (SPECS[11], dict(settle_time=61.0), "simulation.settle_time"),
    (SPECS[11], dict(reach_velocity_scale=1e-9), "simulation.reach_velocity_scale"),
    (SPECS[11], dict(hand_torque_limit=0.0), "simulation.hand_torque_limit"),
    (SPECS[11], dict(mesh_parts=-1), "simulation.mesh_parts"),
    (SPECS[11], dict(mesh_concavity=0.0), "simulation.mesh_concavity"),
    (SPECS[11], dict(mesh_concavity=1.0), "simulation.mesh_concavity"),
    (SPECS[12], dict(radius=0.0), "radius"),
    (SPECS[15], dict(radius=0.0), "radius"),
], ids=lambda v: v if isinstance(v, str) else "")
def test_out_of_range_values_name_the_key(spec, kwargs, key):
    with pytest.raises(ConfigError) as err:
        spec.build(**kwargs)
    assert err.value.key == key


def test_boundaries_open_and_closed():
    assert GraspOptions(standoff=0.0).standoff == 0.0                      # closed: >= 0
    assert SamplerOptions(fraction=1.0).fraction == 1.0                    # closed: <= 1
    assert PlannerSpec(collision_step=0.5).collision_step == 0.5           # (0, 0.5]
    assert FilterOptions(likelihood_floor=0.0, p1_support=1.0).p1_support == 1.0
    assert Capsule(0.04, 0.0).height == 0.0                                # capsule: height >= 0
    with pytest.raises(ConfigError, match="must be > 0"):
        Cylinder(0.04, 0.0)                                                # cylinder: height > 0


def test_scalar_roughening_std_is_broadcast_but_not_a_boolean():
    assert FilterOptions(roughening_std=0.003).roughening_std == (0.003,) * 3
    with pytest.raises(ConfigError) as err:
        FilterOptions(roughening_std=True)
    assert err.value.key == "filter.roughening_std"


@pytest.mark.parametrize("value", ["0.5", "true", math.nan, math.inf, None, [1]], ids=repr)
def test_planner_params_are_finite_numbers_or_booleans(value):
    with pytest.raises(ConfigError) as err:
        PlannerSpec(type="geometric::PRM", params={"max_nearest_neighbors": value})
    assert err.value.key == "planner.max_nearest_neighbors"


def test_planner_params_keep_their_type():
    """An OMPL setter takes an int, a float or a bool: the value is checked, not converted."""
    spec = PlannerSpec(type="geometric::RRTstar", params={"range": 2, "goal_bias": 0.1})
    assert type(spec.params["range"]) is int and spec.params["goal_bias"] == 0.1
    assert PlannerSpec(type="geometric::PRM", params={"max_nearest_neighbors": 5}).params == {"max_nearest_neighbors": 5}


@pytest.mark.parametrize("text,key", [
    ("grasp: {standoff: true}", "grasp.standoff"),
    ("grasp: {standoff: '0.02'}", "grasp.standoff"),
    ("scene: {table: {size: [1.0, true, 0.05]}}", "scene.table.size[1]"),
    ("scene: {object: {shape: box, size: [0.1, '0.1', 0.2]}}", "scene.object.size[1]"),
    ("scene: {object: {radius: true}}", "scene.object.radius"),
    ("scene: {object: {shape: capsule, height: -0.1}}", "scene.object.height"),
    ("planner: {time: '5'}", "planner.time"),
    ("planner: {type: geometric::RRTstar, range: '0.5'}", "planner.range"),
    ("trials: {retreat: .nan}", "trials.retreat"),
    ("replan: {check_step: false}", "replan.check_step"),
    ("filter: {contact_std: 0}", "filter.contact_std"),
    ("grasp_quality: {min_fingers: 2.0}", "grasp_quality.min_fingers"),
    ("output: {figure: 1}", "output.figure"),
    ("seed: true", "seed"),
])
def test_parse_config_names_the_key(text, key):
    import yaml

    with pytest.raises(ConfigError) as err:
        parse_config(yaml.safe_load(text))
    assert err.value.key == key, str(err.value)


def test_mesh_file_must_exist(tmp_path):
    with pytest.raises(ConfigError) as err:
        parse_config({"scene": {"object": {"shape": "mesh", "file": "missing.stl"}}}, tmp_path)
    assert err.value.key == "scene.object.file" and "file not found" in err.value.problem
    (tmp_path / "d.stl").mkdir()
    with pytest.raises(ConfigError, match="not a file"):
        parse_config({"scene": {"object": {"shape": "mesh", "file": "d.stl"}}}, tmp_path)


def test_validate_path(tmp_path):
    f = tmp_path / "a.OBJ"
    f.write_text("v 0 0 0\n")
    assert validate.path("k", "a.OBJ", base_dir=tmp_path, suffixes=(".obj", ".stl")) == f
    assert validate.path("k", f) == f
    for bad in ("", None, 3, True):
        with pytest.raises(ConfigError, match="^k: "):
            validate.path("k", bad, base_dir=tmp_path)
    with pytest.raises(ConfigError, match="must be a .stl file"):
        validate.path("k", "a.OBJ", base_dir=tmp_path, suffixes=(".stl",))


# ------------------------------------------------------------------ every documented section
def _readme_keys() -> list[str]:
    """The dotted keys of the README's Configuration table (``a.b``, ``.c`` -> ``a.c``)."""
    text = README.read_text(encoding="utf-8")
    table = text.split("## Configuration", 1)[1].split("\n\n|", 1)[1].split("\n\n", 1)[0]
    keys = []
    for row in table.splitlines()[2:]:
        cell = row.split("|")[1]
        names = re.findall(r"`([^`]+)`", cell)
        first = names[0]
        keys.append(first)
        keys += [first.rsplit(".", 1)[0] + n for n in names[1:] if n.startswith(".")]
    return keys


#: one non-default valid value per section (what is set must come back from to_dict)
NON_DEFAULT: dict[str, Any] = {
    "name": "other run",
    "seed": 7,
    "robot": {"description": "ur5_allegro"},
    "scene": {"table": {"size": [0.9, 1.0, 0.04]},
              "object": {"shape": "box", "size": [0.05, 0.06, 0.2], "position": [0.5, 0.0, 0.1]}},
    "belief": {"k": 7, "std": [0.01, 0.02, 0.0], "yaw_std": 0.05},
    "observation": {"lambda": 40.0, "d_max": 0.04},
    "objective": {"name": "nominal", "alpha": 0.5, "edge_step": 0.04},
    "planner": {"type": "geometric::PRM", "time": 2.0, "max_nearest_neighbors": 5, "max_edge": 1.2},
    "sampler": {"type": "belief", "fraction": 0.3, "spread": [0.02, 0.02, 0.0]},
    "grasp": {"standoff": 0.03, "grasp_standoff": 0.01, "candidates": 4},
    "trials": {"max_replans": 2, "close_radius": 0.03},
    "replan": {"connect_k": 5, "check_step": 0.02},
    "filter": {"p1": "best", "miss_scale": 0.5, "roughening_std": [0.001, 0.001, 0.0]},
    "grasp_quality": {"min_fingers": 3, "finger_sensors": ["index_tip", "middle_tip", "ring_tip"]},
    "simulation": {"object_mass": 0.5, "touch_threshold": 0.2, "gravity_compensation": False},
    "smoothing": {"iterations": 50, "keep_coverage": False, "collision_step": 0.002},
    "timing": {"acceleration": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "velocity_scale": 0.8, "dt": 0.02},
    "output": {"dir": "out/elsewhere", "figure": False},
}


def test_readme_documents_exactly_the_sections():
    documented = {k.split(".")[0] for k in _readme_keys()}
    assert documented == set(SECTIONS) == set(NON_DEFAULT)


def _subset(given: Any, got: Any) -> bool:
    if isinstance(given, dict):
        return isinstance(got, dict) and all(k in got and _subset(v, got[k]) for k, v in given.items())
    if isinstance(given, list):
        return list(got) == given
    return got == given


@pytest.mark.parametrize("section", list(NON_DEFAULT))
def test_every_section_is_accepted_reported_and_read_back(section):
    default = parse_config({})
    cfg = parse_config({section: NON_DEFAULT[section]})
    assert cfg != default, "the value changed nothing"
    d = cfg.to_dict()
    assert _subset(NON_DEFAULT[section], d[section]), (NON_DEFAULT[section], d[section])
    assert parse_config(d) == cfg
    assert parse_config(d).to_dict() == d


def test_every_documented_key_is_in_the_reported_config():
    d = parse_config({}).to_dict()
    shape_specific = {"scene.object.size", "scene.object.file", "scene.object.scale", "scene.object.origin",
                      "scene.object.sdf_resolution", "scene.object.sdf_margin", "scene.object.sha256"}   # not a cylinder's
    missing = []
    for key in _readme_keys():
        if key in shape_specific or any(c in key for c in "<*") or key.endswith("..."):
            continue
        node: Any = d
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                missing.append(key)
                break
            node = node[part]
    assert missing == []


def test_a_full_config_round_trips():
    raw: dict[str, Any] = {}
    for section, value in NON_DEFAULT.items():
        raw[section] = value
    cfg = parse_config(raw)
    assert isinstance(cfg, RunConfig) and parse_config(cfg.to_dict()) == cfg


@pytest.mark.parametrize("obj,depth,z_fix", [
    ({"position": [0.5, 0.1, 0.05]}, "5.0 cm", "z = 0.1 "),                        # default cylinder, 20 cm
    ({"shape": "box", "size": [0.07, 0.05, 0.1], "position": [0.5, 0.1, 0.0], "rpy": [0.0, 0.0, 0.7]}, "5.0 cm", "z = 0.05 "),
    ({"shape": "sphere", "radius": 0.03, "position": [0.5, 0.0, 0.02]}, "1.0 cm", "z = 0.03 "),
])
def test_an_object_in_the_table_names_the_position(obj, depth, z_fix):
    """An object placed with its bottom below the table top (its base given as its centre): the
    pre-grasp search failed with 'every IK solution collides ... with table' and a hint to grasp
    from the top. Refused up front, naming the depth and the z that sets it on the table."""
    with pytest.raises(ConfigError) as e:
        parse_config({"scene": {"object": obj}}).scene.build()
    assert e.value.key == "scene.object.position", e.value
    assert f"reaches {depth} into the table" in e.value.problem and z_fix in e.value.problem + " ", e.value.problem


def test_an_object_on_beside_or_above_the_table_is_accepted():
    for pos in ([0.5, 0.1, 0.1], [0.5, 0.1, 0.1005], [0.5, 0.1, 0.3], [1.5, 0.0, 0.0], [0.5, 0.1, -0.5]):
        parse_config({"scene": {"object": {"position": pos}}}).scene.build()   # on, 0.5 mm in, above, beside, under


def test_readme_states_the_defaults_of_an_empty_config():
    """The README said every default is shown in configs/x_uncertainty.yaml; `{}` in fact plans
    with no uncertainty, d_max 5 cm and a 2 cm stand-off (coverage 1.0 by arriving), PRM* and
    the uniform sampler. The README sentence now names the defaults; they are checked here."""
    text = " ".join(README.read_text().split())
    assert "defaults shown in `configs/x_uncertainty.yaml`" not in text
    c = parse_config({})
    assert c.belief.std == (0.0, 0.0, 0.0) and "`belief.std` [0, 0, 0]" in text
    assert c.observation.d_max == 0.05 and c.observation.lam == 50.0 and "`observation.d_max` 0.05 and `lambda` 50" in text
    assert c.grasp.standoff == 0.02 and "`grasp.standoff` 0.02" in text
    assert c.grasp.approach_yaw is None and c.grasp.candidates == 8 and "null with 8 candidates" in text
    p = c.planner
    assert (p.type, p.max_milestones, p.time, p.max_edge, p.bounds_margin) == ("geometric::PRMstar", 1000, 5.0, None, None)
    assert "`geometric::PRMstar` with 1000 milestones, 5 s, no `max_edge` / `bounds_margin`" in text
    assert c.sampler.type == "uniform" and "OMPL's `uniform` sampler" in text
