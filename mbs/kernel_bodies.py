"""Compiled (numba) body terms: the mass matrix M(q), the right-hand side Q(x, u) and the rotation R
of every body of a :class:`mbs.assembly.System`, and the state operations retract / normalize / xdot.

The same mathematics as :meth:`mbs.body_flexible.BodyGroup.evaluate` (docs/mbs.md, "Coordinates and
equations"), body by body in loops instead of stacked einsums; the objects come from the system's
own :class:`~mbs.body_flexible.BodyGroup` arrays, so switched-off stiffening and the second-order
inertia (J2, Gr1 + Gr2) are exactly what the numpy evaluation uses.

The pack (:func:`pack_bodies`) is a tuple of three arrays of one numba type for every system:

- ``bint`` (nb, NBINT) int64, one row per body in ``system.bodies`` order: nq, the first global
  position index ix0 (x[ix0:ix0 + 7 + nq] is the body's r, p, q), the first global velocity index
  iv0, and the flags has_J2, has_Gr1, has_Ge1, has_Ct1, has_Oe1 (0/1; a term whose flag is 0 is
  zero and skipped);
- ``boff`` (nb, NOBJ) int64: per body, the offset of each object (``OBJECTS``) in ``bflt``;
- ``bflt`` (N,) float64: every object of every body, C order, shapes as in ``OBJECTS`` (n = nq);
  J2, Gr1 (= the SID's Gr.M1 plus the second-order Gr2) and Ge1 are stored empty where their flag
  is 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# (name, shape as a function of n = nq); the index in this tuple is the column of boff
OBJECTS = (
    ("mass", lambda n: (1,)),
    ("mdCM0", lambda n: (3,)),
    ("mdCM1", lambda n: (3, n)),
    ("J0", lambda n: (3, 3)),
    ("J1", lambda n: (3, 3, n)),
    ("J2", lambda n: (3, 3, n, n)),
    ("Ct0", lambda n: (n, 3)),
    ("Ct1", lambda n: (n, 3, n)),
    ("Cr0", lambda n: (n, 3)),
    ("Cr1", lambda n: (n, 3, n)),
    ("Me", lambda n: (n, n)),
    ("Gr0", lambda n: (3, n, 3)),
    ("Gr1", lambda n: (3, n, 3, n)),
    ("Ge0", lambda n: (n, n, 3)),
    ("Ge1", lambda n: (n, n, 3, n)),
    ("Oe0", lambda n: (n, 6)),
    ("Oe1", lambda n: (n, 6, n)),
    ("ksigma0", lambda n: (n,)),
    ("ksigma1", lambda n: (n, n)),
    ("Ke", lambda n: (n, n)),
    ("De", lambda n: (n, n)),
)
OBJ = {name: k for k, (name, _) in enumerate(OBJECTS)}
NOBJ = len(OBJECTS)
# columns of bint
NQ, IX0, IV0, HAS_J2, HAS_GR1, HAS_GE1, HAS_CT1, HAS_OE1 = range(8)
NBINT = 8

# object columns as plain ints for the compiled code
_MASS, _MDCM0, _MDCM1, _J0, _J1, _J2, _CT0, _CT1, _CR0, _CR1, _ME = range(11)
_GR0, _GR1, _GE0, _GE1, _OE0, _OE1, _KS0, _KS1, _KE, _DE = range(11, 21)


def pack_bodies(system) -> tuple:
    """(bint, boff, bflt) of every body of ``system`` (module docstring), from its body groups."""
    nb = len(system.bodies)
    bint = np.zeros((nb, NBINT), dtype=np.int64)
    boff = np.zeros((nb, NOBJ), dtype=np.int64)
    chunks = []
    pos = 0
    group_of = dict(enumerate(system.groups))  # group index -> BodyGroup
    for k in range(nb):
        grp = group_of[int(system.body_group[k])]
        s = int(system.body_slot[k])
        n = grp.nq
        obj = {"mass": np.array([grp.m[s]])}
        for name in ("mdCM0", "mdCM1", "J0", "J1", "Ct0", "Ct1", "Cr0", "Cr1", "Me", "Gr0", "Ge0", "Oe0", "Oe1",
                     "ksigma0", "ksigma1", "Ke", "De"):
            obj[name] = getattr(grp, name)[s]
        for name in ("J2", "Gr1", "Ge1"):
            a = getattr(grp, name)
            obj[name] = a[s] if a is not None else None
        bint[k, NQ] = n
        bint[k, IX0] = int(system.ix[k][0])
        bint[k, IV0] = int(system.iv[k][0])
        bint[k, HAS_J2] = obj["J2"] is not None and bool(np.any(obj["J2"]))
        bint[k, HAS_GR1] = obj["Gr1"] is not None and bool(np.any(obj["Gr1"]))
        bint[k, HAS_GE1] = obj["Ge1"] is not None and bool(np.any(obj["Ge1"]))
        bint[k, HAS_CT1] = bool(np.any(obj["Ct1"]))
        bint[k, HAS_OE1] = bool(np.any(obj["Oe1"]))
        flags = {"J2": HAS_J2, "Gr1": HAS_GR1, "Ge1": HAS_GE1}
        for j, (name, shape) in enumerate(OBJECTS):
            if name in flags and not bint[k, flags[name]]:
                a = np.zeros(0)  # a second-order term the body does not have: stored empty
            else:
                a = np.ascontiguousarray(obj[name], dtype=np.float64).reshape(shape(n))
            boff[k, j] = pos
            chunks.append(a.ravel())
            pos += a.size
    bflt = np.concatenate(chunks) if chunks else np.zeros(0)
    return bint, boff, np.ascontiguousarray(bflt, dtype=np.float64)


# ------------------------------------------------------------------------------------------------
@njit(cache=True)
def quat_to_matrix(e0, e1, e2, e3, R):
    """R(p) for Euler parameters (not renormalised) into R (3, 3), as mbs.rotations.quat_to_matrix."""
    R[0, 0] = e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3
    R[1, 1] = e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3
    R[2, 2] = e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3
    R[0, 1] = 2.0 * (e1 * e2 - e0 * e3)
    R[1, 0] = 2.0 * (e1 * e2 + e0 * e3)
    R[0, 2] = 2.0 * (e1 * e3 + e0 * e2)
    R[2, 0] = 2.0 * (e1 * e3 - e0 * e2)
    R[1, 2] = 2.0 * (e2 * e3 - e0 * e1)
    R[2, 1] = 2.0 * (e2 * e3 + e0 * e1)


@njit(cache=True)
def cross(a, b):
    """a x b of two (3,) arrays, a new (3,) array."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def bodies_eval(bp, x, u, gravity, load_factor, M, Q, R):
    """Every body's mass-matrix block into M (nv, nv), right-hand side into Q (nv,) and rotation
    into R (nbodies, 3, 3), as ``System.evaluate(..., forces=False)``'s "M" and "Qbody".

    x (nx,), u (nv,) the system state; gravity (3,) inertial [m/s^2], scaled by ``load_factor``.
    M and Q arrive zeroed; the blocks are assigned (entries between bodies stay untouched).
    Objects are read from the flat buffer by offset: object X of shape (d0, d1, ...) at
    bflt[off[X] + ((i0 d1 + i1) d2 + ...)].
    """
    bint, boff, f = bp
    nb = bint.shape[0]
    g = np.empty(3)
    for a in range(3):
        g[a] = gravity[a] * load_factor
    mdCM = np.empty(3)
    J = np.empty((3, 3))
    gb = np.empty(3)
    ht = np.empty(3)
    Jw = np.empty(3)
    Rm = np.empty(3)
    ctq = np.empty(3)
    Om = np.empty(6)
    w = np.empty(3)
    for k in range(nb):
        n = bint[k, NQ]
        ix0 = bint[k, IX0]
        iv0 = bint[k, IV0]
        e0 = iv0 + 6  # first elastic velocity
        off = boff[k]
        Rk = R[k]
        quat_to_matrix(x[ix0 + 3], x[ix0 + 4], x[ix0 + 5], x[ix0 + 6], Rk)
        for a in range(3):
            w[a] = u[iv0 + 3 + a]
        m = f[off[_MASS]]
        # mdCM = mdCM0 + mdCM1 q, J = J0 + J1 q (+ J2 : q q)
        for a in range(3):
            s = 0.0
            for j in range(n):
                s += f[off[_MDCM1] + a * n + j] * x[ix0 + 7 + j]
            mdCM[a] = f[off[_MDCM0] + a] + s
            for b in range(3):
                s = 0.0
                for j in range(n):
                    s += f[off[_J1] + (a * 3 + b) * n + j] * x[ix0 + 7 + j]
                J[a, b] = f[off[_J0] + a * 3 + b] + s
        if bint[k, HAS_J2]:
            for a in range(3):
                for b in range(3):
                    s = 0.0
                    o2 = off[_J2] + (a * 3 + b) * n * n
                    for i in range(n):
                        for j in range(n):
                            s += f[o2 + i * n + j] * x[ix0 + 7 + i] * x[ix0 + 7 + j]
                    J[a, b] += s
        # rigid-body blocks: m I, -(R mdCM)~ R and its transpose, J
        for a in range(3):
            M[iv0 + a, iv0 + a] = m
            Rm[a] = Rk[a, 0] * mdCM[0] + Rk[a, 1] * mdCM[1] + Rk[a, 2] * mdCM[2]
        for b in range(3):
            c0 = -(-Rm[2] * Rk[1, b] + Rm[1] * Rk[2, b])
            c1 = -(Rm[2] * Rk[0, b] - Rm[0] * Rk[2, b])
            c2 = -(-Rm[1] * Rk[0, b] + Rm[0] * Rk[1, b])
            M[iv0, iv0 + 3 + b] = c0
            M[iv0 + 1, iv0 + 3 + b] = c1
            M[iv0 + 2, iv0 + 3 + b] = c2
            M[iv0 + 3 + b, iv0] = c0
            M[iv0 + 3 + b, iv0 + 1] = c1
            M[iv0 + 3 + b, iv0 + 2] = c2
            for a in range(3):
                M[iv0 + 3 + a, iv0 + 3 + b] = J[a, b]
        for a in range(3):
            gb[a] = g[0] * Rk[0, a] + g[1] * Rk[1, a] + g[2] * Rk[2, a]  # R^T g
            Jw[a] = J[a, 0] * w[0] + J[a, 1] * w[1] + J[a, 2] * w[2]
        # ht_b = w x (w x mdCM) (+ 2 w x Ct^T q_dot below)
        c3 = cross(w, mdCM)
        c3 = cross(w, c3)
        for a in range(3):
            ht[a] = c3[a]
        c3 = cross(mdCM, gb)
        c4 = cross(w, Jw)
        for a in range(3):
            Q[iv0 + a] = m * g[a]
            Q[iv0 + 3 + a] = c3[a] - c4[a]
        if n:
            # Ct = Ct0 + Ct1 q (n, 3)
            Ct = np.empty((n, 3))
            hct = bint[k, HAS_CT1]
            for j in range(n):
                for a in range(3):
                    s = 0.0
                    if hct:
                        for i in range(n):
                            s += f[off[_CT1] + (j * 3 + a) * n + i] * x[ix0 + 7 + i]
                    Ct[j, a] = f[off[_CT0] + j * 3 + a] + s
            for j in range(n):
                for a in range(3):
                    s = 0.0
                    for i in range(n):
                        s += f[off[_CR1] + (j * 3 + a) * n + i] * x[ix0 + 7 + i]
                    cr = f[off[_CR0] + j * 3 + a] + s
                    M[iv0 + 3 + a, e0 + j] = cr
                    M[e0 + j, iv0 + 3 + a] = cr
                    rc = Rk[a, 0] * Ct[j, 0] + Rk[a, 1] * Ct[j, 1] + Rk[a, 2] * Ct[j, 2]
                    M[iv0 + a, e0 + j] = rc
                    M[e0 + j, iv0 + a] = rc
                for i in range(n):
                    M[e0 + j, e0 + i] = f[off[_ME] + j * n + i]
            for a in range(3):
                s = 0.0
                for j in range(n):
                    s += u[e0 + j] * Ct[j, a]
                ctq[a] = s
            c3 = cross(w, ctq)
            for a in range(3):
                ht[a] += 2.0 * c3[a]
            # Q_rot -= Gr(q) : q_dot w, Gr = Gr0 + Gr1 q (3, n, 3)
            hgr = bint[k, HAS_GR1]
            for a in range(3):
                s = 0.0
                for j in range(n):
                    for c in range(3):
                        gr = f[off[_GR0] + (a * n + j) * 3 + c]
                        if hgr:
                            t = 0.0
                            o1 = off[_GR1] + ((a * n + j) * 3 + c) * n
                            for i in range(n):
                                t += f[o1 + i] * x[ix0 + 7 + i]
                            gr += t
                        s += gr * u[e0 + j] * w[c]
                Q[iv0 + 3 + a] -= s
            Om[0] = w[0] * w[0]
            Om[1] = w[1] * w[1]
            Om[2] = w[2] * w[2]
            Om[3] = w[0] * w[1]
            Om[4] = w[1] * w[2]
            Om[5] = w[0] * w[2]
            hge = bint[k, HAS_GE1]
            hoe = bint[k, HAS_OE1]
            # Q_e = Ct gb - Ge(q) : q_dot w - Oe(q) Om - ksigma(q) - Ke q - De q_dot
            for j in range(n):
                sg = Ct[j, 0] * gb[0] + Ct[j, 1] * gb[1] + Ct[j, 2] * gb[2]
                se = 0.0
                for i in range(n):
                    for c in range(3):
                        ge = f[off[_GE0] + (j * n + i) * 3 + c]
                        if hge:
                            t = 0.0
                            o1 = off[_GE1] + ((j * n + i) * 3 + c) * n
                            for l in range(n):
                                t += f[o1 + l] * x[ix0 + 7 + l]
                            ge += t
                        se += ge * u[e0 + i] * w[c]
                so = 0.0
                for i in range(6):
                    oe = f[off[_OE0] + j * 6 + i]
                    if hoe:
                        t = 0.0
                        o1 = off[_OE1] + (j * 6 + i) * n
                        for l in range(n):
                            t += f[o1 + l] * x[ix0 + 7 + l]
                        oe += t
                    so += oe * Om[i]
                sk = 0.0
                sq = 0.0
                sd = 0.0
                for i in range(n):
                    sk += f[off[_KS1] + j * n + i] * x[ix0 + 7 + i]
                    sq += f[off[_KE] + j * n + i] * x[ix0 + 7 + i]
                    sd += f[off[_DE] + j * n + i] * u[e0 + i]
                Q[e0 + j] = sg - se - so - (f[off[_KS0] + j] + sk) - sq - sd
        for a in range(3):
            Q[iv0 + a] -= Rk[a, 0] * ht[0] + Rk[a, 1] * ht[1] + Rk[a, 2] * ht[2]


@njit(cache=True)
def bodies_stiffness(bp, x, K, D):
    """Adds the elastic parts of -dQ/dq (Ke + ksigma.M1) into K (nv, nv) and of -dQ/dq_dot (De) into
    D (nv, nv), at each body's elastic block.

    An approximation for a modified-Newton iteration matrix: the centrifugal (Oe.M1), gyroscopic
    (Ge, Gr), self-weight (Ct.M1) and rigid-body parts of the derivatives are left out. ``x`` is
    unused (kept so that a later exact version keeps the signature).
    """
    bint, boff, bflt = bp
    for k in range(bint.shape[0]):
        n = bint[k, NQ]
        if n == 0:
            continue
        e0 = bint[k, IV0] + 6
        off = boff[k]
        for j in range(n):
            for i in range(n):
                K[e0 + j, e0 + i] += bflt[off[_KE] + j * n + i] + bflt[off[_KS1] + j * n + i]
                D[e0 + j, e0 + i] += bflt[off[_DE] + j * n + i]


@njit(cache=True)
def xdot(bp, x, u, out):
    """H(x) u into out (nx,): r_dot = v, p_dot = 1/2 L(p)^T omega_b, q_dot (as System.xdot)."""
    bint = bp[0]
    for k in range(bint.shape[0]):
        n = bint[k, NQ]
        ix0 = bint[k, IX0]
        iv0 = bint[k, IV0]
        for a in range(3):
            out[ix0 + a] = u[iv0 + a]
        e0, e1, e2, e3 = x[ix0 + 3], x[ix0 + 4], x[ix0 + 5], x[ix0 + 6]
        w0, w1, w2 = u[iv0 + 3], u[iv0 + 4], u[iv0 + 5]
        out[ix0 + 3] = 0.5 * (-e1 * w0 - e2 * w1 - e3 * w2)
        out[ix0 + 4] = 0.5 * (e0 * w0 - e3 * w1 + e2 * w2)
        out[ix0 + 5] = 0.5 * (e3 * w0 + e0 * w1 - e1 * w2)
        out[ix0 + 6] = 0.5 * (-e2 * w0 + e1 * w1 + e0 * w2)
        for j in range(n):
            out[ix0 + 7 + j] = u[iv0 + 6 + j]


@njit(cache=True)
def retract(bp, x, dxi, out):
    """x (+) dxi into out (nx,): r + dr, normalise(p (x) quat(dpi)) (body-frame rotation
    increment dpi [rad]), q + dq (as System.retract)."""
    bint = bp[0]
    for i in range(x.shape[0]):
        out[i] = x[i]
    for k in range(bint.shape[0]):
        n = bint[k, NQ]
        ix0 = bint[k, IX0]
        iv0 = bint[k, IV0]
        for a in range(3):
            out[ix0 + a] = x[ix0 + a] + dxi[iv0 + a]
        t0, t1, t2 = dxi[iv0 + 3], dxi[iv0 + 4], dxi[iv0 + 5]
        ang = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        half = 0.5 * ang
        if ang < 1e-6:
            c = 0.5 - ang * ang / 48.0
        else:
            c = np.sin(half) / ang
        b0, b1, b2, b3 = np.cos(half), c * t0, c * t1, c * t2
        a0, a1, a2, a3 = x[ix0 + 3], x[ix0 + 4], x[ix0 + 5], x[ix0 + 6]
        s = a0 * b0 - (a1 * b1 + a2 * b2 + a3 * b3)
        v1 = a0 * b1 + b0 * a1 + (a2 * b3 - a3 * b2)
        v2 = a0 * b2 + b0 * a2 + (a3 * b1 - a1 * b3)
        v3 = a0 * b3 + b0 * a3 + (a1 * b2 - a2 * b1)
        nrm = np.sqrt(s * s + v1 * v1 + v2 * v2 + v3 * v3)
        out[ix0 + 3] = s / nrm
        out[ix0 + 4] = v1 / nrm
        out[ix0 + 5] = v2 / nrm
        out[ix0 + 6] = v3 / nrm
        for j in range(n):
            out[ix0 + 7 + j] = x[ix0 + 7 + j] + dxi[iv0 + 6 + j]


@njit(cache=True)
def normalize(bp, x):
    """Every body's Euler parameters of x (nx,) divided by their norm, in place (System.normalize)."""
    bint = bp[0]
    for k in range(bint.shape[0]):
        i = bint[k, IX0] + 3
        nrm = np.sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2] + x[i + 3] * x[i + 3])
        for a in range(4):
            x[i + a] = x[i + a] / nrm
