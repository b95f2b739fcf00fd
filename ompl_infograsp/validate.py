"""One set of rules for reading user values: every failure is ``ConfigError(key, problem)``.

The rules, the same for every option class and config section:

* a number is an ``int`` or ``float`` (numpy scalars included), finite; booleans are never
  numbers, numeric strings (``"0.02"``) are errors;
* bounds are closed (``lo <= x``) unless ``lo_open``/``hi_open`` say otherwise;
* an integer is an ``int`` (or numpy integer) within ``[lo, hi]``; ``hi`` is how the resource
  limits are stated (``belief.k``, ``planner.max_milestones``, ...: see :data:`LIMITS`);
* a vector is a list, tuple or 1-D array of exactly ``n`` numbers, each named ``key[i]``;
* a choice is one of a fixed set of strings; a path names an existing file.

Optional values (``None`` allowed) are written ``None if v is None else validate.number(...)``
at the call site, so the rule for the value itself is still this module's.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError

#: Upper bounds of the values that size memory or work, checked before anything is allocated.
#: Each is far above any sensible run and far below what would exhaust this 24 GiB machine
#: (e.g. J at k particles holds a few (W x S x k) float arrays per edge; the cached-roadmap
#: re-plan holds (edges x k)).
LIMITS: dict[str, int] = {
    "belief.k": 100_000,
    "planner.max_milestones": 200_000,
    "grasp.close_steps": 10_000,
    "grasp.candidates": 1_000,
    "grasp.ik_max_iter": 100_000,
    "grasp.ik_seeds": 1_000,
    "sampler.attempts": 100_000,
    "--trials": 100_000,
    "--replans": 1_000,
    "--workers": 256,
    "--samples": 1_000_000,
}

#: Lower bounds of the steps that size work (the work grows as 1 / step): far below any sensible
#: run, far above a step that hangs the run. ``planner.collision_step`` 1e-9 rad meant 4e8 checks
#: per roadmap edge; ``timing.dt`` 1e-9 s or ``timing.knot_step`` 1e-9 rad, arrays of 1e9 rows.
MIN_STEPS: dict[str, float] = {
    "planner.collision_step": 1e-4,     # [rad]
    "smoothing.collision_step": 1e-4,   # [rad]
    "timing.dt": 1e-4,                  # [s]
    "timing.knot_step": 1e-4,           # [rad]
    "trials.exec_step": 1e-4,           # [rad]
    "simulation.timestep": 1e-5,        # [s] (MuJoCo's default is 2e-3)
    "simulation.reach_velocity_scale": 1e-3,
}

#: [s] The longest a simulated phase may last (``simulation.settle_time``, ``close_time``,
#: ``lift_time``, ``hold_time``): physics steps at ``simulation.timestep`` run in Python.
MAX_SIM_PHASE = 60.0

#: The most samples a timed trajectory may have (``trajectory.csv`` rows): 10,000 s at the default
#: dt. A near-zero ``timing.velocity_scale`` or ``timing.acceleration`` gave a path lasting years,
#: whose sampling asked for 142 GiB.
MAX_TRAJECTORY_SAMPLES = 1_000_000


def _describe(value: Any) -> str:
    return repr(value) if not isinstance(value, str) else f"the string {value!r}"


def _numeric_text(value: Any, integer: bool = False) -> str:
    """A hint when a string looks like a number: YAML 1.1 (PyYAML) reads ``1e3`` (an exponent
    without a decimal point) as text, and a quoted number is text too."""
    if not isinstance(value, str):
        return ""
    if re.fullmatch(r"\s*[-+]?\d+[eE][-+]?\d+\s*", value):
        mantissa, _, exponent = value.strip().lower().partition("e")
        x = float(value)
        fix = (f"{int(x)}" if integer and x.is_integer() and abs(x) < 1e18 else f"{mantissa}.0e{exponent}")
        return f" (YAML reads {value.strip()} as text: write {fix})"
    try:
        float(value)
    except ValueError:
        return ""
    return " (a number is written without quotes)"


def number(key: str, value: Any, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite real number within the bounds, as ``float``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ConfigError(key, f"must be a number, got {_describe(value)}{_numeric_text(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(key, f"must be finite, got {value!r}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise ConfigError(key, f"must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and (x >= hi if hi_open else x > hi):
        raise ConfigError(key, f"must be {'<' if hi_open else '<='} {hi:g}, got {value!r}")
    return x


def integer(key: str, value: Any, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer within ``[lo, hi]`` (``hi`` defaults to the key's entry in :data:`LIMITS`)."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ConfigError(key, f"must be an integer, got {_describe(value)}{_numeric_text(value, integer=True)}")
    n = int(value)
    hi = LIMITS.get(key) if hi is None else hi
    if lo is not None and n < lo:
        raise ConfigError(key, f"must be >= {lo}, got {n}")
    if hi is not None and n > hi:
        raise ConfigError(key, f"must be <= {hi} (the documented limit), got {n}")
    return n


def vector(key: str, value: Any, n: int, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, broadcast: bool = False) -> tuple[float, ...]:
    """Exactly ``n`` finite numbers (a list, tuple or 1-D array), each within the bounds and
    named ``key[i]`` when it fails. ``broadcast``: a single number stands for ``n`` copies."""
    if broadcast and not isinstance(value, (bool, str, bytes)) and isinstance(value, Real):
        value = (value,) * n
    is_seq = isinstance(value, Sequence) or (isinstance(value, np.ndarray) and value.ndim == 1)
    if isinstance(value, (str, bytes)) or not is_seq or len(value) != n:
        raise ConfigError(key, f"must be a list of {n} numbers, got {_describe(value)}")
    return tuple(number(f"{key}[{i}]", v, lo=lo, hi=hi, lo_open=lo_open) for i, v in enumerate(value))


def boolean(key: str, value: Any) -> bool:
    """``true`` or ``false`` (never 0/1 or a string)."""
    if not isinstance(value, bool):
        raise ConfigError(key, f"must be true or false, got {_describe(value)}")
    return value


def string(key: str, value: Any) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value:
        raise ConfigError(key, f"must be a non-empty string, got {_describe(value)}")
    return value


def choice(key: str, value: Any, valid: Sequence[str]) -> str:
    """One of ``valid``."""
    if not isinstance(value, str) or value not in valid:
        shown = repr(value) if isinstance(value, str) else _describe(value)   # not "the string 'x'"
        raise ConfigError(key, f"unknown value {shown}; valid: {', '.join(valid)}")
    return value


def path(key: str, value: Any, *, base_dir: Path | None = None,
         suffixes: Sequence[str] = ()) -> Path:
    """An existing file: a non-empty string (or ``Path``), ``~`` expanded, relative to
    ``base_dir`` (default: the working directory); its suffix one of ``suffixes`` (any case) if
    given."""
    if isinstance(value, Path):
        value = str(value)
    raw = string(key, value)
    p = Path(raw).expanduser()
    if not p.is_absolute():
        p = (base_dir or Path.cwd()) / p
    if not p.exists():
        raise ConfigError(key, f"file not found: {raw} (looked at {p})")
    if not p.is_file():
        raise ConfigError(key, f"not a file: {p}")
    if suffixes and p.suffix.lower() not in {x.lower() for x in suffixes}:
        raise ConfigError(key, f"must be a {', '.join(suffixes)} file, got {p.name}")
    return p
