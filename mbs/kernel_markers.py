"""Compiled (numba) marker kinematics: the arrays of :class:`mbs.markers.MarkerState` marker by marker,
the same mathematics as :meth:`mbs.markers.MarkerSet.evaluate` (docs/mbs.md, "Marker kinematics").

The pack (:func:`pack_markers`) is a tuple of four arrays of one numba type for every system:

- ``mint`` (nM, NMINT) int64, one row per marker in ``system.markers`` order: the body (-1 for the
  ground), its nq, the branch (``GROUND``, ``RIGID`` (nq = 0 or a rigid body), ``EXP_PLANAR``,
  ``EXP_GENERAL``, ``LINEAR``: the node-rotation branch MarkerSet takes for the marker's body
  group), has_phi1, has_psi1 (the group's flags), the body's first global position index ix0, first
  velocity index iv0 and its nv;
- ``moff`` (nM, NMOBJ) int64: per marker, the offset of each node object (``OBJECTS``) in ``mflt``;
- ``mflt`` (N,) float64: the objects, C order. AP0 and AP1 are already turned into the marker axes
  (AP R_m) as in MarkerSet; a ground marker has origin0 = its position and AP0 = its axes;
- ``cols`` (nM, nvmax) int64: MarkerSet.cols, the global velocity column of each Jacobian column
  (padding and ground markers: the dummy column nv).
"""

from __future__ import annotations

import numpy as np
from numba import njit

OBJECTS = (
    ("origin0", lambda n: (3,)),
    ("origin1", lambda n: (3, n)),
    ("phi0", lambda n: (3, n)),
    ("phi1", lambda n: (3, n, n)),
    ("psi0", lambda n: (3, n)),
    ("psi1", lambda n: (3, n, n)),
    ("AP0", lambda n: (3, 3)),
    ("AP1", lambda n: (3, 3, n)),
)
NMOBJ = len(OBJECTS)
_O0, _O1, _PHI0, _PHI1, _PSI0, _PSI1, _AP0, _AP1 = range(NMOBJ)
# columns of mint
BODY, NQ, BRANCH, HAS_PHI1, HAS_PSI1, IX0, IV0, NV = range(8)
NMINT = 8
GROUND, RIGID, EXP_PLANAR, EXP_GENERAL, LINEAR = range(5)
# inner-loop indices cast to unsigned: numba then compiles no negative-index wraparound into them
_u = np.uint64


def pack_markers(system) -> tuple:
    """(mint, moff, mflt, cols) of every marker of ``system`` (module docstring), from its MarkerSet."""
    ms = system.markers
    nM = ms.nM
    mint = np.zeros((nM, NMINT), dtype=np.int64)
    moff = np.zeros((nM, NMOBJ), dtype=np.int64)
    objs: list[dict | None] = [None] * nM
    for j, i in enumerate(ms.ground):
        mint[i, BODY] = -1
        mint[i, BRANCH] = GROUND
        objs[i] = {"origin0": ms.ground_p[j], "AP0": ms.ground_A[j]}
    for gi, (grp, d) in enumerate(zip(system.groups, ms.per_group)):
        if d is None:
            continue
        n = grp.nq
        if n == 0:
            branch = RIGID
        elif ms.node_rotation == "exponential":
            branch = EXP_PLANAR if d["planar"] else EXP_GENERAL
        else:
            branch = LINEAR
        for loc, i in enumerate(d["ids"]):
            b = int(system.g_bodies[gi][d["slot"][loc]])
            mint[i] = (b, n, branch, int(d["has_phi1"]), int(d["has_psi1"]), int(system.ix[b][0]),
                       int(system.iv[b][0]), grp.nv)
            objs[i] = {name: d[name][loc] for name, _ in OBJECTS}
    chunks = []
    pos = 0
    for i in range(nM):
        n = int(mint[i, NQ])
        for k, (name, shape) in enumerate(OBJECTS):
            a = objs[i].get(name)
            a = np.zeros(shape(n)) if a is None else np.ascontiguousarray(a, dtype=np.float64).reshape(shape(n))
            moff[i, k] = pos
            chunks.append(a.ravel())
            pos += a.size
    mflt = np.ascontiguousarray(np.concatenate(chunks) if chunks else np.zeros(0), dtype=np.float64)
    cols = np.ascontiguousarray(ms.cols, dtype=np.int64).reshape(nM, ms.nvmax)
    return mint, moff, mflt, cols


# ------------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def exp_coefficients(t):
    """sin t / t, (1 - cos t)/t^2, (t - sin t)/t^3, a'(t)/t, b'(t)/t with their series below t = 1e-3
    (as mbs.rotations._exp_coefficients).

    error_model="numpy": the divisions (by t >= 1e-3 only) get no ZeroDivisionError branch. A raise
    path in a compiled function, inlined into markers_eval, stops numba's reference-count pruning
    there: every array argument then costs an atomic incref and decref per call (about 0.4 us)."""
    t2 = t * t
    if t < 1e-3:
        return (1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0, -1.0 / 12.0 + t2 / 180.0,
                -1.0 / 60.0 + t2 / 1260.0)
    s, c = np.sin(t), np.cos(t)
    return (s / t, (1.0 - c) / t**2, (t - s) / t**3, (t * s - 2.0 * (1.0 - c)) / t**4,
            (3.0 * s - 2.0 * t - t * c) / t**5)


@njit(cache=True)
def markers_eval(mp, x, u, R, jacobians, p, A, pd, Ad, pdd, Add, om, Rbody, MJ, MJf, W):
    """The MarkerState arrays at the state x (nx,), u (nv,) with the body rotations R (nbodies, 3, 3)
    of :func:`mbs.kernel_bodies.bodies_eval`, written into the zeroed arrays p (nM, 3), A (nM, 3, 3)
    (columns = axes), pd, Ad, pdd, Add (velocity-dependent parts), om (nM, 3) inertial angular
    velocity, Rbody (nM, 3, 3) and, with ``jacobians``, MJ, MJf (nM, 12, nvmax), W (nM, 6, nvmax)
    (local columns; ``cols`` of the pack maps them to global ones), as MarkerSet.evaluate.

    Straight-line scalar code without allocation: the node frame in body coordinates (origin o, its
    rate oq, axes A_b, their elastic rate aq, the velocity part bdd of their second rate, the node's
    angular velocity Om relative to the body; exponential branches: exp(theta~) and its left
    Jacobian Jl) is held in scalars, A_b, aq and bdd pass through A, Ad and Add column by column,
    the elastic Jacobian columns are formed one column at a time. Inner-loop indices unsigned (``_u``).
    """
    mint, moff, f, cols = mp
    for i in range(mint.shape[0]):
        br = mint[i, BRANCH]
        if br == GROUND:
            oo = moff[i, _O0]
            oa = moff[i, _AP0]
            for a in range(3):
                p[i, a] = f[oo + a]
                Rbody[i, a, a] = 1.0
                for c in range(3):
                    A[i, a, c] = f[oa + 3 * a + c]
            continue
        n = mint[i, NQ]
        ix0 = mint[i, IX0]
        iv0 = mint[i, IV0]
        bk = mint[i, BODY]
        q0 = ix0 + 7
        e0 = iv0 + 6
        r00, r01, r02 = R[bk, 0, 0], R[bk, 0, 1], R[bk, 0, 2]
        r10, r11, r12 = R[bk, 1, 0], R[bk, 1, 1], R[bk, 1, 2]
        r20, r21, r22 = R[bk, 2, 0], R[bk, 2, 1], R[bk, 2, 2]
        w0, w1, w2 = u[iv0 + 3], u[iv0 + 4], u[iv0 + 5]
        oO0 = moff[i, _O0]
        oO1 = moff[i, _O1]
        oPS0 = moff[i, _PSI0]
        oAP0 = moff[i, _AP0]
        # node origin o = origin0 + origin1 q and its rate oq = origin1 q_dot
        so0 = 0.0
        so1 = 0.0
        so2 = 0.0
        oq0 = 0.0
        oq1 = 0.0
        oq2 = 0.0
        for k in range(n):
            qk = x[_u(q0 + k)]
            qdk = u[_u(e0 + k)]
            f0, f1, f2 = f[_u(oO1 + k)], f[_u(oO1 + n + k)], f[_u(oO1 + 2 * n + k)]
            so0 += f0 * qk
            so1 += f1 * qk
            so2 += f2 * qk
            oq0 += f0 * qdk
            oq1 += f1 * qdk
            oq2 += f2 * qdk
        o0 = f[oO0] + so0
        o1 = f[oO0 + 1] + so1
        o2 = f[oO0 + 2] + so2
        # node rotation: Ab (stored in A[i]), aq (in Ad[i]), bdd (in Add[i]), Om; Jl (identity unless
        # exponential general) maps psi.M0 to d(node rotation)/dq
        Om0 = 0.0
        Om1 = 0.0
        Om2 = 0.0
        jl00, jl01, jl02 = 1.0, 0.0, 0.0
        jl10, jl11, jl12 = 0.0, 1.0, 0.0
        jl20, jl21, jl22 = 0.0, 0.0, 1.0
        expo = n > 0 and (br == EXP_PLANAR or br == EXP_GENERAL)
        if n == 0:
            for a in range(3):
                for c in range(3):
                    A[i, a, c] = f[oAP0 + 3 * a + c]
                    Ad[i, a, c] = 0.0
                    Add[i, a, c] = 0.0
        elif br == EXP_PLANAR:
            # rotations about z: exp is the plane rotation, J = I, the rate term vanishes
            thz = 0.0
            thdz = 0.0
            for k in range(n):
                ps = f[_u(oPS0 + 2 * n + k)]
                thz += ps * x[_u(q0 + k)]
                thdz += ps * u[_u(e0 + k)]
            cz, sz = np.cos(thz), np.sin(thz)
            Om2 = thdz
            for c in range(3):
                a0c, a1c, a2c = f[oAP0 + c], f[oAP0 + 3 + c], f[oAP0 + 6 + c]
                b0 = cz * a0c - sz * a1c
                b1 = sz * a0c + cz * a1c
                A[i, 0, c] = b0
                A[i, 1, c] = b1
                A[i, 2, c] = a2c
                aq0 = -thdz * b1
                aq1 = thdz * b0
                Ad[i, 0, c] = aq0
                Ad[i, 1, c] = aq1
                Ad[i, 2, c] = 0.0
                Add[i, 0, c] = -thdz * aq1
                Add[i, 1, c] = thdz * aq0
                Add[i, 2, c] = 0.0
        elif br == EXP_GENERAL:
            th0 = 0.0
            th1 = 0.0
            th2 = 0.0
            v0 = 0.0
            v1 = 0.0
            v2 = 0.0
            for k in range(n):
                qk = x[_u(q0 + k)]
                qdk = u[_u(e0 + k)]
                f0, f1, f2 = f[_u(oPS0 + k)], f[_u(oPS0 + n + k)], f[_u(oPS0 + 2 * n + k)]
                th0 += f0 * qk
                th1 += f1 * qk
                th2 += f2 * qk
                v0 += f0 * qdk
                v1 += f1 * qdk
                v2 += f2 * qdk
            t = np.sqrt(th0 * th0 + th1 * th1 + th2 * th2)
            cf, ca, cb, da, db = exp_coefficients(t)
            # K = theta~, K2 = K K; E = I + cf K + ca K2, Jl = I + ca K + cb K2
            k00 = -th2 * th2 - th1 * th1
            k11 = -th2 * th2 - th0 * th0
            k22 = -th1 * th1 - th0 * th0
            k01 = th1 * th0
            k02 = th2 * th0
            k12 = th2 * th1
            e00 = 1.0 + ca * k00
            e01 = -cf * th2 + ca * k01
            e02 = cf * th1 + ca * k02
            e10 = cf * th2 + ca * k01
            e11 = 1.0 + ca * k11
            e12 = -cf * th0 + ca * k12
            e20 = -cf * th1 + ca * k02
            e21 = cf * th0 + ca * k12
            e22 = 1.0 + ca * k22
            jl00 = 1.0 + cb * k00
            jl01 = -ca * th2 + cb * k01
            jl02 = ca * th1 + cb * k02
            jl10 = ca * th2 + cb * k01
            jl11 = 1.0 + cb * k11
            jl12 = -ca * th0 + cb * k12
            jl20 = -ca * th1 + cb * k02
            jl21 = ca * th0 + cb * k12
            jl22 = 1.0 + cb * k22
            Om0 = jl00 * v0 + jl01 * v1 + jl02 * v2
            Om1 = jl10 * v0 + jl11 * v1 + jl12 * v2
            Om2 = jl20 * v0 + jl21 * v1 + jl22 * v2
            # (dJ[thd]) thd (mbs.rotations.left_jacobian_rate): the rate part of the node's angular acceleration
            tv = th0 * v0 + th1 * v1 + th2 * v2
            kv0 = th1 * v2 - th2 * v1
            kv1 = th2 * v0 - th0 * v2
            kv2 = th0 * v1 - th1 * v0
            kk0 = th1 * kv2 - th2 * kv1
            kk1 = th2 * kv0 - th0 * kv2
            kk2 = th0 * kv1 - th1 * kv0
            vk0 = v1 * kv2 - v2 * kv1
            vk1 = v2 * kv0 - v0 * kv2
            vk2 = v0 * kv1 - v1 * kv0
            dat = da * tv
            dbt = db * tv
            od0 = dat * kv0 + dbt * kk0 + cb * vk0
            od1 = dat * kv1 + dbt * kk1 + cb * vk1
            od2 = dat * kv2 + dbt * kk2 + cb * vk2
            # S = Om_dot~ + Om~ Om~ (bdd = S A_b)
            s00 = -Om2 * Om2 - Om1 * Om1
            s11 = -Om2 * Om2 - Om0 * Om0
            s22 = -Om1 * Om1 - Om0 * Om0
            s01 = -od2 + Om1 * Om0
            s10 = od2 + Om0 * Om1
            s02 = od1 + Om2 * Om0
            s20 = -od1 + Om0 * Om2
            s12 = -od0 + Om2 * Om1
            s21 = od0 + Om1 * Om2
            for c in range(3):
                a0c, a1c, a2c = f[oAP0 + c], f[oAP0 + 3 + c], f[oAP0 + 6 + c]
                b0 = e00 * a0c + e01 * a1c + e02 * a2c
                b1 = e10 * a0c + e11 * a1c + e12 * a2c
                b2 = e20 * a0c + e21 * a1c + e22 * a2c
                A[i, 0, c] = b0
                A[i, 1, c] = b1
                A[i, 2, c] = b2
                Ad[i, 0, c] = -Om2 * b1 + Om1 * b2
                Ad[i, 1, c] = Om2 * b0 - Om0 * b2
                Ad[i, 2, c] = -Om1 * b0 + Om0 * b1
                Add[i, 0, c] = s00 * b0 + s01 * b1 + s02 * b2
                Add[i, 1, c] = s10 * b0 + s11 * b1 + s12 * b2
                Add[i, 2, c] = s20 * b0 + s21 * b1 + s22 * b2
        else:
            # the Taylor frame AP0 + AP1 q, its rate AP1 q_dot; Om = psi.M0 q_dot
            oAP1 = moff[i, _AP1]
            for a in range(3):
                for c in range(3):
                    s = 0.0
                    sd = 0.0
                    o = oAP1 + (a * 3 + c) * n
                    for k in range(n):
                        fk = f[_u(o + k)]
                        s += fk * x[_u(q0 + k)]
                        sd += fk * u[_u(e0 + k)]
                    A[i, a, c] = f[oAP0 + 3 * a + c] + s
                    Ad[i, a, c] = sd
            for k in range(n):
                qdk = u[_u(e0 + k)]
                Om0 += f[_u(oPS0 + k)] * qdk
                Om1 += f[_u(oPS0 + n + k)] * qdk
                Om2 += f[_u(oPS0 + 2 * n + k)] * qdk
        # position p = r + R o; pd = v + R (w x o + o_dot), pdd = R (w x (w x o) + 2 w x o_dot)
        ro0 = r00 * o0 + r01 * o1 + r02 * o2
        ro1 = r10 * o0 + r11 * o1 + r12 * o2
        ro2 = r20 * o0 + r21 * o1 + r22 * o2
        p[i, 0] = x[ix0] + ro0
        p[i, 1] = x[ix0 + 1] + ro1
        p[i, 2] = x[ix0 + 2] + ro2
        wo0 = w1 * o2 - w2 * o1
        wo1 = w2 * o0 - w0 * o2
        wo2 = w0 * o1 - w1 * o0
        ww0 = w1 * wo2 - w2 * wo1
        ww1 = w2 * wo0 - w0 * wo2
        ww2 = w0 * wo1 - w1 * wo0
        wq0 = w1 * oq2 - w2 * oq1
        wq1 = w2 * oq0 - w0 * oq2
        wq2 = w0 * oq1 - w1 * oq0
        t0 = wo0 + oq0
        t1 = wo1 + oq1
        t2 = wo2 + oq2
        pd[i, 0] = u[iv0] + (r00 * t0 + r01 * t1 + r02 * t2)
        pd[i, 1] = u[iv0 + 1] + (r10 * t0 + r11 * t1 + r12 * t2)
        pd[i, 2] = u[iv0 + 2] + (r20 * t0 + r21 * t1 + r22 * t2)
        t0 = ww0 + 2.0 * wq0
        t1 = ww1 + 2.0 * wq1
        t2 = ww2 + 2.0 * wq2
        pdd[i, 0] = r00 * t0 + r01 * t1 + r02 * t2
        pdd[i, 1] = r10 * t0 + r11 * t1 + r12 * t2
        pdd[i, 2] = r20 * t0 + r21 * t1 + r22 * t2
        # axes A = R A_b; Ad[:, c] = R (w x a_c + a_c_dot), Add[:, c] = R (w x (w x a_c) + 2 w x a_c_dot) (+ R bdd)
        for c in range(3):
            b0, b1, b2 = A[i, 0, c], A[i, 1, c], A[i, 2, c]
            aq0, aq1, aq2 = Ad[i, 0, c], Ad[i, 1, c], Ad[i, 2, c]
            wa0 = w1 * b2 - w2 * b1
            wa1 = w2 * b0 - w0 * b2
            wa2 = w0 * b1 - w1 * b0
            ww0 = w1 * wa2 - w2 * wa1
            ww1 = w2 * wa0 - w0 * wa2
            ww2 = w0 * wa1 - w1 * wa0
            wq0 = w1 * aq2 - w2 * aq1
            wq1 = w2 * aq0 - w0 * aq2
            wq2 = w0 * aq1 - w1 * aq0
            A[i, 0, c] = r00 * b0 + r01 * b1 + r02 * b2
            A[i, 1, c] = r10 * b0 + r11 * b1 + r12 * b2
            A[i, 2, c] = r20 * b0 + r21 * b1 + r22 * b2
            t0 = wa0 + aq0
            t1 = wa1 + aq1
            t2 = wa2 + aq2
            Ad[i, 0, c] = r00 * t0 + r01 * t1 + r02 * t2
            Ad[i, 1, c] = r10 * t0 + r11 * t1 + r12 * t2
            Ad[i, 2, c] = r20 * t0 + r21 * t1 + r22 * t2
            t0 = ww0 + 2.0 * wq0
            t1 = ww1 + 2.0 * wq1
            t2 = ww2 + 2.0 * wq2
            h0 = r00 * t0 + r01 * t1 + r02 * t2
            h1 = r10 * t0 + r11 * t1 + r12 * t2
            h2 = r20 * t0 + r21 * t1 + r22 * t2
            if expo:
                bd0, bd1, bd2 = Add[i, 0, c], Add[i, 1, c], Add[i, 2, c]
                h0 += r00 * bd0 + r01 * bd1 + r02 * bd2
                h1 += r10 * bd0 + r11 * bd1 + r12 * bd2
                h2 += r20 * bd0 + r21 * bd1 + r22 * bd2
            Add[i, 0, c] = h0
            Add[i, 1, c] = h1
            Add[i, 2, c] = h2
        for a in range(3):
            for c in range(3):
                Rbody[i, a, c] = R[bk, a, c]
        t0 = w0 + Om0
        t1 = w1 + Om1
        t2 = w2 + Om2
        om[i, 0] = r00 * t0 + r01 * t1 + r02 * t2
        om[i, 1] = r10 * t0 + r11 * t1 + r12 * t2
        om[i, 2] = r20 * t0 + r21 * t1 + r22 * t2
        if not jacobians:
            continue
        # MJ, MJf, W (local columns): rigid columns, the identity and -(v_r x R[:, b]) with v_0 = R o,
        # v_c+1 = a_c
        for a in range(3):
            MJ[i, a, a] = 1.0
            MJf[i, a, a] = 1.0
            W[i, a, a] = 1.0
        for bb in range(3):
            rb0, rb1, rb2 = R[bk, 0, bb], R[bk, 1, bb], R[bk, 2, bb]
            c0 = -(ro1 * rb2 - ro2 * rb1)
            c1 = -(ro2 * rb0 - ro0 * rb2)
            c2 = -(ro0 * rb1 - ro1 * rb0)
            MJ[i, 0, 3 + bb] = c0
            MJ[i, 1, 3 + bb] = c1
            MJ[i, 2, 3 + bb] = c2
            MJf[i, 0, 3 + bb] = c0
            MJf[i, 1, 3 + bb] = c1
            MJf[i, 2, 3 + bb] = c2
            W[i, 0, 3 + bb] = c0
            W[i, 1, 3 + bb] = c1
            W[i, 2, 3 + bb] = c2
            W[i, 3, 3 + bb] = rb0
            W[i, 4, 3 + bb] = rb1
            W[i, 5, 3 + bb] = rb2
            for c in range(3):
                a0c, a1c, a2c = A[i, 0, c], A[i, 1, c], A[i, 2, c]
                v0 = -(a1c * rb2 - a2c * rb1)
                v1 = -(a2c * rb0 - a0c * rb2)
                v2 = -(a0c * rb1 - a1c * rb0)
                MJ[i, 3 + 3 * c, 3 + bb] = v0
                MJ[i, 4 + 3 * c, 3 + bb] = v1
                MJ[i, 5 + 3 * c, 3 + bb] = v2
                MJf[i, 3 + 3 * c, 3 + bb] = v0
                MJf[i, 4 + 3 * c, 3 + bb] = v1
                MJf[i, 5 + 3 * c, 3 + bb] = v2
        if n == 0:
            continue
        # elastic columns 6 + k: R origin1[:, k]; axes rows -(a_c x R Jl psi0[:, k]) (exponential) or
        # R AP1[:, c, k] (linear); MJf and W with phi = phi0 + phi1 q, psi = Jl psi0 (+ psi1 q)
        hphi = mint[i, HAS_PHI1]
        hpsi = mint[i, HAS_PSI1]
        oPH0 = moff[i, _PHI0]
        oPH1 = moff[i, _PHI1]
        oPS1 = moff[i, _PSI1]
        oAP1 = moff[i, _AP1]
        nn = n * n
        for k in range(n):
            ck = 6 + k
            f0, f1, f2 = f[oO1 + k], f[oO1 + n + k], f[oO1 + 2 * n + k]
            MJ[i, 0, ck] = r00 * f0 + r01 * f1 + r02 * f2
            MJ[i, 1, ck] = r10 * f0 + r11 * f1 + r12 * f2
            MJ[i, 2, ck] = r20 * f0 + r21 * f1 + r22 * f2
            f0, f1, f2 = f[oPS0 + k], f[oPS0 + n + k], f[oPS0 + 2 * n + k]
            ps0 = jl00 * f0 + jl01 * f1 + jl02 * f2
            ps1 = jl10 * f0 + jl11 * f1 + jl12 * f2
            ps2 = jl20 * f0 + jl21 * f1 + jl22 * f2
            # phi[:, k] = phi0[:, k] + phi1[:, k, :] q, dpsi = psi1[:, k, :] q
            h0 = 0.0
            h1 = 0.0
            h2 = 0.0
            d0 = 0.0
            d1 = 0.0
            d2 = 0.0
            o = oPH1 + k * n
            o2 = oPS1 + k * n
            if hphi and hpsi:
                for l in range(n):
                    ql = x[_u(q0 + l)]
                    h0 += f[_u(o + l)] * ql
                    h1 += f[_u(o + nn + l)] * ql
                    h2 += f[_u(o + 2 * nn + l)] * ql
                    d0 += f[_u(o2 + l)] * ql
                    d1 += f[_u(o2 + nn + l)] * ql
                    d2 += f[_u(o2 + 2 * nn + l)] * ql
            elif hphi:
                for l in range(n):
                    ql = x[_u(q0 + l)]
                    h0 += f[_u(o + l)] * ql
                    h1 += f[_u(o + nn + l)] * ql
                    h2 += f[_u(o + 2 * nn + l)] * ql
            elif hpsi:
                for l in range(n):
                    ql = x[_u(q0 + l)]
                    d0 += f[_u(o2 + l)] * ql
                    d1 += f[_u(o2 + nn + l)] * ql
                    d2 += f[_u(o2 + 2 * nn + l)] * ql
            h0 = f[oPH0 + k] + h0
            h1 = f[oPH0 + n + k] + h1
            h2 = f[oPH0 + 2 * n + k] + h2
            rp0 = r00 * h0 + r01 * h1 + r02 * h2
            rp1 = r10 * h0 + r11 * h1 + r12 * h2
            rp2 = r20 * h0 + r21 * h1 + r22 * h2
            v0 = r00 * ps0 + r01 * ps1 + r02 * ps2  # R Jl psi0[:, k]
            v1 = r10 * ps0 + r11 * ps1 + r12 * ps2
            v2 = r20 * ps0 + r21 * ps1 + r22 * ps2
            vd0 = r00 * d0 + r01 * d1 + r02 * d2  # R dpsi
            vd1 = r10 * d0 + r11 * d1 + r12 * d2
            vd2 = r20 * d0 + r21 * d1 + r22 * d2
            for c in range(3):
                a0c, a1c, a2c = A[i, 0, c], A[i, 1, c], A[i, 2, c]
                if expo:
                    m0 = -(a1c * v2 - a2c * v1)
                    m1 = -(a2c * v0 - a0c * v2)
                    m2 = -(a0c * v1 - a1c * v0)
                else:
                    l0, l1, l2 = f[oAP1 + c * n + k], f[oAP1 + (3 + c) * n + k], f[oAP1 + (6 + c) * n + k]
                    m0 = r00 * l0 + r01 * l1 + r02 * l2
                    m1 = r10 * l0 + r11 * l1 + r12 * l2
                    m2 = r20 * l0 + r21 * l1 + r22 * l2
                MJ[i, 3 + 3 * c, ck] = m0
                MJ[i, 4 + 3 * c, ck] = m1
                MJ[i, 5 + 3 * c, ck] = m2
                if hpsi:
                    m0 += -(a1c * vd2 - a2c * vd1)
                    m1 += -(a2c * vd0 - a0c * vd2)
                    m2 += -(a0c * vd1 - a1c * vd0)
                MJf[i, 3 + 3 * c, ck] = m0
                MJf[i, 4 + 3 * c, ck] = m1
                MJf[i, 5 + 3 * c, ck] = m2
            if hpsi:
                ps0 += d0
                ps1 += d1
                ps2 += d2
            MJf[i, 0, ck] = rp0
            MJf[i, 1, ck] = rp1
            MJf[i, 2, ck] = rp2
            W[i, 0, ck] = rp0
            W[i, 1, ck] = rp1
            W[i, 2, ck] = rp2
            W[i, 3, ck] = r00 * ps0 + r01 * ps1 + r02 * ps2
            W[i, 4, ck] = r10 * ps0 + r11 * ps1 + r12 * ps2
            W[i, 5, ck] = r20 * ps0 + r21 * ps1 + r22 * ps2
