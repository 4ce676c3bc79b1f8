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
@njit(cache=True)
def exp_coefficients(t):
    """sin t / t, (1 - cos t)/t^2, (t - sin t)/t^3, a'(t)/t, b'(t)/t with their series below t = 1e-3
    (as mbs.rotations._exp_coefficients)."""
    t2 = t * t
    if t < 1e-3:
        return (1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0, -1.0 / 12.0 + t2 / 180.0,
                -1.0 / 60.0 + t2 / 1260.0)
    s, c = np.sin(t), np.cos(t)
    return (s / t, (1.0 - c) / t**2, (t - s) / t**3, (t * s - 2.0 * (1.0 - c)) / t**4,
            (3.0 * s - 2.0 * t - t * c) / t**5)


@njit(cache=True)
def _skew(v, K):
    K[0, 0] = 0.0
    K[0, 1] = -v[2]
    K[0, 2] = v[1]
    K[1, 0] = v[2]
    K[1, 1] = 0.0
    K[1, 2] = -v[0]
    K[2, 0] = -v[1]
    K[2, 1] = v[0]
    K[2, 2] = 0.0


@njit(cache=True)
def _cross(a, b):
    """a x b of two (3,) arrays, a new (3,) array."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def _matmul(A, B, out):
    """out = A @ B for small matrices (loops; no BLAS call)."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True)
def exp_map(theta, E, Jl):
    """exp(theta~) into E (3, 3) and the left Jacobian J(theta) into Jl (3, 3) (mbs.rotations.exp_map)."""
    t = np.sqrt(theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2])
    f0, a, b, _, _ = exp_coefficients(t)
    K = np.empty((3, 3))
    _skew(theta, K)
    K2 = np.empty((3, 3))
    _matmul(K, K, K2)
    for i in range(3):
        for j in range(3):
            e = 1.0 if i == j else 0.0
            E[i, j] = e + f0 * K[i, j] + a * K2[i, j]
            Jl[i, j] = e + a * K[i, j] + b * K2[i, j]


@njit(cache=True)
def left_jacobian_rate(theta, v, out):
    """(dJ(theta)[v]) v into out (3,) (mbs.rotations.left_jacobian_rate)."""
    t = np.sqrt(theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2])
    _, a, b, da, db = exp_coefficients(t)
    tv = theta[0] * v[0] + theta[1] * v[1] + theta[2] * v[2]
    Kv = _cross(theta, v)
    KKv = _cross(theta, Kv)
    vKv = _cross(v, Kv)
    for i in range(3):
        out[i] = (da * tv) * Kv[i] + (db * tv) * KKv[i] + b * vKv[i]


@njit(cache=True)
def _node_frame(f, off, n, br, x, q0, u, e0, o, oq, Ab, aq, bdd, Om, rot):
    """The node of one marker in body coordinates at q = x[q0:q0 + n], q_dot = u[e0:e0 + n]:
    origin o, its rate oq, the marker axes Ab (columns), their elastic rate aq, the velocity part
    bdd of their second rate (exponential branches), the node's angular velocity Om relative to the
    body and rot (3, n) = d(node rotation)/dq (exponential branches; psi.M0 otherwise)."""
    for a in range(3):
        s = 0.0
        sd = 0.0
        for k in range(n):
            s += f[off[_O1] + a * n + k] * x[q0 + k]
            sd += f[off[_O1] + a * n + k] * u[e0 + k]
        o[a] = f[off[_O0] + a] + s
        oq[a] = sd
        for k in range(n):
            rot[a, k] = f[off[_PSI0] + a * n + k]
    AP0 = np.empty((3, 3))
    for a in range(3):
        for c in range(3):
            AP0[a, c] = f[off[_AP0] + a * 3 + c]
    for a in range(3):
        oq[a] = 0.0 if n == 0 else oq[a]
        Om[a] = 0.0
        for c in range(3):
            Ab[a, c] = AP0[a, c]
            aq[a, c] = 0.0
            bdd[a, c] = 0.0
    if n == 0:
        return
    E = np.zeros((3, 3))
    Omt = np.empty((3, 3))
    if br == EXP_PLANAR:
        # rotations about z: exp is the plane rotation, J = I, the rate term vanishes
        thz = 0.0
        thdz = 0.0
        for k in range(n):
            thz += rot[2, k] * x[q0 + k]
            thdz += rot[2, k] * u[e0 + k]
        cz, sz = np.cos(thz), np.sin(thz)
        E[0, 0] = cz
        E[1, 1] = cz
        E[0, 1] = -sz
        E[1, 0] = sz
        E[2, 2] = 1.0
        _matmul(E, AP0, Ab)
        Om[0] = 0.0
        Om[1] = 0.0
        Om[2] = thdz
        _skew(Om, Omt)
        _matmul(Omt, Ab, aq)
        _matmul(Omt, aq, bdd)
    elif br == EXP_GENERAL:
        th = np.zeros(3)
        thd = np.zeros(3)
        for a in range(3):
            for k in range(n):
                th[a] += rot[a, k] * x[q0 + k]
                thd[a] += rot[a, k] * u[e0 + k]
        Jl = np.empty((3, 3))
        exp_map(th, E, Jl)
        _matmul(E, AP0, Ab)
        for a in range(3):
            Om[a] = Jl[a, 0] * thd[0] + Jl[a, 1] * thd[1] + Jl[a, 2] * thd[2]
        _skew(Om, Omt)
        _matmul(Omt, Ab, aq)
        # velocity part of A_b_ddot: (Om_dot_v x) A_b + Om x (Om x A_b)
        Omd = np.empty(3)
        left_jacobian_rate(th, thd, Omd)
        S = np.empty((3, 3))
        S2 = np.empty((3, 3))
        _skew(Omd, S)
        _matmul(Omt, Omt, S2)
        for a in range(3):
            for c in range(3):
                S[a, c] += S2[a, c]
        _matmul(S, Ab, bdd)
        psi0 = rot.copy()
        _matmul(Jl, psi0, rot)
    else:
        # the Taylor frame AP0 + AP1 q
        for a in range(3):
            for c in range(3):
                s = 0.0
                sd = 0.0
                for k in range(n):
                    s += f[off[_AP1] + (a * 3 + c) * n + k] * x[q0 + k]
                    sd += f[off[_AP1] + (a * 3 + c) * n + k] * u[e0 + k]
                Ab[a, c] = AP0[a, c] + s
                aq[a, c] = sd
            s = 0.0
            for k in range(n):
                s += rot[a, k] * u[e0 + k]
            Om[a] = s


@njit(cache=True)
def _rot_columns(Ai, V, out, r0, sign):
    """out[3 + 3 c + a, r0 + k] += sign (a_c x V[:, k])[a]: the axes' rows of a Jacobian."""
    for k in range(V.shape[1]):
        for c in range(3):
            out[3 + 3 * c, r0 + k] += sign * (Ai[1, c] * V[2, k] - Ai[2, c] * V[1, k])
            out[4 + 3 * c, r0 + k] += sign * (Ai[2, c] * V[0, k] - Ai[0, c] * V[2, k])
            out[5 + 3 * c, r0 + k] += sign * (Ai[0, c] * V[1, k] - Ai[1, c] * V[0, k])


@njit(cache=True)
def _jacobians(f, off, n, br, has_phi1, has_psi1, x, q0, Rk, Ro, Ai, rot, J, Jf, Wm):
    """MJ, MJf and W of one marker (local columns) into the zeroed J, Jf (12, nvmax), Wm (6, nvmax)."""
    # rigid columns: the identity and -(v_r x R[:, b]) with v_0 = R o, v_c+1 = a_c
    for a in range(3):
        J[a, a] = 1.0
        Jf[a, a] = 1.0
        Wm[a, a] = 1.0
    for bb in range(3):
        J[0, 3 + bb] = -(Ro[1] * Rk[2, bb] - Ro[2] * Rk[1, bb])
        J[1, 3 + bb] = -(Ro[2] * Rk[0, bb] - Ro[0] * Rk[2, bb])
        J[2, 3 + bb] = -(Ro[0] * Rk[1, bb] - Ro[1] * Rk[0, bb])
    _rot_columns(Ai, Rk, J, 3, -1.0)
    for r in range(12):
        for bb in range(3):
            Jf[r, 3 + bb] = J[r, 3 + bb]
    for a in range(3):
        for bb in range(3):
            Wm[a, 3 + bb] = J[a, 3 + bb]
            Wm[3 + a, 3 + bb] = Rk[a, bb]
    if n == 0:
        return
    for a in range(3):
        for k in range(n):
            J[a, 6 + k] = (Rk[a, 0] * f[off[_O1] + k] + Rk[a, 1] * f[off[_O1] + n + k]
                           + Rk[a, 2] * f[off[_O1] + 2 * n + k])
    expo = br == EXP_PLANAR or br == EXP_GENERAL
    if expo:
        Rrot = np.empty((3, n))
        _matmul(Rk, rot, Rrot)
        _rot_columns(Ai, Rrot, J, 6, -1.0)
    else:
        for c in range(3):
            for a in range(3):
                for k in range(n):
                    J[3 + 3 * c + a, 6 + k] = (Rk[a, 0] * f[off[_AP1] + c * n + k]
                                               + Rk[a, 1] * f[off[_AP1] + (3 + c) * n + k]
                                               + Rk[a, 2] * f[off[_AP1] + (6 + c) * n + k])
    for r in range(3, 12):
        for k in range(n):
            Jf[r, 6 + k] = J[r, 6 + k]
    phi = np.empty((3, n))
    for a in range(3):
        for k in range(n):
            s = 0.0
            if has_phi1:
                for l in range(n):
                    s += f[off[_PHI1] + (a * n + k) * n + l] * x[q0 + l]
            phi[a, k] = f[off[_PHI0] + a * n + k] + s
    Rphi = np.empty((3, n))
    _matmul(Rk, phi, Rphi)
    psi = rot.copy()  # d(node rotation)/dq: J psi.M0 (exponential) or psi.M0 (linear)
    if has_psi1:
        dpsi = np.zeros((3, n))
        for a in range(3):
            for k in range(n):
                for l in range(n):
                    dpsi[a, k] += f[off[_PSI1] + (a * n + k) * n + l] * x[q0 + l]
        Rdpsi = np.empty((3, n))
        _matmul(Rk, dpsi, Rdpsi)
        _rot_columns(Ai, Rdpsi, Jf, 6, -1.0)
        for a in range(3):
            for k in range(n):
                psi[a, k] += dpsi[a, k]
    Rpsi = np.empty((3, n))
    _matmul(Rk, psi, Rpsi)
    for a in range(3):
        for k in range(n):
            Jf[a, 6 + k] = Rphi[a, k]
            Wm[a, 6 + k] = Rphi[a, k]
            Wm[3 + a, 6 + k] = Rpsi[a, k]


@njit(cache=True)
def markers_eval(mp, x, u, R, jacobians, p, A, pd, Ad, pdd, Add, om, Rbody, MJ, MJf, W):
    """The MarkerState arrays at the state x (nx,), u (nv,) with the body rotations R (nbodies, 3, 3)
    of :func:`mbs.kernel_bodies.bodies_eval`, written into the zeroed arrays p (nM, 3), A (nM, 3, 3)
    (columns = axes), pd, Ad, pdd, Add (velocity-dependent parts), om (nM, 3) inertial angular
    velocity, Rbody (nM, 3, 3) and, with ``jacobians``, MJ, MJf (nM, 12, nvmax), W (nM, 6, nvmax)
    (local columns; ``cols`` of the pack maps them to global ones), as MarkerSet.evaluate.
    """
    mint, moff, f, cols = mp
    o = np.empty(3)
    oq = np.empty(3)
    Ab = np.empty((3, 3))
    aq = np.empty((3, 3))
    bdd = np.empty((3, 3))
    Om = np.empty(3)
    w = np.empty(3)
    Ro = np.empty(3)
    t1 = np.empty(3)
    t2 = np.empty(3)
    for i in range(mint.shape[0]):
        br = mint[i, BRANCH]
        off = moff[i]
        if br == GROUND:
            for a in range(3):
                p[i, a] = f[off[_O0] + a]
                Rbody[i, a, a] = 1.0
                for c in range(3):
                    A[i, a, c] = f[off[_AP0] + 3 * a + c]
            continue
        n = mint[i, NQ]
        ix0 = mint[i, IX0]
        iv0 = mint[i, IV0]
        Rk = R[mint[i, BODY]]
        for a in range(3):
            w[a] = u[iv0 + 3 + a]
        rot = np.empty((3, n))
        _node_frame(f, off, n, br, x, ix0 + 7, u, iv0 + 6, o, oq, Ab, aq, bdd, Om, rot)
        # position, axes: p = r + R o, A = R A_b
        for a in range(3):
            Ro[a] = Rk[a, 0] * o[0] + Rk[a, 1] * o[1] + Rk[a, 2] * o[2]
            p[i, a] = x[ix0 + a] + Ro[a]
            for c in range(3):
                Rbody[i, a, c] = Rk[a, c]
                A[i, a, c] = Rk[a, 0] * Ab[0, c] + Rk[a, 1] * Ab[1, c] + Rk[a, 2] * Ab[2, c]
        # pd = v + R (w x o + o_dot), pdd = R (w x (w x o) + 2 w x o_dot)
        wo = _cross(w, o)
        wwo = _cross(w, wo)
        woq = _cross(w, oq)
        for a in range(3):
            t1[a] = wo[a] + oq[a] if n else wo[a]
            t2[a] = wwo[a] + 2.0 * woq[a] if n else wwo[a]
        for a in range(3):
            pd[i, a] = u[iv0 + a] + (Rk[a, 0] * t1[0] + Rk[a, 1] * t1[1] + Rk[a, 2] * t1[2])
            pdd[i, a] = Rk[a, 0] * t2[0] + Rk[a, 1] * t2[1] + Rk[a, 2] * t2[2]
        # Ad[:, c] = R (w x a_c + a_c_dot), Add[:, c] = R (w x (w x a_c) + 2 w x a_c_dot) (+ R bdd)
        expo = n and (br == EXP_PLANAR or br == EXP_GENERAL)
        for c in range(3):
            for a in range(3):
                t1[a] = Ab[a, c]
                t2[a] = aq[a, c]
            wa = _cross(w, t1)
            wwa = _cross(w, wa)
            waq = _cross(w, t2)
            for a in range(3):
                t1[a] = wa[a] + aq[a, c] if n else wa[a]
                t2[a] = wwa[a] + 2.0 * waq[a] if n else wwa[a]
            for a in range(3):
                Ad[i, a, c] = Rk[a, 0] * t1[0] + Rk[a, 1] * t1[1] + Rk[a, 2] * t1[2]
                Add[i, a, c] = Rk[a, 0] * t2[0] + Rk[a, 1] * t2[1] + Rk[a, 2] * t2[2]
                if expo:
                    Add[i, a, c] += Rk[a, 0] * bdd[0, c] + Rk[a, 1] * bdd[1, c] + Rk[a, 2] * bdd[2, c]
        for a in range(3):
            t1[a] = w[a] + Om[a] if n else w[a]
        for a in range(3):
            om[i, a] = Rk[a, 0] * t1[0] + Rk[a, 1] * t1[1] + Rk[a, 2] * t1[2]
        if jacobians:
            _jacobians(f, off, n, br, mint[i, HAS_PHI1], mint[i, HAS_PSI1], x, ix0 + 7, Rk, Ro, A[i], rot,
                       MJ[i], MJf[i], W[i])
