"""The output folder of a run: ``result.json`` (self-describing), ``trajectory.csv``, pictures.

The whole folder is written into a temporary sibling and renamed into place at the end
(:mod:`.outputs`), so a crash, an interrupt or a bad input never leaves a half-written folder
(or one that claims success), and nothing the program did not write is replaced.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .config import dataclass_dict
from ..storage.folders import Claim, atomic_file, publish, staging
from .pipeline import RunOutcome
from ..model.robot import RobotModel
from ..model.shapes import object_record

SCHEMA = "ompl_infograsp/result/1"


def _xyzquat(m: pin.SE3) -> list[float]:
    return [float(v) for v in pin.SE3ToXYZQUAT(m)]


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _primitive(geom: Any) -> dict[str, Any] | None:
    g = geom.geometry
    if isinstance(g, coal.Capsule):
        return {"type": "capsule", "radius": float(g.radius), "length": float(2 * g.halfLength)}
    if isinstance(g, coal.Cylinder):
        return {"type": "cylinder", "radius": float(g.radius), "length": float(2 * g.halfLength)}
    if isinstance(g, coal.Sphere):
        return {"type": "sphere", "radius": float(g.radius)}
    if isinstance(g, coal.Box):
        return {"type": "box", "size": [float(2 * h) for h in g.halfSide]}
    return None


def geometry_along(robot: RobotModel, qs: np.ndarray) -> list[dict[str, Any]]:
    """The robot's collision primitives and their world poses at each full configuration."""
    model, gmodel = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    out = []
    for go in gmodel.geometryObjects:
        prim = _primitive(go)
        if prim is not None:
            out.append({"name": go.name, "link": model.frames[go.parentFrame].name, **prim, "poses": []})
    for q in qs:
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        i = 0
        for k, go in enumerate(gmodel.geometryObjects):
            if _primitive(go) is not None:
                out[i]["poses"].append(_xyzquat(gdata.oMg[k]))
                i += 1
    return out


def _path_metrics(ev: Any, traj: Any, cost: float | None) -> dict[str, Any]:
    """Before/after-smoothing figures of one path: lengths, coverage, timing and jerk."""
    return {
        "joint_path_length": ev.joint_length,
        "palm_path_length": ev.palm_length,
        "particle_coverage": ev.coverage,
        "information_cost": float(ev.edge_costs.sum()),
        "objective_cost": cost,
        "waypoints": int(len(ev.J_edges) + 1),
        "duration": float(traj.duration),
        **{k: v for k, v in traj.jerk().items()},
    }


def execution_dict(o: RunOutcome) -> dict[str, Any] | None:
    """``result.json``'s ``execution``: the smoothed, timed path and the before/after figures."""
    ex, robot = o.execution, o.setup.robot
    if ex is None:
        return None
    dense = ex.evaluation.dense
    full = [robot.full_q(q, robot.q_hand_open) for q in dense]
    display = full + ([np.asarray(o.closure.q)] if o.closure is not None else [])   # as path.q + grasp.q
    sm = ex.smoothing
    traj = ex.trajectory
    return {
        "smoothed": sm is not None,
        "smoothing": sm.as_dict() if sm is not None else None,
        "path_arm": ex.path.tolist(),
        "q": [q.tolist() for q in full],
        "sensor_positions": [robot.sensor_positions(q).tolist() for q in display],
        "palm_positions": [robot.frame_placement(q, robot.palm_frame).translation.tolist() for q in display],
        "J_along_path": ex.evaluation.J_edges.tolist(),
        "before": _path_metrics(o.evaluation, ex.raw_trajectory, sm.cost_before if sm is not None else None),
        "after": _path_metrics(ex.evaluation, traj, sm.cost_after if sm is not None else None),
        "trajectory": {
            **traj.summary(),
            "dt": o.config.timing.dt,
            "velocity_limits": traj.v_max.tolist(),
            "acceleration_limits": traj.a_max.tolist(),
            "velocity_fallbacks": list(traj.fallbacks),
            "waypoint_times": traj.knot_times.tolist(),
            "samples_collision_free": ex.samples_valid,
        },
    }


def verdict_record(v: Any) -> dict[str, Any] | None:
    """The grasp criterion's verdict (``quality.GraspVerdict``) as JSON: NaN angles become null."""
    if v is None:
        return None
    rec = dataclass_dict(v)
    return {k: (_finite(x) if isinstance(x, float) else x) for k, x in rec.items()}


def result_dict(o: RunOutcome, model_files: dict[str, str]) -> dict[str, Any]:
    """``result.json``'s content (see the README's "Outputs" for every key)."""
    cfg, robot, plan = o.config, o.setup.robot, o.plan
    ev = o.evaluation
    dense_arm = ev.dense if ev is not None else np.zeros((0, len(robot.arm_idx_q)))
    path_q = np.array([robot.full_q(q, robot.q_hand_open) for q in dense_arm]) if len(dense_arm) else np.zeros((0, robot.model.nq))
    grasp_q = np.asarray(o.closure.q) if o.closure is not None else None
    display_q = np.vstack([path_q, grasp_q[None]]) if grasp_q is not None else path_q
    sensor_pos = [robot.sensor_positions(q).tolist() for q in display_q]
    palm_pos = [robot.frame_placement(q, robot.palm_frame).translation.tolist() for q in display_q]
    scene = o.setup.scene
    closure = dataclass_dict(o.closure) if o.closure is not None else None
    return {
        "schema": SCHEMA,
        "status": plan.status,
        "config": cfg.to_dict(),
        "robot": {"name": robot.name, "files": model_files, "nq": int(robot.model.nq)},
        "joint_names": [robot.model.names[j] for j in range(1, robot.model.njoints)],
        "arm_joint_names": list(robot.arm_joint_names),
        "path": {
            "q": path_q.tolist(),
            "milestones_arm": plan.path.tolist(),
            "root_arm": o.q_root.tolist(),
            "goal_arm": o.q_goal.tolist(),
        },
        "grasp": {"q": grasp_q.tolist() if grasp_q is not None else None, "closure": closure,
                  "criterion": verdict_record(o.verdict)},
        "planner": {
            "type": cfg.planner.type,
            "name": plan.planner,
            "ompl_status": plan.ompl_status,
            "milestones": plan.milestones,
            "edges": plan.edges,
            "time": cfg.planner.time,
            "max_milestones": cfg.planner.max_milestones,
        },
        "objective": {
            "name": cfg.objective,
            "weights": cfg.weights.as_dict(),
            "cost": _finite(plan.cost),
            "terms": o.objective_terms,
        },
        "metrics": {
            "particle_coverage": ev.coverage if ev else None,
            "joint_path_length": ev.joint_length if ev else None,
            "palm_path_length": ev.palm_length if ev else None,
        },
        "timing": o.timing,
        "execution": execution_dict(o),
        "J_along_path": ev.J_edges.tolist() if ev else [],
        "particles": o.belief.as_xyzquat().tolist(),
        "particle_weights": o.belief.weights.tolist(),
        "particles_touched": ev.touched.tolist() if ev else [],
        "object": {
            **object_record(scene.object_shape),   # shape + dimensions (mesh: file, sha256, triangles)
            "pose": _xyzquat(scene.object_pose),
        },
        "scene": {
            "table": {
                "size": list(scene.table_shape.size),
                "position": scene.table_pose.translation.tolist(),
            }
        },
        "observation": {
            "eta": cfg.observation.eta,
            "lambda": cfg.observation.lam,
            "d_max": cfg.observation.d_max,
            "noise_std": cfg.observation.noise_std,
        },
        "sensors": [{"name": s.name, "frame": s.frame, "radius": s.radius} for s in robot.sensors],
        "sensor_positions": sensor_pos,
        "palm_positions": palm_pos,
        "grasp_candidates": [
            {"q_arm": np.asarray(c.q_arm).tolist(), "approach_yaw": float(c.approach_yaw), "score": float(c.score),
             "grasp_ok": c.grasp_ok}
            for c in o.grasp_candidates
        ],
        "geometry": geometry_along(robot, display_q),
    }


def write_trajectory_csv(path: Path, o: RunOutcome, joint_names: list[str]) -> None:
    """The executed reach, timed: ``t`` [s], every joint's position (the hand held open), then
    ``<arm joint>_vel`` [rad/s] and ``<arm joint>_acc`` [rad/s^2], one row every ``timing.dt``
    (the last at the duration). No path (failed run): the header only. The fingers' closing
    (``grasp.q``) is not timed and is in result.json only."""
    robot = o.setup.robot
    arm = list(robot.arm_joint_names)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *joint_names, *[f"{n}_vel" for n in arm], *[f"{n}_acc" for n in arm]])
        if o.execution is None:
            return
        tr = o.execution.trajectory
        for t, q, qd, qdd in zip(tr.t, tr.q, tr.qd, tr.qdd):
            full = robot.full_q(q, robot.q_hand_open)
            w.writerow([f"{t:.9g}", *[f"{v:.9g}" for v in full], *[f"{v:.9g}" for v in qd], *[f"{v:.9g}" for v in qdd]])


def write_outputs(o: RunOutcome, target: Claim, model_files: dict[str, str]) -> dict[str, Any]:
    """Write the run's folder into a temporary sibling, then put it in place (:mod:`.outputs`:
    only a new or empty folder, or this program's own earlier result, is replaced).
    Returns the result dict."""
    from ..viz import render_figure, render_html

    res = result_dict(o, model_files)
    with staging(target) as tmp:
        with atomic_file(tmp / "result.json") as f:
            json.dump(res, f, indent=1)
        write_trajectory_csv(tmp / "trajectory.csv", o, res["joint_names"])
        if res["status"] != "failed":
            if o.config.output.figure:
                render_figure(res, tmp / "figure.png")
            if o.config.output.html:
                render_html(res, tmp / "view.html")
        publish(tmp, target)
    return res
