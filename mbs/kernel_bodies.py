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
# inner-loop indices cast to unsigned: numba then compiles no negative-index wraparound into them
_u = np.uint64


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
def bodies_eval(bp, x, u, gravity, load_factor, M, Q, R):
    """Every body's mass-matrix block into M (nv, nv), right-hand side into Q (nv,) and rotation
    into R (nbodies, 3, 3), as ``System.evaluate(..., forces=False)``'s "M" and "Qbody".

    x (nx,), u (nv,) the system state; gravity (3,) inertial [m/s^2], scaled by ``load_factor``.
    M and Q arrive zeroed; the blocks are assigned (entries between bodies stay untouched).
    Objects are read from the flat buffer by offset: object X of shape (d0, d1, ...) at
    bflt[off[X] + ((i0 d1 + i1) d2 + ...)]. Straight-line scalar code, no allocation: each term
    linear in q is a row-times-q loop with several independent sums at once, the second-order ones
    (J2, Gr1, Ge1) rows of those; inner-loop indices are cast to unsigned (``_u``) so that no
    negative-index wraparound is compiled into them.
    """
    bint, boff, f = bp
    g0 = gravity[0] * load_factor
    g1 = gravity[1] * load_factor
    g2 = gravity[2] * load_factor
    for k in range(bint.shape[0]):
        n = bint[k, NQ]
        ix0 = bint[k, IX0]
        iv0 = bint[k, IV0]
        e0 = iv0 + 6  # first elastic velocity
        q0 = ix0 + 7  # first elastic coordinate
        # rotation R(p), p not renormalised (mbs.rotations.quat_to_matrix)
        p0, p1, p2, p3 = x[ix0 + 3], x[ix0 + 4], x[ix0 + 5], x[ix0 + 6]
        r00 = p0 * p0 + p1 * p1 - p2 * p2 - p3 * p3
        r11 = p0 * p0 - p1 * p1 + p2 * p2 - p3 * p3
        r22 = p0 * p0 - p1 * p1 - p2 * p2 + p3 * p3
        r01 = 2.0 * (p1 * p2 - p0 * p3)
        r10 = 2.0 * (p1 * p2 + p0 * p3)
        r02 = 2.0 * (p1 * p3 + p0 * p2)
        r20 = 2.0 * (p1 * p3 - p0 * p2)
        r12 = 2.0 * (p2 * p3 - p0 * p1)
        r21 = 2.0 * (p2 * p3 + p0 * p1)
        R[k, 0, 0] = r00
        R[k, 0, 1] = r01
        R[k, 0, 2] = r02
        R[k, 1, 0] = r10
        R[k, 1, 1] = r11
        R[k, 1, 2] = r12
        R[k, 2, 0] = r20
        R[k, 2, 1] = r21
        R[k, 2, 2] = r22
        w0, w1, w2 = u[iv0 + 3], u[iv0 + 4], u[iv0 + 5]
        m = f[boff[k, _MASS]]
        oMD0 = boff[k, _MDCM0]
        oJ0 = boff[k, _J0]
        # mdCM = mdCM0 + mdCM1 q, J = J0 + J1 q (+ J2 : q q)
        d0 = 0.0
        d1 = 0.0
        d2 = 0.0
        j00 = 0.0
        j01 = 0.0
        j02 = 0.0
        j10 = 0.0
        j11 = 0.0
        j12 = 0.0
        j20 = 0.0
        j21 = 0.0
        j22 = 0.0
        oMD1 = boff[k, _MDCM1]
        oJ1 = boff[k, _J1]
        for j in range(n):
            qj = x[_u(q0 + j)]
            d0 += f[_u(oMD1 + j)] * qj
            d1 += f[_u(oMD1 + n + j)] * qj
            d2 += f[_u(oMD1 + 2 * n + j)] * qj
            j00 += f[_u(oJ1 + j)] * qj
            j01 += f[_u(oJ1 + n + j)] * qj
            j02 += f[_u(oJ1 + 2 * n + j)] * qj
            j10 += f[_u(oJ1 + 3 * n + j)] * qj
            j11 += f[_u(oJ1 + 4 * n + j)] * qj
            j12 += f[_u(oJ1 + 5 * n + j)] * qj
            j20 += f[_u(oJ1 + 6 * n + j)] * qj
            j21 += f[_u(oJ1 + 7 * n + j)] * qj
            j22 += f[_u(oJ1 + 8 * n + j)] * qj
        md0 = f[oMD0] + d0
        md1 = f[oMD0 + 1] + d1
        md2 = f[oMD0 + 2] + d2
        j00 = f[oJ0] + j00
        j01 = f[oJ0 + 1] + j01
        j02 = f[oJ0 + 2] + j02
        j10 = f[oJ0 + 3] + j10
        j11 = f[oJ0 + 4] + j11
        j12 = f[oJ0 + 5] + j12
        j20 = f[oJ0 + 6] + j20
        j21 = f[oJ0 + 7] + j21
        j22 = f[oJ0 + 8] + j22
        if n and bint[k, HAS_J2]:
            # J2 : q q = sum_i q_i (J2[a, b, i, :] q), the nine (a, b) at once
            nn = n * n
            s00 = 0.0
            s01 = 0.0
            s02 = 0.0
            s10 = 0.0
            s11 = 0.0
            s12 = 0.0
            s20 = 0.0
            s21 = 0.0
            s22 = 0.0
            for i in range(n):
                o = boff[k, _J2] + i * n
                t00 = 0.0
                t01 = 0.0
                t02 = 0.0
                t10 = 0.0
                t11 = 0.0
                t12 = 0.0
                t20 = 0.0
                t21 = 0.0
                t22 = 0.0
                for j in range(n):
                    qj = x[_u(q0 + j)]
                    t00 += f[_u(o + j)] * qj
                    t01 += f[_u(o + nn + j)] * qj
                    t02 += f[_u(o + 2 * nn + j)] * qj
                    t10 += f[_u(o + 3 * nn + j)] * qj
                    t11 += f[_u(o + 4 * nn + j)] * qj
                    t12 += f[_u(o + 5 * nn + j)] * qj
                    t20 += f[_u(o + 6 * nn + j)] * qj
                    t21 += f[_u(o + 7 * nn + j)] * qj
                    t22 += f[_u(o + 8 * nn + j)] * qj
                qi = x[q0 + i]
                s00 += t00 * qi
                s01 += t01 * qi
                s02 += t02 * qi
                s10 += t10 * qi
                s11 += t11 * qi
                s12 += t12 * qi
                s20 += t20 * qi
                s21 += t21 * qi
                s22 += t22 * qi
            j00 += s00
            j01 += s01
            j02 += s02
            j10 += s10
            j11 += s11
            j12 += s12
            j20 += s20
            j21 += s21
            j22 += s22
        # rigid-body blocks: m I, -(R mdCM)~ R and its transpose, J
        M[iv0, iv0] = m
        M[iv0 + 1, iv0 + 1] = m
        M[iv0 + 2, iv0 + 2] = m
        rm0 = r00 * md0 + r01 * md1 + r02 * md2
        rm1 = r10 * md0 + r11 * md1 + r12 * md2
        rm2 = r20 * md0 + r21 * md1 + r22 * md2
        for b in range(3):
            rb0, rb1, rb2 = R[k, 0, b], R[k, 1, b], R[k, 2, b]
            c0 = -(-rm2 * rb1 + rm1 * rb2)
            c1 = -(rm2 * rb0 - rm0 * rb2)
            c2 = -(-rm1 * rb0 + rm0 * rb1)
            M[iv0, iv0 + 3 + b] = c0
            M[iv0 + 1, iv0 + 3 + b] = c1
            M[iv0 + 2, iv0 + 3 + b] = c2
            M[iv0 + 3 + b, iv0] = c0
            M[iv0 + 3 + b, iv0 + 1] = c1
            M[iv0 + 3 + b, iv0 + 2] = c2
        M[iv0 + 3, iv0 + 3] = j00
        M[iv0 + 3, iv0 + 4] = j01
        M[iv0 + 3, iv0 + 5] = j02
        M[iv0 + 4, iv0 + 3] = j10
        M[iv0 + 4, iv0 + 4] = j11
        M[iv0 + 4, iv0 + 5] = j12
        M[iv0 + 5, iv0 + 3] = j20
        M[iv0 + 5, iv0 + 4] = j21
        M[iv0 + 5, iv0 + 5] = j22
        gb0 = g0 * r00 + g1 * r10 + g2 * r20  # R^T g
        gb1 = g0 * r01 + g1 * r11 + g2 * r21
        gb2 = g0 * r02 + g1 * r12 + g2 * r22
        jw0 = j00 * w0 + j01 * w1 + j02 * w2
        jw1 = j10 * w0 + j11 * w1 + j12 * w2
        jw2 = j20 * w0 + j21 * w1 + j22 * w2
        # ht_b = w x (w x mdCM) (+ 2 w x Ct^T q_dot below)
        c0 = w1 * md2 - w2 * md1
        c1 = w2 * md0 - w0 * md2
        c2 = w0 * md1 - w1 * md0
        ht0 = w1 * c2 - w2 * c1
        ht1 = w2 * c0 - w0 * c2
        ht2 = w0 * c1 - w1 * c0
        Q[iv0] = m * g0
        Q[iv0 + 1] = m * g1
        Q[iv0 + 2] = m * g2
        qr0 = (md1 * gb2 - md2 * gb1) - (w1 * jw2 - w2 * jw1)
        qr1 = (md2 * gb0 - md0 * gb2) - (w2 * jw0 - w0 * jw2)
        qr2 = (md0 * gb1 - md1 * gb0) - (w0 * jw1 - w1 * jw0)
        if n:
            # Ct = Ct0 + Ct1 q (n, 3), Cr = Cr0 + Cr1 q into M with Me; Q_e starts as Ct gb; Gr0 : q_dot w
            hct = bint[k, HAS_CT1]
            oCT0 = boff[k, _CT0]
            oCT1 = boff[k, _CT1]
            oCR0 = boff[k, _CR0]
            oCR1 = boff[k, _CR1]
            oME = boff[k, _ME]
            oGR0 = boff[k, _GR0]
            n3 = 3 * n
            cq0 = 0.0
            cq1 = 0.0
            cq2 = 0.0
            gr0 = 0.0
            gr1 = 0.0
            gr2 = 0.0
            for j in range(n):
                oc = oCT1 + n3 * j
                orr = oCR1 + n3 * j
                a0 = 0.0
                a1 = 0.0
                a2 = 0.0
                b0 = 0.0
                b1 = 0.0
                b2 = 0.0
                if hct:
                    for i in range(n):
                        qi = x[_u(q0 + i)]
                        a0 += f[_u(oc + i)] * qi
                        a1 += f[_u(oc + n + i)] * qi
                        a2 += f[_u(oc + 2 * n + i)] * qi
                        b0 += f[_u(orr + i)] * qi
                        b1 += f[_u(orr + n + i)] * qi
                        b2 += f[_u(orr + 2 * n + i)] * qi
                else:
                    for i in range(n):
                        qi = x[_u(q0 + i)]
                        b0 += f[_u(orr + i)] * qi
                        b1 += f[_u(orr + n + i)] * qi
                        b2 += f[_u(orr + 2 * n + i)] * qi
                ct0 = f[oCT0 + 3 * j] + a0
                ct1 = f[oCT0 + 3 * j + 1] + a1
                ct2 = f[oCT0 + 3 * j + 2] + a2
                cr0 = f[oCR0 + 3 * j] + b0
                cr1 = f[oCR0 + 3 * j + 1] + b1
                cr2 = f[oCR0 + 3 * j + 2] + b2
                ej = e0 + j
                M[iv0 + 3, ej] = cr0
                M[iv0 + 4, ej] = cr1
                M[iv0 + 5, ej] = cr2
                M[ej, iv0 + 3] = cr0
                M[ej, iv0 + 4] = cr1
                M[ej, iv0 + 5] = cr2
                rc0 = r00 * ct0 + r01 * ct1 + r02 * ct2
                rc1 = r10 * ct0 + r11 * ct1 + r12 * ct2
                rc2 = r20 * ct0 + r21 * ct1 + r22 * ct2
                M[iv0, ej] = rc0
                M[iv0 + 1, ej] = rc1
                M[iv0 + 2, ej] = rc2
                M[ej, iv0] = rc0
                M[ej, iv0 + 1] = rc1
                M[ej, iv0 + 2] = rc2
                om = oME + j * n
                for i in range(n):
                    M[_u(ej), _u(e0 + i)] = f[_u(om + i)]
                Q[ej] = ct0 * gb0 + ct1 * gb1 + ct2 * gb2
                qdj = u[ej]
                cq0 += qdj * ct0
                cq1 += qdj * ct1
                cq2 += qdj * ct2
                qw0 = qdj * w0
                qw1 = qdj * w1
                qw2 = qdj * w2
                og = oGR0 + 3 * j
                gr0 += f[og] * qw0 + f[og + 1] * qw1 + f[og + 2] * qw2
                gr1 += f[og + n3] * qw0 + f[og + n3 + 1] * qw1 + f[og + n3 + 2] * qw2
                gr2 += f[og + 2 * n3] * qw0 + f[og + 2 * n3 + 1] * qw1 + f[og + 2 * n3 + 2] * qw2
            ht0 += 2.0 * (w1 * cq2 - w2 * cq1)
            ht1 += 2.0 * (w2 * cq0 - w0 * cq2)
            ht2 += 2.0 * (w0 * cq1 - w1 * cq0)
            if bint[k, HAS_GR1]:
                # (Gr1 q) : q_dot w, row by row: Gr1[a, j, c, :] q for the nine (a, c) at once
                nv3 = n3 * n
                for j in range(n):
                    oa = boff[k, _GR1] + n3 * j
                    ob = oa + nv3
                    oc = ob + nv3
                    s00 = 0.0
                    s01 = 0.0
                    s02 = 0.0
                    s10 = 0.0
                    s11 = 0.0
                    s12 = 0.0
                    s20 = 0.0
                    s21 = 0.0
                    s22 = 0.0
                    for i in range(n):
                        qi = x[_u(q0 + i)]
                        s00 += f[_u(oa + i)] * qi
                        s01 += f[_u(oa + n + i)] * qi
                        s02 += f[_u(oa + 2 * n + i)] * qi
                        s10 += f[_u(ob + i)] * qi
                        s11 += f[_u(ob + n + i)] * qi
                        s12 += f[_u(ob + 2 * n + i)] * qi
                        s20 += f[_u(oc + i)] * qi
                        s21 += f[_u(oc + n + i)] * qi
                        s22 += f[_u(oc + 2 * n + i)] * qi
                    qdj = u[e0 + j]
                    qw0 = qdj * w0
                    qw1 = qdj * w1
                    qw2 = qdj * w2
                    gr0 += s00 * qw0 + s01 * qw1 + s02 * qw2
                    gr1 += s10 * qw0 + s11 * qw1 + s12 * qw2
                    gr2 += s20 * qw0 + s21 * qw1 + s22 * qw2
            # Q_rot -= Gr(q) : q_dot w, Gr = Gr0 + Gr1 q (3, n, 3)
            qr0 -= gr0
            qr1 -= gr1
            qr2 -= gr2
            om0 = w0 * w0
            om1 = w1 * w1
            om2 = w2 * w2
            om3 = w0 * w1
            om4 = w1 * w2
            om5 = w0 * w2
            hge = bint[k, HAS_GE1]
            hoe = bint[k, HAS_OE1]
            oGE0 = boff[k, _GE0]
            oOE0 = boff[k, _OE0]
            oKS0 = boff[k, _KS0]
            # Q_e = Ct gb - Ge(q) : q_dot w - Oe(q) Om - ksigma(q) - Ke q - De q_dot
            for j in range(n):
                ok = boff[k, _KS1] + j * n
                oke = boff[k, _KE] + j * n
                od = boff[k, _DE] + j * n
                og = oGE0 + j * n3
                sk = 0.0
                sq = 0.0
                sd = 0.0
                h0 = 0.0
                h1 = 0.0
                h2 = 0.0
                t0 = 0.0
                t1 = 0.0
                t2 = 0.0
                t3 = 0.0
                t4 = 0.0
                t5 = 0.0
                if hoe:
                    oo = boff[k, _OE1] + 6 * n * j
                    for i in range(n):
                        qi = x[_u(q0 + i)]
                        qdi = u[_u(e0 + i)]
                        sk += f[_u(ok + i)] * qi
                        sq += f[_u(oke + i)] * qi
                        sd += f[_u(od + i)] * qdi
                        h0 += f[_u(og + 3 * i)] * (qdi * w0)
                        h1 += f[_u(og + 3 * i + 1)] * (qdi * w1)
                        h2 += f[_u(og + 3 * i + 2)] * (qdi * w2)
                        t0 += f[_u(oo + i)] * qi
                        t1 += f[_u(oo + n + i)] * qi
                        t2 += f[_u(oo + 2 * n + i)] * qi
                        t3 += f[_u(oo + 3 * n + i)] * qi
                        t4 += f[_u(oo + 4 * n + i)] * qi
                        t5 += f[_u(oo + 5 * n + i)] * qi
                else:
                    for i in range(n):
                        qi = x[_u(q0 + i)]
                        qdi = u[_u(e0 + i)]
                        sk += f[_u(ok + i)] * qi
                        sq += f[_u(oke + i)] * qi
                        sd += f[_u(od + i)] * qdi
                        h0 += f[_u(og + 3 * i)] * (qdi * w0)
                        h1 += f[_u(og + 3 * i + 1)] * (qdi * w1)
                        h2 += f[_u(og + 3 * i + 2)] * (qdi * w2)
                se = h0 + h1 + h2
                if hge:
                    # (Ge1 q) : q_dot w: Ge1[j, i, c, :] q for the three c at once
                    for i in range(n):
                        o1 = boff[k, _GE1] + (j * n + i) * n3
                        v0 = 0.0
                        v1 = 0.0
                        v2 = 0.0
                        for l in range(n):
                            ql = x[_u(q0 + l)]
                            v0 += f[_u(o1 + l)] * ql
                            v1 += f[_u(o1 + n + l)] * ql
                            v2 += f[_u(o1 + 2 * n + l)] * ql
                        qdi = u[e0 + i]
                        se += v0 * (qdi * w0) + v1 * (qdi * w1) + v2 * (qdi * w2)
                o6 = oOE0 + 6 * j
                so = ((f[o6] + t0) * om0 + (f[o6 + 1] + t1) * om1 + (f[o6 + 2] + t2) * om2
                      + (f[o6 + 3] + t3) * om3 + (f[o6 + 4] + t4) * om4 + (f[o6 + 5] + t5) * om5)
                Q[e0 + j] = Q[e0 + j] - se - so - (f[oKS0 + j] + sk) - sq - sd
        Q[iv0 + 3] = qr0
        Q[iv0 + 4] = qr1
        Q[iv0 + 5] = qr2
        Q[iv0] -= r00 * ht0 + r01 * ht1 + r02 * ht2
        Q[iv0 + 1] -= r10 * ht0 + r11 * ht1 + r12 * ht2
        Q[iv0 + 2] -= r20 * ht0 + r21 * ht1 + r22 * ht2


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
