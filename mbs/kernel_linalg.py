"""Dense linear algebra for the compiled kernels (numba): LU with partial pivoting that skips zero
blocks, Cholesky, and the M-metric minimum-norm correction of the constraint projections. Own code
because numba exposes no LU factor/solve pair that a Newton loop can keep over steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def lu_factor(A, piv):
    """LU with partial pivoting in place (A = P L U, L unit lower); False when singular or not finite.
    Rows whose entry below the pivot is zero are skipped (the block structure of multibody matrices)."""
    n = A.shape[0]
    for k in range(n):
        p = k
        mx = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > mx:
                mx = v
                p = i
        piv[k] = p
        if not (mx > 0.0) or not np.isfinite(mx):
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k]
            if f != 0.0:
                f *= inv
                A[i, k] = f
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True, error_model="numpy")
def lu_solve(LU, piv, b):
    """Solve with :func:`lu_factor`'s factors, in place on b."""
    n = b.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * b[j]
        b[i] = s / LU[i, i]


@njit(cache=True, error_model="numpy")
def cholesky(A, L):
    """Lower Cholesky factor of a symmetric matrix into L; False when not positive definite."""
    n = A.shape[0]
    L[:] = 0.0
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0):
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@njit(cache=True, error_model="numpy")
def cholesky_regularised(A, L):
    """:func:`cholesky` of A, or of A + delta I with the smallest delta = 1e-12, 1e-10, ... 1e-4 times
    max(1, max |A_ii|) that makes it positive definite (a singular or indefinite A: the regularised
    solve tends to the minimum-norm least-squares solution of a consistent system as delta -> 0,
    where the reference uses least squares; a compiled least squares would cost 20 s of compilation
    for a case the assembled systems do not meet). False where none does."""
    if cholesky(A, L):
        return True
    n = A.shape[0]
    scale = 1.0
    for i in range(n):
        scale = max(scale, abs(A[i, i]))
    B = A.copy()
    delta = 1e-12 * scale
    while delta <= 1e-4 * scale:
        for i in range(n):
            B[i, i] = A[i, i] + delta
        if cholesky(B, L):
            return True
        delta *= 100.0
    return False


@njit(cache=True, error_model="numpy")
def _chol_solve(L, b, y):
    """y = (L L^T)^-1 b with the lower factor L."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]


@njit(cache=True, error_model="numpy")
def schur_step(M, G, r, out):
    """out = -M^-1 G^T (G M^-1 G^T)^+ r: the M-metric minimum-norm correction for G d = -r
    (``System._schur_step``), both matrices by Cholesky (:func:`cholesky_regularised` where one is not
    positive definite: redundant rows are switched off when a system is assembled, so G M^-1 G^T is
    positive definite on assembled systems), the Schur complement's solve with one refinement step.
    All zeros where no factorisation exists."""
    nv = M.shape[0]
    m = G.shape[0]
    out[:] = 0.0
    L = np.empty((nv, nv))
    MiGt = np.empty((nv, m))
    y = np.empty(nv)
    if not cholesky_regularised(M, L):
        return
    for c in range(m):
        _chol_solve(L, G[c], y)
        for i in range(nv):
            MiGt[i, c] = y[i]
    S = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            s = 0.0
            for i in range(nv):
                s += G[a, i] * MiGt[i, b]
            S[a, b] = s
    _schur_finish(MiGt, S, r, out)


@njit(cache=True, error_model="numpy")
def _schur_finish(MiGt, S, r, out):
    """out = -MiGt S^-1 r (Cholesky of S with one refinement step)."""
    nv, m = MiGt.shape
    Ls = np.empty((m, m))
    z = np.empty(m)
    if not cholesky_regularised(S, Ls):
        out[:] = 0.0
        return
    _chol_solve(Ls, r, z)
    res = np.empty(m)
    for a in range(m):
        s = r[a]
        for b in range(m):
            s -= S[a, b] * z[b]
        res[a] = s
    dz = np.empty(m)
    _chol_solve(Ls, res, dz)
    for a in range(m):
        z[a] += dz[a]
    for i in range(nv):
        s = 0.0
        for c in range(m):
            s += MiGt[i, c] * z[c]
        out[i] = -s


@njit(cache=True, error_model="numpy")
def _block_lu_solve(J, b0, bn, piv, x):
    """x := B^-1 x with the block LU factors of B = diag(J[b0k:b0k+bnk, b0k:b0k+bnk]) in J."""
    for k in range(b0.shape[0]):
        o, n = b0[k], bn[k]
        for i in range(n):
            p = piv[o + i]
            if p != i:
                tmp = x[o + i]
                x[o + i] = x[o + p]
                x[o + p] = tmp
        for i in range(n):
            s = x[o + i]
            for j in range(i):
                s -= J[o + i, o + j] * x[o + j]
            x[o + i] = s
        for i in range(n - 1, -1, -1):
            s = x[o + i]
            for j in range(i + 1, n):
                s -= J[o + i, o + j] * x[o + j]
            x[o + i] = s / J[o + i, o + i]


@njit(cache=True, error_model="numpy")
def block_factor(J, nv, b0, bn, piv, Y, S, spiv):
    """Factor the saddle-point matrix J = [[B, F], [C, 0]] (n = nv + m) whose B (nv, nv) is block
    diagonal (one block per body: rows b0[k] .. b0[k] + bn[k]), in place: LU of each block of B
    (pivots local to the block, in piv[:nv]), Y = B^-1 F (nv, m) and the LU of the Schur complement
    S = C Y (m, m) (pivots in spiv). O(sum nb_k^3 + m^2 nv + m^3) instead of (nv + m)^3: the
    chains' iteration matrix. False where a block or S is singular."""
    m = J.shape[0] - nv
    for k in range(b0.shape[0]):
        o, n = b0[k], bn[k]
        for c in range(n):
            p = c
            mx = abs(J[o + c, o + c])
            for i in range(c + 1, n):
                v = abs(J[o + i, o + c])
                if v > mx:
                    mx = v
                    p = i
            piv[o + c] = p
            if not (mx > 0.0) or not np.isfinite(mx):
                return False
            if p != c:
                for j in range(n):
                    tmp = J[o + c, o + j]
                    J[o + c, o + j] = J[o + p, o + j]
                    J[o + p, o + j] = tmp
            inv = 1.0 / J[o + c, o + c]
            for i in range(c + 1, n):
                f = J[o + i, o + c]
                if f != 0.0:
                    f *= inv
                    J[o + i, o + c] = f
                    for j in range(c + 1, n):
                        J[o + i, o + j] -= f * J[o + c, o + j]
    col = np.empty(nv)
    for c in range(m):
        for i in range(nv):
            col[i] = J[i, nv + c]
        _block_lu_solve(J, b0, bn, piv, col)
        for i in range(nv):
            Y[i, c] = col[i]
    for a in range(m):
        for c in range(m):
            S[a, c] = 0.0
        for i in range(nv):
            g = J[nv + a, i]
            if g != 0.0:
                for c in range(m):
                    S[a, c] += g * Y[i, c]
    return lu_factor(S, spiv)


@njit(cache=True, error_model="numpy")
def block_solve(J, nv, b0, bn, piv, Y, S, spiv, rhs):
    """Solve J z = rhs in place with :func:`block_factor`'s factors: w = B^-1 r1,
    S dl = C w - r2, da = w - Y dl."""
    m = J.shape[0] - nv
    w = rhs[:nv].copy()
    _block_lu_solve(J, b0, bn, piv, w)
    t = np.empty(m)
    for a in range(m):
        s = -rhs[nv + a]
        for i in range(nv):
            s += J[nv + a, i] * w[i]
        t[a] = s
    lu_solve(S, spiv, t)
    for i in range(nv):
        s = w[i]
        for c in range(m):
            s -= Y[i, c] * t[c]
        rhs[i] = s
    for a in range(m):
        rhs[nv + a] = t[a]


@njit(cache=True, error_model="numpy")
def block_schur_step(M, G, r, out, b0, bn):
    """:func:`schur_step` for a block-diagonal M (one block per body: rows b0[k] .. b0[k] + bn[k]):
    Cholesky per block, M^-1 G^T only on the blocks a row of G touches, the Schur complement from
    the nonzero entries of G. O(sum nb_k^3 + m nb nv) instead of O(nv^3); falls back to
    :func:`schur_step` where a block is not positive definite."""
    nv = M.shape[0]
    m = G.shape[0]
    L = np.zeros((nv, nv))
    for k in range(b0.shape[0]):
        o, n = b0[k], bn[k]
        for j in range(n):
            s = M[o + j, o + j]
            for q in range(j):
                s -= L[o + j, o + q] * L[o + j, o + q]
            if not (s > 0.0):
                schur_step(M, G, r, out)
                return
            d = np.sqrt(s)
            L[o + j, o + j] = d
            for i in range(j + 1, n):
                s = M[o + i, o + j]
                for q in range(j):
                    s -= L[o + i, o + q] * L[o + j, o + q]
                L[o + i, o + j] = s / d
    MiGt = np.zeros((nv, m))
    for c in range(m):
        for k in range(b0.shape[0]):
            o, n = b0[k], bn[k]
            touched = False
            for i in range(n):
                if G[c, o + i] != 0.0:
                    touched = True
                    break
            if not touched:
                continue
            for i in range(n):
                s = G[c, o + i]
                for q in range(i):
                    s -= L[o + i, o + q] * MiGt[o + q, c]
                MiGt[o + i, c] = s / L[o + i, o + i]
            for i in range(n - 1, -1, -1):
                s = MiGt[o + i, c]
                for q in range(i + 1, n):
                    s -= L[o + q, o + i] * MiGt[o + q, c]
                MiGt[o + i, c] = s / L[o + i, o + i]
    S = np.zeros((m, m))
    for a in range(m):
        for i in range(nv):
            g = G[a, i]
            if g != 0.0:
                for b in range(m):
                    S[a, b] += g * MiGt[i, b]
    _schur_finish(MiGt, S, r, out)
