"""Run independent jobs (benchmark runs, trials) sequentially, across processes, or on Dask.

A job is a picklable top-level function called with one argument dict (``fn(**args)``); each dict
carries its own seed. OMPL's RNG is process-global and can be seeded only once per process
(``ompl.util.RNG.setSeed`` after the first RNG exists warns "Changing seed now will not lead to
deterministic sampling"), so by default every job runs in a fresh process:

* ``backend="processes"``: ``workers`` jobs at a time, each in a fresh ``python`` subprocess
  (killed if the sweep is interrupted).
* ``backend="sequential"``: one job at a time, each in a fresh ``python`` subprocess
  (``isolate=False``: in the calling process, for debugging; then only the first seed holds).
* ``backend="dask"``: tasks on a ``distributed`` cluster (``client`` or ``address``); with
  ``isolate=True`` each task runs its job in a fresh ``python`` subprocess on the worker (Dask
  worker processes are long-lived and daemonic, so ``multiprocessing`` children are not allowed).

Results come back as :class:`JobRecord` in the job order. A job that raises, or whose process
dies, gives a record with ``error`` set; the sweep goes on. Progress is shown with tqdm on stderr.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import pickle
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback as _tb
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .. import validate
from ..storage.folders import atomic_file
from ..errors import ConfigError, InfograspError

__all__ = [
    "BACKENDS",
    "SweepOptions",
    "JobRecord",
    "MissingDependencyError",
    "run_sweep",
]

BACKENDS: tuple[str, ...] = ("sequential", "processes", "dask")


class MissingDependencyError(InfograspError, ImportError):
    """An optional dependency (``distributed`` for the Dask backend) is not installed."""


@dataclass(frozen=True)
class SweepOptions:
    """How to run a sweep.

    backend: one of :data:`BACKENDS`. workers: processes at a time (``"processes"``).
    address: Dask scheduler address (``"dask"``, when no ``client`` is passed to
    :func:`run_sweep`). isolate: one fresh process per job for ``"sequential"`` and ``"dask"``
    (``"processes"`` always is). seed_key: if not None, every job dict must hold an int under
    this key. progress: show a tqdm bar on stderr. description: the bar's label.
    """

    backend: str = "processes"
    workers: int = 1
    address: str | None = None
    isolate: bool = True
    seed_key: str | None = "seed"
    progress: bool = True
    description: str = "sweep"

    def __post_init__(self) -> None:
        validate.choice("sweep.backend", self.backend, BACKENDS)
        object.__setattr__(self, "workers", validate.integer("sweep.workers", self.workers, lo=1))
        if self.address is not None:
            validate.string("sweep.address", self.address)
        validate.boolean("sweep.isolate", self.isolate)
        if self.seed_key is not None:
            validate.string("sweep.seed_key", self.seed_key)
        validate.boolean("sweep.progress", self.progress)
        validate.string("sweep.description", self.description)


@dataclass(frozen=True)
class JobRecord:
    """The outcome of one job: ``value`` (what the function returned) or ``error``.

    index: position in the job list. args: the job's argument dict. error: ``"Type: message"``
    of the exception (or how the process died), None on success. traceback: its text.
    seconds: wall time of the call in its process (None if unknown). pid, host: where it ran.
    """

    index: int
    args: Mapping[str, Any]
    value: Any = None
    error: str | None = None
    traceback: str | None = None
    seconds: float | None = None
    pid: int | None = None
    host: str | None = None

    @property
    def ok(self) -> bool:
        """True if the job returned normally."""
        return self.error is None


# ----------------------------------------------------------------------------------------------
# What runs inside the worker process


def _call(fn: Callable[..., Any], args: Mapping[str, Any]) -> dict[str, Any]:
    """Call ``fn(**args)``; return a picklable outcome (exceptions are caught, not raised)."""
    t0 = time.perf_counter()
    out: dict[str, Any] = {"pid": os.getpid(), "host": socket.gethostname()}
    try:
        out["value"] = fn(**args)
        out["error"] = None
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - a failing job must not kill the sweep
        out["value"] = None
        out["error"] = f"{type(exc).__name__}: {exc}"
        out["traceback"] = _tb.format_exc()
    out["seconds"] = time.perf_counter() - t0
    if out["error"] is None:
        try:  # fail here, with a clear message, rather than in the transport
            pickle.dumps(out["value"])
        except Exception as exc:  # noqa: BLE001
            out["value"] = None
            out["error"] = f"UnpicklableResult: {type(exc).__name__}: {exc}"
    return out


def _child_main(in_path: str, out_path: str) -> int:
    """Entry point of an isolated job process: read ``(fn, args)``, write ``_call``'s outcome.

    A SIGINT/SIGTERM (Ctrl-C reaches the whole process group) ends the job quietly, without a
    result: the parent drops the record in flight.
    """
    from ..interrupts import install

    install(once=True)   # Ctrl-C reaches the group and the parent's SIGTERM follows: unwind once
    try:
        with open(in_path, "rb") as f:
            fn, args = pickle.load(f)
        out = _call(fn, args)
        with atomic_file(out_path, "wb") as f:  # the parent sees a whole result or none
            pickle.dump(out, f)
    except KeyboardInterrupt:
        return 130
    return 0


def child_entry() -> None:
    """``python -c`` entry of a job process. It ends with ``os._exit`` once its output file is
    complete: the job's OMPL objects would otherwise make nanobind print its (harmless)
    "leaked instances" report at interpreter teardown, once per job."""
    code = _child_main(sys.argv[1], sys.argv[2])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _describe_exit(code: int) -> str:
    if code < 0:
        import signal

        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


#: Job processes still running (killed if the sweep is interrupted).
_LIVE: set[subprocess.Popen] = set()
_LIVE_LOCK = threading.Lock()


#: How long [s] an interrupted job process has to unwind (SIGTERM) before it is killed.
STOP_GRACE = 1.0


def _stop(procs: list[subprocess.Popen]) -> None:
    """Stop job processes: SIGTERM first, which a job turns into an unwinding interrupt (its
    ``finally`` blocks remove its temporary files and stop its own children, e.g. the CoACD
    process of a mesh's convex parts), then SIGKILL whatever still runs after
    :data:`STOP_GRACE`. A plain SIGKILL orphaned those grandchildren (CoACD kept a core busy
    for up to a minute) and left their temporary files in the cache."""
    for proc in procs:
        with contextlib.suppress(OSError):
            proc.terminate()
    deadline = time.monotonic() + STOP_GRACE
    for proc in procs:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(OSError):
                proc.kill()
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.wait(timeout=5)


def _stop_live_jobs() -> None:
    """Stop every job process this sweep started that is still running (after an interrupt)."""
    with _LIVE_LOCK:
        procs = list(_LIVE)
    _stop(procs)


def _call_isolated(fn: Callable[..., Any], args: Mapping[str, Any]) -> dict[str, Any]:
    """Run ``_call(fn, args)`` in a fresh ``python`` subprocess (its own OMPL RNG).

    A plain subprocess, not ``multiprocessing``: it works inside daemonic processes (Dask
    workers) and on every Python version. The child gets this process's ``sys.path``, as
    ``spawn`` would give it.
    """
    with tempfile.TemporaryDirectory(prefix="infograsp-job-") as d:
        in_path, out_path = str(Path(d) / "in.pkl"), str(Path(d) / "out.pkl")
        try:  # by value where plain pickle would need an importable name (e.g. __main__)
            import cloudpickle as pickler
        except ImportError:
            pickler = pickle
        with open(in_path, "wb") as f:
            pickler.dump((fn, dict(args)), f)
        env = dict(os.environ)
        paths = [p if p else os.getcwd() for p in sys.path]
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(paths))
        code = "from ompl_infograsp.experiments.sweep import child_entry; child_entry()"
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", code, in_path, out_path], env=env, cwd=os.getcwd())
        with _LIVE_LOCK:
            _LIVE.add(proc)
        try:
            returncode = proc.wait()
        except BaseException:
            _stop([proc])
            raise
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(proc)
        if os.path.exists(out_path):
            with open(out_path, "rb") as f:
                return pickle.load(f)
        return {
            "value": None,
            "error": f"WorkerDied: the job's process ended without a result ({_describe_exit(returncode)})",
            "seconds": time.perf_counter() - t0,
            "pid": None,
            "host": socket.gethostname(),
        }


# ----------------------------------------------------------------------------------------------
# Backends (run in the calling process)


def _record(index: int, args: Mapping[str, Any], out: Mapping[str, Any]) -> JobRecord:
    return JobRecord(
        index=index,
        args=args,
        value=out.get("value"),
        error=out.get("error"),
        traceback=out.get("traceback"),
        seconds=out.get("seconds"),
        pid=out.get("pid"),
        host=out.get("host"),
    )


def _failed(index: int, args: Mapping[str, Any], exc: BaseException) -> JobRecord:
    return JobRecord(
        index=index,
        args=args,
        error=f"{type(exc).__name__}: {exc}",
        traceback="".join(_tb.format_exception(exc)),
    )


def _run_sequential(fn, jobs, isolate, bar, on_record) -> list[JobRecord]:
    records = []
    for i, args in enumerate(jobs):
        out = _call_isolated(fn, args) if isolate else _call(fn, args)
        records.append(_record(i, args, out))
        on_record(records[-1])
        bar.update(1)
    return records


def _run_processes(fn, jobs, workers, bar, on_record) -> list[JobRecord]:
    """``workers`` jobs at a time, each in a fresh process (threads wait on the processes)."""
    records: list[JobRecord | None] = [None] * len(jobs)
    threads = cf.ThreadPoolExecutor(max_workers=min(workers, len(jobs)))
    try:
        futures = {threads.submit(_call_isolated, fn, args): i for i, args in enumerate(jobs)}
        for fut in cf.as_completed(futures):
            i = futures[fut]
            try:
                records[i] = _record(i, jobs[i], fut.result())
            except Exception as exc:  # noqa: BLE001 - e.g. the arguments did not pickle
                records[i] = _failed(i, jobs[i], exc)
            on_record(records[i])
            bar.update(1)
    except BaseException:  # an interrupt: drop the jobs in flight, stop their processes
        threads.shutdown(wait=False, cancel_futures=True)
        _stop_live_jobs()
        raise
    threads.shutdown(wait=True)
    return records  # type: ignore[return-value]


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise MissingDependencyError(
            "the 'dask' sweep backend needs the optional dependency 'distributed': "
            "pip install 'ompl_infograsp[cluster]' (or 'dask[distributed]')"
        ) from exc
    return distributed


def _run_dask(fn, jobs, client, address, isolate, bar, on_record) -> list[JobRecord]:
    distributed = _import_distributed()
    own = None
    if client is None:
        if address is None:
            raise ConfigError("sweep.address", "the 'dask' backend needs a client or a scheduler address")
        client = own = distributed.Client(address)
    records: list[JobRecord | None] = [None] * len(jobs)
    runner = _call_isolated if isolate else _call
    futures = []
    try:
        futures = [client.submit(runner, fn, args, pure=False) for args in jobs]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in distributed.as_completed(futures):
            i = index[fut.key]
            try:
                records[i] = _record(i, jobs[i], fut.result())
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker
                records[i] = _failed(i, jobs[i], exc)
            on_record(records[i])
            bar.update(1)
    finally:
        if futures:
            client.cancel([f for f in futures if not f.done()])
        if own is not None:
            own.close()
    return records  # type: ignore[return-value]


def run_sweep(
    fn: Callable[..., Any],
    jobs: Sequence[Mapping[str, Any]],
    options: SweepOptions = SweepOptions(),
    *,
    client: Any | None = None,
    on_record: Callable[[JobRecord], None] | None = None,
) -> list[JobRecord]:
    """Run ``fn(**job)`` for every job; return one :class:`JobRecord` per job, in job order.

    ``fn`` must be a top-level (importable, picklable) function and every job dict picklable.
    ``client``: a ``distributed.Client`` for the ``"dask"`` backend (else ``options.address``).
    A job that raises or whose process dies yields a record with ``error`` set.
    ``on_record`` is called in this process with each record as soon as its job ends (e.g. to
    append it to a log: a sweep interrupted later loses none of the finished jobs).
    """
    on_record = on_record or (lambda record: None)
    if not callable(fn):
        raise ConfigError("sweep.fn", f"must be callable, got {fn!r}")
    jobs = [dict(j) for j in jobs]
    if options.seed_key is not None:
        for i, job in enumerate(jobs):
            validate.integer(f"jobs[{i}].{options.seed_key}", job.get(options.seed_key))
    if options.backend != "dask" and client is not None:
        raise ConfigError("sweep.backend", "a client was given but the backend is not 'dask'")
    if options.backend == "dask":
        _import_distributed()  # fail before anything runs
    if not jobs:
        return []
    with tqdm(total=len(jobs), desc=options.description, file=sys.stderr, disable=not options.progress,
              unit="job") as bar:
        if options.backend == "sequential":
            return _run_sequential(fn, jobs, options.isolate, bar, on_record)
        if options.backend == "processes":
            return _run_processes(fn, jobs, options.workers, bar, on_record)
        return _run_dask(fn, jobs, client, options.address, options.isolate, bar, on_record)
