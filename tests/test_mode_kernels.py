"""preprocess.mode_kernels: the compiled sign pass equals the numpy expression it replaced.

translation_signs decides the sign of every mode and Ritz vector, and so the signs of J1, Ge and
Ct in every SID: the compiled pass must pick the same row in every case, ties, columns without
translation and NaNs included.
"""

from __future__ import annotations

import numpy as np
import pytest

from preprocess.eigen import SIGN_TIE
from preprocess.mode_kernels import first_largest_rows


def numpy_first_largest_rows(X, rows_on, tie):
    """The expression of preprocess.eigen.translation_signs before the compiled pass."""
    a = np.abs(np.where(rows_on[:, None], X, 0.0))
    return np.argmax(a >= (1.0 - tie) * a.max(axis=0), axis=0)


@pytest.mark.parametrize("order", ["C", "F"])
def test_same_rows_as_numpy(order):
    rng = np.random.default_rng(2)
    n, k = 400, 24
    X = rng.standard_normal((n, k))
    on = rng.random(n) < 0.6
    on[0] = False  # row 0 is a rotation: the fallback row
    r = np.flatnonzero(on)
    X[r[10], 0], X[r[200], 0] = 9.0, -9.0  # exact tie: the first decides
    X[r[11], 1], X[r[150], 1] = 9.0, -9.0 * (1 - 0.5 * SIGN_TIE)  # tie within SIGN_TIE
    X[r[12], 2], X[r[151], 2] = 9.0, -9.0 * (1 - 2.0 * SIGN_TIE)  # not a tie: the larger decides
    X[r[151], 2] = -9.0 * (1 + 2.0 * SIGN_TIE)
    X[on, 3] = 0.0  # no translation at all (a pure rotation field): row 0
    X[5, 4] = np.nan  # a NaN: row 0, as numpy's argmax of an all-False mask
    X[:, 5] = 0.0
    X = np.asarray(X, order=order)
    got = first_largest_rows(X, on, SIGN_TIE)
    ref = numpy_first_largest_rows(X, on, SIGN_TIE)
    assert np.array_equal(got, ref)
    assert got[0] == r[10] and got[1] == r[11] and got[2] == r[151] and got[3] == 0 and got[4] == 0


def test_no_rows_on():
    X = np.random.default_rng(0).standard_normal((10, 3))
    on = np.zeros(10, dtype=bool)
    assert np.array_equal(first_largest_rows(X, on, SIGN_TIE), numpy_first_largest_rows(X, on, SIGN_TIE))
