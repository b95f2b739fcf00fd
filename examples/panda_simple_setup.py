"""The information objective in a plain OMPL SimpleSetup, for a robot built here from its URDF.

The Franka Panda (7 joints, example-robot-data's URDF, collision meshes and SRDF) is not one of the
package's robot descriptions: this script builds its own pinocchio model, its own coal/pinocchio
validity checker and its own ``og.SimpleSetup``, and takes only the objective (c2-bar, Eq. 2) from
``ompl_infograsp.run.plugin``. It plans a side grasp of a cylinder whose position is uncertain along x,
once with the information objective and once with OMPL's path length, and prints both.

    python examples/panda_simple_setup.py [--time 4]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pinocchio as pin
from ompl import base as ob
from ompl import geometric as og

from ompl_infograsp.belief.particles import BeliefOptions, PoseBelief
from ompl_infograsp.grasp.ik import solve_ik
from ompl_infograsp.grasp.pregrasp import pregrasp_pose
from ompl_infograsp.belief.observation import ObservationModel
from ompl_infograsp.model.resources import example_robot_data_share
from ompl_infograsp.run.plugin import KinematicRobot, information_objective, path_information
from ompl_infograsp.model.scene import Box, Cylinder
from ompl_infograsp.planning.planner import path_to_array
from ompl_infograsp.planning.space import arm_state
from ompl_infograsp.seeding import quiet_ompl, seed_ompl


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time", type=float, default=4.0, help="planning time per objective [s]")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    quiet_ompl()
    seed_ompl(args.seed)                                  # once per process, before any OMPL object

    # --- the robot, from its URDF: kinematics, collision meshes, disabled pairs ---------------
    share = str(example_robot_data_share())
    robots = f"{share}/example-robot-data/robots/panda_description"
    model, geom, _ = pin.buildModelsFromUrdf(f"{robots}/urdf/panda.urdf", package_dirs=[share])
    hand = model.getFrameId("panda_hand")
    # palm frame on the hand's front face: z = approach, y = along the grasped cylinder's axis
    model.addFrame(pin.Frame("palm", model.frames[hand].parentJoint, hand,
                             model.frames[hand].placement * pin.SE3(pin.rpy.rpyToMatrix(0, 0, -math.pi / 2),
                                                                    np.array([0.0, 0.0, 0.066])),
                             pin.FrameType.OP_FRAME))
    for side in ("left", "right"):                        # a tactile pad on each jaw
        f = model.getFrameId(f"panda_{side}finger")
        model.addFrame(pin.Frame(f"{side}_pad", model.frames[f].parentJoint, f,
                                 model.frames[f].placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.045])),
                                 pin.FrameType.OP_FRAME))
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, f"{robots}/srdf/panda.srdf")
    table = geom.addGeometryObject(pin.GeometryObject("table", 0, 0, pin.SE3(np.eye(3), np.array([0.6, 0.0, -0.025])),
                                                      Box((1.0, 1.2, 0.05)).to_coal()))
    for i, g in enumerate(geom.geometryObjects):
        if g.parentJoint > 1:                             # the base link sits on the table
            geom.addCollisionPair(pin.CollisionPair(i, table))
    data, gdata = model.createData(), pin.GeometryData(geom)
    arm = [f"panda_joint{i}" for i in range(1, 8)]
    q_open = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    kin = KinematicRobot(model, arm, "palm", [("left_pad", "left_pad", 0.009), ("right_pad", "right_pad", 0.009)], q_open)

    def valid(state) -> bool:
        q = kin.full_q([state[i] for i in range(7)])
        return not pin.computeCollisions(model, data, geom, gdata, q, True)

    # --- the user's own OMPL set-up ------------------------------------------------------------
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(kin.arm_lower[i]))
        bounds.setHigh(i, float(min(kin.arm_upper[i], math.pi)))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.005)

    # --- the object, the belief about its pose, the goal by IK ----------------------------------
    cylinder = Cylinder(0.03, 0.2)
    p1 = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.1]))
    belief = PoseBelief.sample(p1, BeliefOptions(k=32, std=(0.04, 0.0025, 0.0)), np.random.default_rng(args.seed))
    q_start = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    target = pregrasp_pose(p1, cylinder, approach_yaw=0.0, standoff=0.06)
    q_goal, pos_err, _, ok = solve_ik(kin, target, q_start, rng=np.random.default_rng(args.seed))
    assert ok and valid(q_goal) and valid(q_start), "goal IK failed"

    results = {}
    for name in ("information", "path_length"):
        ss.clear()
        ss.setStartAndGoalStates(arm_state(si, q_start), arm_state(si, q_goal))
        if name == "information":
            objective = information_objective(si, model, palm_frame="palm", sensors=[(s.name, s.frame, s.radius) for s in kin.sensors],
                                              belief=belief, observation=ObservationModel(lam=100.0, d_max=0.015),
                                              q_goal=q_goal, q_root=q_start, arm_joints=arm,
                                              q_hand=q_open, object_shape=cylinder)
        else:
            objective = ob.PathLengthOptimizationObjective(si)
        ss.setOptimizationObjective(objective)
        ss.setPlanner(og.RRTstar(si))
        status = ss.solve(args.time)
        path = ss.getSolutionPath()
        q = path_to_array(path, 7)
        evaluator = objective if name == "information" else information_objective(
            si, model, palm_frame="palm", sensors=[(s.name, s.frame, s.radius) for s in kin.sensors],
            belief=belief, observation=ObservationModel(lam=100.0, d_max=0.015), q_goal=q_goal,
            q_root=q_start, arm_joints=arm, q_hand=q_open, object_shape=cylinder)
        info = path_information(evaluator, q)
        exact = ss.haveExactSolutionPath()
        results[name] = info
        print(f"{name}: {status} exact={exact} waypoints={len(q)} cost={path.cost(objective).value():.4f} "
              f"J_mean={info['J_mean']:.3f} coverage={info['coverage']:.3f} joint_length={info['joint_length']:.3f}")
    print(f"panda (7 joints) goal IK error {pos_err * 1e3:.2f} mm; coverage information/path_length: "
          f"{results['information']['coverage']:.3f}/{results['path_length']['coverage']:.3f}")


if __name__ == "__main__":
    main()
