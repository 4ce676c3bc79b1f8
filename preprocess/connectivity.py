"""Connected parts of a model's DOF graph (K's pattern, the ties, the DOFs of each mesh point), by
a compiled union-find over the stored entries (:func:`preprocess.supports.check_connected`).

A nonzero entry of K is an edge (an explicit zero is not); no matrix is formed (the sums that scipy would need to
join K, the ties and the point DOFs into one graph cost three passes over K on 1e6 DOFs).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


@njit(cache=True)
def _find(parent, a):
    root = a
    while parent[root] != root:
        root = parent[root]
    while parent[a] != root:  # path compression
        nxt = parent[a]
        parent[a] = root
        a = nxt
    return root


@njit(cache=True)
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@njit(cache=True)
def _join_rows(parent, indptr, indices, data, rows_of):
    """Join, for each row r of a CSR matrix, every column of a nonzero entry with ``rows_of[r]``
    (the DOF the row stands for; -1: with the row's first such column)."""
    for r in range(indptr.size - 1):
        a = rows_of[r]
        for p in range(indptr[r], indptr[r + 1]):
            if data[p] == 0.0:
                continue
            if a < 0:
                a = indices[p]
            _union(parent, a, indices[p])


@njit(cache=True)
def _join_pairs(parent, a, b):
    for i in range(a.size):
        _union(parent, a[i], b[i])


@njit(cache=True)
def _roots(parent):
    out = np.empty(parent.size, dtype=np.int64)
    for i in range(parent.size):
        out[i] = _find(parent, i)
    return out


def _data(A: sp.csr_matrix) -> np.ndarray:
    """A's stored values as float64 (|value| for complex ones: only zero or not matters)."""
    d = A.data
    return np.abs(d).astype(np.float64) if np.iscomplexobj(d) else d.astype(np.float64, copy=False)


def component_labels(n: int, patterns=(), groups=(), pairs=()) -> tuple[int, np.ndarray]:
    """(number of parts, label (n,)) of the graph on n nodes with an edge for every nonzero entry
    (i, j) of each square sparse matrix in ``patterns``, between all nonzero columns of each row of
    each matrix in ``groups`` (a constraint row ties its DOFs together), and for each (a, b) of the int
    arrays in ``pairs``. Labels number the parts in the order of their lowest node (scipy's
    ``connected_components`` numbering)."""
    parent = np.arange(n, dtype=np.int64)
    for A in patterns:
        A = sp.csr_matrix(A)
        _join_rows(parent, A.indptr.astype(np.int64), A.indices.astype(np.int64), _data(A),
                   np.arange(A.shape[0], dtype=np.int64))
    for G in groups:
        G = sp.csr_matrix(G)
        _join_rows(parent, G.indptr.astype(np.int64), G.indices.astype(np.int64), _data(G),
                   np.full(G.shape[0], -1, dtype=np.int64))
    for a, b in pairs:
        _join_pairs(parent, np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64))
    roots = _roots(parent)
    _, first, inv = np.unique(roots, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return int(first.size), rank[inv]
