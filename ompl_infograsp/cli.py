"""The ``ompl-infograsp`` command (also ``python -m ompl_infograsp``).

Exit codes: 0 planned (an exact path, the grasp closed); 1 no path to the goal within the budget
(``result.json``'s status ``failed``, or ``approximate``: the path ends short of it); 2 bad input (one
line naming the key, no traceback, nothing written); 130 / 143 stopped by SIGINT (Ctrl-C) / SIGTERM
(no partial output folder is left).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any
from pathlib import Path

from . import interrupts
from .errors import ConfigError, InfograspError

if TYPE_CHECKING:
    from .model.robot_init import InitOptions

EXIT_OK, EXIT_NO_PATH, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, like every other bad input
        sys.stderr.write(f"ompl-infograsp: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _plan(args: argparse.Namespace) -> int:
    from .run import pipeline
    from .run.config import load_config
    from .storage.folders import claim
    from .run.results import write_outputs
    from .seeding import quiet_ompl, seed_ompl

    if args.out is not None and not args.out.strip():   # else named output.dir, a key the user did not write
        raise ConfigError("--out", "must be a folder path, got an empty string")
    cfg = load_config(args.config, seed=args.seed, planner=args.planner, objective=args.objective, time=args.time, out=args.out)
    target = claim(cfg.output.dir, "plan", "--out" if args.out is not None else "output.dir")
    quiet_ompl()
    seed_ompl(cfg.seed)
    setup = pipeline.build_setup(cfg)
    outcome = pipeline.run(cfg, setup)
    res = write_outputs(outcome, target, pipeline.model_files(setup.robot))
    print(summary_line(res, str(cfg.output.dir)))
    return plan_exit_code(res["status"])


def plan_exit_code(status: str) -> int:
    """``plan``'s exit code from ``result.json``'s ``status``: 0 only for an exact path (it ends
    at the pre-grasp and the grasp was closed); 1 for ``failed`` and for ``approximate``, whose
    path ends short of the goal with no grasp (it exited 0, so a script took it for a plan)."""
    return EXIT_OK if status == "exact" else EXIT_NO_PATH


def summary_line(res: dict, out_dir: str) -> str:
    """``plan``'s one-line report from its ``result.json`` content. An exact plan: cost, budget
    used, coverage, the grasp criterion. An approximate one says how far short of the goal it
    ends (no grasp is closed); a failed one that the planner found no path within its budget,
    which budget it had, and what to raise (exit 1)."""
    pl, m, status = res["planner"], res["metrics"], res["status"]
    objective, name = res["objective"]["name"], pl["name"]
    used = f"{pl['milestones']} milestones, {res['timing']['planning']:.2f} s"
    if status == "failed":
        cap = pl.get("max_milestones")
        limits = f"planner.time {pl['time']:g} s" + (f", planner.max_milestones {cap}" if cap is not None and name in ("PRM", "PRMstar") else "")
        why = ("its roadmap does not connect them" if name in ("PRM", "PRMstar") else f"OMPL: {pl.get('ompl_status')}")
        edge = res["config"]["planner"].get("max_edge")
        if edge is not None and name in ("FMT", "BFMT"):    # they connect neighbours farther than that
            why += f"; planner.max_edge {edge:g} rad makes every longer motion invalid, and {name} connects farther (null lifts the limit)"
        return (f"failed: no path from the start to the goal: {objective} with {name} found none within its budget "
                f"({limits}; used {used}; {why}); a larger budget or another planner.type may find one; "
                f"wrote {out_dir}/result.json")
    crit = res["grasp"]["criterion"]
    if status == "approximate":
        import numpy as np
        q = np.asarray(res["path"]["milestones_arm"], float)
        short = float(np.linalg.norm(q[-1] - np.asarray(res["path"]["goal_arm"], float))) if len(q) else float("nan")
        grasp = f"; the path ends {short:.3f} rad (joint distance) short of the goal, so no grasp was closed"
    else:
        grasp = "" if crit is None else ("; grasp criterion holds" if crit["success"] else f"; grasp criterion fails ({crit['reason']})")
    return (f"{status}: {objective} with {name}, cost {res['objective']['cost']}, {used}; "
            f"particle coverage {m['particle_coverage']}{grasp}; wrote {out_dir}/result.json")


def _trials(args: argparse.Namespace) -> int:
    from .experiments.trials import parse_objectives, run_trials

    return run_trials(args.config, args.trials, args.out, parse_objectives(args.objectives),
                      replans=args.replans, workers=args.workers, simulator=args.simulator)


def _bench(args: argparse.Namespace) -> int:
    from .experiments.bench import BACKENDS, run_bench
    from .experiments.bench_config import load_bench
    from .errors import ConfigError
    from .experiments.sweep import SweepOptions

    from . import validate

    bench = load_bench(args.config)
    backend = args.backend or ("dask" if args.address else bench.backend)
    address = args.address or bench.address
    if backend not in BACKENDS:
        raise ConfigError("--backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "dask" and not address:
        raise ConfigError("--address" if args.backend or args.address else "address",
                          "the dask backend needs a scheduler address (--address or address:)")
    workers = bench.workers if args.workers is None else validate.integer("--workers", args.workers, lo=1)
    options = SweepOptions(backend=backend, workers=workers, address=address if backend == "dask" else None)
    res = run_bench(bench, args.out, options)
    solved = sum(1 for r in res.records if r.ok and r.value.get("solved"))
    print(
        f"bench {bench.name}: {len(res.records)} runs ({solved} exact, {res.errors} errors) in {res.seconds:.1f} s; "
        f"wrote {res.database}, {len(res.logs)} logs, summary.md/.csv, {len(res.plots)} plots in {res.out}"
    )
    for r in res.records:
        if not r.ok:
            sys.stderr.write(f"run {r.args['scenario']} {r.args['planner']}_{r.args['objective']} seed {r.args['seed']}: {r.error}\n")
    return EXIT_OK if res.errors == 0 else EXIT_NO_PATH


# ------------------------------------------------------------------------------ robot init
def _floats(key: str, text: str, n: int | None = None) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip() != "")
    except ValueError:
        raise ConfigError(key, f"must be comma-separated numbers, got {text!r}") from None
    if n is not None and len(vals) != n:
        raise ConfigError(key, f"needs {n} numbers, got {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise ConfigError(key, f"must be finite, got {text!r}")
    return vals


def _assignments(key: str, text: str | None) -> tuple[tuple[str, float], ...]:
    if not text:
        return ()
    out = []
    for item in text.split(","):
        name, sep, val = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(key, f"expected joint=value[,joint=value...], got {item!r}")
        out.append((name.strip(), _floats(key, val, 1)[0]))
    return tuple(out)


def _frame(key: str, text: str) -> dict[str, Any]:
    """``NAME=PARENT:x,y,z[:r,p,y]`` -> a frames entry."""
    name, sep, rest = text.partition("=")
    parts = rest.split(":")
    if not sep or not name or len(parts) not in (2, 3) or not parts[0]:
        raise ConfigError(key, f"expected NAME=PARENT:x,y,z[:roll,pitch,yaw], got {text!r}")
    xyz = _floats(key, parts[1], 3)
    rpy = _floats(key, parts[2], 3) if len(parts) == 3 else (0.0, 0.0, 0.0)
    return {"name": name, "parent": parts[0], "xyz": list(xyz), "rpy": list(rpy)}


def _init_options(args: argparse.Namespace) -> "InitOptions":
    """InitOptions from the ``robot init`` command line (ConfigError naming the flag)."""
    from .model.robot_init import InitOptions, name_problem

    sensors = []
    for item in (args.sensors or "").split(","):
        if not item.strip():
            continue
        pattern, sep, radius = item.rpartition(":")
        if not sep or not pattern:
            raise ConfigError("--sensors", f"expected 'regex:radius', got {item!r}")
        r = _floats("--sensors", radius, 1)[0]
        if r <= 0:
            raise ConfigError("--sensors", f"radius must be > 0, got {item!r}")
        try:
            re.compile(pattern)
        except re.error as exc:
            raise ConfigError("--sensors", f"bad regex {pattern!r}: {exc}") from None
        sensors.append((pattern, r))
    frames = [_frame("--frame", f) for f in (args.frame or [])]
    palm = args.palm_frame
    if "=" in palm:
        frames.append(_frame("--palm-frame", palm))
        palm = palm.split("=", 1)[0]
    for key, path in (("--arm-urdf", args.arm_urdf), ("--hand-urdf", args.hand_urdf), ("--arm-srdf", args.arm_srdf)):
        if path is not None and not Path(path).is_file():
            raise ConfigError(key, f"no such file: {path}")
    name = args.name or Path(args.out).name
    problem = None if args.name else name_problem(name)
    if problem:             # the name comes from --out
        raise ConfigError("--name", f"the --out folder's name cannot name the description ({problem}); give --name")
    return InitOptions(
        name=name, arm_urdf=args.arm_urdf, palm_frame=palm, sensors=tuple(sensors),
        hand_urdf=args.hand_urdf, mount_frame=args.mount_frame,
        mount_xyz=_floats("--mount-xyz", args.mount_xyz, 3), mount_rpy=_floats("--mount-rpy", args.mount_rpy, 3),
        arm_srdf=args.arm_srdf,
        hand_joints=tuple(j for j in (args.hand_joints or "").split(",") if j),
        arm_joints=tuple(j for j in (args.arm_joints or "").split(",") if j),
        frames=tuple(frames), hand_open=_assignments("--hand-open", args.hand_open),
        hand_closed=_assignments("--hand-closed", args.hand_closed),
        held=_assignments("--hold", args.hold),
        start=_floats("--start", args.start) if args.start else None,
        samples=args.samples, fit=not args.no_fit, seed=args.seed,
        grasp_criterion=args.grasp_criterion, mesh_links=args.mesh_links, drop_links=args.drop_links)


def _robot_init(args: argparse.Namespace) -> int:
    from .model.robot_init import create_robot

    opts = _init_options(args)
    path, summary = create_robot(opts, args.out)
    print(f"wrote {path}: {summary['dof']} joints ({summary['arm_dof']} arm), "
          f"{summary['geometries']} collision {'primitives' if opts.fit else 'meshes'}, {summary['self_pairs']} self pairs checked, "
          f"disabled {summary['disabled']}, {summary['sensors']} sensors")
    if summary.get("no_collision"):
        print(f"warning: links with a visual but no collision geometry in the URDF: {', '.join(summary['no_collision'])}; "
              "the planner and MuJoCo see nothing there (only sensor spheres on them touch): the fingers pass "
              "through the object", file=sys.stderr)
    if summary.get("buried"):
        meshed = set(summary.get("meshed_links", ()))
        links = sorted({link for _, link, _ in summary["buried"] if link in meshed})
        listed = ", ".join(f"{name} {depth * 1e3:.1f} mm inside {link}" for name, link, depth in summary["buried"])
        hint = (f"; where the sensor is flush with the mesh's face, keep those meshes: --mesh-links '{'|'.join(links)}'"
                if links else "; those primitives are the URDF's own (no mesh to keep): move the sensor")
        print(f"warning: sensors inside their link's collision primitive ({listed}): the primitive meets the "
              f"object before the sensor, which may never touch it{hint}", file=sys.stderr)
    if summary.get("buried_in_meshes"):
        listed = ", ".join(f"{name} {depth * 1e3:.1f} mm inside {link}" for name, link, depth in summary["buried_in_meshes"])
        print(f"warning: sensors inside their link's collision mesh ({listed}): the mesh meets the object before "
              "the sensor, which may never touch it (in MuJoCo the link takes the load and the sensor feels no "
              "grasp); move the sensor onto the mesh's face (--frame)", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ompl-infograsp", description="Exploratory reach-to-grasp planning under object-pose uncertainty.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    plan = sub.add_parser("plan", help="plan one reach-to-grasp from a YAML config")
    plan.add_argument("config", help="YAML run config (see README, Configuration)")
    plan.add_argument("--out", help="output folder (default: the config's output.dir)")
    plan.add_argument("--seed", type=int, help="override the config's seed")
    plan.add_argument("--planner", help="override planner.type, e.g. PRMstar or geometric::RRTstar")
    plan.add_argument("--objective", help="override objective.name: information | nominal | path_length")
    plan.add_argument("--time", type=float, help="override planner.time [s]")
    plan.set_defaults(func=_plan)

    tr = sub.add_parser("trials", help="closed-loop grasp trials: information vs nominal vs path_length")
    tr.add_argument("config")
    tr.add_argument("--trials", type=int, default=20, help="number of paired trials")
    tr.add_argument("--out", required=True, help="output folder (resumes if it holds earlier trials of this config)")
    tr.add_argument("--objectives", default="information,nominal,path_length")
    tr.add_argument("--replans", type=int, default=None, help="max re-plans per trial (default: trials.max_replans)")
    tr.add_argument("--workers", type=int, default=1)
    tr.add_argument("--simulator", default="kinematic",
                    help="kinematic (guarded kinematic execution, geometric grasp criterion) | mujoco (MuJoCo "
                         "executes, senses and lifts; needs the 'sim' extra)")
    tr.set_defaults(func=_trials)

    be = sub.add_parser("bench", help="benchmark objectives x planners x scenarios in OMPL's log format")
    be.add_argument("config", help="bench YAML (configs/bench*.yaml)")
    be.add_argument("--out", required=True, help="output folder (resumes if it holds earlier runs of this bench)")
    be.add_argument("--workers", type=int, default=None, help="processes at a time (default: the bench's workers:)")
    be.add_argument("--backend", default=None, help="sequential | processes | dask")
    be.add_argument("--address", default=None, help="Dask scheduler address for --backend dask")
    be.set_defaults(func=_bench)

    rb = sub.add_parser("robot", help="robot descriptions").add_subparsers(dest="robot_command", required=True, parser_class=_Parser)
    ri = rb.add_parser("init", help="write a robot description (YAML + fitted primitives + SRDF) from URDFs")
    ri.add_argument("--arm-urdf", required=True, help="arm URDF (or one URDF holding arm and hand)")
    ri.add_argument("--arm-srdf", help="an SRDF whose disabled pairs are kept too")
    ri.add_argument("--hand-urdf", help="a separate hand URDF, mounted at --mount-frame")
    ri.add_argument("--mount-frame", help="arm frame the hand's root is attached to")
    ri.add_argument("--mount-xyz", default="0,0,0")
    ri.add_argument("--mount-rpy", default="0,0,0")
    ri.add_argument("--arm-joints", help="planned joints, comma-separated (default: all arm joints)")
    ri.add_argument("--hand-joints", help="hand joints of a single URDF, comma-separated")
    ri.add_argument("--palm-frame", required=True, help="NAME or NAME=PARENT:x,y,z[:r,p,y] (z: palm normal, x: along the fingers)")
    ri.add_argument("--frame", action="append", help="extra frame NAME=PARENT:x,y,z[:r,p,y] (repeatable)")
    ri.add_argument("--sensors", required=True, help="tactile sensors 'frame-regex:radius,...' [m] (a frame matched by several takes the first's radius)")
    ri.add_argument("--hand-open", help="open posture joint=value,...")
    ri.add_argument("--hand-closed", help="closed posture joint=value,... (default: upper limits)")
    ri.add_argument("--hold", help="joints neither planned nor in the hand (a second arm, a torso), held at "
                                   "joint=value,... (default: 0, or the limit nearest it)")
    ri.add_argument("--start", help="start arm configuration, comma-separated [rad]")
    ri.add_argument("--samples", type=int, default=10000, help="random configurations for the disabled pairs")
    ri.add_argument("--no-fit", action="store_true", help="plan with the URDF's meshes (no fitted primitives)")
    ri.add_argument("--mesh-links", help="links (regex, full match) whose collision meshes are kept instead of "
                                         "fitted: a concave part the object must fit into, e.g. a gripper's L-shaped jaw")
    ri.add_argument("--drop-links", help="links (regex, full match) whose collision geometry is left out: a "
                                         "safety volume around a whole hand (the Tiago's hand_safety_box)")
    ri.add_argument("--seed", type=int, default=0)
    ri.add_argument("--grasp-criterion", choices=("hand", "gripper"), default="hand",
                    help="grasp test: thumb + fingers (hand) or two jaw pads '*_pad' (gripper)")
    ri.add_argument("--name", help="description name (default: the --out folder's name)")
    ri.add_argument("--out", required=True, help="new or empty folder to write")
    ri.set_defaults(func=_robot_init)
    return p


def _show_progress() -> None:
    """The package's log records of INFO and above on stderr, one line each (``ompl-infograsp:
    ...``): a first signed-distance grid or convex decomposition, which takes seconds to a
    minute, says so instead of looking hung. A Python user of the package configures logging
    as they like (nothing is shown by default)."""
    import logging

    log = logging.getLogger("ompl_infograsp")
    if not any(getattr(h, "_ompl_infograsp", False) for h in log.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("ompl-infograsp: %(message)s"))
        handler._ompl_infograsp = True          # type: ignore[attr-defined]
        log.addHandler(handler)
    log.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; SIGINT/SIGTERM raise :class:`~.interrupts.Interrupted` from here on."""
    interrupts.install()
    _show_progress()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        func: Callable[[argparse.Namespace], int] = args.func
        code = func(args)
        interrupts.check()      # a signal whose exception Python swallowed still stops with 130 / 143
        return code
    except InfograspError as exc:
        sys.stderr.write(f"ompl-infograsp: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        interrupts.clear()
        sys.stderr.write(f"ompl-infograsp: interrupted ({exc}); nothing half-written was left\n")
        return interrupts.exit_code(exc)


def entry() -> None:
    """Console entry point. Exits without interpreter teardown once everything is flushed:
    nanobind would otherwise print a (harmless, known) "leaked instances" report of OMPL's
    bindings on every exit."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
