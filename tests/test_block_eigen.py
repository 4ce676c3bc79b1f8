"""Block shift-invert Krylov-Schur (preprocess/block_eigen.py) against scipy eigsh on small
plane-stress strips, and the factorisation it runs on (preprocess/linalg.py).

Residual check: ||K x - lam M x|| / ||K x|| below 1e-8 for every mode whose round-off floor
eps || |K| |x| || / ||K x|| allows it (floor < 1e-9), and within 10x of the floor for all. On a
strip of a few thousand DOFs the first bending mode's floor is about 2e-7 (lambda_max / lambda_1
~ 3e9): no double-precision vector gets below it, eigsh's residual sits there too.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementQuad2, ElementVector, MeshQuad, asm
from skfem.helpers import dot

from flexsid.errors import InputError, NumericalError
from preprocess.block_eigen import block_shift_invert, default_block_size
from preprocess.linalg import Factorization

L, H, E, NU, RHO, T = 2.0, 0.05, 7.0e10, 0.3, 8400.0, 0.2


def _plane_stress(u, v, w):
    lam, mu = E * NU / (1 - NU**2), E / (2 * (1 + NU))
    ux, uy, vx, vy = u.grad[0], u.grad[1], v.grad[0], v.grad[1]
    div_u, div_v = ux[0] + uy[1], vx[0] + vy[1]
    return T * (lam * div_u * div_v + mu * (2 * ux[0] * vx[0] + 2 * uy[1] * vy[1] + (ux[1] + uy[0]) * (vx[1] + vy[0])))


def strip(nx, ny):
    """K, M (full strip, 9-node quads, intorder 4: exact on rectangles) and the DOF locations."""
    m = MeshQuad.init_tensor(np.linspace(0, L, nx + 1), np.linspace(-H / 2, H / 2, ny + 1))
    basis = Basis(m, ElementVector(ElementQuad2()), intorder=4)
    K = asm(BilinearForm(_plane_stress), basis)
    M = asm(BilinearForm(lambda u, v, w: RHO * T * dot(u, v)), basis)
    iu, iv = basis.split_indices()
    return K.tocsr(), M.tocsr(), basis.doflocs, iu, iv


@pytest.fixture(scope="module")
def cantilever():
    K, M, loc, _, _ = strip(80, 4)
    free = np.flatnonzero(~np.isclose(loc[0], 0.0))
    return K[free][:, free].tocsr(), M[free][:, free].tocsr()


@pytest.fixture(scope="module")
def free_strip():
    K, M, loc, iu, iv = strip(60, 4)
    R = np.zeros((K.shape[0], 3))
    R[iu, 0] = 1.0
    R[iv, 1] = 1.0
    R[iu, 2] = -loc[1, iu]
    R[iv, 2] = loc[0, iv]
    G = R.T @ (M @ R)  # M-orthonormalise the rigid fields
    R = sla.solve_triangular(np.linalg.cholesky(G), R.T, lower=True).T
    return K, M, R


def residuals(K, M, lam, X):
    KX = K @ X
    res = np.linalg.norm(KX - (M @ X) * lam, axis=0) / np.linalg.norm(KX, axis=0)
    floor = np.finfo(float).eps * np.linalg.norm(abs(K) @ np.abs(X), axis=0) / np.linalg.norm(KX, axis=0)
    return res, floor


def check_pairs(K, M, lam, X, lam_ref, k):
    assert lam.shape == (k,) and X.shape == (K.shape[0], k)
    assert np.all(np.diff(lam) >= 0)
    np.testing.assert_allclose(lam, lam_ref, rtol=1e-8, atol=0)
    res, floor = residuals(K, M, lam, X)
    assert np.all(res <= np.maximum(1e-8, 10 * floor)), (res, floor)
    assert np.all(res[floor < 1e-9] < 1e-8), (res, floor)  # 1e-8 wherever round-off allows it
    assert np.abs(X.T @ (M @ X) - np.eye(k)).max() < 1e-10


def test_cantilever_30_modes_equal_eigsh(cantilever):
    K, M = cantilever
    k = 30
    ref = np.sort(spla.eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM", return_eigenvectors=False))
    fac = Factorization(K, backend="superlu")
    info = {}
    lam, X = block_shift_invert(K, M, k, 0.0, factorization=fac, info=info)
    check_pairs(K, M, lam, X, ref, k)
    assert info["solves"] == fac.nsolves and info["block_size"] == default_block_size(k)
    assert info["ritz_relative_residual"] <= 1e-10
    # only the first bending mode (floor ~2e-7 here) stays above 1e-8, as eigsh's does
    res, _ = residuals(K, M, lam, X)
    assert np.sum(res < 1e-8) >= k - 1


def test_free_free_rigid_modes_deflated(free_strip):
    K, M, R = free_strip
    k = 30
    lam1 = (4.730 / L) ** 4 * E * (T * H**3 / 12) / (RHO * T * H)  # Euler-Bernoulli free-free estimate
    sigma = -0.05 * lam1
    ref = np.sort(spla.eigsh(K.tocsc(), k=k + 3, M=M.tocsc(), sigma=sigma, which="LM", return_eigenvectors=False))
    assert np.all(np.abs(ref[:3]) < 1e-6 * ref[3])  # eigsh finds the 3 rigid modes first
    lam, X = block_shift_invert(K, M, k, sigma, deflate=R)
    check_pairs(K, M, lam, X, ref[3:], k)
    assert np.abs(R.T @ (M @ X)).max() < 1e-10


def test_deflation_is_orthonormalised_here(free_strip):
    """Unnormalised rigid fields give the same modes (they are M-orthonormalised inside)."""
    K, M, R = free_strip
    sigma = -2000.0
    lam_a, X_a = block_shift_invert(K, M, 6, sigma, deflate=R)
    lam_b, _ = block_shift_invert(K, M, 6, sigma, deflate=R @ np.array([[2.0, 0, 0], [1.0, 3.0, 0], [0, 0.5, 7.0]]))
    np.testing.assert_allclose(lam_a, lam_b, rtol=1e-10)


@pytest.mark.parametrize("p, basis", [(1, 40), (4, 24), (3, 30), (16, None)])
def test_block_sizes_and_restarts(cantilever, p, basis):
    """Small bases force thick restarts; every block size gives the same pairs."""
    K, M = cantilever
    k = 10
    ref = np.sort(spla.eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM", return_eigenvectors=False))
    info = {}
    lam, X = block_shift_invert(K, M, k, 0.0, block_size=p, max_basis=basis, info=info)
    check_pairs(K, M, lam, X, ref, k)
    if basis is not None and basis <= 30:
        assert info["restarts"] >= 1


def test_projector_keeps_to_a_symmetric_subspace():
    """With the bending (antisymmetric in y) projector of a symmetric cantilever strip, the pairs
    are the bending ones of the full spectrum, and they stay in the subspace."""
    K, M, loc, iu, iv = strip(60, 4)
    free = np.flatnonzero(~np.isclose(loc[0], 0.0))
    K, M, loc = K[free][:, free].tocsr(), M[free][:, free].tocsr(), loc[:, free]
    comp = np.zeros(free.size, int)
    comp[np.isin(free, iv)] = 1
    key = {(round(x, 9), round(y, 9), c): i for i, (x, y, c) in enumerate(zip(loc[0], loc[1], comp))}
    mirror = np.array([key[(round(x, 9), round(-y, 9) + 0.0, c)] for x, y, c in zip(loc[0], loc[1], comp)])
    sign = np.where(comp == 0, 1.0, -1.0)  # (S u)(x, y) = (u_x, -u_y)(x, -y)

    def bending(Y):
        return 0.5 * (Y - sign[:, None] * Y[mirror] if Y.ndim == 2 else Y - sign * Y[mirror])

    full = np.sort(spla.eigsh(K.tocsc(), k=30, M=M.tocsc(), sigma=0.0, which="LM", return_eigenvectors=False))
    lam, X = block_shift_invert(K, M, 12, 0.0, projector=bending)
    assert np.abs(bending(X) - X).max() < 1e-10 * np.abs(X).max()
    res, floor = residuals(K, M, lam, X)
    # each lambda matches one of the full spectrum to 1e-8, or to 10x its round-off floor where that
    # is larger: K x of any double vector carries eps || |K| |x| || (first bending mode here: ~1e-7,
    # where eigsh and a dense eigh differ by 1.2e-7 too)
    assert np.all(np.min(np.abs(lam[:, None] / full[None, :] - 1), axis=1) < np.maximum(1e-8, 10 * floor))
    assert np.all(res <= np.maximum(1e-8, 10 * floor))
    assert np.all(res[floor < 1e-9] < 1e-8)


def test_static_cases_share_the_factorisation(cantilever):
    K, M = cantilever
    fac = Factorization(K, backend="superlu")
    block_shift_invert(K, M, 8, 0.0, factorization=fac)
    n0 = fac.nsolves
    F = np.random.default_rng(0).standard_normal((K.shape[0], 6))
    U = fac.solve(F)
    assert fac.nsolves == n0 + 6
    np.testing.assert_allclose(U, spla.spsolve(K.tocsc(), F), rtol=1e-6, atol=1e-12 * np.abs(U).max())


def test_small_problem_uses_dense_path():
    K, M, loc, _, _ = strip(12, 2)
    free = np.flatnonzero(~np.isclose(loc[0], 0.0))
    K, M = K[free][:, free], M[free][:, free]
    info = {}
    lam, X = block_shift_invert(K, M, 5, 0.0, info=info)
    ref = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 4])
    assert info["method"] == "dense"
    np.testing.assert_allclose(lam, ref, rtol=1e-7)  # two dense solves differ by ~1e-8 on mode 1 already
    assert np.abs(X.T @ (M @ X) - np.eye(5)).max() < 1e-10


def test_bad_input_and_no_convergence(cantilever):
    K, M = cantilever
    with pytest.raises(InputError):
        block_shift_invert(K, M, 0, 0.0)
    with pytest.raises(InputError):
        block_shift_invert(K, M, K.shape[0] + 1, 0.0)
    with pytest.raises(NumericalError):
        block_shift_invert(K, M, 10, 0.0, block_size=2, max_basis=16, maxiter=0)


def test_factorization_contract():
    A = sp.csr_matrix(np.array([[4.0, 1, 0], [1, 3, 1], [0, 1, 2]]))
    fac = Factorization(A, backend="superlu")
    assert fac.backend == "superlu"
    b = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(A @ fac.solve(b), b)
    B = np.arange(12.0).reshape(3, 4)
    np.testing.assert_allclose(A @ fac.solve(B), B, atol=1e-12)
    assert fac.nsolves == 5
    with pytest.raises(NumericalError):
        Factorization(sp.csr_matrix(np.array([[1.0, 0], [0, 0]])), backend="superlu")
    with pytest.raises(ValueError):
        Factorization(A, backend="umfpack")
