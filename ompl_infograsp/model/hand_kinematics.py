"""Hand placements along arm motions, with the hand held rigid in its open posture.

The paper plans in the arm's joints only: "we are not interested in changing the configuration of
the hand during the reach-to-grasp planning" (Sec. I). With the fingers fixed, every tactile sensor
sits at a constant offset in the palm frame, so one forward-kinematics pass to the palm per
waypoint gives all sensor centres by a batched rigid transform (numpy), instead of one frame
placement per sensor.

Batches of arm waypoints (an edge's, a roadmap's) go through the compiled forward kinematics of
the reduced arm chain (:func:`ompl_infograsp.kernels.palm_placements`: one call for all
waypoints, tested equal to pinocchio's to 1e-12); single configurations through pinocchio.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .. import kernels
from .robot import RobotModel, frame_index

#: pinocchio joint model short names -> :mod:`ompl_infograsp.kernels` joint codes.
_JOINT_CODES: dict[str, int] = {
    "JointModelRX": kernels.JOINT_REVOLUTE_X,
    "JointModelRY": kernels.JOINT_REVOLUTE_Y,
    "JointModelRZ": kernels.JOINT_REVOLUTE_Z,
    "JointModelRevoluteUnaligned": kernels.JOINT_REVOLUTE_AXIS,
    "JointModelPX": kernels.JOINT_PRISMATIC_X,
    "JointModelPY": kernels.JOINT_PRISMATIC_Y,
    "JointModelPZ": kernels.JOINT_PRISMATIC_Z,
}


def _unshadowed(model: pin.Model, joints: list[int]) -> pin.Model:
    """A copy of ``model`` in which each of ``joints`` named as another frame (the SO-100's joint
    ``gripper`` moves its link ``gripper``) is renamed ``<name>_joint``, joint and joint frame:
    pinocchio.buildReducedModel turns a locked joint into a fixed-joint frame of its name, then
    looks frames up by name and refuses one that two frames share."""
    names = [f.name for f in model.frames]
    if not any(names.count(model.names[j]) > 1 for j in joints):
        return model
    out = pin.Model(model)
    for j in joints:
        name = str(out.names[j])
        if names.count(name) < 2:
            continue
        new, k = f"{name}_joint", 1
        while new in names:
            new, k = f"{name}_joint{k}", k + 1
        out.names[j] = new
        for i, f in enumerate(out.frames):
            if f.type == pin.FrameType.JOINT and f.name == name and int(f.parentJoint) == j:
                frame = out.frames[i]
                frame.name = new
                out.frames[i] = frame
        names.append(new)
    return out


class RigidHand:
    """Palm placements and sensor centres for arm configurations, hand posture fixed."""

    def __init__(self, robot: RobotModel, q_hand: np.ndarray | None = None) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.palm_id = robot.palm_frame_id
        q_hand = robot.q_hand_open if q_hand is None else np.asarray(q_hand, dtype=float)
        self.q_template = robot.full_q(np.zeros(len(robot.arm_idx_q)), q_hand)
        self.arm_idx = np.asarray(robot.arm_idx_q)
        # Sensor centres in the palm frame: independent of the arm, since the hand is rigid.
        pin.framesForwardKinematics(self.model, self.data, self.q_template)
        palm_inv = self.data.oMf[self.palm_id].inverse()
        self.sensor_offsets = np.array(
            [(palm_inv * self.data.oMf[s.frame_id]).translation for s in robot.sensors]
        )  # (S, 3)
        self.sensor_radii = np.array([s.radius for s in robot.sensors])
        # FK along edges runs on the arm alone: every joint but the planned arm joints locked
        # (the hand at q_hand, the rest of a big URDF -- the Baxter's other arm and head -- at its
        # held value): 6 instead of 21 joints per pass.
        planned = set(robot.arm_joint_names)
        locked = [j for j in range(1, robot.model.njoints) if robot.model.names[j] not in planned]
        self.arm_model = pin.buildReducedModel(_unshadowed(robot.model, locked), locked, self.q_template)
        self.arm_data = self.arm_model.createData()
        self.arm_palm_id = frame_index(self.arm_model, robot.palm_frame, robot.model.frames[self.palm_id].type)
        arm_ids = [self.arm_model.getJointId(n) for n in robot.arm_joint_names]
        self.arm_order = np.array([self.arm_model.joints[j].idx_q for j in arm_ids])
        #: The arm chain packed for the compiled FK (:meth:`chain`).
        self.chain_f, self.chain_i = self._pack_chain()
        #: Radius of a ball about the palm frame origin that holds every sensor sphere.
        self.reach_radius = float(
            np.max(np.linalg.norm(self.sensor_offsets, axis=1) + self.sensor_radii)
        )

    def full_q(self, q_arm: np.ndarray) -> np.ndarray:
        q = self.q_template.copy()
        q[self.arm_idx] = q_arm
        return q

    def palm(self, q_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Palm position (3,) and rotation (3, 3) at one arm configuration."""
        q = self.full_q(q_arm)
        pin.forwardKinematics(self.model, self.data, q)
        m = pin.updateFramePlacement(self.model, self.data, self.palm_id)
        return m.translation.copy(), m.rotation.copy()

    def _pack_chain(self) -> tuple[np.ndarray, np.ndarray]:
        """The reduced arm model as the flat arrays of :func:`kernels.edge_geometry`.

        ``chain_f`` = joint placement rotations (N*9), translations (N*3), unaligned revolute
        axes (N*3), the palm frame's placement rotation (9) and translation (3);
        ``chain_i`` = [N, palm parent joint, joint codes (N), index into the arm q (N),
        parents (N)]. Raises ``NotImplementedError`` for joints other than 1-DOF revolute or
        prismatic ones.
        """
        m = self.arm_model
        nj = m.njoints
        if m.nq != m.nv or m.nq != nj - 1:
            raise NotImplementedError(f"arm model with nq={m.nq}, nv={m.nv}, {nj - 1} joints: "
                                      "only 1-DOF joints are supported by the compiled FK")
        q_pos = {int(iq): i for i, iq in enumerate(self.arm_order)}  # model idx_q -> arm q index
        jrot, jpos, jaxis = np.zeros((nj, 3, 3)), np.zeros((nj, 3)), np.zeros((nj, 3))
        codes, jq = np.zeros(nj, dtype=np.int64), np.zeros(nj, dtype=np.int64)
        for j in range(1, nj):
            joint = m.joints[j]
            name = joint.shortname()
            if name not in _JOINT_CODES:
                raise NotImplementedError(f"joint {m.names[j]!r} of type {name} is not supported "
                                          "by the compiled FK")
            codes[j] = _JOINT_CODES[name]
            if codes[j] == kernels.JOINT_REVOLUTE_AXIS:
                jaxis[j] = np.asarray(joint.extract().axis, dtype=float)
            jq[j] = q_pos[joint.idx_q]
            jrot[j] = m.jointPlacements[j].rotation
            jpos[j] = m.jointPlacements[j].translation
        frame = m.frames[self.arm_palm_id]
        chain_f = np.concatenate([jrot.ravel(), jpos.ravel(), jaxis.ravel(),
                                  np.asarray(frame.placement.rotation).ravel(),
                                  np.asarray(frame.placement.translation).ravel()])
        chain_i = np.concatenate([[nj, int(frame.parentJoint)], codes, jq,
                                  np.asarray(m.parents, dtype=np.int64)]).astype(np.int64)
        return np.ascontiguousarray(chain_f), np.ascontiguousarray(chain_i)

    def palm_batch(self, q_arms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Palm positions (W, 3) and rotations (W, 3, 3) for arm waypoints (W, n_arm), in one
        compiled FK call on the reduced arm chain."""
        qs = np.ascontiguousarray(q_arms, dtype=float).reshape(-1, len(self.arm_order))
        w = len(qs)
        pos = np.empty((w, 3))
        rot = np.empty((w, 3, 3))
        jrot, jpos, jaxis, frot, fpos = kernels.unpack_chain_f(self.chain_f, self.chain_i)
        jtype, jq, parents, fjoint = kernels.unpack_chain_i(self.chain_i)
        kernels.palm_placements(qs, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, pos, rot)
        return pos, rot

    def palm_jacobian(self, q_arm: np.ndarray) -> np.ndarray:
        """(6, n_arm) Jacobian of the palm: [linear; angular] velocity in world-aligned axes at the
        palm origin, per arm joint velocity (pinocchio ``LOCAL_WORLD_ALIGNED``)."""
        model, data = self.arm_model, self.arm_data
        q = np.empty(model.nq)
        q[self.arm_order] = np.asarray(q_arm, dtype=float)
        jac = pin.computeFrameJacobian(model, data, q, self.arm_palm_id, pin.LOCAL_WORLD_ALIGNED)
        # revolute arm joints: idx_v == idx_q, so the q order maps the columns too
        return np.asarray(jac)[:, self.arm_order]

    def sensor_centres(self, palm_pos: np.ndarray, palm_rot: np.ndarray) -> np.ndarray:
        """World sensor centres (W, S, 3) from palm placements (W, 3), (W, 3, 3)."""
        return np.einsum("wij,sj->wsi", palm_rot, self.sensor_offsets) + palm_pos[:, None, :]
