"""Closing the fingers by IK at the end of the reach (Sec. I's "inverse kinematic planner at the end
of the reach-and-grasp trajectory"): per finger, flex from open towards closed until contact
(bisection), then keep flexing the joints distal to the contacting link until the fingertip
touches. A parallel gripper's jaws are fingers of one joint."""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..geometry.distances import sensor_object_distances
from ..model.robot import RobotModel
from ..model.scene import Cylinder, coal_transform
from .options import GraspOptions

__all__ = ["FingerClosure", "close_fingers"]

@dataclass(frozen=True, eq=False)
class FingerClosure:
    """Result of closing the fingers on the object.

    ``fingers`` names the fingers (thumb, index, ...); ``contact[i]`` is True if finger i's tip
    touches the object (tip sensor within ``contact_tolerance``), ``link_contact[i]`` if any of
    its links does; ``tip_distances[i]`` is the fingertip sensor's signed distance [m] (closed
    form, distances.py); ``contact_link[i]`` names the link finger i stopped on (or "").
    ``max_penetration`` [m] >= 0 is the deepest penetration of any hand link (coal);
    ``searches[i]`` counts finger i's 1-D searches (2+ when its distal joints kept flexing).
    """

    q: np.ndarray                       # (nq,) full configuration
    fingers: tuple[str, ...]
    contact: tuple[bool, ...]
    link_contact: tuple[bool, ...]
    contact_link: tuple[str, ...]
    tip_distances: np.ndarray           # (F,)
    max_penetration: float
    searches: tuple[int, ...] = ()      # 1-D closing searches per finger (> 1: distal re-flexing)

    @property
    def n_tip_contacts(self) -> int:
        return int(sum(self.contact))




class _FingerGeometry:
    """Coal distances from the hand's collision capsules to one object (cylinder)."""

    def __init__(self, robot: RobotModel, object_pose: pin.SE3, cylinder: Cylinder) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.gm = robot.collision_model
        self.gd = pin.GeometryData(self.gm)
        self.obj = cylinder.to_coal() if hasattr(cylinder, "to_coal") else coal.Cylinder(
            float(cylinder.radius), float(cylinder.height))
        self.obj_tf = coal_transform(object_pose)
        self.req = coal.DistanceRequest()
        self.req.enable_signed_distance = True
        hand = set(robot.hand_links)
        self.hand_geoms = [i for i, l in enumerate(robot.geometry_link) if l in hand]
        self.pairs = [(int(cp.first), int(cp.second)) for cp in self.gm.collisionPairs]

    def update(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gd)

    def object_distance(self, g: int) -> float:
        M = self.gd.oMg[g]
        tf = coal_transform(M)
        res = coal.DistanceResult()
        return float(coal.distance(self.gm.geometryObjects[g].geometry, tf, self.obj, self.obj_tf,
                                   self.req, res))

    def pair_distance(self, a: int, b: int) -> float:
        Ma, Mb = self.gd.oMg[a], self.gd.oMg[b]
        res = coal.DistanceResult()
        return float(coal.distance(
            self.gm.geometryObjects[a].geometry,
            coal_transform(Ma),
            self.gm.geometryObjects[b].geometry,
            coal_transform(Mb),
            self.req, res))


def _finger_groups(robot: RobotModel) -> list[tuple[str, list[int], list[int], int]]:
    """Per finger: (name, q indices of its joints proximal -> distal, geometry indices, tip
    sensor index). A finger is a serial chain of hand joints starting at a hand joint whose parent
    is not a hand joint (the five-finger hand's ``<finger>_joint<k>``, the Allegro's four chains,
    each jaw of a parallel gripper). Its name is the ``<finger>`` of ``<finger>_joint<k>`` when
    the chain's joints share it, else the chain's first joint's name; its tip sensor is the one
    called ``<name>_tip``, else the sensor attached to the chain's distal joint (-1: none).
    A link behind a held joint of the hand (neither arm nor hand, :func:`_moving_hand_joint`:
    pybullet's KUKA gripper's fingertip, behind ``left_base_tip_joint``) belongs to the finger
    that moves it: its geometry and its sensor are the finger's."""
    model = robot.model
    hand_ids = [int(model.getJointId(jn)) for jn in robot.hand_joint_names]
    hand_set = set(hand_ids)
    chains: dict[int, list[int]] = {}
    for j in hand_ids:
        root = j
        while int(model.parents[root]) in hand_set:
            root = int(model.parents[root])
        chains.setdefault(root, []).append(j)
    out: list[tuple[str, list[int], list[int], int]] = []
    chains_first: list[int] = []
    for root, jids in chains.items():
        jids.sort()  # a serial finger: ids increase from the palm outwards
        names = [str(model.names[j]) for j in jids]
        prefixes = {n.split("_joint")[0] for n in names if "_joint" in n}
        f = prefixes.pop() if len(prefixes) == 1 and all("_joint" in n for n in names) else names[0]
        if any(f == o[0] for o in out):   # two chains with one prefix (a gripper's jaws)
            f = names[0]
            out[-1] = (str(model.names[chains_first[-1]]),) + out[-1][1:] if out[-1][0] != str(model.names[chains_first[-1]]) else out[-1]
        chains_first.append(jids[0])
        qidx = [int(model.joints[j].idx_q) for j in jids]
        geoms = [i for i, g in enumerate(robot.collision_model.geometryObjects)
                 if _moving_hand_joint(robot, int(g.parentJoint)) in jids]
        tip = [k for k, s in enumerate(robot.sensors) if s.name == f"{f}_tip"]
        if not tip:
            tip = [k for k, s in enumerate(robot.sensors)
                   if _moving_hand_joint(robot, int(model.frames[s.frame_id].parentJoint)) == jids[-1]]
        out.append((f, qidx, geoms, tip[0] if tip else -1))
    return out


def _moving_hand_joint(robot: RobotModel, joint: int) -> int:
    """The hand joint that moves pinocchio joint ``joint``'s body: itself if it is a hand joint,
    else, through held joints (neither arm nor hand, fixed at their ``held`` value), the nearest
    hand joint above it; 0 for the arm, the universe, or a held joint with no hand joint above."""
    model = robot.model
    hand = set(robot.hand_joint_names)
    held = set(getattr(robot, "held_joint_names", ()) or ())
    j = int(joint)
    while j > 0:
        name = str(model.names[j])
        if name in hand:
            return j
        if name not in held:
            return 0
        j = int(model.parents[j])
    return 0


def _chain_anchors(robot: RobotModel, qidx: list[int]) -> np.ndarray:
    """For each joint of a finger chain (proximal -> distal), the chain position of the first
    joint it moves with: itself, or an earlier joint of the chain that is its URDF mimic leader or
    follows the same leader (the Tiago Pro gripper's fingertip joint, -1 x the finger joint, as
    its inner finger joint is +1 x: a parallel linkage). The closing moves a coupled joint only
    together with its anchor, never flexes it on its own after the anchor stopped."""
    model = robot.model
    names = [next(str(model.names[k]) for k in range(1, model.njoints) if int(model.joints[k].idx_q) == iq)
             for iq in qidx]
    mimic = getattr(robot, "mimic", {}) or {}
    leaders = [mimic[n][0] if n in mimic else n for n in names]
    return np.array([leaders.index(lead) for lead in leaders], dtype=int)


def _passive_links(robot: RobotModel, groups: list) -> tuple[list, dict[int, tuple[int, float, float]], dict[int, int]]:
    """Split :func:`_finger_groups` into the fingers that close and the passive links of a
    linkage: a chain without a sensor whose every joint is a URDF mimic of a hand joint outside
    it (the xArm gripper's inner knuckles, which follow ``drive_joint`` as the other bar of each
    jaw's four-bar linkage). Such a chain is no finger: closed on its own it swung to wherever it
    touched something (0.47 rad with the jaws at 0.31), breaking the linkage and pressing its
    box into the object. It moves with a *driver*: the joint of a closing finger that follows
    the same leader (or is it) and whose chain root lies nearest its own (the jaw on its side).

    Returns (the closing groups, ``{follower q index: (driver q index, multiplier, offset)}``
    with follower = multiplier * driver + offset, ``{follower geometry: driver q index}``)."""
    mimic = getattr(robot, "mimic", {}) or {}
    model = robot.model
    name_of = {int(model.joints[k].idx_q): str(model.names[k]) for k in range(1, model.njoints)
               if model.joints[k].nq == 1}
    jid_of = {iq: int(model.getJointId(n)) for iq, n in name_of.items()}
    sensor_joints = {_moving_hand_joint(robot, int(model.frames[s.frame_id].parentJoint)) for s in robot.sensors}
    hand = set(robot.hand_joint_names)

    def rule(n: str) -> tuple[str, float, float]:       # n = m * leader + o (a leader: itself)
        lead, m, o = mimic.get(n, (n, 1.0, 0.0))
        return lead, float(m), float(o)

    passive, closing = [], []
    for g in groups:
        names = [name_of[iq] for iq in g[1]]
        no_sensor = g[3] < 0 and not any(jid_of[iq] in sensor_joints for iq in g[1])
        led = all(n in mimic and mimic[n][0] in hand and mimic[n][0] not in names and rule(n)[1] != 0.0
                  for n in names)
        (passive if no_sensor and led else closing).append(g)
    if not passive or not closing:
        return groups, {}, {}
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_start)
    couple: dict[int, tuple[int, float, float]] = {}
    geom_driver: dict[int, int] = {}
    for _, qidx, geoms, _ in passive:
        root = data.oMi[jid_of[qidx[0]]].translation
        for iq in qidx:
            lead, m_f, o_f = rule(name_of[iq])
            best = None
            for _, cq, _, _ in closing:
                for c in cq:
                    lead_c, m_c, o_c = rule(name_of[c])
                    if lead_c != lead or m_c == 0.0:
                        continue
                    dist = float(np.linalg.norm(data.oMi[jid_of[cq[0]]].translation - root))
                    if best is None or dist < best[0]:
                        best = (dist, c, m_c, o_c)
            if best is None:
                return groups, {}, {}
            _, c, m_c, o_c = best
            # follower = m_f * lead + o_f, lead = (driver - o_c) / m_c
            couple[iq] = (c, m_f / m_c, o_f - m_f * o_c / m_c)
        for gi in geoms:
            geom_driver[gi] = couple[int(model.joints[_moving_hand_joint(robot, int(robot.collision_model.geometryObjects[gi].parentJoint))].idx_q)][0]
    return closing, couple, geom_driver


def _has_opposition_joint(robot: RobotModel, qidx: list[int]) -> bool:
    """True if the finger's first joint turns about an axis not parallel to its second joint's
    (an opposition joint, the thumb's CMC) rather than flexing in the finger's plane."""
    if len(qidx) < 2:
        return False
    model = robot.model
    data = model.createData()
    q = robot.full_q(np.zeros(len(robot.arm_idx_q)))
    pin.computeJointJacobians(model, data, q)
    axes = []
    for iq in qidx[:2]:
        j = next(k for k in range(1, model.njoints) if int(model.joints[k].idx_q) == iq)
        w = pin.getJointJacobian(model, data, j, pin.WORLD)[3:, int(model.joints[j].idx_v)]
        axes.append(w / np.linalg.norm(w))
    return float(np.linalg.norm(np.cross(axes[0], axes[1]))) > 0.1


def close_fingers(robot: RobotModel, scene_object_pose: pin.SE3, cylinder: Cylinder,
                  q_arm: np.ndarray, options: GraspOptions | None = None,
                  q_hand_closed: np.ndarray | None = None) -> FingerClosure:
    """Close every finger on the cylinder at ``scene_object_pose`` (arm fixed at ``q_arm``).

    Algorithm, per finger (thumb and fingers in the hand's joint order; fingers already closed
    stay where they stopped and block the later ones through the hand's self-collision pairs):

    1. Active joints = all of the finger's joints. Move them along the synergy
       ``q = q_from + s (q_closed - q_from)``, ``s in [0, 1]`` (``q_closed``: the upper joint
       limits, i.e. fully flexed, unless ``q_hand_closed`` is given). A finger whose first joint
       is an *opposition* joint (its axis not parallel to the second joint's: the thumb's CMC)
       first moves that joint alone, swinging the extended thumb across the palm until it
       touches (or reaches its limit), then continues with its flexion joints as in 3.
    2. Let ``d(s)`` = min of the coal signed distances of the finger's capsules to the object, of
       the closed-form distance of its tip sensor sphere to the object, and of the coal distances
       to the other hand geometry it may collide with. A coarse scan (``close_steps`` steps)
       finds the first step with ``d <= 0``; bisection on that bracket then finds the last
       ``s`` with ``0 <= d(s) < contact_tolerance`` (no penetration by construction).
    3. If the link that stopped the finger is its distal link (or the tip sensor), the tip
       touches: done. Otherwise lock the joints up to and including that link's joint and
       repeat 1-2 with the joints distal to it only (the "second 1-D search"), so the finger
       wraps until its tip touches or its joints reach their limits. A joint coupled by a URDF
       mimic to an earlier joint of its chain (:func:`_chain_anchors`: a parallel linkage's
       fingertip) moves only with that joint: it is never flexed on its own. A chain with no
       sensor, all mimics of hand joints outside it (a linkage's passive bar: the xArm's inner
       knuckles), is no finger: it moves with its driver (:func:`_passive_links`).
    4. If the distal link touches with its side but the tip sensor is still farther than
       ``contact_tolerance``, flex the distal joint alone once more, with link distances offset by
       ``0.9 * max_penetration``, until the tip touches (links then sink < 1 mm).

    Returns a :class:`FingerClosure`; ``max_penetration`` is checked with coal over every hand
    capsule (and the palm): 0 after steps 1-3, < 0.9 ``max_penetration`` after step 4 (unless
    the pre-grasp itself already penetrates).
    """
    opt = options or GraspOptions()
    geo = _FingerGeometry(robot, scene_object_pose, cylinder)
    q = robot.full_q(np.asarray(q_arm, float))
    if q_hand_closed is None:           # the description's closed posture (default: upper limits)
        q_hand_closed = getattr(robot, "q_hand_closed", None)
    q_closed = (np.array(robot.upper) if q_hand_closed is None
                else robot.full_q(np.asarray(q_arm, float), q_hand_closed))
    rot = np.asarray(scene_object_pose.rotation)[None]
    tr = np.asarray(scene_object_pose.translation)[None]
    radii = robot.sensor_radii
    groups, coupled, passive_geoms = _passive_links(robot, _finger_groups(robot))
    lo_, hi_ = robot.lower, robot.upper

    def couple(qq: np.ndarray) -> None:
        """Passive linkage joints to their drivers' values (in place), within their limits."""
        for f, (c, m, o) in coupled.items():
            qq[f] = min(max(m * qq[c] + o, lo_[f]), hi_[f])
    pair_map: dict[int, list[int]] = {}
    for a, b in geo.pairs:
        pair_map.setdefault(a, []).append(b)
        pair_map.setdefault(b, []).append(a)
    hand_set = set(geo.hand_geoms)
    sensor_fids = [s.frame_id for s in robot.sensors]

    def tip_distance(k: int) -> float:
        if k < 0:
            return math.inf
        pos = geo.data.oMf[sensor_fids[k]].translation
        return float(sensor_object_distances(pos[None, None], radii[k:k + 1], rot, tr, cylinder)[0, 0, 0])

    fingers, contact, link_contact, contact_link, tips, searches = [], [], [], [], [], []
    for f, qidx, geoms, tip in groups:
        qidx_a = np.array(qidx)
        # the passive links this finger's joints drive move with it and are checked with it
        geoms = list(geoms) + [gi for gi, c in passive_geoms.items() if c in qidx]
        # geometry -> position of its joint in the finger chain
        chain_pos = {g: qidx.index(passive_geoms[g] if g in passive_geoms else int(robot.model.joints[
                         _moving_hand_joint(robot, int(geo.gm.geometryObjects[g].parentJoint))].idx_q))
                     for g in geoms}
        others = {g: [o for o in pair_map.get(g, []) if o in hand_set and o not in geoms] for g in geoms}
        distal = max(chain_pos.values()) if chain_pos else len(qidx) - 1
        oppose_first = _has_opposition_joint(robot, qidx)
        anchor = _chain_anchors(robot, qidx)

        def evaluate(qq: np.ndarray, first: int = 0, allow: float = 0.0) -> tuple[float, int, bool, str]:
            """(min distance, chain position of the closest link, closest is the object?, what)
            over the links moved by the joints at chain positions >= ``first``; link-object
            distances are offset by the penetration allowance ``allow`` (tip sensor: none)."""
            q_full = q.copy()
            q_full[qidx_a] = qq
            couple(q_full)
            geo.update(q_full)
            pin.updateFramePlacements(geo.model, geo.data)
            best, pos, on_obj, what = math.inf, -1, True, ""
            for g in geoms:
                if chain_pos[g] < first:          # locked link: it does not move any more
                    continue
                d = geo.object_distance(g) + allow
                if d < best:
                    best, pos, on_obj, what = d, chain_pos[g], True, robot.geometry_link[g]
                for o in others[g]:
                    d = geo.pair_distance(g, o)
                    if d < best:
                        best, pos, on_obj, what = d, chain_pos[g], False, robot.geometry_link[o]
            dt = tip_distance(tip)
            if dt < best:
                best, pos, on_obj, what = dt, distal, True, robot.sensors[tip].name
            return best, pos, on_obj, what

        start = 0
        touched_link = ""
        any_contact = False
        n_search = 0
        allow = 0.0
        while start < len(qidx):
            stop = start + 1 if oppose_first else len(qidx)
            active = qidx_a[start:stop]
            q_from = q[qidx_a].copy()
            target = q_from.copy()
            target[start:stop] = q_closed[active]
            # a joint coupled (URDF mimic) to a locked joint of its chain stays with it
            locked_to = anchor[start:stop] < start
            target[start:stop][locked_to] = q_from[start:stop][locked_to]
            if np.allclose(target, q_from):
                if oppose_first:                  # opposition joint already closed: flex
                    oppose_first, start = False, start + 1
                    continue
                break

            n_search += 1

            def at(s: float) -> np.ndarray:
                return q_from + s * (target - q_from)

            s_lo, hit = 0.0, None
            d0 = evaluate(at(0.0), start, allow)[0]
            if d0 <= 0:
                hit = 0.0
            else:
                for i in range(1, opt.close_steps + 1):
                    s = i / opt.close_steps
                    d = evaluate(at(s), start, allow)[0]
                    if d <= 0:
                        hit = s
                        break
                    s_lo = s
            if hit is None:                       # reached the closed posture without contact
                q[qidx_a] = at(1.0)
                couple(q)
                if oppose_first:                  # opposed without contact: now flex
                    oppose_first, start = False, start + 1
                    continue
                break
            oppose_first = False
            s_hi = hit
            if s_hi > 0:
                for _ in range(60):
                    d_lo = evaluate(at(s_lo), start, allow)[0]
                    if d_lo < opt.contact_tolerance:
                        break
                    mid = 0.5 * (s_lo + s_hi)
                    d = evaluate(at(mid), start, allow)[0]
                    if d <= 0:
                        s_hi = mid
                    else:
                        s_lo = mid
            q[qidx_a] = at(s_lo)
            couple(q)
            _, pos, on_obj, what = evaluate(at(s_lo), start, allow)
            any_contact = any_contact or on_obj
            touched_link = what if on_obj else f"blocked by {what}"
            if pos >= distal:
                # The distal link touches with its side but the tip sensor does not: keep
                # flexing the distal joint alone, letting links sink up to 90 % of
                # max_penetration, until the tip touches (third 1-D search, once).
                q_full = q.copy()
                geo.update(q_full)
                pin.updateFramePlacements(geo.model, geo.data)
                if (on_obj and allow == 0.0 and opt.max_penetration > 0
                        and tip_distance(tip) >= opt.contact_tolerance):
                    allow = 0.9 * opt.max_penetration
                    start = distal
                    continue
                break
            start = max(start, pos) + 1          # strictly increasing: terminates
        q_full = q.copy()
        geo.update(q_full)
        pin.updateFramePlacements(geo.model, geo.data)
        dt = tip_distance(tip)
        fingers.append(f)
        tips.append(dt)
        contact.append(bool(dt < opt.contact_tolerance + 1e-9))
        link_contact.append(bool(any_contact))
        contact_link.append(touched_link)
        searches.append(n_search)

    geo.update(q)
    pen = 0.0
    for g in geo.hand_geoms:
        pen = max(pen, -geo.object_distance(g))
    return FingerClosure(q.copy(), tuple(fingers), tuple(contact), tuple(link_contact),
                         tuple(contact_link), np.array(tips), float(max(0.0, pen)),
                         tuple(searches))
