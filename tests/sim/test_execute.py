"""Guarded reaches and grasp-and-lift in MuJoCo (ompl_infograsp/sim/execute.py) on the default
scenario: the hand goes to the project's own pre-grasp (run/pipeline), reaches in and closes
(grasp/closing's kinematic closing as the target), lifts 7 cm and holds 2 s; a displaced object
is touched by a fingertip and barely pushed; a reach with nothing in the way touches nothing."""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from ompl_infograsp.grasp.closing import close_fingers  # noqa: E402
from ompl_infograsp.grasp.pregrasp import reach_in  # noqa: E402
from ompl_infograsp.planning.space import dense_path  # noqa: E402
from ompl_infograsp.run import pipeline  # noqa: E402
from ompl_infograsp.run.config import load_config  # noqa: E402
from ompl_infograsp.sim.execute import MujocoExecutor, linear_timing  # noqa: E402

TRANSIT_SPEED = 0.5   # [rad/s] the largest joint's speed on the way to the pre-grasp
APPROACH_SPEED = 0.1  # [rad/s] the guarded reach-in
DT = 0.01


class Scenario:
    """The default config's start, its pre-grasp (run/pipeline.pregrasp_goal), a straight joint
    path to it (collision-free: checked) and the reach-in (grasp/pregrasp.reach_in)."""

    def __init__(self, config: str = "configs/default.yaml") -> None:
        self.cfg = load_config(config)
        self.setup = pipeline.build_setup(self.cfg)
        self.robot = self.setup.robot
        self.q_root = pipeline.start_configuration(self.cfg, self.setup)
        self.q_goal = pipeline.pregrasp_goal(self.cfg, self.setup, self.q_root).q
        self.transit = dense_path(np.array([self.q_root, self.q_goal]), 0.02)
        assert all(self.setup.checker.is_valid_arm(q) for q in self.transit)
        self.approach = np.vstack([self.q_goal[None], reach_in(self.robot, self.q_goal, self.cfg.grasp.reach_in_distance,
                                                               self.cfg.grasp)])

    def reach(self, ex: MujocoExecutor):
        """Transit then guarded reach-in; returns (transit result, approach result or None)."""
        ex.reset(self.robot.full_q(self.q_root))
        first = ex.follow(*linear_timing(self.transit, TRANSIT_SPEED, DT))
        if first.stopped:
            return first, None
        return first, ex.follow(*linear_timing(self.approach, APPROACH_SPEED, DT))


    def closed_off_the_most_likely_pose(self, dx: float):
        """The object moved ``dx`` [m] along x from p^1: a MuJoCo executor there, the transit and
        guarded reach-in run (both checked), and the kinematic closing where the reach stopped.
        Returns (executor, closure)."""
        p0 = self.setup.scene.object_pose
        true_pose = pin.SE3(p0.rotation, p0.translation + np.array([dx, 0.0, 0.0]))
        ex = MujocoExecutor(self.robot, self.setup.scene, true_pose, options=self.cfg.simulation)
        transit, approach = self.reach(ex)
        assert not transit.stopped and approach is not None
        closure = close_fingers(self.robot, ex.object_pose(), self.setup.scene.object_shape,
                                approach.q[self.robot.arm_idx_q], self.cfg.grasp)
        return ex, closure


@pytest.fixture(scope="module")
def scenario():
    return Scenario()


def test_linear_timing():
    path = np.array([[0.0, 0.0], [0.5, 0.1], [0.5, -0.3]])
    t, p = linear_timing(path, 1.0, 0.1)
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.9) and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(p[0], path[0])
    np.testing.assert_allclose(p[-1], path[-1])
    assert np.abs(np.diff(p, axis=0)).max() <= 0.1 + 1e-9           # joint speed <= 1 rad/s
    t1, p1 = linear_timing(path[:1], 1.0, 0.1)
    assert t1.tolist() == [0.0] and p1.shape == (1, 2)


def test_grasp_and_lift_the_cylinder_at_its_true_pose(scenario):
    s, robot = scenario, scenario.robot
    t0 = time.perf_counter()
    ex = MujocoExecutor(robot, s.setup.scene)
    t_build = time.perf_counter() - t0
    transit, approach = s.reach(ex)
    t_reach = time.perf_counter() - t0 - t_build
    assert not transit.stopped, (transit.touch_forces, transit.link_contact)
    assert approach is not None
    # the guarded reach-in may stop when the palm pad meets the object at the very end: that is
    # the pre-grasp reached (the kinematic trials' guarded approach), the fingers close there
    if approach.stopped:
        assert approach.push < 0.005
    q_arm = approach.q[robot.arm_idx_q]
    closure = close_fingers(robot, ex.object_pose(), s.setup.scene.object_shape, q_arm, s.cfg.grasp)
    t1 = time.perf_counter()
    grasp = ex.close_and_lift(closure.q[robot.hand_idx_q], s.cfg.grasp)
    t_grasp = time.perf_counter() - t1
    print(f"\nMuJoCo wall time: build {t_build:.2f} s, reach (transit {transit.time:.1f} s + approach "
          f"{approach.time:.1f} s simulated) {t_reach:.2f} s, close+lift+hold {t_grasp:.2f} s "
          f"({grasp.seconds}); object rise {grasp.object_rise * 100:.1f} cm, slip {grasp.slip * 100:.1f} cm, "
          f"contacts {grasp.contacts_end}, tip forces {np.round(grasp.touch_forces_end, 2)}")
    assert grasp.success, grasp.reason
    assert grasp.object_rise == pytest.approx(0.07, abs=0.02)
    assert grasp.palm_rise == pytest.approx(0.07, abs=0.005)
    assert grasp.contacts_end >= 3
    assert grasp.object_touch_end.sum() >= 2           # at least thumb + one finger pad on it
    # held by the hand alone: its pads and finger links, no arm link
    assert grasp.held_by and not grasp.arm_holds, grasp.held_by
    assert sum(h.startswith("sensor:") for h in grasp.held_by) >= 2, grasp.held_by


@pytest.mark.parametrize("dx", [0.0, 0.006])
def test_the_panda_lifts_the_cylinder_and_holds_it(dx):
    """configs/panda_x_uncertainty.yaml at p^1: the jaws close on the 6 cm cylinder, lift it 7 cm
    and hold it. The second jaw mimics the first (URDF <mimic>): the pair stays symmetric instead
    of drifting sideways, and with a jaw's armature in kg (0.1) the contact is stiff enough that
    the cylinder does not creep out of the jaws (before: the pads sank 1 cm in, one jaw ended at
    its open limit and the cylinder fell out during the hold). 6 mm off p^1 (one jaw arrives
    first and centres the cylinder), MuJoCo's soft friction alone let it creep 2.4 cm down the
    jaws in the 3 s of lift and hold (not lifted); with ``simulation.noslip_iterations`` it does
    not slip."""
    s = Scenario("configs/panda_x_uncertainty.yaml")
    robot = s.robot
    ex, closure = s.closed_off_the_most_likely_pose(dx)
    grasp = ex.close_and_lift(closure.q[robot.hand_idx_q], s.cfg.grasp)
    assert grasp.success, grasp.reason
    assert grasp.object_rise > 0.06 and grasp.slip < 0.005
    jaws = grasp.q_end[robot.hand_idx_q]
    assert abs(jaws[0] - jaws[1]) < 1e-3 and jaws.max() < 0.039    # symmetric, neither at its open limit
    assert grasp.object_touch_end[:2].all()                        # both pads still on the cylinder
    assert not grasp.arm_holds and {f"sensor:{n}" for n in robot.sensor_names[:2]} <= set(grasp.held_by), grasp.held_by


@pytest.mark.parametrize("config", ["configs/panda_x_uncertainty.yaml", "configs/default.yaml"])
def test_the_guarded_reach_in_at_p1_ends_at_the_planned_grasp(config):
    """With the object at p^1 the guarded reach-in may stop only where the palm sensor meets the
    object at the very end (the grasp stand-off). The Panda's 15 mm palm sphere reached 8 mm past
    its 7 mm stand-off: every guarded reach stopped 7.9 mm short and the jaws closed 8 mm off the
    axis; at 7 mm it stops 0.1 mm short, as the five-finger hand does."""
    s = Scenario(config)
    robot = s.robot
    ex = MujocoExecutor(robot, s.setup.scene, options=s.cfg.simulation)
    transit, approach = s.reach(ex)
    assert not transit.stopped and approach is not None
    end = robot.frame_placement(robot.full_q(s.approach[-1]), robot.palm_frame).translation
    here = robot.frame_placement(approach.q, robot.palm_frame).translation
    assert float(np.linalg.norm(here - end)) < 0.001
    assert approach.push_at_stop < 0.001


SO100_CONFIG = """
name: so100_small_cylinder
seed: 1
robot: {{description: {desc}, start: [0.0, 1.6044, -1.5247, 1.1496, 0.0]}}
scene:
  table: {{size: [0.6, 0.35, 0.05], position: [0.0, -0.28, -0.025]}}
  object: {{shape: cylinder, radius: 0.0125, height: 0.06, position: [0.0, -0.22, 0.03], rpy: [0.0, 0.0, 0.0]}}
belief: {{k: 8, std: [0.01, 0.002, 0.0]}}
observation: {{d_max: 0.01}}
grasp: {{approach: top, standoff: 0.04, grasp_standoff: 0.01, candidates: 2}}
"""


def test_a_gripper_with_a_fixed_jaw_squeezes_and_lifts(tmp_path):
    """The SO-100 (robot init from example-robot-data's URDF): one moving jaw, the other pad on
    the fixed jaw (an arm link). Its moving jaw stops at the first touch; the fixed pad feels the
    object only once the squeeze presses it there, so the tactile check reads it after the
    squeeze. Before, the squeeze waited for the check, the check for the fixed pad: every closing
    was "no_tactile_grasp" though the kinematic criterion held."""
    import subprocess
    import sys

    from ompl_infograsp.grasp.quality import tactile_grasp_check
    from ompl_infograsp.model.resources import example_robot_data_share

    urdf = example_robot_data_share() / "example-robot-data/robots/so_arm_description/urdf/so100.urdf"
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "robot", "init", "--arm-urdf", str(urdf),
                           "--hand-joints", "gripper", "--frame", "jaw_pad=jaw:-0.0043,-0.0606,0",
                           "--frame", "fixed_pad=gripper:0.0156,-0.085,0",
                           "--palm-frame", "palm_center=gripper:-0.006,-0.05,0:1.5707963,0,0",
                           "--sensors", ".*_pad:0.008", "--hand-open", "gripper=0.6", "--hand-closed", "gripper=-0.2",
                           "--grasp-criterion", "gripper", "--start=0,1.5,-1.5,0,0", "--samples", "300",
                           "--out", str(tmp_path / "so100")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "so100.yaml").write_text(SO100_CONFIG.format(desc=tmp_path / "so100" / "so100.yaml"))
    s = Scenario(str(tmp_path / "so100.yaml"))
    robot = s.robot
    ex = MujocoExecutor(robot, s.setup.scene, options=s.cfg.simulation)
    transit, approach = s.reach(ex)
    assert not transit.stopped and approach is not None
    closure = close_fingers(robot, ex.object_pose(), s.setup.scene.object_shape, approach.q[robot.arm_idx_q], s.cfg.grasp)
    felt = []
    grasp = ex.close_and_lift(closure.q[robot.hand_idx_q], s.cfg.grasp,
                              lift_if=lambda t: felt.append(t.copy()) or tactile_grasp_check(robot, t, s.cfg.grasp_quality))
    assert grasp.success, grasp.reason
    assert felt[0].tolist() == [True, False] and felt[-1].tolist() == [True, True]   # the fixed pad, after the squeeze
    assert grasp.object_rise > 0.05 and grasp.object_touch_end.all()


def _in_front_of_middle_tip(s: Scenario) -> pin.SE3:
    """The true object where the middle fingertip's reach-in ends 1 cm inside it: 1 cm farther
    along the palm normal than the tip, at the nominal height (about 8 cm along x and -13 cm
    along y from p^1: the open fingers point 15 cm beyond the palm)."""
    robot = s.robot
    q_end = robot.full_q(s.approach[-1])
    n = robot.frame_placement(q_end, robot.palm_frame).rotation[:, 2]
    k = robot.sensor_names.index("middle_tip")
    tip = robot.sensor_positions(q_end)[k]
    p0 = s.setup.scene.object_pose
    c = tip + n * (s.setup.scene.object_shape.radius + robot.sensor_radii[k] - 0.01)
    c[2] = p0.translation[2]
    return pin.SE3(p0.rotation, c)


def test_a_fingertip_touches_a_displaced_object_and_the_motion_stops(scenario):
    s, robot = scenario, scenario.robot
    true_pose = _in_front_of_middle_tip(s)
    path = np.vstack([s.transit, s.approach[1:]])
    ex = MujocoExecutor(robot, s.setup.scene, true_pose)
    ex.reset(robot.full_q(s.q_root))
    times, q = linear_timing(path, 0.3, DT)
    t0 = time.perf_counter()
    res = ex.follow(times, q)
    print(f"\nguarded reach {res.time:.2f} s simulated in {time.perf_counter() - t0:.2f} s; stopped at "
          f"sample {res.index}/{len(times)}, touched {np.array(robot.sensor_names)[res.touched].tolist()}, "
          f"forces {np.round(res.touch_forces, 2)}, peak {res.peak_force:.1f} N, push {res.push * 1000:.2f} mm")
    k = robot.sensor_names.index("middle_tip")
    assert res.stopped and res.index < len(times) - 1
    assert res.touched[k] and res.object_touch[k]
    assert not res.touched[robot.sensor_names.index("palm")]
    assert res.push < 0.01 and res.push_angle < 0.05           # the touch barely pushed it
    # the reported sensor centres are where the robot was: MuJoCo's measured q through pinocchio
    np.testing.assert_allclose(res.sensor_positions, robot.sensor_positions(res.q), atol=1e-6)
    assert res.centres.shape == (res.index + 1, len(robot.sensors), 3)
    np.testing.assert_allclose(res.centres[-1], robot.sensor_positions(res.q_samples[-1]), atol=1e-6)
    # the arm stopped: it is held near where it touched
    assert np.abs(res.q_end - res.q)[robot.arm_idx_q].max() < 0.02


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.035, 0.0)], ids=["nominal_to_pregrasp", "x+3.5cm_full_reach"])
def test_a_reach_with_nothing_in_the_way_touches_nothing(scenario, offset):
    s, robot = scenario, scenario.robot
    p0 = s.setup.scene.object_pose
    true_pose = pin.SE3(p0.rotation, p0.translation + np.array([*offset, 0.0]))
    path = s.transit if offset == (0.0, 0.0) else np.vstack([s.transit, s.approach[1:]])
    ex = MujocoExecutor(robot, s.setup.scene, true_pose)
    ex.reset(robot.full_q(s.q_root))
    res = ex.follow(*linear_timing(path, TRANSIT_SPEED, DT))
    assert not res.stopped and res.index is None
    assert not res.touched.any() and not res.object_touch.any() and not res.link_contact
    assert res.peak_force == 0.0 and res.push < 1e-3
    assert res.max_tracking_error < 0.02
    np.testing.assert_allclose(res.q_end[robot.arm_idx_q], path[-1], atol=5e-3)


def test_deterministic(scenario):
    s, robot = scenario, scenario.robot
    out = []
    for _ in range(2):
        ex = MujocoExecutor(robot, s.setup.scene, _in_front_of_middle_tip(s))
        ex.reset(robot.full_q(s.q_goal))
        out.append(ex.follow(*linear_timing(s.approach, 0.3, DT)))
    a, b = out
    assert a.index == b.index and np.array_equal(a.q, b.q) and np.array_equal(a.touch_forces, b.touch_forces)
