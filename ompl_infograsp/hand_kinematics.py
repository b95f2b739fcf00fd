"""Hand placements along arm motions, with the hand held rigid in its open posture.

The paper plans in the arm's joints only: "we are not interested in changing the configuration of
the hand during the reach-to-grasp planning" (Sec. I). With the fingers fixed, every tactile sensor
sits at a constant offset in the palm frame, so one forward-kinematics pass to the palm per
waypoint gives all sensor centres by a batched rigid transform (numpy), instead of one frame
placement per sensor.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .robot import RobotModel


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
        # FK along edges runs on the arm alone: the hand joints locked at q_hand (6 instead of
        # 21 joints per pass).
        locked = [robot.model.getJointId(n) for n in robot.hand_joint_names]
        self.arm_model = pin.buildReducedModel(robot.model, locked, self.q_template)
        self.arm_data = self.arm_model.createData()
        self.arm_palm_id = self.arm_model.getFrameId(robot.palm_frame)
        arm_ids = [self.arm_model.getJointId(n) for n in robot.arm_joint_names]
        self.arm_order = np.array([self.arm_model.joints[j].idx_q for j in arm_ids])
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

    def palm_batch(self, q_arms: np.ndarray, ends: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Palm positions (W, 3) and rotations (W, 3, 3) for arm waypoints (W, n_arm).

        ``ends = (pos_first, rot_first, pos_last, rot_last)``: the placements of the first and
        last waypoint, already known (an edge's end nodes); only the interior is computed.
        """
        w = len(q_arms)
        pos = np.empty((w, 3))
        rot = np.empty((w, 3, 3))
        model, data, palm = self.arm_model, self.arm_data, self.arm_palm_id
        q = np.empty(model.nq)
        first, last = 0, w
        if ends is not None and w >= 2:
            pos[0], rot[0], pos[-1], rot[-1] = ends
            first, last = 1, w - 1
        for i in range(first, last):
            q[self.arm_order] = q_arms[i]
            pin.forwardKinematics(model, data, q)
            m = pin.updateFramePlacement(model, data, palm)
            pos[i] = m.translation
            rot[i] = m.rotation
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
