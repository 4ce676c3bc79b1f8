"""The force elements compiled with numba: their generalized forces, as :meth:`mbs.forces.ForceSet.evaluate`.

:func:`pack_forces` turns the active elements of a :class:`mbs.forces.ForceSet` into a tuple of
arrays of one numba type for every system (:data:`FORCE_PACK_FIELDS`), the elements ordered by type
as the reference evaluates them (spring_damper, rotational_spring_damper,
translational_spring_damper, friction, node_load), each type in the order of the list:

====  ==========  ===========  ================================================================
 k    name        dtype/shape  meaning
====  ==========  ===========  ================================================================
 0    kind        int64 (ne,)  :data:`FORCE_CODES` of the element type
 1    i           int64 (ne,)  marker i (base; the node load's marker)
 2    j           int64 (ne,)  marker j (follower; -1 for a node load)
 3    par         f8 (ne, 6)   stiffness, damping, length (l0, theta0 or s0), preload (f0 or
                               tau0), friction coefficient, velocity_scale [m/s]
 4    tri         f8 (ne,3,3)  rows t1, t2, n of ``axis_triple(axis)`` (marker i axes)
 5    free        int64 (ne,)  rotational spring-damper between two free markers (joint < 0): 1
 6    frame       int64 (ne,)  node load axes: :data:`LOAD_FRAMES` code
 7    load        f8 (ne, 6)   node load force [N] and torque [N m] in those axes
 8    nr_ptr      int64 (ne+1) friction: its normal rows are nr_rows[nr_ptr[e]:nr_ptr[e + 1]]
 9    nr_rows     int64 (nr,)  global constraint rows (the full multiplier vector, m_all)
====  ==========  ===========  ================================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .forces import ForceSet
from .joints import axis_triple

FORCE_CODES = {"spring_damper": 0, "rotational_spring_damper": 1, "translational_spring_damper": 2,
               "friction": 3, "node_load": 4}
LOAD_FRAMES = {"inertial": 0, "marker": 1, "body": 2}
FORCE_PACK_FIELDS = ("kind", "i", "j", "par", "tri", "free", "frame", "load", "nr_ptr", "nr_rows")


def pack_forces(system) -> tuple:
    """The active force elements of ``system`` (a :class:`mbs.assembly.System` or a
    :class:`mbs.forces.ForceSet`) as the tuple of :data:`FORCE_PACK_FIELDS` (module docstring)."""
    fs = system if isinstance(system, ForceSet) else system.forces
    els = [e for kind in FORCE_CODES for e in fs.elements if e.type == kind and e.active]
    ne = len(els)
    kind = np.array([FORCE_CODES[e.type] for e in els], dtype=np.int64).reshape(ne)
    i = np.array([e.i for e in els], dtype=np.int64).reshape(ne)
    j = np.array([e.j if e.type != "node_load" else -1 for e in els], dtype=np.int64).reshape(ne)
    par = np.array([(e.stiffness, e.damping, e.length, e.preload, e.coefficient, e.velocity_scale)
                    for e in els], dtype=float).reshape(ne, 6)
    tri = np.array([axis_triple(e.axis) if e.type != "node_load" else np.eye(3) for e in els],
                   dtype=float).reshape(ne, 3, 3)
    free = np.array([1 if e.joint < 0 else 0 for e in els], dtype=np.int64).reshape(ne)
    frame = np.array([LOAD_FRAMES[e.frame] if e.type == "node_load" else 0 for e in els],
                     dtype=np.int64).reshape(ne)
    load = np.array([np.concatenate([np.asarray(e.force, dtype=float), np.asarray(e.torque, dtype=float)])
                     for e in els], dtype=float).reshape(ne, 6)
    rows = [np.asarray(e.normal_rows, dtype=np.int64).ravel()
            if e.type == "friction" and e.normal_rows is not None else np.zeros(0, dtype=np.int64) for e in els]
    nr_ptr = np.cumsum([0] + [len(r) for r in rows]).astype(np.int64)
    nr_rows = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
    return (kind, i, j, np.ascontiguousarray(par), np.ascontiguousarray(tri), free, frame,
            np.ascontiguousarray(load), nr_ptr, nr_rows)


@njit(cache=True)
def forces_need_multipliers(fp):
    """Whether an element depends on the multipliers (friction), as ``ForceSet.needs_multipliers``."""
    kind = fp[0]
    for e in range(kind.shape[0]):
        if kind[e] == 3:
            return True
    return False


@njit(cache=True)
def _cross3(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _axis(A, m, coef, out):
    for r in range(3):
        out[r] = A[m, r, 0] * coef[0] + A[m, r, 1] * coef[1] + A[m, r, 2] * coef[2]


@njit(cache=True)
def _add(W, cols, m, wr, sign, Q):
    """Q[cols[m]] += sign * W[m]^T wr: the generalized force of the wrench wr (F, L) at marker m."""
    for v in range(W.shape[2]):
        s = 0.0
        for k in range(6):
            s += W[m, k, v] * wr[k]
        Q[cols[m, v]] += sign * s


@njit(cache=True)
def forces_eval(fp, p, A, pd, om, Rbody, W, cols, lam_full, has_lam, load_factor, Q):
    """Add the generalized forces of the force elements into Q (as ``ForceSet.evaluate(ms, nv, lam,
    load_factor)``).

    Parameters
    ----------
    fp : tuple
        :func:`pack_forces`.
    p, A, pd, om : ndarray (nM, 3), (nM, 3, 3), (nM, 3), (nM, 3)
        Marker positions [m], axes (columns), velocities [m/s], angular velocities [rad/s], inertial.
    Rbody : ndarray (nM, 3, 3)
        The rotation of each marker's body frame (ground: I), for node loads in body axes.
    W, cols : ndarray (nM, 6, nvmax), int64 (nM, nvmax)
        The wrench maps and global velocity columns (dummy column nv).
    lam_full : ndarray (m_all,)
        All multipliers (friction's normal force); read only when ``has_lam``.
    has_lam : bool
        False: no multipliers (the friction normal force is 0).
    load_factor : float
        Scales the node loads.
    Q : ndarray (nv + 1,)
        Added to [N, N m]; the last entry collects padding and ground markers.
    """
    kind, I, J, par, tri, free, frame, load, nr_ptr, nr_rows = fp
    wr = np.zeros(6)
    t1i = np.zeros(3)
    t2i = np.zeros(3)
    ni = np.zeros(3)
    t1j = np.zeros(3)
    d = np.zeros(3)
    dv = np.zeros(3)
    ax = np.zeros(3)
    a = np.zeros(3)
    b = np.zeros(3)
    for e in range(kind.shape[0]):
        typ = kind[e]
        mi = I[e]
        mj = J[e]
        k_, c_, x0, f0 = par[e, 0], par[e, 1], par[e, 2], par[e, 3]
        wr[:] = 0.0
        if typ == 4:  # node load
            for r in range(3):
                for h in range(2):
                    s = 0.0
                    for cc in range(3):
                        if frame[e] == 0:
                            Acc = 1.0 if r == cc else 0.0
                        elif frame[e] == 1:
                            Acc = A[mi, r, cc]
                        else:
                            Acc = Rbody[mi, r, cc]
                        s += Acc * (load[e, 3 * h + cc] * load_factor)
                    wr[3 * h + r] = s
            _add(W, cols, mi, wr, 1.0, Q)
            continue
        for r in range(3):
            d[r] = p[mj, r] - p[mi, r]
            dv[r] = pd[mj, r] - pd[mi, r]
        if typ == 0:  # spring-damper along the line of the markers
            ln = np.sqrt(_dot3(d, d))
            sc = ln if ln > 0 else 1.0
            for r in range(3):
                a[r] = d[r] / sc
            ld = _dot3(a, dv)
            f = k_ * (ln - x0) + c_ * ld + f0
            for r in range(3):
                wr[r] = f * a[r]
            _add(W, cols, mi, wr, 1.0, Q)
            _add(W, cols, mj, wr, -1.0, Q)
            continue
        _axis(A, mi, tri[e, 2], ni)
        if typ == 1:  # rotational spring-damper about n_i (mbs.forces.joint_angle)
            _axis(A, mi, tri[e, 0], t1i)
            _axis(A, mi, tri[e, 1], t2i)
            _axis(A, mj, tri[e, 0], t1j)
            _cross3(t1i, t1j, a)
            s = _dot3(ni, a)
            c = _dot3(t1i, t1j)
            th = np.arctan2(s, c)
            if free[e] == 1:
                r2 = max(s * s + c * c, 1e-300)
                _cross3(t1j, t2i, a)
                _cross3(t1j, t1i, b)
                for r in range(3):
                    ax[r] = (c * a[r] - s * b[r]) / r2
            else:
                for r in range(3):
                    ax[r] = ni[r]
            thd = 0.0
            for r in range(3):
                thd += ax[r] * (om[mj, r] - om[mi, r])
            tau = -k_ * (th - x0) - c_ * thd + f0
            for r in range(3):
                wr[3 + r] = tau * ax[r]
            _add(W, cols, mj, wr, 1.0, Q)
            _add(W, cols, mi, wr, -1.0, Q)
        elif typ == 2:  # translational spring-damper along n_i
            sv = _dot3(ni, d)
            _cross3(om[mi], ni, a)
            sd = _dot3(ni, dv) + _dot3(a, d)
            f = -k_ * (sv - x0) - c_ * sd + f0
            for r in range(3):
                wr[r] = f * ni[r]
            _add(W, cols, mj, wr, 1.0, Q)
            # on i: -F at p_j, its moment about p_i f (n_i x d)
            _cross3(ni, d, a)
            for r in range(3):
                wr[r] = -f * ni[r]
                wr[3 + r] = f * a[r]
            _add(W, cols, mi, wr, 1.0, Q)
        else:  # friction along n_i, from the normal reaction of the joint
            v = _dot3(ni, dv)
            N = 0.0
            if has_lam:
                s = 0.0
                for h in range(nr_ptr[e], nr_ptr[e + 1]):
                    s += lam_full[nr_rows[h]] ** 2
                N = np.sqrt(s)
            mu, ve = par[e, 4], par[e, 5]
            f = -mu * N * v / np.sqrt(v * v + ve * ve)
            for r in range(3):
                wr[r] = f * ni[r]
            _add(W, cols, mj, wr, 1.0, Q)
            _add(W, cols, mi, wr, -1.0, Q)
    return None
