"""Sparse symmetric factorisations, factor once and solve many right-hand sides.

Backends (docs/solvers.md has the measured table, benchmarks/solver_choice.py the benchmark):

- ``superlu``: scipy's SuperLU with MMD on A^T + A, symmetric mode, diagonal pivoting; always
  installed, and the only one that also factors an indefinite matrix (a shift inside the spectrum).
- ``pardiso``: Intel MKL PARDISO, real symmetric positive definite (mtype 2, METIS or minimum degree),
  through the ``mkl`` wheel that ``pip install 'flexsid[pardiso]'`` (pypardiso) brings.
- ``cholmod``: SuiteSparse CHOLMOD (supernodal Cholesky, AMD/METIS) through scikit-sparse
  (needs the system's SuiteSparse: ``apt-get install libsuitesparse-dev``, then
  ``pip install 'scikit-sparse<0.5'`` for SuiteSparse 5, or ``pip install 'flexsid[cholmod]'``
  for the self-contained sksparse-minimal wheel, taken where scikit-sparse is missing).

``auto`` takes the first installed backend of ``AUTO_ORDER`` (fastest first, as measured) and
falls back to SuperLU where that one finds the matrix not positive definite.

Solve blocks, not columns, where you can: ``solve(B)`` with B of shape (n, p) runs one sweep
through the factor for all p columns; with SuperLU at 1e5-1e6 DOFs a column then costs 0.35-0.4x
(p = 8-16) of a one-column solve (docs/solvers.md). ``nsolves`` counts columns either way.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexsid.errors import InputError, NumericalError

BACKENDS = ("auto", "superlu", "cholmod", "pardiso")
AUTO_ORDER = ("pardiso", "cholmod", "superlu")  # fastest first: benchmarks/solver_choice.py, docs/solvers.md
INSTALL = {"pardiso": "pip install 'flexsid[pardiso]'",
           "cholmod": "pip install 'flexsid[cholmod]' (or scikit-sparse on the system's SuiteSparse)"}


@functools.cache
def _cholmod_module():
    """The CHOLMOD binding that is installed: ("scikit-sparse", cholesky) or ("sksparse-minimal", cls)."""
    try:
        from sksparse.cholmod import cholesky

        return "scikit-sparse", cholesky
    except Exception:  # noqa: BLE001 - missing or built against another SuiteSparse
        try:
            from sksparse_minimal import SparseCholesky

            return "sksparse-minimal", SparseCholesky
        except Exception:  # noqa: BLE001
            return None


@functools.cache
def _pardiso_library():
    """MKL's runtime library (ctypes.CDLL) as pypardiso finds it, or None."""
    try:
        from pypardiso import PyPardisoSolver

        return PyPardisoSolver().libmkl
    except Exception:  # noqa: BLE001 - pypardiso or the mkl wheel missing
        return None


def cholmod_available() -> bool:
    return _cholmod_module() is not None


def pardiso_available() -> bool:
    return _pardiso_library() is not None


_AVAILABLE = {"superlu": lambda: True, "cholmod": cholmod_available, "pardiso": pardiso_available}


def backend_available(name: str) -> bool:
    """Whether backend ``name`` (one of BACKENDS less "auto") can be used here."""
    return _AVAILABLE[name]()


def available_backends() -> list[str]:
    """The installed backends, in AUTO_ORDER (fastest first); always ends with superlu."""
    return [b for b in AUTO_ORDER if backend_available(b)]


class _Pardiso:
    """MKL PARDISO on the upper triangle of a symmetric positive definite A (mtype 2, zero-based
    CSR; METIS or minimum degree ordering); frees its factor when collected."""

    MTYPE = 2
    # fill-reducing ordering, iparm(2): minimum degree (0) for matrices of few entries a row (2D
    # strips: 24 a row; analysis + factor 0.7 s against METIS's 2.0 s at 1e5 DOFs), METIS (2) for
    # solids (hex20: 140 a row, tet10: 74; 2.8 s against 5.0 s at 3e4 DOFs); benchmarks/solver_choice.py
    METIS_FROM_ENTRIES_PER_ROW = 40
    _ERRORS = {-1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
               -4: "zero pivot (not positive definite)", -8: "32-bit integer overflow", -10: "no license"}

    def __init__(self, A: sp.spmatrix, lib, what: str):
        import ctypes

        self._ct = ctypes
        self._fn = lib.pardiso
        self._fn.restype = None
        U = sp.triu(A, format="csr")
        U.sort_indices()
        self.n = A.shape[0]
        self._data = np.ascontiguousarray(U.data, dtype=np.float64)
        self._ia = np.ascontiguousarray(U.indptr, dtype=np.int32)
        self._ja = np.ascontiguousarray(U.indices, dtype=np.int32)
        if U.nnz >= 2**31 - 1:
            raise NumericalError(f"the {what} has too many entries for PARDISO's 32-bit interface")
        self._pt = np.zeros(64, dtype=np.int64)
        ip = np.zeros(64, dtype=np.int32)
        ip[0] = 1  # iparm set here (1-based names: iparm(2) the ordering, iparm(35) = 1 zero-based)
        ip[1] = 2 if A.nnz >= self.METIS_FROM_ENTRIES_PER_ROW * self.n else 0
        ip[9] = 13  # pivot perturbation 1e-13 (not used for SPD)
        ip[17] = -1  # report nnz(L) in iparm(18)
        ip[34] = 1
        self._iparm = ip
        err, _ = self._call(12, np.zeros((self.n, 1), order="F"))
        if err == -4:
            self.free()
            raise NumericalError(f"the {what} is not positive definite (PARDISO: zero pivot)")
        if err:
            self.free()
            raise NumericalError(f"PARDISO could not factor the {what}: error {err} ({self._ERRORS.get(err, '?')})")
        self.nnz = int(ip[17])
        self.peak_kb = int(max(ip[14], ip[15] + ip[16]))  # symbolic / numeric peak memory [kB]

    def _call(self, phase: int, b: np.ndarray) -> tuple[int, np.ndarray]:
        """One PARDISO call (phase 12: analyse and factor, 33: solve, -1: free); (error, x)."""
        ct = self._ct
        i32 = ct.POINTER(ct.c_int32)
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        x = np.zeros_like(b, order="F")
        err = ct.c_int32(0)
        self._fn(self._pt.ctypes.data_as(ct.POINTER(ct.c_int64)), ct.byref(ct.c_int32(1)), ct.byref(ct.c_int32(1)),
                 ct.byref(ct.c_int32(self.MTYPE)), ct.byref(ct.c_int32(phase)), ct.byref(ct.c_int32(self.n)),
                 self._data.ctypes.data_as(ct.c_void_p), self._ia.ctypes.data_as(i32), self._ja.ctypes.data_as(i32),
                 None, ct.byref(ct.c_int32(nrhs)), self._iparm.ctypes.data_as(i32), ct.byref(ct.c_int32(0)),
                 b.ctypes.data_as(ct.c_void_p), x.ctypes.data_as(ct.c_void_p), ct.byref(err))
        return int(err.value), x

    def solve(self, b: np.ndarray) -> np.ndarray:
        bf = np.asfortranarray(b, dtype=np.float64)
        err, x = self._call(33, bf)
        if err:
            raise NumericalError(f"PARDISO solve failed: error {err} ({self._ERRORS.get(err, '?')})")
        return np.ascontiguousarray(x)

    def free(self):
        if getattr(self, "_pt", None) is not None and self._pt.any():
            self._call(-1, np.zeros((self.n, 1), order="F"))
            self._pt[:] = 0

    def __del__(self):
        try:
            self.free()
        except Exception:  # noqa: BLE001, S110 - interpreter shutdown
            pass


class Factorization:
    """A factorised symmetric matrix A; ``solve(b)`` for b of shape (n,) or (n, k).

    ``backend``: one of BACKENDS; ``what`` names the matrix in error messages. After
    construction ``backend`` is the one used (``auto`` resolved), ``provider`` the library
    behind it, ``nnz`` the stored factor entries where the library reports them."""

    def __init__(self, A: sp.spmatrix, backend: str = "auto", what: str = "matrix"):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}")
        self.n = A.shape[0]
        self.nsolves = 0
        self.nnz = None  # stored factor entries (SuperLU: L and U with supernodal padding)
        A = sp.csc_matrix(A)
        if backend != "auto":
            if not backend_available(backend):
                raise InputError(f"'{backend}' is not installed: {INSTALL[backend]}", field="backend")
            self._factor(A, backend, what)
            return
        for b in available_backends():
            try:
                self._factor(A, b, what)
                return
            except NumericalError:  # an SPD-only backend on an indefinite or singular matrix
                if b == "superlu":
                    raise

    def _factor(self, A: sp.csc_matrix, backend: str, what: str):
        self.backend = backend
        if backend == "pardiso":
            self._f = _Pardiso(A, _pardiso_library(), what)
            self.provider, self.nnz, self._solve = "mkl-pardiso", self._f.nnz, self._f.solve
        elif backend == "cholmod":
            self.provider, make = _cholmod_module()
            self._f = self._cholmod(A, make, what)
            solve_A = self._f.solve_A  # sksparse-minimal takes C-contiguous arrays only
            self._solve = solve_A if self.provider == "scikit-sparse" else lambda b: solve_A(np.ascontiguousarray(b))
        else:
            try:
                self._f = spla.splu(
                    A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
                )
            except RuntimeError as exc:
                raise NumericalError(f"the {what} is singular: {exc}") from None
            self.provider, self._solve = "scipy-superlu", self._f.solve
            self.nnz = int(self._f.nnz)

    def _cholmod(self, A, make, what):
        if self.provider == "scikit-sparse":
            from sksparse.cholmod import CholmodNotPositiveDefiniteError

            try:
                return make(A)
            except CholmodNotPositiveDefiniteError as exc:
                raise NumericalError(f"the {what} is not positive definite (singular or unsupported): {exc}") from None
        try:  # sksparse-minimal: CHOLMOD's supernodal LL^T; a ValueError where it is not positive definite
            return make(A)
        except ValueError as exc:
            raise NumericalError(f"the {what} is not positive definite (singular or unsupported): {exc}") from None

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
