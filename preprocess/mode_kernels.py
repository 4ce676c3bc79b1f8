"""Compiled (numba) passes over mode shapes (n, k) that numpy would make in several full-size
temporaries (preprocess/eigen.py)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def first_largest_rows(X, rows_on, tie):
    """(k,) for each column of X (n, k): the first row r with rows_on[r] whose |X[r, c]| is at
    least (1 - tie) times the column's largest |X| over those rows; 0 where there is none (no row
    on, a column of no translation, or a NaN in it: what numpy's argmax over the masked |X| gives)."""
    n, k = X.shape
    big = np.zeros(k)
    nan = np.zeros(k, dtype=np.bool_)
    for r in range(n):
        if rows_on[r]:
            for c in range(k):
                v = abs(X[r, c])
                if v != v:
                    nan[c] = True
                elif v > big[c]:
                    big[c] = v
    level = np.empty(k)
    for c in range(k):
        level[c] = (1.0 - tie) * big[c]
    first = np.zeros(k, dtype=np.int64)
    found = nan | (big == 0.0)  # a NaN column, or one without translation, keeps row 0
    left = k - int(found.sum())
    for r in range(n):
        if left == 0:
            break
        if rows_on[r]:
            for c in range(k):
                if not found[c] and abs(X[r, c]) >= level[c]:
                    first[c] = r
                    found[c] = True
                    left -= 1
    return first
