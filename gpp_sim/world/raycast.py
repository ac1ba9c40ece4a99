"""Lidar ray casting that visits only the geoms a ray can reach: ``mj_multiRay``'s answer, faster.

``mj_multiRay`` tests every ray against every eligible geom (about 1 us per ray on
the AWS hospital's ray pool of 80 walls), while one LDS-01 ray meets a handful. Here
each geom's bounding sphere, seen from the scan origin, covers an interval of
azimuths, and only the rays in it are tested, with the intersection arithmetic
of MuJoCo's own ``ray_plane`` / ``ray_box`` / ``ray_cylinder`` / ``ray_sphere``
(``engine_ray.c``) in the same order, so distances equal MuJoCo's
(tests/test_raycast.py compares them with ``mj_multiRay`` ray for ray).

Eligibility is ``mj_multiRay``'s: not in the excluded body, visible (alpha > 0),
planes always, others by geom group. A model holding another eligible geom type
(mesh, capsule, ...), or a scan whose rays are not evenly spread in azimuth (a robot
tipped far over), is cast by ``mj_multiRay`` itself.
"""

from __future__ import annotations

import math

import numpy as np
from ..kernels import njit

MJ_MINVAL = 1e-15
_PLANE, _SPHERE, _CYLINDER, _BOX = 0, 2, 5, 6      # mjtGeom values
SUPPORTED_TYPES = (_PLANE, _SPHERE, _CYLINDER, _BOX)


@njit(cache=True, inline="always")
def _quad(a, b, c):
    det = b * b - a * c
    if det < MJ_MINVAL:
        return -1.0
    det = math.sqrt(det)
    x0 = (-b - det) / a
    x1 = (-b + det) / a
    if x0 >= 0:
        return x0
    if x1 >= 0:
        return x1
    return -1.0


@njit(cache=True, inline="always")
def _sphere(pos, dist_sqr, px, py, pz, vx, vy, vz):
    dx, dy, dz = px - pos[0], py - pos[1], pz - pos[2]
    a = vx * vx + vy * vy + vz * vz
    b = vx * dx + vy * dy + vz * dz
    c = dx * dx + dy * dy + dz * dz - dist_sqr
    return _quad(a, b, c)


@njit(cache=True, inline="always")
def _local(pos, mat, px, py, pz, vx, vy, vz):
    dx, dy, dz = px - pos[0], py - pos[1], pz - pos[2]
    l0 = mat[0] * dx + mat[3] * dy + mat[6] * dz
    l1 = mat[1] * dx + mat[4] * dy + mat[7] * dz
    l2 = mat[2] * dx + mat[5] * dy + mat[8] * dz
    w0 = mat[0] * vx + mat[3] * vy + mat[6] * vz
    w1 = mat[1] * vx + mat[4] * vy + mat[7] * vz
    w2 = mat[2] * vx + mat[5] * vy + mat[8] * vz
    return l0, l1, l2, w0, w1, w2


@njit(cache=True, inline="always")
def _box_face(sol, a0, a1, s0, s1, x):
    """``sol`` if the face point (a0, a1) lies within the face (half sizes s0, s1) and is nearer than ``x``."""
    if sol >= 0 and abs(a0) <= s0 and abs(a1) <= s1 and (x < 0 or sol < x):
        return sol
    return x


@njit(cache=True, inline="always")
def _ray_geom(t, pos, mat, size, px, py, pz, vx, vy, vz):
    """MuJoCo's ray_plane / ray_sphere / ray_cylinder / ray_box for one ray (-1: no hit)."""
    if t == _PLANE:
        if mat[2] * vx + mat[5] * vy + mat[8] * vz > -MJ_MINVAL:   # the local z of the ray, as _local has it
            return -1.0
        l0, l1, l2, w0, w1, w2 = _local(pos, mat, px, py, pz, vx, vy, vz)
        x = -l2 / w2
        if x < 0:
            return -1.0
        p0 = l0 + x * w0
        p1 = l1 + x * w1
        if (size[0] <= 0 or abs(p0) <= size[0]) and (size[1] <= 0 or abs(p1) <= size[1]):
            return x
        return -1.0
    if t == _SPHERE:
        return _sphere(pos, size[0] * size[0], px, py, pz, vx, vy, vz)
    if t == _CYLINDER:
        if _sphere(pos, size[0] * size[0] + size[1] * size[1], px, py, pz, vx, vy, vz) < 0:
            return -1.0
        l0, l1, l2, w0, w1, w2 = _local(pos, mat, px, py, pz, vx, vy, vz)
        x = -1.0
        if abs(w2) > MJ_MINVAL:
            for side in (-1.0, 1.0):
                sol = (side * size[1] - l2) / w2
                if sol >= 0:
                    p0 = l0 + sol * w0
                    p1 = l1 + sol * w1
                    if p0 * p0 + p1 * p1 <= size[0] * size[0]:
                        if x < 0 or sol < x:
                            x = sol
        a = w0 * w0 + w1 * w1
        b = w0 * l0 + w1 * l1
        c = l0 * l0 + l1 * l1 - size[0] * size[0]
        sol = _quad(a, b, c)
        if sol >= 0 and abs(l2 + sol * w2) <= size[1]:
            if x < 0 or sol < x:
                x = sol
        return x
    # box: faces normal to each local axis with a non-zero direction component
    s0, s1, s2 = size[0], size[1], size[2]
    if _sphere(pos, s0 * s0 + s1 * s1 + s2 * s2, px, py, pz, vx, vy, vz) < 0:
        return -1.0
    l0, l1, l2, w0, w1, w2 = _local(pos, mat, px, py, pz, vx, vy, vz)
    x = -1.0
    if abs(w0) > MJ_MINVAL:
        for side in (-1.0, 1.0):
            sol = (side * s0 - l0) / w0
            x = _box_face(sol, l1 + sol * w1, l2 + sol * w2, s1, s2, x)
    if abs(w1) > MJ_MINVAL:
        for side in (-1.0, 1.0):
            sol = (side * s1 - l1) / w1
            x = _box_face(sol, l0 + sol * w0, l2 + sol * w2, s0, s2, x)
    if abs(w2) > MJ_MINVAL:
        for side in (-1.0, 1.0):
            sol = (side * s2 - l2) / w2
            x = _box_face(sol, l0 + sol * w0, l1 + sol * w1, s0, s1, x)
    return x


@njit(cache=True)
def _eligible(base, plane, supported, ggroup, groups, out):
    """mj_multiRay's geom filter into ``out``; the count, or -1 if an eligible geom's type is unsupported."""
    n = 0
    for g in range(base.shape[0]):
        if not base[g]:
            continue
        grp = min(5, max(0, ggroup[g]))
        if plane[g] or groups[grp] != 0:
            if not supported[g]:
                return -1
            out[n] = g
            n += 1
    return n


@njit(cache=True, inline="always")
def _rel(ux, uy, x, y):
    """Angle from unit direction (ux, uy) to vector (x, y), in (-pi, pi]."""
    return math.atan2(ux * y - uy * x, ux * x + uy * y)


@njit(cache=True)
def _wedge(t, pos, mat, size, rbound, px, py):
    """Azimuth interval (start, width) holding the geom's xy projection as seen from (px, py), or
    width < 0 when the origin lies inside it (or the projection is not bounded here)."""
    dx, dy = pos[0] - px, pos[1] - py
    d = math.sqrt(dx * dx + dy * dy)
    phi = math.atan2(dy, dx)
    vertical = abs(mat[8]) > 1.0 - 1e-9
    if t == _BOX and vertical:
        ax, ay, bx, by = mat[0] * size[0], mat[3] * size[0], mat[1] * size[1], mat[4] * size[1]
        lx = mat[0] * -dx + mat[3] * -dy          # the origin in the box's xy frame
        ly = mat[1] * -dx + mat[4] * -dy
        if abs(lx) <= size[0] and abs(ly) <= size[1]:
            return 0.0, -1.0
        ux, uy = dx / d, dy / d
        lo, hi = math.inf, -math.inf
        for sa in (-1.0, 1.0):
            for sb in (-1.0, 1.0):
                e = _rel(ux, uy, dx + sa * ax + sb * bx, dy + sa * ay + sb * by)
                lo, hi = min(lo, e), max(hi, e)
        return phi + lo, hi - lo
    r = rbound
    if (t == _CYLINDER and vertical) or t == _SPHERE:
        r = size[0]
    if d <= r:
        return 0.0, -1.0
    half = math.asin(r / d)
    return phi - half, 2.0 * half


@njit(cache=True)
def _cast(origin, vec, n, eligible, gtype, gpos, gmat, gsize, grbound, cutoff, inc, spread, geomid, dist):
    """Nearest hit of each of ``n`` rays (``vec`` (n, 3)); ties to the lower geom id, as mj_multiRay.
    ``inc``: azimuth step between rays; ``spread``: the most a ray's azimuth strays from ray 0's
    plus k steps (negative: rays not evenly spread, every eligible geom is tested with every ray).
    Geoms are visited nearest first by a lower bound of any hit on them (xy distance to the
    centre less the bounding radius; for an upright box, to its footprint), and a ray that
    already hit nearer than a geom's bound skips it: the nearest hit, and its tie rule, are
    those of testing every geom."""
    px, py, pz = origin[0], origin[1], origin[2]
    for k in range(n):
        geomid[k] = -1
        dist[k] = -1.0
    psi0 = math.atan2(vec[0, 1], vec[0, 0])
    two_pi = 2.0 * math.pi
    slack = spread / inc + 1.0 if spread >= 0 else 0.0     # rays of slack on each side
    ne = eligible.shape[0]
    bound = np.empty(ne)
    sphere = np.empty(ne)       # the bounding sphere's bound: the cutoff's test, as before
    for gi in range(ne):
        g = eligible[gi]
        t = gtype[g]
        if t == _PLANE:
            bound[gi] = sphere[gi] = -1.0
            continue
        dx, dy = gpos[g, 0] - px, gpos[g, 1] - py
        bound[gi] = sphere[gi] = math.sqrt(dx * dx + dy * dy) - grbound[g]
        mat, size = gmat[g], gsize[g]
        if t == _BOX and abs(mat[8]) > 1.0 - 1e-9:
            # an upright box: any hit lies over its footprint rectangle, so no nearer than the
            # rectangle's xy distance (less the tilt's reach and a rounding margin)
            lx = mat[0] * -dx + mat[3] * -dy
            ly = mat[1] * -dx + mat[4] * -dy
            ex, ey = max(abs(lx) - size[0], 0.0), max(abs(ly) - size[1], 0.0)
            tilt = size[2] * math.sqrt(mat[2] * mat[2] + mat[5] * mat[5])
            d = math.sqrt(ex * ex + ey * ey)
            bound[gi] = max(bound[gi], d - tilt - 1e-6 * (1.0 + d))
    order = np.argsort(bound)
    for oi in range(ne):
        gi = order[oi]
        g = eligible[gi]
        t = gtype[g]
        pos, mat, size = gpos[g], gmat[g], gsize[g]
        lb = bound[gi]
        k0, k1 = 0, n - 1
        if t != _PLANE and spread >= 0:
            if sphere[gi] > cutoff:
                continue
            a0, width = _wedge(t, pos, mat, size, grbound[g], px, py)
            if width >= 0:
                lo = (a0 - psi0) % two_pi                  # azimuth offset from ray 0, in [0, 2 pi)
                k0 = int(math.floor(lo / inc - slack))
                k1 = int(math.ceil((lo + width) / inc + slack))
                if k1 - k0 + 1 >= n:
                    k0, k1 = 0, n - 1
        if t == _PLANE:                    # every ray; most miss at once (level or rising)
            nz0, nz1, nz2 = mat[2], mat[5], mat[8]
            for k in range(n):
                if nz0 * vec[k, 0] + nz1 * vec[k, 1] + nz2 * vec[k, 2] > -MJ_MINVAL:
                    continue
                best = dist[k]
                x = _ray_geom(t, pos, mat, size, px, py, pz, vec[k, 0], vec[k, 1], vec[k, 2])
                if x >= 0 and (best < 0 or x < best or (x == best and g < geomid[k])):
                    dist[k] = x
                    geomid[k] = g
            continue
        k = k0 % n
        for _ in range(k1 - k0 + 1):       # rays k0..k1, wrapped round the scan
            best = dist[k]
            if best < 0 or lb <= best:
                x = _ray_geom(t, pos, mat, size, px, py, pz, vec[k, 0], vec[k, 1], vec[k, 2])
                if x >= 0 and (best < 0 or x < best or (x == best and g < geomid[k])):
                    dist[k] = x
                    geomid[k] = g
            k += 1
            if k == n:
                k = 0


@njit(cache=True)
def _azimuth_spread(vec, local, n):
    """Largest angle between ray k's azimuth and ray 0's azimuth plus the sensor-frame angle
    from ray 0 to ray k (``local``: sensor-frame unit directions), or -1 if a ray is more than
    60 deg off the horizontal plane or more than 30 deg off that azimuth."""
    rot = math.atan2(vec[0, 1], vec[0, 0]) - math.atan2(local[0, 1], local[0, 0])
    cr, sr = math.cos(rot), math.sin(rot)
    worst = 0.0
    for k in range(n):
        x, y = vec[k, 0], vec[k, 1]
        h = math.sqrt(x * x + y * y)
        if h < 0.5:
            return -1.0
        ex, ey = cr * local[k, 0] - sr * local[k, 1], sr * local[k, 0] + cr * local[k, 1]
        c = (ex * x + ey * y) / h
        if c < 0.866:
            return -1.0
        worst = max(worst, abs(ex * y - ey * x) / h)
    return math.asin(min(worst, 1.0))


class RayCaster:
    """Casts scans into one compiled model as ``mj_multiRay(..., geomgroup, flg_static=1, bodyexclude)``
    would, testing each geom only against the rays whose azimuth falls in the wedge its xy
    projection covers from the scan origin (``_wedge``)."""

    def __init__(self, model, geomgroups: np.ndarray, body_exclude: int):
        self.model = model
        self._groups = np.asarray(geomgroups, dtype=np.uint8)
        self._exclude = int(body_exclude)
        m = model
        mat = m.geom_matid
        alpha = m.geom_rgba[:, 3].copy()
        if m.nmat:
            alpha[mat >= 0] = m.mat_rgba[mat[mat >= 0], 3]
        # eligible whatever the groups: the body and visibility rules (groups are read per scan:
        # the ray pool parks slots by moving them to a group no scan casts over)
        self._base = (m.geom_bodyid != self._exclude) & (alpha != 0)
        self._plane = m.geom_type == _PLANE
        self._supported = np.isin(m.geom_type, SUPPORTED_TYPES)
        self._ids = np.empty(m.ngeom, np.int32)
        # views taken once (each attribute access of a MuJoCo struct makes a new one)
        self._arrays = (m.geom_group, m.geom_type, m.geom_size, m.geom_rbound)

    def eligible(self) -> np.ndarray | None:
        """Ids of the geoms a scan can hit now; None if one is of a type this caster does not handle."""
        n = _eligible(self._base, self._plane, self._supported, self._arrays[0], self._groups, self._ids)
        return None if n < 0 else self._ids[:n]

    def cast(self, data, origin: np.ndarray, vec: np.ndarray, local: np.ndarray, inc: float, cutoff: float,
             geomid: np.ndarray, dist: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """Fill ``geomid``/``dist`` (-1 where nothing is hit) for the rays ``vec`` ((n, 3) unit vectors in
        the world: the sensor rotation applied to ``local``, whose angles step by ``inc`` > 0) from
        ``origin`` in ``data``'s pose of the model. ``rotation``: the sensor's (3, 3) world orientation,
        from which ``vec`` is filled first (``local @ rotation.T``, in the same call)."""
        import mujoco

        n = vec.shape[0]
        ggroup, gtype, gsize, grbound = self._arrays
        if _eligible_cast(self._base, self._plane, self._supported, ggroup, self._groups, self._ids, origin, vec,
                          local, n, gtype, data.geom_xpos, data.geom_xmat, gsize, grbound, float(cutoff), float(inc),
                          geomid, dist, rotation):
            return
        mujoco.mj_multiRay(self.model, data, origin, vec.ravel(), self._groups, 1, self._exclude,
                           geomid, dist, None, n, cutoff)


@njit(cache=True)
def _eligible_cast(base, plane, supported, ggroup, groups, ids, origin, vec, local, n, gtype, gpos, gmat, gsize,
                   grbound, cutoff, inc, geomid, dist, rotation):
    """``vec`` from ``local`` and ``rotation`` (unless None), then :func:`_eligible`,
    :func:`_azimuth_spread` and :func:`_cast` in one call; False (nothing cast) where
    ``mj_multiRay`` must cast instead (an unsupported eligible geom, rays not evenly spread)."""
    if rotation is not None:
        for k in range(n):
            l0, l1, l2 = local[k, 0], local[k, 1], local[k, 2]
            for j in range(3):
                vec[k, j] = l0 * rotation[j, 0] + l1 * rotation[j, 1] + l2 * rotation[j, 2]
    m = _eligible(base, plane, supported, ggroup, groups, ids)
    spread = _azimuth_spread(vec, local, n) if inc > 0 and n > 1 else -1.0
    if m < 0 or spread < 0:
        return False
    _cast(origin, vec, n, ids[:m], gtype, gpos, gmat, gsize, grbound, cutoff, inc, spread, geomid, dist)
    return True
