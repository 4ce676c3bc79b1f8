"""Generalized-alpha steps compiled whole: the Newton loop, the iteration matrix and its LU, the
velocity projection and the step control of :class:`mbs.integrator_galpha.GeneralizedAlpha`, run in
numba over the compiled evaluation of ``mbs.kernel_system`` until an output time is passed.

The scheme is the one of ``mbs.integrator_galpha`` line for line (its docstrings have the rules);
what differs is the iteration matrix. Instead of coloured finite differences of the residual it is
assembled from what the evaluation already has (docs/mbs.md, "The compiled kernel"):

    [ M + kx (Ke + ksigma.M1) + kv De    Gf^T ]      kx = h^2 beta c, kv = h gamma c,
    [ c G                                0    ]      c = (1 - alpha_f) / (1 - alpha_m),

the exact derivative less the velocity-dependent (gyroscopic, centrifugal) and the reaction and
force-element stiffness terms, of relative size h |omega| and h^2 |lambda| / (m L) per iteration:
a modified Newton matrix, factored (own partial-pivoting LU, zero blocks skipped) and kept over
steps while Newton converges. When a fresh analytic matrix does not converge (stiff springs, fast
spin), the step is retried with the matrix by forward differences of the compiled residual, and the
run keeps that kind from then on (``jac_mode`` 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernel_linalg import block_factor, block_schur_step, block_solve, lu_factor, lu_solve
from .kernel_system import _bodies_stiffness, _joints_g_t, _normalize, _retract, eval_options, system_eval

# indices into the float state ``fs`` and the counters ``st``
F_T, F_H, F_LU_H, F_TB, F_MAXSTEP, F_MINSTEP, F_RTOL, F_ATOL, F_NTOL, F_AM, F_AF, F_GAMMA, F_BETA, F_C, \
    F_T0, F_HFIX, F_SHARE, F_FLOOR, F_PT, F_PH = range(20)
N_FS = 20
I_FIXED, I_PROJECT, I_MAXITER, I_LU_OK, I_JAC_MODE, I_LU_KIND = range(6)
N_IS = 6
S_STEPS, S_REJECTED, S_NEWTON, S_JACOBIANS, S_FAILURES, S_PROJECTIONS, S_EVALS, S_FD = range(8)
N_ST = 8
# return codes of :func:`advance`
OK, FAIL_MIN_STEP, FAIL_SINGULAR, FAIL_NONFINITE, MORE = 0, 1, 2, 3, 4


# -- the step ---------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _state(bp, x0, u0, a0, abar0, a_new, h, af, am, beta, gamma, x, u, abar, dxi):
    """x, u, abar, dxi of the step with the accelerations a_new (GeneralizedAlpha._state)."""
    for i in range(a_new.shape[0]):
        abar[i] = (af * a0[i] - am * abar0[i] + (1.0 - af) * a_new[i]) / (1.0 - am)
        dxi[i] = h * u0[i] + h * h * ((0.5 - beta) * abar0[i] + beta * abar[i])
        u[i] = u0[i] + h * ((1.0 - gamma) * abar0[i] + gamma * abar[i])
    _retract(bp, x0, dxi, x)


@njit(cache=True, error_model="numpy")
def _residual(K, t, x, u, a, lam, h, beta, r):
    """r = [M a - Q + Gf^T lam, g / (beta h^2)] at (t, x, u) (GeneralizedAlpha._residual)."""
    bp, mp, jp, fp, ws, gravity, act = K
    M, Q, Gf, g, lam_full = ws[0], ws[1], ws[18], ws[16], ws[22]
    nv = a.shape[0]
    m = act.shape[0]
    lam_full[:] = 0.0
    for k in range(m):
        lam_full[act[k]] = lam[k]
    system_eval(bp, mp, jp, fp, ws, gravity, t, x, u, eval_options(True, 1.0, True, False, True))
    for i in range(nv):
        s = 0.0
        for j in range(nv):
            s += M[i, j] * a[j]
        r[i] = s - Q[i]
    for k in range(m):
        row = act[k]
        lk = lam[k]
        for j in range(nv):
            r[j] += Gf[row, j] * lk
    bh2 = beta * h * h
    for k in range(m):
        r[nv + k] = g[act[k]] / bh2


@njit(cache=True, error_model="numpy")
def _analytic_matrix(K, x, h, beta, gamma, c, J):
    """The modified-Newton iteration matrix (module docstring) from the last evaluation at x."""
    bp, mp, jp, fp, ws, gravity, act = K
    M, G, Gf, Ks, D = ws[0], ws[17], ws[18], ws[23], ws[24]
    nv = M.shape[0]
    m = act.shape[0]
    Ks[:] = 0.0
    D[:] = 0.0
    _bodies_stiffness(bp, x, Ks, D)
    kx = h * h * beta * c
    kv = h * gamma * c
    J[:] = 0.0
    for i in range(nv):
        for j in range(nv):
            J[i, j] = M[i, j] + kx * Ks[i, j] + kv * D[i, j]
    for k in range(m):
        row = act[k]
        for j in range(nv):
            J[j, nv + k] = Gf[row, j]
            J[nv + k, j] = c * G[row, j]


@njit(cache=True, error_model="numpy")
def _fd_matrix(K, t, x0, u0, a0v, abar0, a, lam, h, fs, sx_v, r0, J, xw, uw, abw, dxw, aw, rw):
    """The iteration matrix by forward differences of the compiled residual (a position step of 1e-7,
    scaled, per column as GeneralizedAlpha._jacobian), the multiplier columns Gf^T."""
    bp, mp, jp, fp, ws, gravity, act = K
    af, am, beta, gamma, c = fs[F_AF], fs[F_AM], fs[F_BETA], fs[F_GAMMA], fs[F_C]
    nv = a.shape[0]
    m = act.shape[0]
    kx = h * h * beta * c
    J[:] = 0.0
    for j in range(nv):
        step = 1e-7 / (kx * sx_v[j])
        aw[:] = a
        aw[j] += step
        _state(bp, x0, u0, a0v, abar0, aw, h, af, am, beta, gamma, xw, uw, abw, dxw)
        _residual(K, t, xw, uw, aw, lam, h, beta, rw)
        for i in range(nv + m):
            J[i, j] = (rw[i] - r0[i]) / step
    # restore the evaluation at the current iterate (M, G, Gf for the multiplier columns)
    _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, xw, uw, abw, dxw)
    _residual(K, t, xw, uw, a, lam, h, beta, rw)
    Gf = ws[18]
    for k in range(m):
        row = act[k]
        for i in range(nv):
            J[i, nv + k] = Gf[row, i]


@njit(cache=True, error_model="numpy", inline="always")
def _newton_tol(fs, tol, h, kx, e_fac, a, a_prev, sx_v):
    """GeneralizedAlpha._newton_tol (the fixed-step Newton test that follows the truncation error)."""
    span = max(fs[F_TB] - fs[F_T0], h)
    e_max = 0.0
    a_max = 0.0
    for i in range(a.shape[0]):
        e_max = max(e_max, abs((a[i] - a_prev[i]) * sx_v[i]))
        a_max = max(a_max, abs(a[i] * sx_v[i]))
    e_loc = e_fac * e_max
    floor = kx * fs[F_FLOOR] * max(1.0, a_max)
    return min(tol, max(2.0 * fs[F_SHARE] * kx * e_loc / (span * h), floor))


@njit(cache=True, error_model="numpy", inline="always")
def _error(fs, a_new, a_prev, h, x_new, sx_v, pos_of_v):
    """GeneralizedAlpha._error: the RMS of the local error estimate over atol + rtol |x|."""
    beta, atol, rtol = fs[F_BETA], fs[F_ATOL], fs[F_RTOL]
    n = a_new.shape[0]
    s = 0.0
    for i in range(n):
        e = h * h * abs(beta - 1.0 / 6.0) * (a_new[i] - a_prev[i])
        ref = abs(x_new[pos_of_v[i]]) * sx_v[i] if pos_of_v[i] >= 0 else 1.0
        w = atol + rtol * ref
        v = e * sx_v[i] / w
        s += v * v
    return np.sqrt(s / max(n, 1))


@njit(cache=True, error_model="numpy", inline="always")
def _newton(K, t_new, h, fs, ist, st, sx_v, x0, u0, a0v, abar0, lam0, a, lam, x, u, abar, dxi, J, piv, BF, r, dz,
            work):
    """Newton for one step (GeneralizedAlpha._newton); returns 0 converged (a, lam, x, u, abar, dxi and
    the workspace evaluation of the last iterate), 1 not converged, 2 singular iteration matrix."""
    bp, mp, jp, fp, ws, gravity, act = K
    af, am, beta, gamma, c = fs[F_AF], fs[F_AM], fs[F_BETA], fs[F_GAMMA], fs[F_C]
    nv = a0v.shape[0]
    m = lam0.shape[0]
    kx = h * h * beta * c
    tol = fs[F_NTOL] * fs[F_ATOL]
    e_fac = h * h * abs(beta - 1.0 / 6.0)
    fixed = ist[I_FIXED] == 1
    xw, uw, abw, dxw, aw, rw, best_a, best_lam = work
    a[:] = a0v
    lam[:] = lam0
    fresh = False
    have_best = False
    fresh0 = False  # attempt 0 made a fresh matrix: attempt 1 would repeat it exactly
    for attempt in range(3):
        if attempt == 1 and fresh0:
            continue
        if attempt == 2:
            if ist[I_JAC_MODE] == 1:
                break
            ist[I_JAC_MODE] = 1  # the analytic matrix did not converge: finite differences from now on
        reuse = ist[I_LU_OK] == 1 and 0.5 < h / fs[F_LU_H] < 2.0 and attempt == 0
        if attempt >= 1:
            a[:] = a0v
            lam[:] = lam0
        _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, x, u, abar, dxi)
        _residual(K, t_new, x, u, a, lam, h, beta, r)
        st[S_EVALS] += 1
        if not reuse:
            if ist[I_JAC_MODE] == 0:
                _analytic_matrix(K, x, h, beta, gamma, c, J)
            else:
                _fd_matrix(K, t_new, x0, u0, a0v, abar0, a, lam, h, fs, sx_v, r, J, xw, uw, abw, dxw, aw, rw)
                st[S_EVALS] += nv + 1
                st[S_FD] += 1
            st[S_JACOBIANS] += 1
            ist[I_LU_OK] = 0
            # the analytic matrix has one block per body in its mass part: a block factorisation
            ist[I_LU_KIND] = 0 if ist[I_JAC_MODE] == 0 else 1
            if ist[I_LU_KIND] == 0:
                ok = block_factor(J, nv, BF[0], BF[1], piv, BF[2], BF[3], BF[4])
            else:
                ok = lu_factor(J, piv)
            if not ok:
                return 2
            ist[I_LU_OK] = 1
            fs[F_LU_H] = h
            fresh = True
            if attempt == 0:
                fresh0 = True
        prev = -1.0
        for it in range(ist[I_MAXITER]):
            st[S_NEWTON] += 1
            for i in range(nv + m):
                dz[i] = -r[i]
            if ist[I_LU_KIND] == 0:
                block_solve(J, nv, BF[0], BF[1], piv, BF[2], BF[3], BF[4], dz)
            else:
                lu_solve(J, piv, dz)
            finite = True
            for i in range(nv + m):
                if not np.isfinite(dz[i]):
                    finite = False
            if not finite:
                break
            err = 0.0
            for i in range(nv):
                a[i] += dz[i]
                err = max(err, abs(kx * dz[i] * sx_v[i]))
            for k in range(m):
                lam[k] += dz[nv + k]
            if err <= tol and not fixed:
                _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, x, u, abar, dxi)
                return 0
            if err <= tol:
                if err <= _newton_tol(fs, tol, h, kx, e_fac, a, a0v, sx_v):
                    _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, x, u, abar, dxi)
                    return 0
                best_a[:] = a
                best_lam[:] = lam
                have_best = True
            if prev >= 0.0 and err > 0.5 * prev and not fresh:
                break
            if prev >= 0.0 and err > 2.0 * prev:
                break
            prev = err
            _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, x, u, abar, dxi)
            _residual(K, t_new, x, u, a, lam, h, beta, r)
            st[S_EVALS] += 1
        if have_best:
            a[:] = best_a
            lam[:] = best_lam
            _state(bp, x0, u0, a0v, abar0, a, h, af, am, beta, gamma, x, u, abar, dxi)
            # the workspace holds the evaluation of a later iterate; the projection needs M and G only,
            # which move by less than the Newton tolerance between them
            return 0
    st[S_FAILURES] += 1
    return 1


@njit(cache=True, error_model="numpy")
def advance(K, t_target, fs, ist, st, sx_v, pos_of_v, x, u, a, abar, lam, J, piv, BF, prev_x, prev_u, prev_dxi,
            max_steps):
    """Accepted steps from fs[F_T] until one reaches t_target (or t_bound), at most ``max_steps``.

    J (n, n), piv (n,): the iteration matrix and its factors; BF = (b0, bn, Y, S, spiv): the bodies'
    velocity blocks (first index, size) and the Schur-complement work arrays of
    ``kernel_linalg.block_factor``.

    Updates the state (x, u, a, abar, lam, fs[F_T], fs[F_H]) in place and the last step's data for the
    dense output (prev_x, prev_u, prev_dxi, fs[F_PT], fs[F_PH]). Returns OK, MORE (max_steps taken
    before t_target), FAIL_MIN_STEP (fs[F_H] the step that was too small), FAIL_SINGULAR or
    FAIL_NONFINITE."""
    bp, mp, jp, fp, ws, gravity, act = K
    nv = a.shape[0]
    m = lam.shape[0]
    x1 = np.empty_like(x)
    u1 = np.empty_like(u)
    a1 = np.empty_like(a)
    ab1 = np.empty_like(a)
    lam1 = np.empty_like(lam)
    dxi = np.empty_like(a)
    r = np.empty(nv + m)
    dz = np.empty(nv + m)
    work = (np.empty_like(x), np.empty_like(u), np.empty_like(a), np.empty_like(a), np.empty_like(a),
            np.empty(nv + m), np.empty_like(a), np.empty_like(lam))
    gt = np.zeros(ws[16].shape[0])
    corr = np.empty(nv)
    M, G = ws[0], ws[17]
    fixed = ist[I_FIXED] == 1
    tb = fs[F_TB]
    for n_done in range(max_steps):
        while True:
            t = fs[F_T]
            hcur = fs[F_H]
            h = min(hcur, fs[F_MAXSTEP], tb - t)
            last = h < hcur * (1.0 - 1e-12)
            if h < fs[F_MINSTEP]:
                if tb - t < fs[F_MINSTEP]:
                    h = tb - t
                else:
                    fs[F_PH] = h
                    return FAIL_MIN_STEP
            t_new = t + h
            code = _newton(K, t_new, h, fs, ist, st, sx_v, x, u, a, abar, lam, a1, lam1, x1, u1, ab1, dxi, J, piv, BF,
                           r, dz, work)
            if code != 0:
                st[S_REJECTED] += 1
                if code == 2 and hcur < 1e3 * fs[F_MINSTEP]:
                    return FAIL_SINGULAR
                fs[F_H] = h * 0.25
                ist[I_LU_OK] = 0
                continue
            if not fixed:
                err = _error(fs, a1, a, h, x1, sx_v, pos_of_v)
                if err > 1.0:
                    st[S_REJECTED] += 1
                    fs[F_H] = h * max(0.3, 0.9 * err ** (-1.0 / 3.0))
                    continue
                fac = min(2.0, 0.9 * max(err, 1e-10) ** (-1.0 / 3.0))
                if not last and (fac > 1.25 or fac < 0.8):
                    fs[F_H] = min(h * fac, fs[F_MAXSTEP])
            elif not last:
                fs[F_H] = min(hcur * 2.0, fs[F_HFIX])
            if ist[I_PROJECT] == 1 and m > 0:
                gt[:] = 0.0
                _joints_g_t(jp, t_new, gt)
                Ga = np.empty((m, nv))
                gd = np.empty(m)
                big = 0.0
                for k in range(m):
                    row = act[k]
                    s = gt[row]
                    for j in range(nv):
                        Ga[k, j] = G[row, j]
                        s += G[row, j] * u1[j]
                    gd[k] = s
                    big = max(big, abs(s))
                if big > fs[F_ATOL]:
                    block_schur_step(M, Ga, gd, corr, BF[0], BF[1])
                    for j in range(nv):
                        u1[j] += corr[j]
                    st[S_PROJECTIONS] += 1
            prev_x[:] = x
            prev_u[:] = u
            prev_dxi[:] = dxi
            fs[F_PT] = t
            fs[F_PH] = h
            _normalize(bp, x1)
            x[:] = x1
            u[:] = u1
            a[:] = a1
            abar[:] = ab1
            lam[:] = lam1
            fs[F_T] = t_new
            st[S_STEPS] += 1
            break
        finite = True
        for i in range(x.shape[0]):
            if not np.isfinite(x[i]):
                finite = False
        for i in range(u.shape[0]):
            if not np.isfinite(u[i]):
                finite = False
        if not finite:
            return FAIL_NONFINITE
        t = fs[F_T]
        if t + 1e-14 * max(1.0, abs(t)) >= t_target or not t < tb - 1e-14 * max(1.0, abs(tb)):
            return OK
    return MORE
