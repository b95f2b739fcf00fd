"""The numpy implementation of the information objective's edge cost before the compiled kernels
(commit 510ca5a), kept as the reference the fast path is tested against.

Same arithmetic as it was shipped: pinocchio FK at every interior waypoint on the reduced arm
model, the end placements from the full model (the node cache), ``ParticleFrames`` as three
GEMMs, ``h``/``Phi``/J with ``np.add.reduceat``, hand travel and d_Q in numpy. Eq. 2's symmetric
edge weight, Eq. 3's J, Eq. 1's heuristic terms.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ompl_infograsp.geometry.distances import (_cylinder_sd_inplace, point_box_signed_distance,
                                      point_sphere_signed_distance, shape_kind)
from ompl_infograsp.geometry.metrics import d_bound, hand_travel, joint_limit_penalty, se3_distance
from ompl_infograsp.planning.objective import EdgeTerms, InformationGainObjective
from ompl_infograsp.belief.observation import J_MIN, ObservationModel


class NumpyParticleFrames:
    """The particles' object frames as three (3, K) matrices: ``points @ a[i] - b[i]``."""

    def __init__(self, rotations: np.ndarray, translations: np.ndarray, shape) -> None:
        rot = np.asarray(rotations, dtype=float)
        tr = np.asarray(translations, dtype=float)
        self.shape = shape
        self.kind = shape_kind(shape)
        self.a = [np.ascontiguousarray(rot[:, :, i].T) for i in range(3)]
        b = np.einsum("kji,kj->ik", rot, tr)
        self.b = [np.ascontiguousarray(b[i]) for i in range(3)]

    def point_distances(self, points: np.ndarray) -> np.ndarray:
        x, y, z = (points @ a - b for a, b in zip(self.a, self.b))
        if self.kind == "cylinder":
            return _cylinder_sd_inplace(x, y, z, float(self.shape.radius), float(self.shape.height))
        xyz = np.stack([x, y, z], axis=-1)
        if self.kind == "box":
            return point_box_signed_distance(xyz, self.shape.size)
        return point_sphere_signed_distance(xyz, float(self.shape.radius))


def information_factors_rows(obs: ObservationModel, d: np.ndarray, starts: np.ndarray,
                             weights: np.ndarray | None = None) -> np.ndarray:
    """J (Eq. 3) of several edges from one (P, K) distance array; edge e owns rows
    ``starts[e]:starts[e + 1]``. ``weights`` (K,): the weighted mean over p^2..p^k instead."""
    k = d.shape[1]
    if k <= 1:
        return np.ones(len(starts))
    h = np.exp(-obs.lam * np.maximum(d, 0.0))
    h *= obs.eta
    h *= d <= obs.d_max
    diff = h[:, 1:] - h[:, :1]
    diff *= diff
    phi = np.add.reduceat(diff, starts, axis=0) / (obs.noise_std ** 2)
    if weights is None:
        j = np.exp(-phi).sum(axis=1) / (k - 1)
    elif weights[1:].sum() > 0:
        j = np.exp(-phi) @ weights[1:] / weights[1:].sum()
    else:
        j = np.ones(len(starts))
    return np.clip(j, J_MIN, 1.0)


def information_factor_rows(obs: ObservationModel, d: np.ndarray, weights: np.ndarray | None = None) -> float:
    if d.shape[1] <= 1 or not (d <= obs.d_max).any():
        return 1.0
    return float(information_factors_rows(obs, d, np.zeros(1, dtype=np.int64), weights)[0])


class ReferenceObjective:
    """The shipped numpy edge cost of an :class:`InformationGainObjective`'s problem."""

    def __init__(self, obj: InformationGainObjective) -> None:
        self.obj = obj
        self.w = obj.weights
        self.hand = obj.hand
        belief = obj.problem.belief     # from the problem, not from the objective's own copies
        self.frames = NumpyParticleFrames(belief.rotations, belief.translations, obj.problem.scene.object_shape)
        self.cache: dict[bytes, tuple] = {}

    def node(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        key = q.tobytes()
        if key not in self.cache:
            pos, rot = self.hand.palm(q)  # the full 21-DOF model, as the node cache did
            self.cache[key] = (pos, rot, self.obj.goal_distance(pos, rot),
                               joint_limit_penalty(q, self.obj.lower, self.obj.upper, self.w.cfg_margin))
        return self.cache[key]

    def palm_batch(self, q_arms: np.ndarray, ends: tuple) -> tuple[np.ndarray, np.ndarray]:
        """pinocchio FK of the interior waypoints on the reduced arm model; ends given."""
        h = self.hand
        w = len(q_arms)
        pos, rot = np.empty((w, 3)), np.empty((w, 3, 3))
        q = np.empty(h.arm_model.nq)
        pos[0], rot[0], pos[-1], rot[-1] = ends
        for i in range(1, w - 1):
            q[h.arm_order] = q_arms[i]
            pin.forwardKinematics(h.arm_model, h.arm_data, q)
            m = pin.updateFramePlacement(h.arm_model, h.arm_data, h.arm_palm_id)
            pos[i], rot[i] = m.translation, m.rotation
        return pos, rot

    def information_factor(self, pos: np.ndarray, rot: np.ndarray) -> float:
        obj = self.obj
        if not obj.information or len(obj._translations) < 2:
            return 1.0
        centres = np.einsum("wij,sj->wsi", rot, self.hand.sensor_offsets) + pos[:, None, :]
        d = self.frames.point_distances(centres.reshape(-1, 3))
        d -= np.tile(self.hand.sensor_radii, len(pos))[:, None]
        weights = np.asarray(obj.problem.belief.weights, dtype=float) if obj.weights.j_weighted else None
        return information_factor_rows(obj.problem.observation, d, weights)

    def edge_terms(self, q_a: np.ndarray, q_b: np.ndarray) -> EdgeTerms:
        w = self.w
        pos_a, rot_a, dq_a, dcfg_a = self.node(q_a)
        pos_b, rot_b, dq_b, dcfg_b = self.node(q_b)
        delta = q_b - q_a
        steps = max(1, math.ceil(float(np.abs(delta).max()) / w.edge_step))
        qs = q_a + np.multiply.outer(np.arange(steps + 1) / steps, delta)
        pos, rot = self.palm_batch(qs, (pos_a, rot_a, pos_b, rot_b))
        db = d_bound(hand_travel(pos, rot, w.rotation_weight), q_a, q_b, w.joint_weight)
        j = self.information_factor(pos, rot)
        j_eff = w.j_floor + (1.0 - w.j_floor) * j if self.obj.information else 1.0
        cost = w.delta * j_eff * db + 0.5 * w.beta * (dq_a + dq_b) + 0.5 * w.gamma * (dcfg_a + dcfg_b)
        return EdgeTerms(j, j_eff, db, dq_a, dq_b, dcfg_a, dcfg_b, cost, len(qs))

    def heuristic(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        if np.array_equal(q_a, q_b):
            return 0.0
        w = self.w
        pos_a, rot_a, dq_a, dcfg_a = self.node(q_a)
        pos_b, rot_b, dq_b, dcfg_b = self.node(q_b)
        lb = float(se3_distance(pos_a, rot_a, pos_b, rot_b, w.rotation_weight))
        lb += w.joint_weight * float(np.linalg.norm(q_b - q_a))
        return w.delta * self.obj.j_min * lb + 0.5 * w.beta * (dq_a + dq_b) + 0.5 * w.gamma * (dcfg_a + dcfg_b)

    def node_cost(self, q: np.ndarray) -> float:
        w = self.w
        pos, rot, dq, dcfg = self.node(q)
        rpos, rrot, _, _ = self.node(self.obj.problem.q_root)
        return w.alpha * float(se3_distance(pos, rot, rpos, rrot, w.rotation_weight)) + w.beta * dq + w.gamma * dcfg
