"""Compiled (numba) kernels of the information objective's hot path: one edge of Eq. 2.

OMPL asks for one edge at a time (``motionCost``), so the numpy formulation pays about 35 calls on
small arrays per edge. These kernels do the same arithmetic in loops, in four steps that stay
separate so that each can be replaced on its own:

1. :func:`edge_geometry` -- the edge's waypoints, the palm placement at each of them (forward
   kinematics of the arm chain, :func:`palm_placement`), the hand travel and the end-node terms
   ``d_Q`` and ``d_cfg`` (Eqs. 1-2), and the world centres of the sensor spheres (rows
   (waypoint, sensor)) that some particle could be in range of (exact culling).
2. the distance step, sensor sphere -> object at every particle pose: :func:`cylinder_distances`,
   :func:`box_distances`, :func:`sphere_distances` (closed forms, the same formulas as
   :mod:`ompl_infograsp.geometry.distances`). Any other shape (a mesh) plugs in here: the next step only
   needs a (rows, K) array of signed distances.
3. :func:`information_factors` -- ``h`` (Sec. II.A), ``Phi_i`` and ``J`` (Eq. 3) from distances,
   for one or many edges (contiguous row segments).
4. the weight itself is combined in Python (:meth:`InformationGainObjective.edge_terms`).

The numpy implementation these replace is kept in ``tests/helpers/reference_objective.py``; the tests
check the costs agree to 1e-9 relative on thousands of edges (they agree to about 1e-15: only
the order of floating-point sums differs).

**Compilation cache.** Every kernel is compiled with ``cache=True``: the first process compiles
(a few seconds, once per machine and numba version) and writes the machine code next to this
file (``__pycache__``); later processes load it (tens of milliseconds). If that folder is not
writable, the cache goes to ``$NUMBA_CACHE_DIR`` if set, else to a per-user folder
(``$XDG_CACHE_HOME`` or ``~/.cache``, ``ompl_infograsp/numba``), else to the temporary folder.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path


def _cache_dir(package_dir: Path) -> str | None:
    """The folder numba should cache in, or None for numba's default (``package_dir``'s
    ``__pycache__``, when it is writable, or ``$NUMBA_CACHE_DIR`` when set)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    pycache = package_dir / "__pycache__"
    try:
        pycache.mkdir(exist_ok=True)
        probe = pycache / f".numba_probe_{os.getpid()}"
        probe.touch()
        probe.unlink()
        return None
    except OSError:
        pass
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for root in (base, tempfile.gettempdir()):
        path = os.path.join(root, "ompl_infograsp", "numba")
        try:
            os.makedirs(path, exist_ok=True)
            if os.access(path, os.W_OK):
                return path
        except OSError:
            continue
    return None


_dir = _cache_dir(Path(__file__).resolve().parent)
if _dir is not None:
    os.environ["NUMBA_CACHE_DIR"] = _dir

import numba  # noqa: E402
import numpy as np  # noqa: E402

if _dir is not None:  # numba may have been imported (and read its config) before us
    numba.config.CACHE_DIR = _dir

__all__ = [
    "JOINT_REVOLUTE_X", "JOINT_REVOLUTE_Y", "JOINT_REVOLUTE_Z", "JOINT_REVOLUTE_AXIS",
    "JOINT_PRISMATIC_X", "JOINT_PRISMATIC_Y", "JOINT_PRISMATIC_Z",
    "palm_placement", "palm_placements", "edge_geometry", "sensor_rows",
    "cylinder_distances", "box_distances", "sphere_distances", "information_factors",
    "heuristic_terms", "unpack_chain_f", "unpack_chain_i", "segment_rows",
]

#: Joint type codes of the arm chain (:meth:`RigidHand._pack_chain`).
JOINT_REVOLUTE_X, JOINT_REVOLUTE_Y, JOINT_REVOLUTE_Z, JOINT_REVOLUTE_AXIS = 0, 1, 2, 3
JOINT_PRISMATIC_X, JOINT_PRISMATIC_Y, JOINT_PRISMATIC_Z = 4, 5, 6

#: Indices into the ``params`` vector of :func:`edge_geometry` / :func:`heuristic_terms`.
P_EDGE_STEP, P_ROT_W, P_JOINT_W, P_CFG_MARGIN, P_ROW_REACH2, P_CULL = 0, 1, 2, 3, 4, 5
N_PARAMS = 6

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@_inline
def _object_frame(px, py, pz, a, b, i):
    """Point (px, py, pz) in the frame of particle i (``ParticleFrames``: ``a[i, j, k] = R_k[j, i]``,
    ``b = R_k^T t_k``)."""
    x = px * a[0, 0, i] + py * a[0, 1, i] + pz * a[0, 2, i] - b[0, i]
    y = px * a[1, 0, i] + py * a[1, 1, i] + pz * a[1, 2, i] - b[1, i]
    z = px * a[2, 0, i] + py * a[2, 1, i] + pz * a[2, 2, i] - b[2, i]
    return x, y, z


# ----------------------------------------------------------------------------- validity
@_jit
def outside_limits(q, lower, upper):
    """True if some ``q[i]`` is below ``lower[i]`` or above ``upper[i]``: the validity checker's
    joint-limit test (measured: 0.9 us against 6.7 us for two numpy comparisons and ``any``s on a
    6-vector, called ~100k times per plan)."""
    for i in range(q.shape[0]):
        if q[i] < lower[i] or q[i] > upper[i]:
            return True
    return False


# ----------------------------------------------------------------------------- kinematics
@_jit
def palm_placement(q, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, orot, opos, pos_out, rot_out):
    """Palm position ``pos_out`` (3,) and rotation ``rot_out`` (3, 3) at arm configuration ``q``.

    Forward kinematics as pinocchio's: for joints 1..N-1 in order, ``oMi = oMi[parent] *
    jointPlacement_i * M_i(q[jq[i]])`` (``oMi = liMi`` below the root), then the palm frame
    ``oMf = oMi[fjoint] * framePlacement``. ``jrot`` (N, 3, 3) / ``jpos`` (N, 3): joint
    placements; ``jtype`` (N,): the ``JOINT_*`` codes; ``jaxis`` (N, 3): the axis of
    ``JOINT_REVOLUTE_AXIS`` joints (unit); ``orot``/``opos``: scratch (N, 3, 3) / (N, 3).
    """
    lr = np.empty((3, 3))  # liMi = jointPlacement * M(q), then oMi
    lp = np.empty(3)
    for j in range(1, len(parents)):
        qj = q[jq[j]]
        t = jtype[j]
        m00, m01, m02 = 1.0, 0.0, 0.0
        m10, m11, m12 = 0.0, 1.0, 0.0
        m20, m21, m22 = 0.0, 0.0, 1.0
        px, py, pz = 0.0, 0.0, 0.0
        if t <= JOINT_REVOLUTE_AXIS:
            c = math.cos(qj)
            s = math.sin(qj)
            if t == JOINT_REVOLUTE_X:
                m11, m12, m21, m22 = c, -s, s, c
            elif t == JOINT_REVOLUTE_Y:
                m00, m02, m20, m22 = c, s, -s, c
            elif t == JOINT_REVOLUTE_Z:
                m00, m01, m10, m11 = c, -s, s, c
            else:  # Rodrigues: c I + s [a]x + (1 - c) a a^T
                ax, ay, az = jaxis[j, 0], jaxis[j, 1], jaxis[j, 2]
                v = 1.0 - c
                m00, m01, m02 = c + v * ax * ax, v * ax * ay - s * az, v * ax * az + s * ay
                m10, m11, m12 = v * ax * ay + s * az, c + v * ay * ay, v * ay * az - s * ax
                m20, m21, m22 = v * ax * az - s * ay, v * ay * az + s * ax, c + v * az * az
        elif t == JOINT_PRISMATIC_X:
            px = qj
        elif t == JOINT_PRISMATIC_Y:
            py = qj
        else:
            pz = qj
        for a in range(3):
            r0, r1, r2 = jrot[j, a, 0], jrot[j, a, 1], jrot[j, a, 2]
            lr[a, 0] = r0 * m00 + r1 * m10 + r2 * m20
            lr[a, 1] = r0 * m01 + r1 * m11 + r2 * m21
            lr[a, 2] = r0 * m02 + r1 * m12 + r2 * m22
            lp[a] = jpos[j, a] + (r0 * px + r1 * py + r2 * pz)
        par = parents[j]
        if par == 0:
            orot[j] = lr
            opos[j] = lp
        else:
            for a in range(3):
                o0, o1, o2 = orot[par, a, 0], orot[par, a, 1], orot[par, a, 2]
                for b in range(3):
                    orot[j, a, b] = o0 * lr[0, b] + o1 * lr[1, b] + o2 * lr[2, b]
                opos[j, a] = opos[par, a] + (o0 * lp[0] + o1 * lp[1] + o2 * lp[2])
    for a in range(3):
        for b in range(3):
            rot_out[a, b] = orot[fjoint, a, 0] * frot[0, b] + orot[fjoint, a, 1] * frot[1, b] + orot[fjoint, a, 2] * frot[2, b]
        pos_out[a] = opos[fjoint, a] + (orot[fjoint, a, 0] * fpos[0] + orot[fjoint, a, 1] * fpos[1] + orot[fjoint, a, 2] * fpos[2])


@_jit
def palm_placements(qs, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, pos_out, rot_out):
    """:func:`palm_placement` at every row of ``qs`` (W, n) into ``pos_out`` (W, 3), ``rot_out``
    (W, 3, 3): the FK of a whole edge (or roadmap) in one call."""
    n = len(parents)
    orot = np.empty((n, 3, 3))
    opos = np.empty((n, 3))
    for w in range(qs.shape[0]):
        palm_placement(qs[w], jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, orot, opos,
                       pos_out[w], rot_out[w])


# ----------------------------------------------------------------------------- Eqs. 1-2 terms
@_jit
def _angle(r1, r2):
    """Geodesic angle between two rotations, ``arccos(clip((tr(r1^T r2) - 1) / 2))``
    (:func:`metrics.rotation_angle`)."""
    tr = 0.0
    for a in range(3):
        for b in range(3):
            tr += r1[a, b] * r2[a, b]
    x = (tr - 1.0) * 0.5
    return math.acos(min(max(x, -1.0), 1.0))


@_jit
def _goal_distance(pos, rot, goal_pos, goal_rot, metric, rot_w):
    """``d_Q(x, goal)`` of Eqs. 1-2 (:class:`metrics.GoalDistance`):
    ``sqrt(max(a^T M a, 0)) + rot_w * angle(R, R_goal)``, ``a = p - p_goal``."""
    a0 = pos[0] - goal_pos[0]
    a1 = pos[1] - goal_pos[1]
    a2 = pos[2] - goal_pos[2]
    m = (a0 * (metric[0, 0] * a0 + metric[0, 1] * a1 + metric[0, 2] * a2)
         + a1 * (metric[1, 0] * a0 + metric[1, 1] * a1 + metric[1, 2] * a2)
         + a2 * (metric[2, 0] * a0 + metric[2, 1] * a1 + metric[2, 2] * a2))
    return math.sqrt(max(m, 0.0)) + rot_w * _angle(rot, goal_rot)


@_jit
def _joint_limit_penalty(q, lower, upper, margin):
    """``d_cfg(x)`` (:func:`metrics.joint_limit_penalty`): ``sum_j max(0, 1 - dist_j / margin)^2``."""
    s = 0.0
    for j in range(len(q)):
        dist = min(q[j] - lower[j], upper[j] - q[j])
        v = max(0.0, 1.0 - dist / margin)
        s += v * v
    return s


@_jit
def sensor_rows(pos, rot, first, last, sens_off, sens_r, centre, row_reach2, cull, pts, prad, n0):
    """Sensor-sphere centres (world) at waypoints ``first..last-1`` appended to ``pts`` (P, 3) /
    ``prad`` (P,) from row ``n0``; returns the new row count.

    Rows are (waypoint, sensor), waypoint-major as in Sec. II.A's stacked ``h_t``. With ``cull``,
    a row whose centre is farther than ``sqrt(row_reach2)`` from the centre of all particle
    origins is left out: no particle is within ``d_max`` of it, its ``h`` is 0 for every particle
    and it adds nothing to any ``Phi_i`` (exact).
    """
    n = n0
    for w in range(first, last):
        for s in range(sens_off.shape[0]):
            ox, oy, oz = sens_off[s, 0], sens_off[s, 1], sens_off[s, 2]
            cx = rot[w, 0, 0] * ox + rot[w, 0, 1] * oy + rot[w, 0, 2] * oz + pos[w, 0]
            cy = rot[w, 1, 0] * ox + rot[w, 1, 1] * oy + rot[w, 1, 2] * oz + pos[w, 1]
            cz = rot[w, 2, 0] * ox + rot[w, 2, 1] * oy + rot[w, 2, 2] * oz + pos[w, 2]
            if cull:
                dx, dy, dz = cx - centre[0], cy - centre[1], cz - centre[2]
                if dx * dx + dy * dy + dz * dz > row_reach2:
                    continue
            pts[n, 0] = cx
            pts[n, 1] = cy
            pts[n, 2] = cz
            prad[n] = sens_r[s]
            n += 1
    return n


@_jit
def segment_rows(pos, rot, offsets, e0, e1, sens_off, sens_r, centre, row_reach2, cull, pts, prad, starts):
    """:func:`sensor_rows` of edges ``e0..e1-1`` whose waypoints are ``offsets[e]:offsets[e + 1]``
    of ``pos`` / ``rot``; ``starts[e - e0]`` gets the first row of edge e. Returns the row count
    (the batched J of a re-plan: one segment per edge)."""
    n = 0
    for e in range(e0, e1):
        starts[e - e0] = n
        n = sensor_rows(pos, rot, offsets[e], offsets[e + 1], sens_off, sens_r, centre, row_reach2,
                        cull, pts, prad, n)
    return n


@_jit
def edge_geometry(q_a, q_b, chain_f, chain_i, goal_pos, goal_rot, metric, lower, upper, params,
                  sens_off, sens_r, centre, pos, rot, pts, prad, out):
    """Everything of one edge x -> x' that does not depend on the particles' distances.

    The waypoints ``q_a + (i / n) (q_b - q_a)``, ``n = max(1, ceil(max|q_b - q_a| / edge_step))``
    (:meth:`InformationGainObjective.waypoints`), their palm placements into ``pos`` / ``rot``,
    and into ``out`` (7,): hand travel ``sum d`` between neighbouring waypoints
    (:func:`metrics.hand_travel`), the joint-space length ``|q_b - q_a|``, ``d_Q`` and ``d_cfg``
    at both ends (Eqs. 1-2), and the number of waypoints. Returns the number of (waypoint,
    sensor) rows written to ``pts`` / ``prad`` (:func:`sensor_rows`, culled if ``params[P_CULL]``),
    or ``-W`` without computing anything if the buffers hold fewer than the edge's W waypoints.

    ``chain_f`` / ``chain_i``: the arm chain packed by :meth:`RigidHand._pack_chain` (:func:`unpack_chain_f`,
    :func:`unpack_chain_i`). ``pos``/``rot``/``pts``/``prad`` must hold the edge's waypoints (rows).
    """
    n = len(q_a)
    step = params[P_EDGE_STEP]
    big = 0.0
    for j in range(n):
        big = max(big, abs(q_b[j] - q_a[j]))
    steps = max(1, int(math.ceil(big / step)))
    if steps + 1 > pos.shape[0] or (steps + 1) * sens_off.shape[0] > pts.shape[0]:
        return -(steps + 1)  # buffers too small: the caller grows them and calls again
    jrot, jpos, jaxis, frot, fpos = unpack_chain_f(chain_f, chain_i)
    jtype, jq, parents, fjoint = unpack_chain_i(chain_i)
    nj = len(parents)
    orot = np.empty((nj, 3, 3))
    opos = np.empty((nj, 3))
    q = np.empty(n)
    for i in range(steps + 1):
        if i == 0:
            q[:] = q_a
        elif i == steps:
            q[:] = q_b
        else:
            t = i / steps
            for j in range(n):
                q[j] = q_a[j] + t * (q_b[j] - q_a[j])
        palm_placement(q, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, orot, opos, pos[i], rot[i])
    lin = 0.0
    ang = 0.0
    for i in range(steps):
        dx = pos[i + 1, 0] - pos[i, 0]
        dy = pos[i + 1, 1] - pos[i, 1]
        dz = pos[i + 1, 2] - pos[i, 2]
        lin += math.sqrt(dx * dx + dy * dy + dz * dz)
        ang += _angle(rot[i + 1], rot[i])
    jl = 0.0
    for j in range(n):
        jl += (q_b[j] - q_a[j]) ** 2
    rot_w = params[P_ROT_W]
    out[0] = lin + rot_w * ang
    out[1] = math.sqrt(jl)
    out[2] = _goal_distance(pos[0], rot[0], goal_pos, goal_rot, metric, rot_w)
    out[3] = _goal_distance(pos[steps], rot[steps], goal_pos, goal_rot, metric, rot_w)
    out[4] = _joint_limit_penalty(q_a, lower, upper, params[P_CFG_MARGIN])
    out[5] = _joint_limit_penalty(q_b, lower, upper, params[P_CFG_MARGIN])
    out[6] = steps + 1
    return sensor_rows(pos, rot, 0, steps + 1, sens_off, sens_r, centre, params[P_ROW_REACH2],
                       params[P_CULL] != 0.0, pts, prad, 0)


@_jit
def heuristic_terms(q_a, q_b, chain_f, chain_i, goal_pos, goal_rot, metric, lower, upper, params, out):
    """The terms of the admissible heuristic h(x, y) (Eq. 1's goal and joint-limit terms):
    ``out`` = (SE(3) distance d of the palms, |q_b - q_a|, d_Q(x), d_Q(y), d_cfg(x), d_cfg(y))."""
    jrot, jpos, jaxis, frot, fpos = unpack_chain_f(chain_f, chain_i)
    jtype, jq, parents, fjoint = unpack_chain_i(chain_i)
    nj = len(parents)
    orot = np.empty((nj, 3, 3))
    opos = np.empty((nj, 3))
    pa = np.empty(3)
    ra = np.empty((3, 3))
    pb = np.empty(3)
    rb = np.empty((3, 3))
    palm_placement(q_a, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, orot, opos, pa, ra)
    palm_placement(q_b, jrot, jpos, jtype, jaxis, jq, parents, frot, fpos, fjoint, orot, opos, pb, rb)
    rot_w = params[P_ROT_W]
    d = math.sqrt((pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 + (pa[2] - pb[2]) ** 2)
    out[0] = d + rot_w * _angle(ra, rb)
    jl = 0.0
    for j in range(len(q_a)):
        jl += (q_b[j] - q_a[j]) ** 2
    out[1] = math.sqrt(jl)
    out[2] = _goal_distance(pa, ra, goal_pos, goal_rot, metric, rot_w)
    out[3] = _goal_distance(pb, rb, goal_pos, goal_rot, metric, rot_w)
    out[4] = _joint_limit_penalty(q_a, lower, upper, params[P_CFG_MARGIN])
    out[5] = _joint_limit_penalty(q_b, lower, upper, params[P_CFG_MARGIN])


@_jit
def unpack_chain_i(chain_i):
    """``chain_i`` = [N, fjoint, jtype (N), jq (N), parents (N)]."""
    nj = chain_i[0]
    return chain_i[2:2 + nj], chain_i[2 + nj:2 + 2 * nj], chain_i[2 + 2 * nj:2 + 3 * nj], chain_i[1]


@_jit
def unpack_chain_f(chain_f, chain_i):
    """``chain_f`` = [jrot (N*9), jpos (N*3), jaxis (N*3), frot (9), fpos (3)]."""
    nj = chain_i[0]
    o = 0
    jrot = chain_f[o:o + 9 * nj].reshape((nj, 3, 3))
    o += 9 * nj
    jpos = chain_f[o:o + 3 * nj].reshape((nj, 3))
    o += 3 * nj
    jaxis = chain_f[o:o + 3 * nj].reshape((nj, 3))
    o += 3 * nj
    frot = chain_f[o:o + 9].reshape((3, 3))
    fpos = chain_f[o + 9:o + 12]
    return jrot, jpos, jaxis, frot, fpos


# ----------------------------------------------------------------------------- distance step
@_jit
def cylinder_distances(pts, prad, n, a, b, radius, height, d):
    """Signed distances ``d[r, k]`` (Sec. II.A's ``|x - p^i|``, read as in
    :mod:`ompl_infograsp.belief.observation`) from sensor sphere r (centre ``pts[r]``, radius
    ``prad[r]``, rows < n) to a cylinder (axis local z, centred) at every particle pose k.

    Object frame: ``local_i = sum_j p_j a[i, j, k] - b[i, k]`` (:class:`distances.ParticleFrames`:
    ``a[i, j, k] = R_k[j, i]``, ``b = R_k^T t_k``). Exact closed form
    (:func:`distances.point_cylinder_signed_distance`) minus the sensor radius.
    """
    k = a.shape[2]
    half = 0.5 * height
    for r in range(n):
        px, py, pz = pts[r, 0], pts[r, 1], pts[r, 2]
        rr = prad[r]
        for i in range(k):
            x, y, z = _object_frame(px, py, pz, a, b, i)
            dr = math.sqrt(x * x + y * y) - radius
            dz = abs(z) - half
            inside = min(max(dr, dz), 0.0)
            dr = max(dr, 0.0)
            dz = max(dz, 0.0)
            d[r, i] = math.sqrt(dr * dr + dz * dz) + inside - rr


@_jit
def box_distances(pts, prad, n, a, b, half_x, half_y, half_z, d):
    """As :func:`cylinder_distances` for a centred box of half extents ``half_*``
    (:func:`distances.point_box_signed_distance`: ``|max(q, 0)| + min(max_i q_i, 0)``)."""
    k = a.shape[2]
    for r in range(n):
        px, py, pz = pts[r, 0], pts[r, 1], pts[r, 2]
        for i in range(k):
            qx = abs(px * a[0, 0, i] + py * a[0, 1, i] + pz * a[0, 2, i] - b[0, i]) - half_x
            qy = abs(px * a[1, 0, i] + py * a[1, 1, i] + pz * a[1, 2, i] - b[1, i]) - half_y
            qz = abs(px * a[2, 0, i] + py * a[2, 1, i] + pz * a[2, 2, i] - b[2, i]) - half_z
            ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
            d[r, i] = math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0) - prad[r]


@_jit
def sphere_distances(pts, prad, n, a, b, radius, d):
    """As :func:`cylinder_distances` for a sphere of ``radius`` at the object origin."""
    k = a.shape[2]
    for r in range(n):
        px, py, pz = pts[r, 0], pts[r, 1], pts[r, 2]
        for i in range(k):
            x, y, z = _object_frame(px, py, pz, a, b, i)
            d[r, i] = math.sqrt(x * x + y * y + z * z) - radius - prad[r]


@_jit
def capsule_distances(pts, prad, n, a, b, radius, height, d):
    """As :func:`cylinder_distances` for a capsule (segment z in [-height/2, height/2], radius
    ``radius``; :func:`distances.point_capsule_signed_distance`)."""
    k = a.shape[2]
    half = 0.5 * height
    for r in range(n):
        px, py, pz = pts[r, 0], pts[r, 1], pts[r, 2]
        for i in range(k):
            x, y, z = _object_frame(px, py, pz, a, b, i)
            dz = max(abs(z) - half, 0.0)
            d[r, i] = math.sqrt(x * x + y * y + dz * dz) - radius - prad[r]


@_jit
def grid_distances(pts, prad, n, a, b, values, n0, n1, n2, lo, h, box_c, box_half, cutoff, d):
    """As :func:`cylinder_distances` for a mesh given by its signed-distance grid
    (:class:`geometry.mesh_sdf.MeshSDF`: ``values`` (n0, n1, n2) at the nodes from ``lo`` at
    spacing ``h``, C order): trilinear inside the grid, the nearest grid value plus the distance
    to the grid box outside, as :meth:`MeshSDF.distance_xyz` (the same arithmetic; equal to
    rounding).

    ``cutoff``: a pair whose bounding-box distance (a lower bound of the mesh's: the mesh is in
    its box ``box_c +- box_half``) minus the sensor radius exceeds it gets that bound instead of
    the grid value, so every returned value <= ``cutoff`` is the grid's and every pair whose grid
    value is <= ``cutoff`` gets it. ``inf``: the grid everywhere.

    Per sensor row, four loops, so that the arithmetic runs on SIMD lanes and only the gather is
    scalar: (1) every particle's object frame and bounding-box bound, and how many are within
    the cutoff (no branch; a row with none within is done: most rows a plan asks for); (2) the
    indices of the pairs within, compacted (branch-free: the write index advances by the test),
    and their frames gathered (unless all are within, as when exact); (3) their cells, fractions
    and far field (no branch, no gather); (4) the 8 corner reads (4 cache lines: z-neighbours are
    adjacent; unsigned indices, which numba does not test for wraparound) and the interpolation.
    Measured at k = 64 against the cylinder's closed form, 2026-12-18: 1.1-1.7x on the sensor
    rows PRM plans hand the objective's distance step
    (``benchmarks/bench_mesh_distances_planning.py``, seeds 1-4), 2.3-3.1x on sensors uniform
    within 10 cm of the object (``benchmarks/bench_mesh_distances.py``), 6.3-8.3x exact. The
    kernel before (no count in (1), four arrays compacted per pair in (2), signed indices):
    1.9-2.5x, 2.8-3.5x and 7.5-9.4x on the same rows. That kernel replaced a two-loop one on an
    8-corner cell table (8x the memory: 90 MB for the mug)."""
    k = a.shape[2]
    inv_h = 1.0 / h
    u_max, v_max, w_max = n0 - 1.0, n1 - 1.0, n2 - 1.0
    i_max, j_max, k_max = np.int32(n0 - 2), np.int32(n1 - 2), np.int32(n2 - 2)
    s0 = np.uint32(n1 * n2)
    s1 = np.uint32(n2)
    # the 8 corners' offsets from a cell's first node, unsigned (as every index below): numba
    # tests a signed index for wraparound on each read
    o1, o2, o3 = np.uint64(1), np.uint64(s1), np.uint64(s1 + 1)
    o4, o5, o6, o7 = np.uint64(s0), np.uint64(s0 + 1), np.uint64(s0 + s1), np.uint64(s0 + s1 + 1)
    flat = values.ravel()
    xs = np.empty(k)
    ys = np.empty(k)
    zs = np.empty(k)
    near = np.empty(k, np.uint32)
    nx = np.empty(k)
    ny = np.empty(k)
    nz = np.empty(k)
    cell = np.empty(k, np.uint32)
    fxs = np.empty(k)
    fys = np.empty(k)
    fzs = np.empty(k)
    far = np.empty(k)
    cx, cy, cz = box_c[0], box_c[1], box_c[2]
    hx, hy, hz = box_half[0], box_half[1], box_half[2]
    lx, ly, lz = lo[0], lo[1], lo[2]
    for r in range(n):
        px, py, pz = pts[r, 0], pts[r, 1], pts[r, 2]
        rr = prad[r]
        m = 0
        for i in range(k):                                   # (1) frames, bounds, count within
            x, y, z = _object_frame(px, py, pz, a, b, i)
            xs[i] = x
            ys[i] = y
            zs[i] = z
            qx = max(abs(x - cx) - hx, 0.0)
            qy = max(abs(y - cy) - hy, 0.0)
            qz = max(abs(z - cz) - hz, 0.0)
            bd = math.sqrt(qx * qx + qy * qy + qz * qz) - rr
            d[r, i] = bd
            m += bd <= cutoff
        if m == 0:                                           # none within: the bounds stand
            continue
        if m == k:                                           # all within (exact): as they are
            for i in range(k):
                near[i] = np.uint32(i)
            sx, sy, sz = xs, ys, zs
        else:                                                # the few within, compacted
            m = 0
            for i in range(k):                               # (2) branch-free: indices only
                near[m] = np.uint32(i)
                m += d[r, i] <= cutoff
            for t in range(m):
                j = near[t]
                nx[t] = xs[j]
                ny[t] = ys[j]
                nz[t] = zs[j]
            sx, sy, sz = nx, ny, nz
        for t in range(m):                                   # (3) cells, fractions, far field
            u = (sx[t] - lx) * inv_h
            v = (sy[t] - ly) * inv_h
            w = (sz[t] - lz) * inv_h
            uc = min(max(u, 0.0), u_max)
            vc = min(max(v, 0.0), v_max)
            wc = min(max(w, 0.0), w_max)
            fi = min(np.int32(uc), i_max)
            fj = min(np.int32(vc), j_max)
            fk = min(np.int32(wc), k_max)
            fxs[t] = uc - np.float64(fi)
            fys[t] = vc - np.float64(fj)
            fzs[t] = wc - np.float64(fk)
            cell[t] = np.uint32(fi) * s0 + np.uint32(fj) * s1 + np.uint32(fk)
            ou = u - uc
            ov = v - vc
            ow = w - wc
            far[t] = h * math.sqrt(ou * ou + ov * ov + ow * ow)      # 0 inside the grid
        for t in range(m):                                   # (4) gather, trilinear
            c = np.uint64(cell[t])
            fx, fy, fz = fxs[t], fys[t], fzs[t]
            v0 = flat[c]
            v1 = flat[c + o1]
            v2 = flat[c + o2]
            v3 = flat[c + o3]
            v4 = flat[c + o4]
            v5 = flat[c + o5]
            v6 = flat[c + o6]
            v7 = flat[c + o7]
            a00 = v0 + fz * (v1 - v0)
            a01 = v2 + fz * (v3 - v2)
            a10 = v4 + fz * (v5 - v4)
            a11 = v6 + fz * (v7 - v6)
            b0 = a00 + fy * (a01 - a00)
            b1 = a10 + fy * (a11 - a10)
            d[r, near[t]] = (b0 + fx * (b1 - b0) + far[t]) - rr


# ----------------------------------------------------------------------------- Eq. 3
@_jit
def information_factors(d, starts, n, eta, lam, d_max, noise_var, j_min, wts, out):
    """``J`` (Eq. 3) of edges owning row segments ``starts[e]:starts[e + 1]`` (the last runs to
    ``n``) of the distances ``d`` (rows, K; particle p^1 in column 0) into ``out``.

    ``h(d) = eta exp(-lambda max(d, 0))`` for ``d <= d_max``, else 0 (Sec. II.A);
    ``Phi_i = sum_rows (h_i - h_1)^2 / noise_var``; ``J = sum_{i >= 2} exp(-Phi_i) / (k - 1)``
    clipped to ``[j_min, 1]`` (:meth:`ObservationModel.information_factor`); 1 for k = 1.
    ``wts`` empty: that plain mean (Eq. 3). ``wts`` (K,): the belief's weighted mean
    ``sum_{i >= 2} w_i exp(-Phi_i) / sum_{i >= 2} w_i`` instead (1 if those weights are all 0).
    """
    k = d.shape[1]
    ne = len(starts)
    if k <= 1:
        out[:ne] = 1.0
        return
    weighted = len(wts) > 0
    w_rest = 0.0
    if weighted:
        for i in range(1, k):
            w_rest += wts[i]
    phi = np.empty(k)
    h = np.empty(k)
    for e in range(ne):
        lo = starts[e]
        hi = starts[e + 1] if e + 1 < ne else n
        phi[:] = 0.0
        for r in range(lo, hi):
            near = False
            for i in range(k):
                v = d[r, i]
                if v <= d_max:
                    h[i] = eta * math.exp(-lam * max(v, 0.0))
                    near = True
                else:
                    h[i] = 0.0
            if not near:
                continue
            h1 = h[0]
            for i in range(1, k):
                df = h[i] - h1
                phi[i] += df * df
        total = 0.0
        if weighted:
            for i in range(1, k):
                total += wts[i] * math.exp(-(phi[i] / noise_var))
            j = total / w_rest if w_rest > 0.0 else 1.0
        else:
            for i in range(1, k):
                total += math.exp(-(phi[i] / noise_var))
            j = total / (k - 1)
        out[e] = max(min(j, 1.0), j_min)
