"""Sparse symmetric factorisations, factor once and solve many right-hand sides.

Backends: ``superlu`` (scipy, always installed: SuperLU with MMD on A^T + A, symmetric mode,
diagonal pivoting) and ``cholmod`` (scikit-sparse, optional, faster and about half the memory).
``auto`` takes CHOLMOD where it is installed, else SuperLU. docs/solvers.md says why.

Solve blocks, not columns, where you can: ``solve(B)`` with B of shape (n, p) runs one sweep
through the factor for all p columns; with SuperLU at 1e5-1e6 DOFs a column then costs 0.35-0.4x
(p = 8-16) of a one-column solve (docs/solvers.md). ``nsolves`` counts columns either way.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexsid.errors import NumericalError

BACKENDS = ("auto", "superlu", "cholmod")


def cholmod_available() -> bool:
    try:
        import sksparse.cholmod  # noqa: F401
    except Exception:
        return False
    return True


class Factorization:
    """A factorised symmetric matrix A; ``solve(b)`` for b of shape (n,) or (n, k)."""

    def __init__(self, A: sp.spmatrix, backend: str = "auto", what: str = "matrix"):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}")
        if backend == "auto":
            backend = "cholmod" if cholmod_available() else "superlu"
        self.backend = backend
        self.n = A.shape[0]
        self.nsolves = 0
        self.nnz = None  # stored factor entries (SuperLU: L and U with supernodal padding)
        A = sp.csc_matrix(A)
        if backend == "cholmod":
            from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

            try:
                self._f = cholesky(A)
            except CholmodNotPositiveDefiniteError as exc:
                raise NumericalError(f"the {what} is not positive definite (singular or unsupported): {exc}") from None
            self._solve = self._f.solve_A
        else:
            try:
                self._f = spla.splu(
                    A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
                )
            except RuntimeError as exc:
                raise NumericalError(f"the {what} is singular: {exc}") from None
            self._solve = self._f.solve
            self.nnz = int(self._f.nnz)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A^-1 b for b of shape (n,) or (n, k) (all k columns in one sweep)."""
        b = np.asarray(b, dtype=float)
        self.nsolves += 1 if b.ndim == 1 else b.shape[1]
        x = self._solve(b)
        if not np.all(np.isfinite(x)):
            raise NumericalError("the solve produced non-finite values: the matrix is singular")
        return x

    def operator(self) -> spla.LinearOperator:
        return spla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve, dtype=float)
