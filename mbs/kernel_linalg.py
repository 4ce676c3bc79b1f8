"""Dense linear algebra for the compiled kernels (numba): LU with partial pivoting that skips zero
blocks, Cholesky, and the M-metric minimum-norm correction of the constraint projections. Own code
because numba exposes no LU factor/solve pair that a Newton loop can keep over steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def schur_step(M, G, r, out):
    """out = -M^-1 G^T (G M^-1 G^T)^+ r: the M-metric minimum-norm correction for G d = -r
    (``System._schur_step``). M by Cholesky (least squares where it is not positive definite);
    G M^-1 G^T by Cholesky where it is positive definite (independent rows: redundant ones are
    switched off when a system is assembled), else by least squares as the reference."""
    nv = M.shape[0]
    m = G.shape[0]
    L = np.empty((nv, nv))
    MiGt = np.empty((nv, m))
    y = np.empty(nv)
    if cholesky(M, L):
        for c in range(m):
            _chol_solve(L, G[c], y)
            for i in range(nv):
                MiGt[i, c] = y[i]
    else:
        MiGt[:] = np.linalg.lstsq(M, np.ascontiguousarray(G.T), rcond=np.finfo(np.float64).eps * nv)[0]
    S = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            s = 0.0
            for i in range(nv):
                s += G[a, i] * MiGt[i, b]
            S[a, b] = s
    Ls = np.empty((m, m))
    z = np.empty(m)
    if cholesky(S, Ls):
        _chol_solve(Ls, r, z)
        # one step of iterative refinement: the Cholesky solve of a stiff Schur complement to round-off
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
    else:
        z[:] = np.linalg.lstsq(S, r, rcond=np.finfo(np.float64).eps * m)[0]
    for i in range(nv):
        s = 0.0
        for c in range(m):
            s += MiGt[i, c] * z[c]
        out[i] = -s
