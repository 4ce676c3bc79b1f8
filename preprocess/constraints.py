"""Linear homogeneous constraints G x = 0 turned into a basis x = T y of the admissible space.

Supports (a DOF held), interface ties of 2D reference nodes (rigid or averaging) and custom
multi-point constraints are all rows of G. Each constraint involves a few DOFs, so G is
sparse with few nonzero columns; a column-pivoted QR of that dense block picks the dependent
DOFs, drops redundant rows, and gives x_D = -R11^-1 R12 x_rest. T is the identity on the
independent DOFs plus that small block, so T^T K T stays as sparse as K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .congruence import congruence


@dataclass
class Reduction:
    """x = T y: ``independent`` DOFs keep their values; ``dependent`` ones follow from them."""

    T: sp.csr_matrix  # (n, n - r)
    independent: np.ndarray  # (n - r,) global DOF indices forming y
    dependent: np.ndarray  # (r,) global DOF indices eliminated
    n: int

    @property
    def nfree(self) -> int:
        return self.T.shape[1]

    def reduce_matrix(self, A: sp.spmatrix) -> sp.csr_matrix:
        """T^T A T, sparse (a real A: one compiled pass, :func:`preprocess.congruence.congruence`,
        equal to scipy's two sparse products to the bit)."""
        if self.dependent.size == 0:
            return sp.csr_matrix(A)
        if self._is_selection:
            idx = self.independent
            return sp.csr_matrix(A)[idx][:, idx].tocsr()
        T = self.T
        if np.issubdtype(A.dtype, np.floating) or np.issubdtype(A.dtype, np.integer):
            return congruence(T, A)
        return (T.T @ sp.csr_matrix(A) @ T).tocsr()

    def reduce_vector(self, f: np.ndarray) -> np.ndarray:
        """T^T f for f of shape (n,) or (n, k)."""
        return self.T.T @ f

    def expand(self, y: np.ndarray) -> np.ndarray:
        """T y: full-length field(s) from the independent values."""
        return self.T @ y

    def restrict(self, x: np.ndarray) -> np.ndarray:
        """y with T y = x for an admissible x (the independent entries)."""
        return x[self.independent]

    @property
    def _is_selection(self) -> bool:
        return self.T.nnz == self.nfree


def build_reduction(G: sp.spmatrix | None, n: int, tol: float = 1e-10) -> Reduction:
    """Basis T of {x : G x = 0} for a sparse (m, n) constraint matrix G (rows may be redundant)."""
    if G is None or G.shape[0] == 0 or G.nnz == 0:
        eye = sp.identity(n, format="csr")
        return Reduction(eye, np.arange(n), np.zeros(0, dtype=int), n)
    G = sp.csr_matrix(G)
    G.eliminate_zeros()
    cols = np.unique(G.indices)
    rows = np.unique(G.nonzero()[0])
    Gd = G[rows][:, cols].toarray()
    # scale rows so that lever-arm rows and unit rows weigh the same
    Gd /= np.abs(Gd).max(axis=1, keepdims=True)
    Q, R, P = sla.qr(Gd, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    r = int(np.sum(diag > tol * max(diag[0], 1e-300))) if diag.size else 0
    dep_local = P[:r]
    rest_local = P[r:]
    dependent = cols[dep_local]
    rest = cols[rest_local]
    # x_D = C x_rest
    C = -sla.solve_triangular(R[:r, :r], R[:r, r:]) if rest_local.size else np.zeros((r, 0))
    C[np.abs(C) < 1e-14 * max(1.0, np.abs(C).max(initial=0.0))] = 0.0

    is_dep = np.zeros(n, dtype=bool)
    is_dep[dependent] = True
    independent = np.flatnonzero(~is_dep)
    col_of = -np.ones(n, dtype=np.int64)
    col_of[independent] = np.arange(independent.size)

    # identity part
    ri = [independent]
    ci = [np.arange(independent.size)]
    vi = [np.ones(independent.size)]
    # dependent rows: x_D = C x_rest (rest columns are all independent)
    if C.size:
        dr, rc = np.nonzero(C)
        ri.append(dependent[dr])
        ci.append(col_of[rest[rc]])
        vi.append(C[dr, rc])
    T = sp.csr_matrix(
        (np.concatenate(vi), (np.concatenate(ri), np.concatenate(ci))), shape=(n, independent.size)
    )
    return Reduction(T, independent, dependent, n)


def dof_constraints(dofs: np.ndarray, n: int) -> sp.csr_matrix:
    """Rows x_d = 0 for each DOF index in ``dofs``."""
    dofs = np.asarray(dofs, dtype=np.int64).ravel()
    return sp.csr_matrix((np.ones(dofs.size), (np.arange(dofs.size), dofs)), shape=(dofs.size, n))


def stack(*blocks: sp.spmatrix | None, n: int) -> sp.csr_matrix:
    """Stack constraint blocks (None entries skipped) into one (m, n) matrix."""
    parts = [sp.csr_matrix(b) for b in blocks if b is not None and b.shape[0] > 0]
    if not parts:
        return sp.csr_matrix((0, n))
    return sp.vstack(parts, format="csr")
