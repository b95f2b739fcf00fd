"""Options of the MuJoCo physics checks (config section ``simulation``)."""

from __future__ import annotations

from dataclasses import dataclass

from .. import validate


@dataclass(frozen=True)
class SimOptions:
    """Config section ``simulation``: the MuJoCo model generated from the robot and the scene
    (:mod:`ompl_infograsp.sim.mjcf`) and how :class:`~ompl_infograsp.sim.execute.MujocoExecutor`
    runs guarded reaches and grasps.

    timestep: [s] 1e-5 to 0.05, the physics step (implicitfast integrator).
    object_mass: [kg] > 0, the free object's mass (its inertia follows from its shape).
    friction: >= 0, sliding friction of the object and the robot (MuJoCo takes the larger of a
        contact's two geoms); the table uses it too.
    torsional_friction: [m] >= 0, torsional friction of the object's contacts (condim 4).
    touch_threshold: [N] > 0, a tactile reading above it stops a guarded motion.
    contact_threshold: [N] > 0, a robot-object contact force on a geometry without a sensor above
        it stops a guarded motion.
    kp_arm / kv_arm: [N m/rad] / [N m s/rad] > 0, position-actuator stiffness and damping of the
        arm joints (N/m and N s/m for a prismatic joint).
    kp_hand / kv_hand: the same for the revolute hand joints.
    kp_hand_slide / kv_hand_slide: [N/m] / [N s/m] > 0, the same for prismatic hand joints (a
        parallel gripper's jaws).
    hand_torque_limit: [N m] > 0, actuator torque limit of a revolute hand joint (closing is
        force-limited: the squeeze is set by this limit).
    hand_slide_force_limit: [N] > 0, the same for a prismatic (gripper) joint.
    gravity_compensation: gravity compensation of the robot's bodies (``gravcomp``): the PD
        servos then only track, they do not hold the links up.
    settle_time: [s] >= 0, <= 60, time the scene settles after a reset and after a guarded stop.
    close_time: [s] > 0, <= 60, time over which the hand's targets ramp to their closing targets.
    close_overshoot: [rad or m] >= 0, how far beyond the kinematic closing configuration the
        hand joints are driven (towards the closed posture, clipped to the joint limits), so the
        force limits set the squeeze.
    lift_height: [m] > 0, how far the palm is lifted straight up after closing.
    lift_time: [s] > 0, <= 60, duration of the lift.
    hold_time: [s] >= 0, <= 60, how long the lifted object is held before the grasp is judged.
    min_lift: [m] > 0, the object's centre must rise at least this much for a success.
    reach_velocity_scale: [0.001, 1], the share of the URDF joint velocity limits a simulated trial
        reach is timed with (``trials --simulator mujoco``; a guarded motion near an object is
        slow, so that a touch stops it before it pushes): replaces ``timing.velocity_scale``.
    tactile_check: in a simulated trial, lift only if the closed hand's sensors feel a grasp
        (:func:`~ompl_infograsp.grasp.quality.tactile_grasp_check`: the thumb and ``min_fingers``
        fingertips, or both jaws); otherwise re-open (a failed closing) instead of lifting.
    guarded_closing: each finger stops closing where it first feels the object (a contact force
        above ``touch_threshold`` on its links or pads), and the squeeze (``close_overshoot``
        beyond) comes only once every finger has stopped; without it every finger is driven
        straight to ``close_overshoot`` beyond the kinematic closing (a finger that arrives first
        pushes the object, and without the thumb there it tips the cylinder over).
    noslip_iterations: integer >= 0, MuJoCo's noslip solver iterations (``option
        noslip_iterations``): they remove the creep of MuJoCo's soft friction, which let a
        held object slide out of a grasp with 15 times the friction it needed (the Panda's jaws:
        2 cm in the 3 s of lift and hold, and off-centre grasps dropped). 0: the soft contacts
        alone (benchmarks/trials_x_mujoco* were run so).
    mesh_parts: integer >= 0, at most this many convex parts of a mesh object (and of a concave
        hand mesh, :data:`~ompl_infograsp.sim.mjcf.HULL_GAP`)
        (:mod:`~ompl_infograsp.sim.convex_parts`, CoACD): MuJoCo collides each mesh geom as its
        convex hull, which closes a mug's opening and fills an L-bracket's notch. 0: the one
        hull (as before 2026-12-18).
    mesh_concavity: (0, 1), CoACD's concavity threshold, relative to the mesh's size (smaller:
        tighter parts, more of them).
    """

    timestep: float = 0.002
    object_mass: float = 0.3
    friction: float = 1.0
    torsional_friction: float = 0.005
    touch_threshold: float = 0.5
    contact_threshold: float = 0.5
    kp_arm: float = 3000.0
    kv_arm: float = 100.0
    kp_hand: float = 3.0
    kv_hand: float = 0.05
    kp_hand_slide: float = 2000.0
    kv_hand_slide: float = 20.0
    hand_torque_limit: float = 0.4
    hand_slide_force_limit: float = 30.0
    gravity_compensation: bool = True
    settle_time: float = 0.3
    close_time: float = 0.6
    close_overshoot: float = 0.5
    lift_height: float = 0.07
    lift_time: float = 1.0
    hold_time: float = 2.0
    min_lift: float = 0.05
    reach_velocity_scale: float = 0.1
    tactile_check: bool = True
    guarded_closing: bool = True
    noslip_iterations: int = 5
    mesh_parts: int = 16
    mesh_concavity: float = 0.08

    def __post_init__(self) -> None:
        def num(name: str, lo_open: bool) -> None:
            hi = validate.MAX_SIM_PHASE if name.endswith("_time") else None   # a phase's length [s]
            object.__setattr__(self, name, validate.number(f"simulation.{name}", getattr(self, name),
                                                           lo=0.0, lo_open=lo_open, hi=hi))

        for name in ("timestep", "object_mass", "touch_threshold", "contact_threshold", "kp_arm", "kv_arm",
                     "kp_hand", "kv_hand", "kp_hand_slide", "kv_hand_slide", "hand_torque_limit", "hand_slide_force_limit", "close_time",
                     "lift_height", "lift_time", "min_lift"):
            num(name, True)
        for name in ("friction", "torsional_friction", "settle_time", "close_overshoot", "hold_time"):
            num(name, False)
        object.__setattr__(self, "reach_velocity_scale",
                           validate.number("simulation.reach_velocity_scale", self.reach_velocity_scale,
                                           lo=validate.MIN_STEPS["simulation.reach_velocity_scale"], hi=1.0))
        object.__setattr__(self, "noslip_iterations",
                           validate.integer("simulation.noslip_iterations", self.noslip_iterations, lo=0, hi=1000))
        object.__setattr__(self, "mesh_parts",
                           validate.integer("simulation.mesh_parts", self.mesh_parts, lo=0, hi=256))
        object.__setattr__(self, "mesh_concavity",
                           validate.number("simulation.mesh_concavity", self.mesh_concavity, lo=0.0,
                                           lo_open=True, hi=1.0, hi_open=True))
        object.__setattr__(self, "tactile_check", validate.boolean("simulation.tactile_check", self.tactile_check))
        object.__setattr__(self, "guarded_closing", validate.boolean("simulation.guarded_closing", self.guarded_closing))
        object.__setattr__(self, "gravity_compensation",
                           validate.boolean("simulation.gravity_compensation", self.gravity_compensation))
        object.__setattr__(self, "timestep", validate.number("simulation.timestep", self.timestep,
                                                             lo=validate.MIN_STEPS["simulation.timestep"], hi=0.05))
