"""A bench YAML validated: the :class:`BenchConfig`, its scenarios and one job per run (:func:`bench_jobs`).

A bench YAML (``configs/bench.yaml``)::

    name: bench                      # one token; prefix of nothing, shown in the summary
    objectives: [information, nominal, path_length]
    planners: [PRM, PRMstar, RRTstar, BITstar]     # or geometric::<name>
    scenarios:                       # run configs; relative paths: against this file's folder,
      - no_uncertainty.yaml          #   then the current folder
      - {name: x_unc, config: x_uncertainty.yaml}  # optional explicit experiment name
      - {name: tiny, config: {belief: {k: 16}}}    # or an inline run config
    runs: 10                         # seeds per (scenario, planner, objective)
    seed: 1                          # run r (0-based) uses seed + r, the same for every
                                     #   planner/objective (paired: same belief, same goal)
    time: 5.0                        # common override of planner.time [s]       (optional)
    max_milestones: 1000             # common override of planner.max_milestones (optional)
    overrides: {belief: {k: 32}}     # deep-merged into every scenario config   (optional)
    backend: processes               # sequential | processes | dask (--backend wins)
    workers: 1                       # (--workers wins when given)
    address: null                    # Dask scheduler (--address wins)

:func:`load_bench` / :func:`parse_bench` check everything before any work, every scenario's run
config included; :mod:`.bench` runs the jobs and :mod:`.bench_report` writes the outputs.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import validate
from ..errors import ConfigError
from ..planning.objective import OBJECTIVE_NAMES
from ..planning.planner import PLANNER_TYPES
from ..run.config import SECTIONS, absolute_files, apply_overrides, load_yaml, parse_config
from .sweep import SweepOptions

__all__ = ["Scenario", "BenchConfig", "load_bench", "parse_bench", "bench_jobs"]

_TOKEN_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_BENCH_KEYS = (
    "name", "objectives", "planners", "scenarios", "runs", "seed", "time", "max_milestones",
    "overrides", "backend", "workers", "address",
)


@dataclass(frozen=True)
class Scenario:
    """One experiment: a run config (raw YAML mapping, already validated) and its name."""

    name: str
    raw: Mapping[str, Any]
    source: str  # the config path, or "inline"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _TOKEN_RE.match(self.name):
            raise ConfigError("scenarios.name", f"must be one token of [A-Za-z0-9_.-], got {self.name!r}")


@dataclass(frozen=True)
class BenchConfig:
    """A validated bench YAML (see the module docstring)."""

    name: str
    objectives: tuple[str, ...]
    planners: tuple[str, ...]  # bare names, e.g. "PRMstar"
    scenarios: tuple[Scenario, ...]
    runs: int = 1
    seed: int = 1
    time: float | None = None
    max_milestones: int | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    backend: str = "processes"
    workers: int = 1
    address: str | None = None

    def __post_init__(self) -> None:
        if not _TOKEN_RE.match(self.name):
            raise ConfigError("name", f"must be one token of [A-Za-z0-9_.-], got {self.name!r}")
        for key in ("objectives", "planners", "scenarios"):
            if not getattr(self, key):
                raise ConfigError(key, "must list at least one entry")
        for o in self.objectives:
            if o not in OBJECTIVE_NAMES:
                raise ConfigError("objectives", f"unknown objective {o!r}; valid: {', '.join(OBJECTIVE_NAMES)}")
        for p in self.planners:
            if p not in PLANNER_TYPES:
                raise ConfigError("planners", f"unknown planner {p!r}; valid: {', '.join(PLANNER_TYPES)}")
        for key in ("objectives", "planners"):
            v = getattr(self, key)
            if len(set(v)) != len(v):
                raise ConfigError(key, f"entries must be unique, got {list(v)}")
        names = [s.name for s in self.scenarios]
        if len(set(names)) != len(names):
            raise ConfigError("scenarios", f"scenario names must be unique, got {names} (give each a name:)")
        object.__setattr__(self, "runs", validate.integer("runs", self.runs, lo=1, hi=100_000))
        object.__setattr__(self, "seed", validate.integer("seed", self.seed, lo=0, hi=2**32 - 1))
        if self.time is not None:
            object.__setattr__(self, "time", validate.number("time", self.time, lo=0.0, lo_open=True))
        if self.max_milestones is not None:
            object.__setattr__(self, "max_milestones", validate.integer("max_milestones", self.max_milestones, lo=1,
                                                                        hi=validate.LIMITS["planner.max_milestones"]))
        if not isinstance(self.overrides, Mapping):
            raise ConfigError("overrides", f"must be a mapping of config sections, got {self.overrides!r}")
        for k in self.overrides:
            if k not in SECTIONS or k in ("seed", "name"):
                raise ConfigError(f"overrides.{k}", f"unknown section; valid: {', '.join(s for s in SECTIONS if s not in ('seed', 'name'))}")
        # the bench file's own keys (SweepOptions' checks named sweep.workers / sweep.backend /
        # sweep.address, keys no file has, and let workers: 1000 past the --workers limit)
        from .sweep import BACKENDS
        validate.choice("backend", self.backend, BACKENDS)
        object.__setattr__(self, "workers", validate.integer("workers", self.workers, lo=1,
                                                             hi=validate.LIMITS["--workers"]))
        if self.address is not None:
            validate.string("address", self.address)
        SweepOptions(backend=self.backend, workers=self.workers, address=self.address)  # validates

    @property
    def planner_names(self) -> tuple[str, ...]:
        """Log "planner" names ``<planner>_<objective>`` (planner-major order)."""
        return tuple(f"{p}_{o}" for p in self.planners for o in self.objectives)

    def run_config(self, scenario: Scenario, planner: str, objective: str, seed: int) -> dict[str, Any]:
        """The raw run config of one job (overrides applied; :func:`parse_config` accepts it)."""
        raw = _deep_merge(dict(scenario.raw), dict(self.overrides))
        raw = apply_overrides(raw, seed=seed, planner=planner, objective=objective, time=self.time)
        if self.max_milestones is not None:
            raw["planner"] = {**(raw.get("planner") or {}), "max_milestones": int(self.max_milestones)}
        raw["output"] = {**(raw.get("output") or {}), "figure": False, "html": False}
        return raw


def _deep_merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def _str_list(raw: Any, key: str) -> tuple[str, ...]:
    if isinstance(raw, str):
        raw = [s.strip() for s in raw.split(",") if s.strip()]
    if not isinstance(raw, (list, tuple)) or not all(isinstance(s, str) and s for s in raw):
        raise ConfigError(key, f"must be a list of names, got {raw!r}")
    return tuple(raw)


def _resolve(path: str, base_dir: Path | None, key: str) -> Path:
    p = Path(path).expanduser()
    candidates = [p] if p.is_absolute() else ([base_dir / p] if base_dir else []) + [Path.cwd() / p]
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError(key, f"scenario config not found: {path} (looked in {', '.join(str(c.parent) for c in candidates)})")


def _scenario(raw: Any, i: int, base_dir: Path | None) -> Scenario:
    key = f"scenarios[{i}]"
    name = None
    if isinstance(raw, Mapping):
        extra = set(raw) - {"name", "config"}
        if extra or "config" not in raw:
            raise ConfigError(key, f"expected a path or {{name:, config: path-or-mapping}}, got keys {sorted(raw)}")
        name, cfg = raw.get("name"), raw["config"]
        if name is not None and not isinstance(name, str):
            raise ConfigError(f"{key}.name", f"must be a string, got {name!r}")
    else:
        cfg = raw
    if isinstance(cfg, str):
        path = _resolve(cfg, base_dir, key)
        try:
            data = load_yaml(path)
        except ConfigError as exc:
            raise ConfigError(f"{key} ({cfg})", exc.problem) from None
        source = str(path)
        default_name = data.get("name") if isinstance(data.get("name"), str) else path.stem
        data = absolute_files(data, path.parent)
    elif isinstance(cfg, Mapping):
        data, source, default_name = dict(cfg), "inline", cfg.get("name") or f"scenario{i}"
    else:
        raise ConfigError(key, f"must be a config path or a mapping, got {cfg!r}")
    name = name or str(default_name)
    try:
        parse_config(data)
    except ConfigError as exc:
        raise ConfigError(f"{key} ({source}): {exc.key}", exc.problem) from None
    return Scenario(name=name, raw=data, source=source)


def parse_bench(raw: Any, base_dir: str | os.PathLike[str] | None = None) -> BenchConfig:
    """Validate a loaded bench YAML; ``base_dir`` resolves relative scenario paths first."""
    if not isinstance(raw, Mapping):
        raise ConfigError("bench", f"must be a mapping, got {type(raw).__name__}")
    for k in raw:
        if k not in _BENCH_KEYS:
            raise ConfigError(str(k), f"unknown key; valid: {', '.join(_BENCH_KEYS)}")
    base = Path(base_dir) if base_dir is not None else None
    planners = tuple(p.split("::", 1)[1] if p.startswith("geometric::") else p
                     for p in _str_list(raw.get("planners", ["PRMstar"]), "planners"))
    scen_raw = raw.get("scenarios")
    if not isinstance(scen_raw, (list, tuple)) or not scen_raw:
        raise ConfigError("scenarios", f"must be a non-empty list of config paths, got {scen_raw!r}")
    scenarios = tuple(_scenario(s, i, base) for i, s in enumerate(scen_raw))
    name = raw.get("name", "bench")
    if not isinstance(name, str):
        raise ConfigError("name", f"must be a string, got {name!r}")
    bench = BenchConfig(
        name=name,
        objectives=_str_list(raw.get("objectives", list(OBJECTIVE_NAMES)), "objectives"),
        planners=planners,
        scenarios=scenarios,
        runs=raw.get("runs", 1),
        seed=raw.get("seed", 1),
        time=raw.get("time"),
        max_milestones=raw.get("max_milestones"),
        overrides=raw.get("overrides") or {},
        backend=raw.get("backend", "processes"),
        workers=raw.get("workers", 1),
        address=raw.get("address"),
    )
    for job in bench_jobs(bench):  # every run config must parse, before anything runs
        try:
            parse_config(job["raw"])
        except ConfigError as exc:
            raise ConfigError(f"scenario {job['scenario']} x {job['planner']} x {job['objective']}: {exc.key}",
                              exc.problem) from None
    return bench


def load_bench(path: str | os.PathLike[str]) -> BenchConfig:
    """Read and validate a bench YAML file (scenario paths relative to its folder, then cwd)."""
    p = Path(path)
    return parse_bench(load_yaml(p), base_dir=p.resolve().parent)


def bench_jobs(bench: BenchConfig) -> list[dict[str, Any]]:
    """One job dict (the keyword arguments of :func:`bench_job`) per run, scenario-major."""
    jobs = []
    for scenario in bench.scenarios:
        for planner in bench.planners:
            for objective in bench.objectives:
                for r in range(bench.runs):
                    seed = bench.seed + r
                    jobs.append({
                        "scenario": scenario.name,
                        "planner": planner,
                        "objective": objective,
                        "run": r,
                        "seed": seed,
                        "raw": bench.run_config(scenario, planner, objective, seed),
                    })
    return jobs

