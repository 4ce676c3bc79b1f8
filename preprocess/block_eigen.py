"""Lowest eigenpairs of K x = lambda M x by block shift-invert Krylov-Schur (thick-restarted block Lanczos).

Details: docs/solvers.md, section "The module `preprocess/block_eigen.py`".
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from flexsid.errors import InputError, NumericalError

from .linalg import Factorization

DENSE_LIMIT = 600  # n - nr at or below this: dense generalized eigensolve on the complement


def default_block_size(k: int) -> int:
    """Block size for k wanted pairs: about k / 4, between 4 and 8 (docs/solvers.md: larger
    blocks need many more solves, smaller ones lose the multi-RHS gain of the solve)."""
    return int(min(8, max(4, round(k / 4))))


def default_max_basis(k: int, p: int) -> int:
    """Basis size before a restart: 4 k + p columns (30 modes converge in about 3-4 k without one)."""
    return 4 * k + p


def block_shift_invert(K, M, k: int, sigma: float = 0.0, factorization=None, deflate=None, tol: float = 1e-10,
                       block_size: int | None = None, max_basis: int | None = None, maxiter: int = 100,
                       seed: int = 0, backend: str = "auto", projector=None, refine: bool = True,
                       info: dict | None = None):
    """The ``k`` eigenpairs of (K, M) nearest ``sigma`` (the lowest k for sigma below the spectrum).

    K, M          : (n, n) sparse symmetric; M positive definite (on the M-complement of ``deflate``).
    sigma         : the shift; 0 for a supported model, a negative one (say 5 % of the first
                    flexible lambda) for a free one. The returned pairs are those nearest sigma.
    factorization : an object with ``solve(B)`` for B of shape (n,) or (n, p) applying
                    (K - sigma M)^-1 with this same sigma, e.g. :class:`preprocess.linalg.Factorization`
                    (then ``.nsolves`` counts the columns); built here with ``backend`` if None.
    deflate       : optional (n, nr) rigid fields to project out with the M-orthogonal projector
                    (M-orthonormalised here again, so any basis of them will do).
    projector     : optional callable Y -> P Y for Y of shape (n, p): an M-orthogonal projector onto
                    a subspace that (K, M) leave invariant (the axial or the bending half of a
                    symmetric model); the pairs are then those of that subspace. Applied with the
                    deflation after every solve, as eigen.py's ARPACK operator does.
    tol           : ||C x - theta x||_M <= tol |theta| for every returned pair.
    block_size    : p (default :func:`default_block_size`); ``max_basis``: basis columns before a
                    thick restart (default :func:`default_max_basis`; memory is n (max_basis + p)
                    doubles); ``maxiter``: restarts before giving up; ``seed``: the start block.
    refine        : one more block solve of the k Ritz vectors, with Rayleigh-Ritz for C (k solves
                    more): the basis carries the round-off of Gram-Schmidt cancellation, which K
                    amplifies; after the solve the residuals sit at their round-off floor like
                    ARPACK's (without it: up to ~10-100x above it for k = 10-30).
    info          : optional dict, filled with solves, block_size, basis, restarts, the largest
                    Ritz residual and the time in factorisation, solves and orthogonalisation.

    Returns (lam, X): lam (k,) ascending, X (n, k) with X^T M X = I and X^T M R = 0.
    Raises InputError for k outside 1..n - nr, NumericalError if it does not converge.
    """
    t_start = time.perf_counter()
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    if K.shape != (n, n) or M.shape != (n, n):
        raise InputError(f"K and M must be square of the same size, got {K.shape} and {M.shape}", field="K, M")
    R, MR = _rigid_basis(M, deflate, n)
    nr = R.shape[1]
    if not 1 <= k <= n - nr:
        raise InputError(f"must be between 1 and {n - nr} (DOFs less rigid fields), got {k}", field="k")
    stats = {"method": "block shift-invert Krylov-Schur", "sigma": float(sigma), "n": int(n), "n_deflated": int(nr)}

    if n - nr <= DENSE_LIMIT:
        lam, X = _dense(K, M, R, MR, k, sigma, projector)
        stats.update(method="dense", solves=0, restarts=0, time_s=time.perf_counter() - t_start)
        if info is not None:
            info.update(stats)
        return lam, X

    t0 = time.perf_counter()
    fac = factorization if factorization is not None else Factorization(
        K - sigma * M, backend=backend, what="shifted stiffness K - sigma M")
    t_factor = time.perf_counter() - t0

    p = int(block_size) if block_size else default_block_size(k)
    p = max(1, min(p, (n - nr) // 3))
    if max_basis is None:
        max_basis = default_max_basis(k, p)
    nb = max(-(-int(max_basis) // p), -(-(k + p) // p) + 1)  # blocks in a full basis, room to keep k + a block
    m = nb * p
    if m + p > n - nr:
        lam, X = _dense(K, M, R, MR, k, sigma, projector)
        stats.update(method="dense", solves=0, restarts=0, time_s=time.perf_counter() - t_start)
        if info is not None:
            info.update(stats)
        return lam, X

    rng = np.random.default_rng(seed)
    V = np.empty((n, m + p), order="F")
    H = np.zeros((m + p, m + p))
    tm = {"solve": 0.0, "orth": 0.0, "ritz": 0.0}
    nsolves = 0

    def project(Y):
        if projector is not None:
            Y = np.asfortranarray(projector(Y), dtype=float)
        if nr:
            Y -= R @ (MR.T @ Y)
            if projector is not None:
                Y = np.asfortranarray(projector(Y), dtype=float)
        return Y

    # start block: random, projected, M-orthonormal; MVn = M V_next (the block the next solve takes)
    t0 = time.perf_counter()
    Y = project(rng.standard_normal((n, p)))
    Y = project(np.asfortranarray(fac.solve(np.asfortranarray(M @ Y))))  # into the range of C
    nsolves += p
    tm["solve"] += time.perf_counter() - t0
    _, MVn, _, _ = _orthonormalise(M, V[:, :0], Y, rng, project, out=V[:, :p])
    MVp = None  # M V_{j-1}, M V_j: the blocks of the local sweep
    cur = 0  # columns of V whose C-image is in H; V[:, cur:cur+p] is the next (residual) block
    restarts = 0
    fresh = True
    while True:
        t0 = time.perf_counter()
        Y = fac.solve(MVn)  # C V_next = (K - sigma M)^-1 (M V_next)
        nsolves += p
        Y = project(np.asfortranarray(Y))
        t1 = time.perf_counter()
        tm["solve"] += t1 - t0
        # local sweep over the last two blocks, except right after a restart (the residual block
        # couples to every kept Ritz vector there)
        Q, MQ, h, B = _orthonormalise(M, V[:, :cur + p], Y, rng, project,
                                      MV_local=None if fresh else (MVp, MVn), out=V[:, cur + p:cur + 2 * p])
        MVp, MVn = MVn, MQ
        fresh = False
        H[:cur + p, cur:cur + p] = h
        H[cur + p:cur + 2 * p, cur:cur + p] = B
        H[cur:cur + p, cur + p:cur + 2 * p] = B.T
        cur += p
        tm["orth"] += time.perf_counter() - t1
        if cur < k:
            continue
        # Rayleigh-Ritz on the cur-column basis (every block: an eigh of cur x cur is cheap);
        # the coupling to the residual block gives the residuals
        t0 = time.perf_counter()
        Hs = H[:cur, :cur]
        theta, S = sla.eigh(0.5 * (Hs + Hs.T))
        order = np.argsort(-np.abs(theta), kind="stable")
        theta, S = theta[order], S[:, order]
        Bc = H[cur:cur + p, :cur]
        resid = np.linalg.norm(Bc @ S, axis=0)
        ok = resid <= tol * np.abs(theta)
        nconv = int(np.argmin(ok)) if not ok.all() else ok.size
        tm["ritz"] += time.perf_counter() - t0
        if nconv >= k:
            break
        if cur + p <= m:
            continue
        if restarts >= maxiter:
            raise NumericalError(
                f"block shift-invert did not converge: {nconv} of {k} pairs after {restarts} restarts "
                f"({nsolves} solves); largest relative residual {np.max(resid[:k] / np.abs(theta[:k])):.2e}")
        # thick restart: keep the best Ritz vectors (the wanted ones and some more), then the residual block
        keep = min(m - p, max(k + p, m // 2))
        t0 = time.perf_counter()
        Sk = S[:, :keep]
        V[:, :keep] = V[:, :cur] @ Sk
        V[:, keep:keep + p] = V[:, cur:cur + p]
        Bk = Bc @ Sk
        H[:] = 0.0
        H[np.arange(keep), np.arange(keep)] = theta[:keep]
        H[keep:keep + p, :keep] = Bk
        H[:keep, keep:keep + p] = Bk.T
        cur = keep
        restarts += 1
        fresh = True
        tm["orth"] += time.perf_counter() - t0

    # x -> C x / theta = x + V_next (B_c s) / theta (the Krylov relation, no extra solve), then
    # M-normalised (V_next is M-orthogonal to x, so the norm is known)
    lam = sigma + 1.0 / theta[:k]
    order = np.argsort(lam)
    lam, th, Sk = lam[order], theta[:k][order], S[:, :k][:, order]
    Bs = (Bc @ Sk) / th[None, :]
    X = V[:, :cur] @ Sk
    X += V[:, cur:cur + p] @ Bs
    X /= np.sqrt(1.0 + np.einsum("ij,ij->j", Bs, Bs))[None, :]
    del V
    if refine:
        # one subspace-iteration step with Rayleigh-Ritz for C: Y = C X, T = X^T M C X; the new
        # vectors Y w have passed through the solve, the values stay shift-invert ones (1 / theta)
        t0 = time.perf_counter()
        MX = np.asfortranarray(M @ X)
        Y = project(np.asfortranarray(fac.solve(MX)))
        nsolves += k
        tm["solve"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        T = MX.T @ Y
        th, W = np.linalg.eigh(0.5 * (T + T.T))
        order = np.argsort(-np.abs(th), kind="stable")[:k]
        th, W = th[order], W[:, order]
        lam = sigma + 1.0 / th
        order = np.argsort(lam)
        lam, th, W = lam[order], th[order], W[:, order]
        X = Y @ (W / th[None, :])
        G = X.T @ np.asarray(M @ X)
        try:  # G = I + O(tol): M-orthonormalise, the columns hardly mix
            Lc = np.linalg.cholesky(0.5 * (G + G.T))
        except np.linalg.LinAlgError:
            raise NumericalError("the refined eigenvectors are linearly dependent") from None
        X = sla.solve_triangular(Lc, X.T, lower=True).T
        tm["orth"] += time.perf_counter() - t0
    stats.update(solves=nsolves, block_size=p, basis=m, restarts=restarts, refine=bool(refine),
                 ritz_relative_residual=float(np.max(resid[:k] / np.abs(theta[:k]))),
                 factor_s=t_factor, solve_s=tm["solve"], orth_s=tm["orth"], ritz_s=tm["ritz"],
                 time_s=time.perf_counter() - t_start)
    if info is not None:
        info.update(stats)
    return lam, X


def _rigid_basis(M, deflate, n):
    """(R, M R) with R M-orthonormal; (n, 0) arrays when nothing is deflated."""
    if deflate is None:
        return np.zeros((n, 0)), np.zeros((n, 0))
    R = np.asarray(deflate, dtype=float)
    if R.ndim == 1:
        R = R[:, None]
    if R.shape[0] != n:
        raise InputError(f"must have {n} rows, got {R.shape[0]}", field="deflate")
    if R.shape[1] == 0:
        return np.zeros((n, 0)), np.zeros((n, 0))
    for _ in range(2):  # M-orthonormalise (a no-op to round-off for an M-orthonormal input)
        G = R.T @ (M @ R)
        try:
            L = np.linalg.cholesky(0.5 * (G + G.T))
        except np.linalg.LinAlgError:
            raise NumericalError("the deflation fields are linearly dependent in the M-inner product") from None
        R = sla.solve_triangular(L, R.T, lower=True).T
    return np.ascontiguousarray(R), np.asarray(M @ R)


def _matmul_into(A, W, out):
    """A @ W written into ``out`` (an (n, p) Fortran-ordered view): as (W^T A^T)^T, so that BLAS
    writes the C-ordered transpose directly (numpy's matmul into a Fortran-ordered ``out`` does
    not take the BLAS path)."""
    if out is None:
        return A @ W
    if out.flags.f_contiguous and A.flags.f_contiguous:
        np.matmul(W.T, A.T, out=out.T)
    else:
        out[...] = A @ W
    return out


def _svqb(M, Y, MY=None, out=None, mout=None):
    """Y = Q B with Q M-orthonormal (SVQB: eigen-decomposition of the scaled Gram matrix).

    Returns (Q, MQ, B, bad, cond): ``bad`` flags directions at round-off (left unscaled, not
    amplified); cond = s_max / s_min of the scaled Gram matrix (orthogonality after one pass is
    about eps * cond). Q and M Q are written into ``out`` and ``mout`` ((n, p) Fortran-ordered
    views, e.g. a slice of the basis) when given.
    """
    if MY is None:
        MY = np.asarray(M @ Y)
    G = Y.T @ MY
    G = 0.5 * (G + G.T)
    p = G.shape[0]
    d = np.sqrt(np.maximum(np.diag(G), 0.0))
    if d.max(initial=0.0) == 0.0:
        Q = np.zeros_like(Y) if out is None else out
        if out is not None:
            out[...] = 0.0
        return Q, np.zeros_like(MY), np.zeros((p, p)), np.ones(p, bool), np.inf
    d = np.where(d > 1e-300, d, 1.0)
    s, U = np.linalg.eigh(G / np.outer(d, d))
    bad = s <= 1e-24 * max(s[-1], 1e-300)
    cond = float(s[-1] / max(s[0], 1e-300))
    s = np.where(bad, 1.0, s)
    W = (U / d[:, None]) / np.sqrt(s)[None, :]  # Y W has M-orthonormal columns (where not bad)
    B = (np.sqrt(s)[:, None] * U.T) * d[None, :]  # Y = (Y W) B
    if mout is not None and not MY.flags.f_contiguous:
        MY = np.asfortranarray(MY)
    return _matmul_into(Y, W, out), _matmul_into(MY, W, mout), B, bad, cond


def _sub_matmul(Y, V, c):
    """Y -= V @ c in place, the product made in Y's (Fortran) order so the update streams."""
    Y -= np.matmul(c.T, V.T).T


def _orthonormalise(M, V, Y, rng, project, MV_local=None, out=None, level: float = 1e-14, eta: float = 0.5):
    """Q, MQ, h, B with Y = V h + Q B, Q M-orthonormal and M-orthogonal to V (itself M-orthonormal).

    Classical Gram-Schmidt against V, then SVQB (twice where the block is ill-conditioned). With
    ``MV_local`` (the M-images of the last blocks of V, oldest first) the first sweep takes only
    those columns (in exact arithmetic the Lanczos block C V_j has components on V_{j-1} and V_j only)
    and one sweep against all of V follows; a second full sweep is made only where that one
    removed more than 1 - ``eta`` of what was left (DGKS). Without it both sweeps are full (CGS2,
    "twice is enough"). A full sweep reads V twice (V^T (M Y), then Y - V c): that traffic, the
    products with M and every pass over an (n, p) block are what this costs on large models, so
    M V is not stored (the local coefficients come from the kept M V_l: two products with M per
    block) and Y (the caller's, overwritten) is updated in place. Directions of Y at round-off of its size
    (an invariant subspace was found) are replaced by random ones, with zero coupling rows in B.
    Q goes into ``out`` when given.
    """
    p = Y.shape[1]
    nv = V.shape[1]
    h = np.zeros((nv, p))
    csum = np.zeros(p)  # squared M-norm removed by the last full sweep (for DGKS)
    again = nv > 0
    if nv:
        nl = 0 if MV_local is None else sum(a.shape[1] for a in MV_local)
        if 0 < nl < nv:
            c = np.vstack([a.T @ Y for a in MV_local])  # V_l^T M Y = (M V_l)^T Y: no product with M
            _sub_matmul(Y, V[:, nv - nl:], c)
            h[nv - nl:] += c
            MY = np.asarray(M @ Y)
            c = V.T @ MY
            _sub_matmul(Y, V, c)
            h += c
            csum = np.einsum("ij,ij->j", c, c)
            again = False
        else:
            c = V.T @ np.asarray(M @ Y)
            _sub_matmul(Y, V, c)
            h += c
    Q, MQ, B, bad, cond = _svqb(M, Y, out=None if again else out)
    if not again and nv:
        # DGKS: ||Y after||^2 = diag(B^T B); what the sweep removed is csum (Pythagoras)
        left = np.einsum("ij,ij->j", B, B)
        again = bool(np.any(left < eta**2 * (left + csum)))
    if again:
        c = V.T @ np.asarray(M @ Y)
        _sub_matmul(Y, V, c)
        h += c
        Q, MQ, B, bad, cond = _svqb(M, Y, out=out)
    norm0 = np.sqrt(np.einsum("ij,ij->j", h, h) + np.einsum("ij,ij->j", B, B)).max(initial=0.0)
    if cond > 1e4:  # orthogonality after one pass is about eps * cond: one more pass
        Q, MQ, B2, bad, _ = _svqb(M, Q, MQ, out=Q)
        B = B2 @ B
    weak = bad | (np.linalg.norm(B, axis=1) <= level * max(norm0, 1e-300))
    if weak.any():
        B[weak] = 0.0
        good = ~weak
        Z = project(rng.standard_normal((Y.shape[0], int(weak.sum()))))
        base = np.hstack([V, Q[:, good]])
        for _ in range(2):
            Z = Z - base @ (base.T @ np.asarray(M @ Z))
            Z, MZ, _, zbad, _ = _svqb(M, Z)
        if zbad.any():
            raise NumericalError("block orthonormalisation broke down (the operator has too few directions)")
        Q[:, weak] = Z
        MQ[:, weak] = MZ
    return Q, MQ, h, B


def _dense(K, M, R, MR, k, sigma, projector=None):
    """Dense generalized eigensolve on the M-complement of R (within the projector's range)."""
    Kd = K.toarray()
    Md = M.toarray()
    Z = sla.null_space(MR.T) if R.shape[1] else None
    if projector is not None:
        B = np.asarray(projector(np.eye(K.shape[0]) if Z is None else Z), dtype=float)
        if R.shape[1]:
            B = B - R @ (MR.T @ B)
        Z = sla.orth(B)
    if Z is not None:
        if Z.shape[1] < k:
            raise InputError(f"must be at most {Z.shape[1]} (the dimension of the subspace), got {k}", field="k")
        Kd, Md = Z.T @ Kd @ Z, Z.T @ Md @ Z
    try:
        lam, Y = sla.eigh(0.5 * (Kd + Kd.T), 0.5 * (Md + Md.T))
    except np.linalg.LinAlgError as exc:
        raise NumericalError(f"dense eigensolve failed: {exc}") from None
    idx = np.argsort(np.abs(lam - sigma), kind="stable")[:k]
    idx = idx[np.argsort(lam[idx])]
    lam, Y = lam[idx], Y[:, idx]
    X = Z @ Y if Z is not None else Y
    return lam, X
