"""The joints' constraint rows compiled with numba: g, the Jacobians G and Gf and the jets gdot, gddot.

The same mathematics as :meth:`mbs.joints.JointSet.evaluate` (rows of ``mbs.joints._rows``), with the
gradients of each row with respect to the 24 marker coordinates (point p and axes a_c of the base i
and the follower j) written out instead of the Dual type, and the jets (value, first and second time
derivative) as in ``mbs.jets.Jet``. Marker coordinate order of one side (12): p (3), then the axes
a_0, a_1, a_2 (the columns of A), 3 components each, as ``mbs.joints._seeds``.

:func:`pack_joints` turns a :class:`mbs.joints.JointSet` into a tuple of arrays of one numba type for
every system (:data:`JOINT_PACK_FIELDS`):

====  ==========  ===========  ================================================================
 k    name        dtype/shape  meaning
====  ==========  ===========  ================================================================
 0    kind        int64 (nj,)  :data:`JOINT_CODES` of the joint type
 1    drive       int64 (nj,)  :data:`DRIVE_CODES` of its drive, -1 without one
 2    drive_par   f8 (nj, 4)   angle0 [rad], omega [rad/s], ramp_time [s], angle1 [rad]
 3    i           int64 (nj,)  base marker index
 4    j           int64 (nj,)  follower marker index
 5    tri         f8 (nj,3,3)  rows t1, t2, n of ``axis_triple(axis)`` (base marker axes)
 6    fax         f8 (nj, 3)   the universal joint's unit cross pin m (follower marker axes)
 7    row0        int64 (nj,)  first global row (JointSet order, all rows)
 8    nrows       int64 (nj,)  rows of the joint (the drive row last)
====  ==========  ===========  ================================================================

The compiled functions take the marker arrays of :class:`mbs.markers.MarkerState` (contiguous
float64, ``cols`` int64) and write into arrays the caller gives (zeroed).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .joints import JointSet, axis_triple

JOINT_CODES = {"spherical": 0, "revolute": 1, "prismatic": 2, "fixed": 3, "universal": 4, "cylindrical": 5}
DRIVE_CODES = {"angle": 0, "angular_velocity": 1, "spinup": 2, "smooth_angle": 3}
JOINT_PACK_FIELDS = ("kind", "drive", "drive_par", "i", "j", "tri", "fax", "row0", "nrows")
NROWS_MAX = 7  # fixed (6) + a drive row: the scratch size of one joint

_T1I, _T2I, _NI, _NJ, _T1J, _MJ, _D = 0, 1, 2, 3, 4, 5, 6
_TWO_PI = 2.0 * np.pi


def pack_joints(system) -> tuple:
    """The joints of ``system`` (a :class:`mbs.assembly.System` or a :class:`mbs.joints.JointSet`)
    as the tuple of arrays of :data:`JOINT_PACK_FIELDS` (module docstring); no joints: empty arrays."""
    js = system if isinstance(system, JointSet) else system.joints
    jl = js.joints
    nj = len(jl)
    kind = np.array([JOINT_CODES[jt.type] for jt in jl], dtype=np.int64).reshape(nj)
    drive = np.array([-1 if jt.drive is None else DRIVE_CODES[jt.drive.kind] for jt in jl],
                     dtype=np.int64).reshape(nj)
    par = np.zeros((nj, 4))
    for k, jt in enumerate(jl):
        if jt.drive is not None:
            d = jt.drive
            par[k] = (d.angle0, d.omega, d.ramp_time, d.angle1)
    i = np.array([jt.i for jt in jl], dtype=np.int64).reshape(nj)
    j = np.array([jt.j for jt in jl], dtype=np.int64).reshape(nj)
    tri = np.array([axis_triple(jt.axis) for jt in jl], dtype=float).reshape(nj, 3, 3)
    fax = np.array([np.asarray(jt.follower_axis, dtype=float) / np.linalg.norm(jt.follower_axis)
                    for jt in jl], dtype=float).reshape(nj, 3)
    row0 = np.asarray(js.row0, dtype=np.int64).reshape(nj)
    nrows = np.array([jt.nrows for jt in jl], dtype=np.int64).reshape(nj)
    return (kind, drive, np.ascontiguousarray(par), i, j, np.ascontiguousarray(tri),
            np.ascontiguousarray(fax), np.ascontiguousarray(row0), nrows)


@njit(cache=True)
def drive_value(kind, par, t):
    """theta_d(t), its first and second derivative [rad, rad/s, rad/s^2] of a drive (``mbs.joints.Drive``):
    ``kind`` a :data:`DRIVE_CODES` value, ``par`` (angle0, omega, ramp_time, angle1)."""
    a0, w, T, a1 = par[0], par[1], par[2], par[3]
    if kind == 0:
        return a0, 0.0, 0.0
    if kind == 1:
        return a0 + w * t, w, 0.0
    if kind == 2:
        if t < T:
            k = T / (2 * np.pi)
            th = (w / T) * (0.5 * t * t + k * k * (np.cos(t / k) - 1.0))
            thd = (w / T) * (t - k * np.sin(t / k))
            thdd = (w / T) * (1.0 - np.cos(t / k))
            return a0 + th, thd, thdd
        return a0 + w * (t - 0.5 * T), w, 0.0
    s = min(max(t / T, 0.0), 1.0)
    d = a1 - a0
    h = s**3 * (10 - 15 * s + 6 * s * s)
    hd = 0.0
    hdd = 0.0
    if 0 < s < 1:
        hd = 30 * s * s * (1 - s) ** 2 / T
        hdd = 60 * s * (1 - s) * (1 - 2 * s) / T**2
    return a0 + d * h, d * hd, d * hdd


# The vectors of one joint live in a scratch V (order 0..2, vector, 3): t1_i, t2_i, n_i (base axes),
# n_j, t1_j (follower axes, the base triple's coefficients), m_j (follower, the cross pin),
# d = p_j - p_i, and X = t1_i x t1_j (the drive); _SIDE says whose axes make each of the first six.
_X = 7
_SIDE = np.array([0, 0, 0, 1, 1, 1], dtype=np.int64)
# the rows of each joint type (mbs.joints._rows) without the drive: (op, a, b), op 0 component a of d,
# op 1 the product V[a] . V[b], op -1 no row
_SPEC = np.full((6, 6, 3), -1, dtype=np.int64)
_C3 = [(0, 0, 0), (0, 1, 0), (0, 2, 0)]
for _k, _rows_k in enumerate([
        _C3,
        _C3 + [(1, _NJ, _T1I), (1, _NJ, _T2I)],
        [(1, _D, _T1I), (1, _D, _T2I), (1, _NJ, _T1I), (1, _NJ, _T2I), (1, _T1J, _T2I)],
        _C3 + [(1, _NJ, _T1I), (1, _NJ, _T2I), (1, _T1J, _T2I)],
        _C3 + [(1, _NI, _MJ)],
        [(1, _D, _T1I), (1, _D, _T2I), (1, _NJ, _T1I), (1, _NJ, _T2I)]]):
    _SPEC[_k, : len(_rows_k)] = _rows_k


@njit(cache=True)
def _grad_of(grad, r, a, CO, V, w):
    """grad[r] += the derivative of V[0, a] . w with respect to the 24 marker coordinates, w = V[0, w]
    held: d = p_j - p_i moves with both points, the others with the axes of their side (coefficients CO[a])."""
    if a == _D:
        for k in range(3):
            grad[r, k] -= V[0, w, k]
            grad[r, 12 + k] += V[0, w, k]
        return
    b = 12 * _SIDE[a] + 3
    for c in range(3):
        for k in range(3):
            grad[r, b + 3 * c + k] += CO[a, c] * V[0, w, k]


@njit(cache=True)
def joints_eval(jp, t, p, A, pd, Ad, pdd, Add, MJ, MJf, cols, nv, jacobian, jets, g, G, Gf, gdot, gddot):
    """All m_all constraint rows in JointSet order (as ``JointSet.evaluate(ms, t, nv, jacobian, jets)``).

    Parameters
    ----------
    jp : tuple
        :func:`pack_joints`.
    t : float
        Time [s] (drives).
    p, A, pd, Ad, pdd, Add : ndarray (nM, 3), (nM, 3, 3)
        Marker positions [m] and axes (columns, inertial) with their rates and velocity-dependent
        second derivatives (``MarkerState``).
    MJ, MJf, cols : ndarray (nM, 12, nvmax), (nM, 12, nvmax), int64 (nM, nvmax)
        Marker Jacobians and global velocity columns (dummy column nv); MJ, MJf read when ``jacobian``.
    nv : int
        Velocity coordinates of the system.
    jacobian, jets : bool
        Fill G, Gf; fill gdot, gddot (otherwise those arrays are not touched and may be empty).
    g : ndarray (m_all,)
        Out: the rows [m, rad].
    G, Gf : ndarray (m_all, nv + 1)
        Out (added to, arrive zeroed): the Jacobians; column nv collects padding and ground markers.
    gdot, gddot : ndarray (m_all,)
        Out: the first time derivative (G u + g_t) and the velocity part of the second.
    """
    kind, drv, dpar, I, J, tri, fax, row0, nrows = jp
    nvmax = cols.shape[1]
    order = 2 if jets else 0
    V = np.zeros((3, 8, 3))
    CO = np.zeros((6, 3))  # coefficients of the six axis vectors in their marker's axes
    val = np.zeros((NROWS_MAX, 3))
    grad = np.zeros((NROWS_MAX, 24))
    dsa = np.zeros((2, 3))  # the drive: ds/d(axis c of i), of j, per unit coefficient
    for q in range(kind.shape[0]):
        typ = kind[q]
        mi, mj = I[q], J[q]
        for c in range(3):
            CO[_T1I, c] = tri[q, 0, c]
            CO[_T2I, c] = tri[q, 1, c]
            CO[_NI, c] = tri[q, 2, c]
            CO[_NJ, c] = tri[q, 2, c]
            CO[_T1J, c] = tri[q, 0, c]
            CO[_MJ, c] = fax[q, c]
        for o in range(order + 1):
            F = A if o == 0 else (Ad if o == 1 else Add)
            P = p if o == 0 else (pd if o == 1 else pdd)
            for a in range(6):
                m = mi if _SIDE[a] == 0 else mj
                for k in range(3):
                    V[o, a, k] = F[m, k, 0] * CO[a, 0] + F[m, k, 1] * CO[a, 1] + F[m, k, 2] * CO[a, 2]
            for k in range(3):
                V[o, _D, k] = P[mj, k] - P[mi, k]
        if jacobian:
            grad[:, :] = 0.0
        r = 0
        for h in range(6):
            op, a, b = _SPEC[typ, h, 0], _SPEC[typ, h, 1], _SPEC[typ, h, 2]
            if op < 0:
                break
            if op == 0:  # component a of d
                val[r, 0], val[r, 1], val[r, 2] = V[0, _D, a], V[1, _D, a], V[2, _D, a]
                if jacobian:
                    grad[r, a] = -1.0
                    grad[r, 12 + a] = 1.0
            else:  # V[a] . V[b] with its jets (mbs.jets.dot)
                v0 = v1 = v2 = 0.0
                for k in range(3):
                    v0 += V[0, a, k] * V[0, b, k]
                    v1 += V[1, a, k] * V[0, b, k] + V[0, a, k] * V[1, b, k]
                    v2 += V[2, a, k] * V[0, b, k] + 2.0 * V[1, a, k] * V[1, b, k] + V[0, a, k] * V[2, b, k]
                val[r, 0], val[r, 1], val[r, 2] = v0, v1, v2
                if jacobian:
                    _grad_of(grad, r, a, CO, V, b)
                    _grad_of(grad, r, b, CO, V, a)
            r += 1
        if drv[q] >= 0:  # atan2(n_i . (t1_i x t1_j), t1_i . t1_j) - theta_d, wrapped by 2 pi k
            th0, th1, th2 = drive_value(drv[q], dpar[q], t)
            for o in range(order + 1):  # the jets of X = t1_i x t1_j
                for k in range(3):
                    V[o, _X, k] = 0.0
                for oa in range(o + 1):
                    ob = o - oa
                    fac = 2.0 if o == 2 and oa == 1 else 1.0
                    for k in range(3):
                        k1, k2 = (k + 1) % 3, (k + 2) % 3
                        V[o, _X, k] += fac * (V[oa, _T1I, k1] * V[ob, _T1J, k2] - V[oa, _T1I, k2] * V[ob, _T1J, k1])
            s = c = s1 = s2 = c1 = c2 = 0.0
            for k in range(3):
                s += V[0, _NI, k] * V[0, _X, k]
                c += V[0, _T1I, k] * V[0, _T1J, k]
                s1 += V[1, _NI, k] * V[0, _X, k] + V[0, _NI, k] * V[1, _X, k]
                s2 += V[2, _NI, k] * V[0, _X, k] + 2.0 * V[1, _NI, k] * V[1, _X, k] + V[0, _NI, k] * V[2, _X, k]
                c1 += V[1, _T1I, k] * V[0, _T1J, k] + V[0, _T1I, k] * V[1, _T1J, k]
                c2 += V[2, _T1I, k] * V[0, _T1J, k] + 2.0 * V[1, _T1I, k] * V[1, _T1J, k] + V[0, _T1I, k] * V[2, _T1J, k]
            th = np.arctan2(s, c)
            r2 = s * s + c * c
            diff = th - th0
            val[r, 0] = diff - _TWO_PI * np.rint(diff / _TWO_PI)
            if jets:
                num = c * s1 - s * c1
                num1 = c * s2 - s * c2
                r21 = 2.0 * (s * s1 + c * c1)
                val[r, 1] = num / r2 - th1
                val[r, 2] = (num1 * r2 - num * r21) / (r2 * r2) - th2
            if jacobian:
                # ds/d(a_c of i) = tri2[c] X + tri0[c] (t1_j x n_i), ds/d(a_c of j) = tri0[c] (n_i x t1_i);
                # dc/d(a_c of i) = tri0[c] t1_j, dc/d(a_c of j) = tri0[c] t1_i; dth = (c ds - s dc) / r2
                for k in range(3):
                    k1, k2 = (k + 1) % 3, (k + 2) % 3
                    dsa[0, k] = V[0, _T1J, k1] * V[0, _NI, k2] - V[0, _T1J, k2] * V[0, _NI, k1]
                    dsa[1, k] = V[0, _NI, k1] * V[0, _T1I, k2] - V[0, _NI, k2] * V[0, _T1I, k1]
                for cc in range(3):
                    t2c, t0c = tri[q, 2, cc], tri[q, 0, cc]
                    for k in range(3):
                        dsi = t2c * V[0, _X, k] + t0c * dsa[0, k]
                        grad[r, 3 + 3 * cc + k] = (c * dsi - s * (t0c * V[0, _T1J, k])) / r2
                        grad[r, 15 + 3 * cc + k] = (c * (t0c * dsa[1, k]) - s * (t0c * V[0, _T1I, k])) / r2
            r += 1
        r0 = row0[q]
        for rr in range(nrows[q]):
            R = r0 + rr
            g[R] = val[rr, 0]
            if jets:
                gdot[R] = val[rr, 1]
                gddot[R] = val[rr, 2]
            if jacobian:
                for side in range(2):
                    m = mi if side == 0 else mj
                    for kk in range(12):
                        gk = grad[rr, 12 * side + kk]
                        if gk == 0.0:
                            continue
                        for v in range(nvmax):
                            col = cols[m, v]
                            G[R, col] += gk * MJ[m, kk, v]
                            Gf[R, col] += gk * MJf[m, kk, v]
    return None


@njit(cache=True)
def joints_g_t(jp, t, out):
    """The explicit time derivative of the rows (``JointSet.g_t``) into ``out`` (m_all,): -theta_d'(t)
    [rad/s] on drive rows, 0 elsewhere."""
    kind, drv, dpar, I, J, tri, fax, row0, nrows = jp
    out[:] = 0.0
    for q in range(kind.shape[0]):
        if drv[q] >= 0:
            out[row0[q] + nrows[q] - 1] = -drive_value(drv[q], dpar[q], t)[1]
    return None
