"""CollisionChecker: the robot against itself, the table and the object (at its most likely pose).

Pairs checked:
  * robot self pairs: those of ``robot.collision_model`` (all pairs minus the SRDF's disabled
    pairs and pairs on one link);
  * robot vs table and robot vs object: every robot geometry that can move (parent joint != 0);
    geometries fixed to the world (the UR5 base) are static like the table, so such a pair is
    constant and is left out (the base is not on the table in ``default_scene``; a scene that puts
    the table under the base must not overlap the base's geometry).

For arm-only queries (``is_valid_arm``, the planner's state validity) the hand is held at its open
posture. The checker then uses a second geometry model in which the hand is rigid: its geometries
are fixed to the mount frame at their open-posture placements, and collinear capsules of one
finger with the same radius (a straight finger) are merged into one capsule -- the same solid, so
the answer is identical to ``is_valid(robot.full_q(q_arm))`` (the tests check this) while the arm-
hand and hand-obstacle pair count drops about 3x. The hand-internal pairs are constant there: they
are checked once at construction (the open hand must be free of self-collision) and left out.

Both queries run through a sweep-and-prune broad phase over those pairs (pinocchio's
``BroadPhaseManager``): coal's narrow phase only runs for pairs whose axis-aligned bounding boxes
overlap, which answers exactly as the pairwise loop (``broadphase=False``) in about half the time.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..kernels import outside_limits
from .robot import RobotModel
from .scene import Scene, coal_transform


class CollisionChecker:
    """Validity of full (nq,) and arm (n_arm,) configurations: joint limits and collisions."""

    def __init__(self, robot: RobotModel, scene: Scene, include_object: bool = True,
                 broadphase: bool = True) -> None:
        self.robot = robot
        self.scene = scene
        self.include_object = include_object
        self.model: pin.Model = robot.model
        self.data: pin.Data = robot.model.createData()
        gm: pin.GeometryModel = robot.collision_model.copy()
        self.n_robot_geoms = int(gm.ngeoms)
        moving = [i for i, g in enumerate(gm.geometryObjects) if g.parentJoint != 0]
        self.table_id = gm.addGeometryObject(
            pin.GeometryObject("table", 0, 0, scene.table_pose, scene.table_shape.to_coal()))
        obstacles = [self.table_id]
        self.object_id: int | None = None
        if include_object:
            self.object_id = gm.addGeometryObject(
                pin.GeometryObject("object", 0, 0, scene.object_pose, scene.object_shape.to_coal()))
            obstacles.append(self.object_id)
        for k, (shape, pose) in enumerate(scene.extra):
            obstacles.append(gm.addGeometryObject(
                pin.GeometryObject(f"obstacle_{k}", 0, 0, pose, shape.to_coal())))
        for i in moving:
            for o in obstacles:
                gm.addCollisionPair(pin.CollisionPair(i, o))
        self.geom_model = gm
        self.geom_data = pin.GeometryData(gm)

        hand_links = set(robot.hand_links)
        link = list(robot.geometry_link)
        self.hand_internal_pairs = [
            k for k, cp in enumerate(gm.collisionPairs)
            if cp.first < self.n_robot_geoms and cp.second < self.n_robot_geoms
            and link[cp.first] in hand_links and link[cp.second] in hand_links]
        self.n_pairs = len(gm.collisionPairs)
        self.geom_model_arm = self._rigid_hand_model(obstacles)
        self.geom_data_arm = pin.GeometryData(self.geom_model_arm)
        self.n_pairs_arm = len(self.geom_model_arm.collisionPairs)
        # Broad phase (AABB sweep-and-prune) in front of the same pairs: only pairs whose AABBs
        # overlap reach coal's narrow phase; the answer is the same (tests compare), ~2x faster.
        # ``broadphase=False``: coal on every pair (the benchmark's comparison).
        self.broadphase = bool(broadphase)
        self._bp_arm = _broadphase(self.model, self.geom_model_arm, self.geom_data_arm, self.broadphase)
        self._bp_full = _broadphase(self.model, self.geom_model, self.geom_data, self.broadphase)

        self._lower, self._upper, self._arm_lower, self._arm_upper = (
            np.ascontiguousarray(v, dtype=float) for v in (robot.lower, robot.upper, robot.arm_lower, robot.arm_upper))
        self._q = robot.full_q(np.zeros(len(robot.arm_joint_names)))
        idx = robot.arm_idx_q
        self._arm_slice = (slice(int(idx[0]), int(idx[-1]) + 1)
                           if np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))) else idx)
        hq = robot.hand_idx_q
        if ((self._q[hq] < self._lower[hq]) | (self._q[hq] > self._upper[hq])).any():
            raise ModelError(f"{robot.name}: hand_open posture is outside the hand joint limits")
        bad = self.colliding_pairs(self._q, hand_only=True)
        if bad:
            raise ModelError(f"{robot.name}: the open hand collides with itself: {bad}")

    def _rigid_hand_model(self, obstacles: list[int]) -> pin.GeometryModel:
        """Arm geometries + the open hand as rigid (merged) primitives on the mount frame + obstacles."""
        robot, gm = self.robot, self.geom_model
        model, data = robot.model, robot.model.createData()
        q_open = robot.full_q(np.zeros(len(robot.arm_joint_names)))
        pin.framesForwardKinematics(model, data, q_open)
        mount_id = robot.frame_id(robot.mount_frame)
        mount = model.frames[mount_id]
        o_m_mount = data.oMf[mount_id]
        link = robot.geometry_link
        hand_links = set(robot.hand_links)
        allowed = {frozenset((link[cp.first], link[cp.second])) for cp in robot.collision_model.collisionPairs}

        out = pin.GeometryModel()
        arm_ids: list[int] = []
        arm_link: dict[int, str] = {}
        for i in range(self.n_robot_geoms):
            if link[i] not in hand_links:
                j = out.addGeometryObject(pin.GeometryObject(gm.geometryObjects[i]))
                arm_ids.append(j)
                arm_link[j] = link[i]
        # Hand geometries in the mount frame; merge collinear equal-radius capsules (straight finger).
        pieces: list[dict] = []
        for i in range(self.n_robot_geoms):
            if link[i] not in hand_links:
                continue
            g = gm.geometryObjects[i]
            pl = o_m_mount.inverse() * data.oMi[g.parentJoint] * g.placement   # in the mount frame
            piece = {"links": {link[i]}, "geom": g.geometry, "placement": pl}
            prev = pieces[-1] if pieces else None
            if prev is not None and isinstance(g.geometry, coal.Capsule) and isinstance(prev["geom"], coal.Capsule):
                merged = _merge_capsules(prev["geom"], prev["placement"], g.geometry, pl)
                if merged is not None:
                    prev["geom"], prev["placement"] = merged
                    prev["links"] |= {link[i]}
                    continue
            pieces.append(piece)
        hand_ids: list[tuple[int, set[str]]] = []
        for k, piece in enumerate(pieces):
            name = "hand_rigid_" + "+".join(sorted(piece["links"]))
            obj = pin.GeometryObject(name, mount.parentJoint, mount_id,
                                     mount.placement * piece["placement"], piece["geom"])
            hand_ids.append((out.addGeometryObject(obj), piece["links"]))
        obst_ids = [out.addGeometryObject(pin.GeometryObject(gm.geometryObjects[o])) for o in obstacles]
        # Obstacle pairs first: in a cluttered workspace they are the likeliest hits.
        for j in arm_ids + [h for h, _ in hand_ids]:
            if out.geometryObjects[j].parentJoint != 0:
                for o in obst_ids:
                    out.addCollisionPair(pin.CollisionPair(j, o))
        for a_i, a in enumerate(arm_ids):
            for b in arm_ids[a_i + 1:]:
                if frozenset((arm_link[a], arm_link[b])) in allowed:
                    out.addCollisionPair(pin.CollisionPair(a, b))
        for a in arm_ids:
            for h, links in hand_ids:
                if any(frozenset((arm_link[a], l)) in allowed for l in links):
                    out.addCollisionPair(pin.CollisionPair(a, h))
        return out

    # ------------------------------------------------------------------ queries
    def is_valid(self, q_full: np.ndarray) -> bool:
        """True if q (21,) is inside the joint limits and nothing collides."""
        q = np.ascontiguousarray(q_full, dtype=float)
        if outside_limits(q, self._lower, self._upper):
            return False
        return not self._bp_full(q)

    def is_valid_arm(self, q_arm: np.ndarray) -> bool:
        """True if the arm configuration (6,) with the hand open is valid."""
        q_arm = np.ascontiguousarray(q_arm, dtype=float)
        if outside_limits(q_arm, self._arm_lower, self._arm_upper):
            return False
        q = self._q
        q[self._arm_slice] = q_arm
        return not self._bp_arm(q)

    def _colliding(self, q_full: np.ndarray) -> list[tuple[int, int, int]]:
        """(pair index, geometry, geometry) of every colliding pair at q, by a fresh check."""
        gd = pin.GeometryData(self.geom_model)
        pin.computeCollisions(self.model, self.data, self.geom_model, gd, np.asarray(q_full, float), False)
        pairs = self.geom_model.collisionPairs
        return [(k, int(pairs[k].first), int(pairs[k].second))
                for k, cr in enumerate(gd.collisionResults) if cr.isCollision()]

    def colliding_pairs(self, q_full: np.ndarray, hand_only: bool = False) -> list[tuple[str, str]]:
        """Names of every colliding pair at q (all pairs; ``hand_only``: hand-internal pairs)."""
        names = [g.name for g in self.geom_model.geometryObjects]
        keep = set(self.hand_internal_pairs) if hand_only else None
        return [(names[a], names[b]) for k, a, b in self._colliding(q_full) if keep is None or k in keep]

    def colliding_bodies(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        """Colliding pairs at q (21,) by body: a robot geometry as its link's name, the scene's as
        ``table``, ``object``, ``obstacle_<k>``; each pair once, sorted. ``("joint limits", "")``
        first if q is outside the joint limits (:meth:`is_valid` is then False for that reason)."""
        q = np.asarray(q_full, float)
        out = [("joint limits", "")] if outside_limits(np.ascontiguousarray(q), self._lower, self._upper) else []
        link = self.robot.geometry_link
        names = [link[i] if i < self.n_robot_geoms else g.name for i, g in enumerate(self.geom_model.geometryObjects)]
        return out + sorted({tuple(sorted((names[a], names[b]))) for _, a, b in self._colliding(q)})

    def min_distance(self, q_full: np.ndarray) -> float:
        """Smallest distance [m] over all checked pairs at q (negative: penetration)."""
        gd = pin.GeometryData(self.geom_model)
        pin.computeDistances(self.model, self.data, self.geom_model, gd, np.asarray(q_full, float))
        return float(min(r.min_distance for r in gd.distanceResults))

    def object_contact_geometries(self, q_full: np.ndarray) -> list[int]:
        """Robot geometries (indices into ``robot.collision_model``) in collision with the object.

        The contact of a link without a tactile sensor: which link touched is known (a real robot
        tells it from its joint torques or a force/torque sensor, a simulator from its contact
        list), where on the link is not. Empty without an object or without a collision."""
        if self.object_id is None:
            return []
        gd = pin.GeometryData(self.geom_model)
        pin.computeCollisions(self.model, self.data, self.geom_model, gd, np.asarray(q_full, float), False)
        out = []
        for k, cr in enumerate(gd.collisionResults):
            cp = self.geom_model.collisionPairs[k]
            if cr.isCollision() and self.object_id in (cp.first, cp.second):
                out.append(int(cp.second if cp.first == self.object_id else cp.first))
        return sorted(set(out))

    def __repr__(self) -> str:
        return (f"CollisionChecker(geoms={self.geom_model.ngeoms}, pairs={self.n_pairs}, "
                f"arm_pairs={self.n_pairs_arm}, include_object={self.include_object})")


def _broadphase(model: pin.Model, gm: pin.GeometryModel, gd: pin.GeometryData, enabled: bool = True):
    """``collides(q) -> bool`` over ``gm``'s collision pairs, stopping at the first collision.

    ``enabled``: through a sweep-and-prune broad-phase manager (pinocchio's
    ``computeCollisions(model, data, manager, q, stop)``, with its own data): it checks exactly the
    pairs of ``gm`` (disabled pairs stay disabled) and runs coal's narrow phase only where the two
    geometries' axis-aligned bounding boxes overlap, so it answers as the pairwise loop does (the
    tests compare them) in about half the time. Otherwise coal on every pair (``gd``).

    The pairwise loop on a long-lived ``gd`` depends slightly on the checks before it (coal's
    per-pair state): in one 100k-check PRM run on the Panda, 3 answers differed from a fresh
    pairwise check (one missed a 3 mm hand-object penetration); the broad phase gave the fresh
    answer in all 3."""
    data = model.createData()
    if not enabled:
        return lambda q: pin.computeCollisions(model, data, gm, gd, q, True)
    bp_data = pin.GeometryData(gm)
    manager = pin.BroadPhaseManager_SSaPCollisionManager(model, gm, bp_data)

    def collides(q: np.ndarray) -> bool:
        return pin.computeCollisions(model, data, manager, q, True)

    collides.manager, collides.geometry_data = manager, bp_data      # keep them alive
    return collides


def _merge_capsules(g1: "coal.Capsule", p1: pin.SE3, g2: "coal.Capsule", p2: pin.SE3,
                    tol: float = 1e-9) -> tuple["coal.Capsule", pin.SE3] | None:
    """One capsule equal to the union of two (same radius, collinear, touching or overlapping
    segments), or None if the union is not a capsule."""
    if abs(g1.radius - g2.radius) > tol:
        return None
    z1, z2 = p1.rotation[:, 2], p2.rotation[:, 2]
    if abs(abs(float(z1 @ z2)) - 1.0) > 1e-9:
        return None
    c1, c2 = p1.translation, p2.translation
    d = c2 - c1
    if np.linalg.norm(d - z1 * float(d @ z1)) > 1e-7:      # not on one line
        return None
    h1, h2 = g1.halfLength, g2.halfLength
    t2 = float(d @ z1)
    if abs(t2) > h1 + h2 + 1e-7:                            # a gap between the segments
        return None
    lo, hi = min(-h1, t2 - h2), max(h1, t2 + h2)
    centre = c1 + z1 * (lo + hi) / 2.0
    return coal.Capsule(g1.radius, hi - lo), pin.SE3(p1.rotation.copy(), centre)


def robot_object_distances(robot: RobotModel, q_full: np.ndarray, geometry_ids: list[int] | tuple[int, ...],
                           rotations: np.ndarray, translations: np.ndarray, shape) -> np.ndarray:
    """(K,) signed distance [m] from the union of robot geometries ``geometry_ids`` (indices into
    ``robot.collision_model``) at ``q_full`` to the object ``shape`` at each pose (``rotations``
    (K, 3, 3), ``translations`` (K, 3)); negative: penetration (coal's depth for primitives; a
    mesh object's BVH gives 0 when overlapping).

    The link-contact observation of :func:`~ompl_infograsp.belief.filter.link_contact_likelihood`
    compares these with 0: the object at particle ``i`` explains a contact of those links when
    its surface is there."""
    ids = [int(g) for g in geometry_ids]
    rot = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    tr = np.asarray(translations, dtype=float).reshape(-1, 3)
    if not ids:
        raise ValueError("geometry_ids must name at least one robot geometry")
    gm = robot.collision_model
    if min(ids) < 0 or max(ids) >= gm.ngeoms:
        raise ValueError(f"geometry_ids must be in [0, {gm.ngeoms}), got {ids}")
    data = robot.model.createData()
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(robot.model, data, gm, gd, np.asarray(q_full, float))
    obj = shape.to_coal()
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    tfs = [coal_transform(gd.oMg[g]) for g in ids]
    geoms = [gm.geometryObjects[g].geometry for g in ids]
    out = np.empty(len(tr))
    for k in range(len(tr)):
        obj_tf = coal.Transform3s(rot[k], tr[k])
        best = np.inf
        for geom, tf in zip(geoms, tfs):
            res.clear()
            best = min(best, float(coal.distance(geom, tf, obj, obj_tf, req, res)))
        out[k] = best
    return out
