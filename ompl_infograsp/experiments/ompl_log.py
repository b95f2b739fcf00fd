"""OMPL benchmark logs written by us, and the Planner Arena database built from them by OMPL.

OMPL's ``Benchmark`` cannot record our own per-run metrics from Python (properties set in a
post-run callback never reach the log), so we write the log ourselves, byte for byte in the format
of ``ompl::tools::Benchmark::saveResultsToStream`` (OMPL 2.0.1), and let OMPL's own parser
``ompl.tools.readBenchmarkLog`` build the SQLite database that Planner Arena reads.

Our "planners" are (objective x planner) combinations, e.g. ``"PRMstar_information"``; our metrics
are run properties. Each property is a :class:`Column` ``"<name> <TYPE>"`` (``"J mean REAL"``);
``readBenchmarkLog`` turns it into a column of the ``runs`` table named with the words of
``<name>`` joined by ``_`` (``J_mean``), of SQL type ``<TYPE>``.

The format (one item per line; ``[...]`` repeated)::

    OMPL version 2.0.1
    Experiment <name, one token>
    <n> experiment properties
    [<name> <TYPE> = <value>]
    Running on <host, one token>
    Starting at <YYYY-MM-DD HH:MM:SS>
    <<<|
    <setup info, lines>|>>>
    <<<|
    <cpu info, lines>|>>>
    <seed> is the random seed
    <max time> seconds per run
    <max memory> MB per run
    <run count> runs per planner
    <total duration> seconds spent to collect the data
    1 enum type
    status|Unknown status|Invalid start|...           (label of value 0, 1, ...)
    <n> planners
    [<planner name>
     <n> common properties
     [<name> = <value>]                                (sorted by name)
     <n> properties for each run
     [<name> <TYPE>]                                   (sorted)
     <n> runs
     [<value>; <value>; ... <value>; ]                 (empty value = NULL)
     (optional)  <n> progress properties for each run
                 [<name> <TYPE>]
                 <n> runs
                 [<v>,<v>,...,;<v>,<v>,...,;...]       (one time point per ';')
     .]

What ``readBenchmarkLog`` makes of it (read from its source; the validation below enforces it):
the experiment name and host are the *last whitespace token* of their line; a multiline block
ends only at a line starting with ``|>>>`` (a block without a final newline makes the parser loop
forever at end of file); run values are split on ``"; "``; ``nan`` / ``inf`` / empty become NULL
(``-inf`` would be stored as text, so we write every non-finite REAL as empty); column names go
into ``ALTER TABLE runs ADD <name> <TYPE>`` unquoted, so they must be SQL identifiers that are not
keywords; experiment-property names lose their spaces (``"objective alpha"`` becomes column
``objectivealpha`` of ``experiments``); enums are only inserted if no enum of that name is in the
database yet.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import io
import math
import numbers
import os
import re
import shutil
import socket
import sqlite3
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import validate
from ..errors import ConfigError
from ..storage.folders import atomic_path

__all__ = [
    "COLUMN_TYPES",
    "OMPL_STATUS_LABELS",
    "Column",
    "Experiment",
    "PlannerRuns",
    "format_log",
    "write_log",
    "write_database",
    "read_runs",
    "status_index",
]

#: Column types we can write. OMPL itself writes REAL, INTEGER, BOOLEAN and ENUM.
COLUMN_TYPES: tuple[str, ...] = ("REAL", "INTEGER", "BOOLEAN", "ENUM", "TEXT")

#: Labels of ``ompl::base::PlannerStatus`` values 0 .. TYPE_COUNT-1 as OMPL 2.0.1 writes them
#: (``PlannerStatus::asString``; ABORT and INFEASIBLE have no string of their own).
OMPL_STATUS_LABELS: tuple[str, ...] = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Unknown status",
    "Unknown status",
)

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*( [A-Za-z0-9_]+)*$")
_TOKEN_RE = re.compile(r"^\S+$")
# Columns readBenchmarkLog creates itself; ours must not collide with them (SQLite names are
# case-insensitive, OMPL's "already exists?" test is not).
_RUNS_FIXED = ("id", "experimentid", "plannerid")
_PROGRESS_FIXED = ("runid",)
_EXPERIMENTS_FIXED = (
    "id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname",
    "cpuinfo", "date", "seed", "setup",
)


def _check_sql_column(key: str, db_name: str, sql_type: str) -> None:
    """Run the exact ``ALTER TABLE ... ADD <name> <TYPE>`` OMPL will run, on a scratch table."""
    conn = sqlite3.connect(":memory:")
    try:
        conn.execute("CREATE TABLE t (x INTEGER)")
        conn.execute(f"ALTER TABLE t ADD {db_name} {sql_type}")
    except sqlite3.Error as exc:
        raise ConfigError(key, f"{db_name!r} is not usable as an SQLite column name ({exc})") from None
    finally:
        conn.close()


@dataclass(frozen=True)
class Column:
    """One run (or progress, or experiment) property: ``name`` words and an SQL ``type``.

    ``name`` is one or more words of ``[A-Za-z0-9_]`` separated by single spaces, starting with a
    letter or ``_`` (``"J mean"``, ``"collision checks"``); ``type`` one of :data:`COLUMN_TYPES`.
    """

    name: str
    type: str

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.match(self.name):
            raise ConfigError(
                "column.name",
                f"must be words of [A-Za-z0-9_] separated by single spaces, got {self.name!r}",
            )
        if self.type not in COLUMN_TYPES:
            raise ConfigError(f"column {self.name!r}", f"type must be one of {COLUMN_TYPES}, got {self.type!r}")
        _check_sql_column(f"column {self.name!r}", self.db_name, self.type)

    @property
    def log_name(self) -> str:
        """The property as it appears in the log: ``"J mean REAL"``."""
        return f"{self.name} {self.type}"

    @property
    def db_name(self) -> str:
        """The ``runs`` column ``readBenchmarkLog`` makes of it: ``"J_mean"``."""
        return self.name.replace(" ", "_")

    @staticmethod
    def parse(spec: str | Column) -> Column:
        """``"J mean REAL"`` -> ``Column("J mean", "REAL")`` (a Column is returned as is)."""
        if isinstance(spec, Column):
            return spec
        if not isinstance(spec, str):
            raise ConfigError("column", f"expected 'name TYPE' or a Column, got {spec!r}")
        words = spec.split()
        if len(words) < 2:
            raise ConfigError("column", f"expected 'name TYPE', got {spec!r}")
        return Column(" ".join(words[:-1]), words[-1])


def status_index(status: Any, labels: Sequence[str] = OMPL_STATUS_LABELS) -> int:
    """An ENUM value as its index: an int in range, a label (first match), or an object with
    ``.value`` (``ompl.base.PlannerStatus.PlannerStatusType``)."""
    if hasattr(status, "value") and not isinstance(status, numbers.Number):
        status = status.value
    if isinstance(status, str):
        if status not in labels:
            raise ConfigError("status", f"unknown label {status!r}; labels: {list(labels)}")
        return list(labels).index(status)
    if isinstance(status, bool) or not isinstance(status, numbers.Integral):
        raise ConfigError("status", f"expected an int or a label, got {status!r}")
    if not 0 <= int(status) < len(labels):
        raise ConfigError("status", f"{status} is outside 0..{len(labels) - 1}")
    return int(status)


def _format_value(key: str, column: Column, value: Any, enums: Mapping[str, Sequence[str]],
                  forbidden: str) -> str:
    """One value as text, in the spelling OMPL's parser (and SQLite's type affinity) accept."""
    if value is None:
        return ""
    t = column.type
    if t == "REAL":
        if isinstance(value, str) or not isinstance(value, numbers.Real):
            raise ConfigError(key, f"REAL value must be a number, got {value!r}")
        v = float(value)
        return repr(v) if math.isfinite(v) else ""
    if t == "INTEGER":
        if isinstance(value, numbers.Integral) and not isinstance(value, bool):
            return str(int(value))
        if isinstance(value, numbers.Real) and not isinstance(value, bool) and float(value).is_integer():
            return str(int(value))
        raise ConfigError(key, f"INTEGER value must be an integer, got {value!r}")
    if t == "BOOLEAN":
        if isinstance(value, (bool, numbers.Integral)) and int(value) in (0, 1):
            return "1" if bool(value) else "0"
        if type(value).__name__ == "bool_":  # numpy bool
            return "1" if bool(value) else "0"
        raise ConfigError(key, f"BOOLEAN value must be a bool (or 0/1), got {value!r}")
    if t == "ENUM":
        labels = enums.get(column.db_name)
        if labels is None:
            raise ConfigError(key, f"no enum named {column.db_name!r} in the experiment's enums {list(enums)}")
        try:
            return str(status_index(value, labels))
        except ConfigError as exc:
            raise ConfigError(key, exc.problem) from None
    text = str(value)
    bad = [c for c in forbidden + "\n\r" if c in text]
    if bad:
        raise ConfigError(key, f"TEXT value must not contain {bad!r}, got {text!r}")
    return text


def _check_free_text(key: str, text: str) -> None:
    if "\n" in text or "\r" in text:
        raise ConfigError(key, f"must be a single line, got {text!r}")


def _block(key: str, text: str) -> str:
    """A ``<<<| ... |>>>`` body: ends with a newline; no line may start with ``|>>>``."""
    if any(line.startswith("|>>>") for line in text.splitlines()):
        raise ConfigError(key, "no line may start with '|>>>'")
    if text and not text.endswith("\n"):
        text += "\n"
    return text


def _columns(key: str, specs: Iterable[str | Column], fixed: Sequence[str]) -> tuple[Column, ...]:
    cols = tuple(Column.parse(s) for s in specs)
    seen: dict[str, str] = {f.lower(): f for f in fixed}
    for c in cols:
        low = c.db_name.lower()
        if low in seen:
            raise ConfigError(key, f"column {c.log_name!r} clashes with {seen[low]!r} (SQLite names are case-insensitive)")
        seen[low] = c.log_name
    return tuple(sorted(cols, key=lambda c: c.log_name))  # OMPL sorts the property names


def _ompl_version() -> str:
    try:
        from importlib.metadata import version

        return version("ompl")
    except Exception:  # noqa: BLE001 - no metadata: still write a parseable version
        return "0.0.0"


@dataclass(frozen=True)
class Experiment:
    """The experiment header of a log (one log = one experiment = one row of ``experiments``).

    ``name`` and ``host`` must be single tokens (OMPL's parser keeps the last token of their
    line). ``properties`` maps ``"name TYPE"`` to a value; they become columns of
    ``experiments`` (named with the spaces removed, as OMPL does). ``enums`` maps an ENUM column's
    ``db_name`` to its labels (value i = label i); the default is OMPL's ``status``.
    ``run_count`` defaults to the largest number of runs of any planner.
    """

    name: str
    total_time: float
    time_limit: float
    seed: int = 0
    memory_limit: float = 0.0
    run_count: int | None = None
    host: str = field(default_factory=socket.gethostname)
    start_time: _dt.datetime = field(default_factory=_dt.datetime.now)
    setup_info: str = ""
    cpu_info: str = ""
    properties: Mapping[str, Any] = field(default_factory=dict)
    enums: Mapping[str, Sequence[str]] = field(default_factory=lambda: {"status": OMPL_STATUS_LABELS})
    version: str = field(default_factory=_ompl_version)

    def __post_init__(self) -> None:
        for key in ("name", "host", "version"):
            v = getattr(self, key)
            if not isinstance(v, str) or not _TOKEN_RE.match(v):
                raise ConfigError(f"experiment.{key}", f"must be one non-empty token without whitespace, got {v!r}")
        for key in ("total_time", "time_limit", "memory_limit"):
            validate.number(f"experiment.{key}", getattr(self, key), lo=0.0)
        validate.integer("experiment.seed", self.seed, lo=0)
        if self.run_count is not None:
            validate.integer("experiment.run_count", self.run_count, lo=0)
        if not isinstance(self.start_time, _dt.datetime):
            raise ConfigError("experiment.start_time", f"must be a datetime, got {self.start_time!r}")
        _block("experiment.setup_info", self.setup_info)
        _block("experiment.cpu_info", self.cpu_info)
        seen: dict[str, str] = {f: f for f in _EXPERIMENTS_FIXED}
        for spec, value in self.properties.items():
            col = Column.parse(spec)
            db = col.name.replace(" ", "").replace("-", "_").lower()
            _check_sql_column(f"experiment.properties[{spec!r}]", db, col.type)
            if db in seen:
                raise ConfigError(f"experiment.properties[{spec!r}]", f"clashes with experiments column {seen[db]!r}")
            seen[db] = spec
            _format_value(f"experiment.properties[{spec!r}]", col, value, self.enums, forbidden="")
            if " = " in str(value):
                raise ConfigError(f"experiment.properties[{spec!r}]", "value must not contain ' = '")
        for name, labels in self.enums.items():
            if not _TOKEN_RE.match(name) or "|" in name:
                raise ConfigError(f"experiment.enums[{name!r}]", "enum name must be one token without '|'")
            if not labels or any(("|" in lab or "\n" in lab or "\r" in lab) for lab in labels):
                raise ConfigError(f"experiment.enums[{name!r}]", "labels must be non-empty, without '|' or newlines")


@dataclass(frozen=True)
class PlannerRuns:
    """One "planner" of the log (for us an objective x planner combination) and its runs.

    ``runs``: one mapping per run, column name (``"J mean"``, without the type) -> value; a
    missing or ``None`` value is written empty (NULL). ``common``: the planner's settings
    (``"name = value"`` lines; Planner Arena shows them; the database keeps them as text in
    ``plannerConfigs.settings``). ``progress``: optional, one list of time points per run, each a
    mapping progress-column name -> value (needs ``progress_columns`` with ``"time REAL"``).
    """

    name: str
    runs: Sequence[Mapping[str, Any]]
    common: Mapping[str, Any] = field(default_factory=dict)
    progress: Sequence[Sequence[Mapping[str, Any]]] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError("planner.name", f"must be a non-empty string, got {self.name!r}")
        _check_free_text("planner.name", self.name)
        for k, v in self.common.items():
            _check_free_text(f"planner {self.name!r}.common", f"{k} = {v}")
        if self.progress and len(self.progress) != len(self.runs):
            raise ConfigError(
                f"planner {self.name!r}.progress",
                f"needs one series per run ({len(self.runs)}), got {len(self.progress)}",
            )


def format_log(
    experiment: Experiment,
    planners: Sequence[PlannerRuns],
    columns: Sequence[str | Column],
    progress_columns: Sequence[str | Column] = (),
) -> str:
    """The text of an OMPL benchmark log (see the module docstring for the format).

    ``columns``: the run-property schema (``"J mean REAL"`` or :class:`Column`), the same for
    every planner; every key of every run must be one of its names. ``progress_columns``: the
    schema of the optional progress series (must contain ``"time REAL"`` if any is given).
    REAL values are written with full precision (``repr``), where OMPL writes 6 digits.
    """
    if not planners:
        raise ConfigError("planners", "there is no experimental data to save")
    cols = _columns("columns", columns, _RUNS_FIXED)
    pcols = _columns("progress_columns", progress_columns, _PROGRESS_FIXED)
    if pcols and "time REAL" not in {c.log_name for c in pcols}:
        raise ConfigError("progress_columns", "must contain 'time REAL' (the progress table's key)")
    names = [p.name for p in planners]
    if len(set(names)) != len(names):
        raise ConfigError("planners", f"planner names must be unique, got {names}")
    by_name = {c.name: c for c in cols}
    pby_name = {c.name: c for c in pcols}
    enums = experiment.enums
    for c in (*cols, *pcols):
        if c.type == "ENUM" and c.db_name not in enums:
            raise ConfigError(f"column {c.log_name!r}", f"no enum {c.db_name!r} in experiment.enums {list(enums)}")

    run_count = experiment.run_count
    if run_count is None:
        run_count = max(len(p.runs) for p in planners)
    out: list[str] = []
    w = out.append
    w(f"OMPL version {experiment.version}\n")
    w(f"Experiment {experiment.name}\n")
    props = sorted(experiment.properties.items(), key=lambda kv: Column.parse(kv[0]).log_name)
    w(f"{len(props)} experiment properties\n")
    for spec, value in props:
        col = Column.parse(spec)
        text = _format_value(f"experiment.properties[{spec!r}]", col, value, enums, forbidden="")
        w(f"{col.log_name} = {text}\n")
    w(f"Running on {experiment.host}\n")
    w(f"Starting at {experiment.start_time.strftime('%Y-%m-%d %H:%M:%S')}\n")
    w("<<<|\n" + _block("setup_info", experiment.setup_info) + "|>>>\n")
    w("<<<|\n" + _block("cpu_info", experiment.cpu_info) + "|>>>\n")
    w(f"{int(experiment.seed)} is the random seed\n")
    w(f"{float(experiment.time_limit)!r} seconds per run\n")
    w(f"{float(experiment.memory_limit)!r} MB per run\n")
    w(f"{int(run_count)} runs per planner\n")
    w(f"{float(experiment.total_time)!r} seconds spent to collect the data\n")
    w(f"{len(enums)} enum type{'s' if len(enums) != 1 else ''}\n")
    for name, labels in enums.items():
        w(name + "".join("|" + lab for lab in labels) + "\n")
    w(f"{len(planners)} planners\n")
    for p in planners:
        w(p.name + "\n")
        common = sorted(p.common.items(), key=lambda kv: str(kv[0]))
        w(f"{len(common)} common properties\n")
        for k, v in common:
            w(f"{k} = {v}\n")
        w(f"{len(cols)} properties for each run\n")
        for c in cols:
            w(c.log_name + "\n")
        w(f"{len(p.runs)} runs\n")
        for i, run in enumerate(p.runs):
            unknown = sorted(set(run) - set(by_name))
            if unknown:
                raise ConfigError(f"planner {p.name!r}.runs[{i}]", f"unknown columns {unknown}; schema: {sorted(by_name)}")
            w("".join(
                _format_value(f"planner {p.name!r}.runs[{i}][{c.name!r}]", c, run.get(c.name), enums, ";") + "; "
                for c in cols
            ) + "\n")
        if p.progress:
            if not pcols:
                raise ConfigError(f"planner {p.name!r}.progress", "given without progress_columns")
            w(f"{len(pcols)} progress properties for each run\n")
            for c in pcols:
                w(c.log_name + "\n")
            w(f"{len(p.progress)} runs\n")
            for i, series in enumerate(p.progress):
                line = []
                for j, sample in enumerate(series):
                    unknown = sorted(set(sample) - set(pby_name))
                    if unknown:
                        raise ConfigError(f"planner {p.name!r}.progress[{i}][{j}]", f"unknown columns {unknown}")
                    if sample.get("time") is None:
                        raise ConfigError(f"planner {p.name!r}.progress[{i}][{j}]", "needs a 'time'")
                    line.append("".join(
                        _format_value(f"planner {p.name!r}.progress[{i}][{j}][{c.name!r}]", c, sample.get(c.name),
                                      enums, ",;") + ","
                        for c in pcols
                    ) + ";")
                w("".join(line) + "\n")
        w(".\n")
    return "".join(out)


def write_log(
    path: str | os.PathLike[str],
    experiment: Experiment,
    planners: Sequence[PlannerRuns],
    columns: Sequence[str | Column],
    progress_columns: Sequence[str | Column] = (),
) -> Path:
    """Write :func:`format_log`'s text to ``path`` atomically (temp file, fsync, ``os.replace``).

    Returns the path. Nothing is written if validation fails.
    """
    text = format_log(experiment, planners, columns, progress_columns)
    path = Path(path)
    with atomic_path(path, ".tmp") as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
    return path


def _ompl_statistics():
    """OMPL's ``readBenchmarkLog(dbname, filenames, moveitformat)`` and ``computeViews``."""
    try:
        from ompl.tools import computeViews, readBenchmarkLog
    except ImportError:  # the C++ tools module missing: the pure-Python parser is still there
        from ompl._benchmark_statistics import computeViews, readBenchmarkLog
    return readBenchmarkLog, computeViews


def write_database(
    log_paths: Sequence[str | os.PathLike[str]],
    db_path: str | os.PathLike[str],
    *,
    append: bool = False,
    views: bool = True,
) -> Path:
    """Build the Planner Arena SQLite database from OMPL logs with OMPL's ``readBenchmarkLog``.

    Several logs (one per worker, say) are merged: one ``experiments`` row per log, planners with
    the same name and settings share one ``plannerConfigs`` row, every run is a ``runs`` row whose
    columns are the union of the logs' run properties. ``append=False`` replaces ``db_path``;
    ``append=True`` adds to an existing database. Either way the result appears atomically (the
    parser works on a temporary copy). ``views``: also create OMPL's ``bestPlannerConfigs*``
    views (as ``ompl_benchmark_statistics.py`` does), if ``runs`` has ``time`` and ``solved``.
    The parser's progress prints are swallowed.
    """
    logs = [str(Path(p)) for p in log_paths]
    if not logs:
        raise ConfigError("log_paths", "no log files given")
    for p in logs:
        if not Path(p).is_file():
            raise ConfigError("log_paths", f"no such log file: {p}")
    read_log, compute_views = _ompl_statistics()
    db_path = Path(db_path)
    with atomic_path(db_path, ".db.tmp") as tmp:
        if append and db_path.exists():
            shutil.copyfile(db_path, tmp)
        else:
            tmp.unlink()
        with contextlib.redirect_stdout(io.StringIO()):
            read_log(str(tmp), logs, False)
            if views:
                conn = sqlite3.connect(tmp)
                try:
                    have = {row[1] for row in conn.execute("PRAGMA table_info(runs)")}
                finally:
                    conn.close()
                if {"time", "solved"} <= have:
                    compute_views(str(tmp), False)
    return db_path


def read_runs(db_path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """All runs of a database, each a dict of its ``runs`` columns plus ``planner`` (the
    ``plannerConfigs`` name) and ``experiment`` (the ``experiments`` name), in insertion order."""
    conn = sqlite3.connect(str(db_path))
    conn.row_factory = sqlite3.Row
    try:
        rows = conn.execute(
            "SELECT plannerConfigs.name AS planner, experiments.name AS experiment, runs.* FROM runs "
            "JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
            "JOIN experiments ON experiments.id = runs.experimentid ORDER BY runs.id"
        ).fetchall()
        return [dict(r) for r in rows]
    finally:
        conn.close()
