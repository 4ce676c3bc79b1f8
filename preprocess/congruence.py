"""T^T A T for a sparse constraint basis T, in one compiled pass (:meth:`Reduction.reduce_matrix`).

scipy forms ``(T.T @ A @ T).tocsr()`` as two general sparse products, each converting its operands
between CSR and CSC: on a 1e6-DOF strip that is about 2.5 s per matrix, for a T that is the
identity but for a few hundred tied or held DOFs. :func:`congruence` makes the same matrix row by
row: for column j of T, the row B_j = sum_k t_kj A[k, :] (k ascending), then
row j = sum_i t_il B_j[i] (i ascending). That is the order in which scipy's two products add their
terms, and exact zeros are dropped where scipy drops them, so the result equals scipy's bit for bit
(values, pattern and ordering; tests/test_congruence.py), and nothing downstream (the
factorisation's ordering included) sees a difference.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


@njit(cache=True)
def _congruence(n, nf, a_ptr, a_ind, a_dat, t_ptr, t_ind, t_dat, tc_ptr, tc_ind, tc_dat, cap, index):
    """CSR arrays (indptr, indices, data) of T^T A T: A (n, n) CSR, T (n, nf) CSR, Tc its CSC;
    ``cap`` the first guess of the stored entries (grown as needed); the index arrays of the
    result have the dtype of ``index`` (an empty array)."""
    out_ptr = np.zeros(nf + 1, dtype=index.dtype)
    out_ind = np.empty(cap, dtype=index.dtype)
    out_dat = np.empty(cap)
    b_val = np.zeros(n)  # B_j, dense over the rows of A
    b_on = np.zeros(n, dtype=np.bool_)
    b_list = np.empty(n, dtype=np.int64)
    r_val = np.zeros(nf)  # row j of the result, dense over the columns of T
    r_on = np.zeros(nf, dtype=np.bool_)
    r_list = np.empty(nf, dtype=np.int64)
    nnz = 0
    for j in range(nf):
        nb = 0
        ordered = True  # the indices came in ascending order (a plain column of T): no sort
        for p in range(tc_ptr[j], tc_ptr[j + 1]):  # k ascending (Tc's indices sorted)
            k = tc_ind[p]
            t = tc_dat[p]
            for q in range(a_ptr[k], a_ptr[k + 1]):
                i = a_ind[q]
                if not b_on[i]:
                    b_on[i] = True
                    if nb and i < b_list[nb - 1]:
                        ordered = False
                    b_list[nb] = i
                    nb += 1
                b_val[i] += a_dat[q] * t
        if not ordered:
            b_list[:nb].sort()
        nr = 0
        ordered = True
        for s in range(nb):
            i = b_list[s]
            v = b_val[i]
            b_val[i] = 0.0
            b_on[i] = False
            if v == 0.0:  # scipy's product keeps no exact zeros
                continue
            for q in range(t_ptr[i], t_ptr[i + 1]):
                col = t_ind[q]
                if not r_on[col]:
                    r_on[col] = True
                    if nr and col < r_list[nr - 1]:
                        ordered = False
                    r_list[nr] = col
                    nr += 1
                r_val[col] += t_dat[q] * v
        if not ordered:
            r_list[:nr].sort()
        if nnz + nr > out_ind.size:
            grow = max(2 * out_ind.size, nnz + nr)
            ind2 = np.empty(grow, dtype=index.dtype)
            dat2 = np.empty(grow)
            ind2[:nnz] = out_ind[:nnz]
            dat2[:nnz] = out_dat[:nnz]
            out_ind, out_dat = ind2, dat2
        for s in range(nr):
            col = r_list[s]
            v = r_val[col]
            r_val[col] = 0.0
            r_on[col] = False
            if v != 0.0:
                out_ind[nnz] = col
                out_dat[nnz] = v
                nnz += 1
        out_ptr[j + 1] = nnz
    return out_ptr, out_ind[:nnz], out_dat[:nnz], nnz


def _canonical(X: sp.csr_matrix) -> sp.csr_matrix:
    """X as float64 CSR with sorted, summed indices (a copy only where X is not already)."""
    if X.dtype != np.float64:
        X = X.astype(np.float64)
    if not X.has_canonical_format:
        X = X.copy()
        X.sum_duplicates()
    return X


def congruence(T: sp.spmatrix, A: sp.spmatrix) -> sp.csr_matrix:
    """T^T A T (nf, nf) CSR for A (n, n) and T (n, nf) sparse: scipy's ``(T.T @ A @ T).tocsr()``
    to the bit, sorted indices, no explicit zeros."""
    A = sp.csr_matrix(A)
    T = sp.csr_matrix(T)
    n, nf = T.shape
    if A.shape != (n, n):
        raise ValueError(f"A must be ({n}, {n}) for T of shape {T.shape}, got {A.shape}")
    A, T = _canonical(A), _canonical(T)
    Tc = T.tocsc()
    Tc.sort_indices()
    cap = int(A.nnz + 16 * (T.nnz - min(T.shape)) + 16)  # A's entries, room for the ties' fill
    for index in (np.int32, np.int64):  # int32 indices where they hold the result (scipy's choice)
        ptr, ind, dat, nnz = _congruence(n, nf, A.indptr, A.indices, A.data, T.indptr, T.indices, T.data,
                                         Tc.indptr, Tc.indices, Tc.data, cap, np.empty(0, dtype=index))
        if nnz < 2**31 and nf < 2**31:
            break
    out = sp.csr_matrix((dat, ind, ptr), shape=(nf, nf))
    out.has_sorted_indices = True
    return out
