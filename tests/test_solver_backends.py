"""The sparse factorisation backends of preprocess/linalg.py: every installed one solves an SPD
system as a block and gives the eigenfrequencies SuperLU gives; backends that are not installed
are skipped (pip install 'flexsid[pardiso]' / 'flexsid[cholmod]' bring them).

Tolerances: the SPD test matrix is the 5-point Laplacian of a 40 x 40 grid plus a diagonal of 1
(condition number about 6e2), so a backward-stable factorisation leaves relative residuals near
eps * cond = 1e-13; 1e-10 leaves a margin of 1e3. Eigenfrequencies: the cantilever of
data/models/stocky_beam_2d.toml (L / h = 5, 40 x 8 quad9, about 2 700 DOFs). Not the slender
paper strip (L / h = 667): there lambda_max / lambda_1 is so large that the Rayleigh quotient
of mode 1 carries round-off of 1e-5 (measured: 1e-5 to 5e-5 apart between backends), which says
nothing about the backend. On the stocky strip the spectrum spans far less, and the frequencies of
two backward-stable factorisations must agree to 1e-8 (docs/solvers.md: 2e-9 even for the
L / h = 40 strip of 3e3 DOFs).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import preprocess.linalg as la
from flexsid.errors import InputError, NumericalError
from preprocess.linalg import Factorization

NAMED = [b for b in la.BACKENDS if b != "auto"]


def _need(backend):
    if not la.backend_available(backend):
        pytest.skip(f"{backend} is not installed ({la.INSTALL.get(backend, '')})")


def spd(m: int = 40) -> sp.csc_matrix:
    T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(m, m))
    return sp.csc_matrix(sp.kronsum(T, T) + sp.eye(m * m))


@pytest.mark.parametrize("backend", NAMED)
def test_spd_block_and_column_solves(backend):
    _need(backend)
    A = spd()
    rng = np.random.default_rng(1)
    B = rng.standard_normal((A.shape[0], 7))
    f = Factorization(A, backend=backend, what="Laplacian")
    assert f.backend == backend and f.provider
    X = f.solve(B)
    assert X.shape == B.shape
    res = np.linalg.norm(A @ X - B, axis=0) / np.linalg.norm(B, axis=0)
    assert res.max() < 1e-10, res
    x = f.solve(B[:, 2])
    assert x.shape == (A.shape[0],)
    np.testing.assert_allclose(x, X[:, 2], rtol=0, atol=1e-12 * np.abs(X[:, 2]).max())
    np.testing.assert_allclose(X, np.linalg.solve(A.toarray(), B), rtol=0, atol=1e-10 * np.abs(X).max())
    assert f.nsolves == 8


def indefinite() -> sp.csc_matrix:
    """spd(20) - 2.7 I: eigenvalues 1 - 2.7 + mu_i + mu_j, mu_k = 2 - 2 cos(k pi / 21), from -1.66
    to 6.26, none nearer 0 than 0.053 (condition number about 120)."""
    return sp.csc_matrix(spd(20) - 2.7 * sp.eye(400))


@pytest.mark.parametrize("backend", NAMED)
def test_indefinite_refused_or_solved(backend):
    """A shift inside the spectrum: PARDISO (mtype 2, Cholesky) refuses; CHOLMOD refuses in its
    supernodal LL^T and factors in its simplicial LDL^T (small matrices), as SuperLU's diagonal
    pivots do; whatever factors must solve."""
    _need(backend)
    A, b = indefinite(), np.ones(400)
    try:
        f = Factorization(A, backend=backend, what="shifted test matrix")
    except NumericalError as exc:
        assert backend != "superlu" and "not positive definite" in str(exc)
        return
    assert backend != "pardiso"
    assert np.linalg.norm(A @ f.solve(b) - b) < 1e-10 * np.linalg.norm(b)


def test_auto_falls_back_where_a_backend_refuses():
    A, b = indefinite(), np.ones(400)
    f = Factorization(A, backend="auto")
    assert f.backend in la.available_backends() and f.backend != "pardiso"
    assert np.linalg.norm(A @ f.solve(b) - b) < 1e-10 * np.linalg.norm(b)


def test_auto_takes_the_first_installed_and_superlu_always_exists():
    avail = la.available_backends()
    assert avail[-1] == "superlu" and avail == [b for b in la.AUTO_ORDER if b in avail]
    assert Factorization(spd(10), backend="auto").backend == avail[0]


def test_missing_backend_is_one_line(monkeypatch):
    monkeypatch.setitem(la._AVAILABLE, "pardiso", lambda: False)
    with pytest.raises(InputError, match=r"pip install 'flexsid\[pardiso\]'") as exc:
        Factorization(spd(10), backend="pardiso")
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError):
        Factorization(spd(10), backend="umfpack")


@pytest.fixture(scope="module")
def strip_model():
    from preprocess.model_file import load_model

    return load_model("stocky_beam_2d")


@pytest.fixture(scope="module")
def superlu_modes(strip_model):
    from preprocess.eigen import solve_modes

    return solve_modes(strip_model, "cantilever", count=8, backend="superlu")


@pytest.mark.parametrize("backend", [b for b in NAMED if b != "superlu"])
def test_same_frequencies_as_superlu(backend, strip_model, superlu_modes):
    _need(backend)
    from preprocess.eigen import solve_modes

    modes = solve_modes(strip_model, "cantilever", count=8, backend=backend)
    assert modes.info["backend"] == backend
    assert superlu_modes.info["backend"] == "superlu"
    np.testing.assert_allclose(modes.frequencies_hz, superlu_modes.frequencies_hz, rtol=1e-8, atol=0)
