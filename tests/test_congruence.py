"""preprocess.congruence: T^T A T in one compiled pass equals scipy's two sparse products to the bit.

The reduction of every constrained model goes through it (Reduction.reduce_matrix), so the claim is
exact equality of values, pattern and index order with ``(T.T @ A @ T).tocsr()``: nothing downstream,
the factorisation's fill-reducing ordering included, may see a difference.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from preprocess.congruence import congruence
from preprocess.constraints import build_reduction
from preprocess.model_file import load_model
from preprocess.supports import make_support, stack, support_constraints


def _scipy(T, A):
    return (T.T @ sp.csr_matrix(A) @ T).tocsr()


def _assert_bit_equal(got, ref):
    ref = ref.copy()
    ref.sort_indices()
    assert got.shape == ref.shape
    assert np.array_equal(got.indptr, ref.indptr)
    assert np.array_equal(got.indices, ref.indices)
    assert np.array_equal(got.data, ref.data)  # exact: zero tolerance
    assert got.has_sorted_indices


def _model_reduction(name, overrides=None, support="cantilever"):
    model = load_model(name, overrides or {})
    G = stack(model.constraints, support_constraints(model, make_support(model, support)), n=model.ndof)
    return model, build_reduction(G, model.ndof)


@pytest.mark.parametrize("name, overrides, support", [
    ("paper_beam_2d", {"discretisation.elements_x": 40, "discretisation.elements_y": 4}, "cantilever"),
    ("paper_beam_2d", {"discretisation.elements_x": 40, "discretisation.elements_y": 4}, "simply-supported"),
    ("l_bracket", None, "cantilever"),
    ("bracket3d", None, "cantilever"),
])
def test_model_reductions_equal_scipy(name, overrides, support):
    model, red = _model_reduction(name, overrides, support)
    assert not red._is_selection  # the tied masters make T more than a selection
    for A in (model.K, model.M):
        _assert_bit_equal(congruence(red.T, A), _scipy(red.T, A))
        _assert_bit_equal(red.reduce_matrix(A), _scipy(red.T, A))


def test_random_dense_ties_and_cancellation():
    """Rows of T with many entries in any order (the accumulator's sort), entries of A that cancel
    to exact zeros (dropped, as scipy drops them), an unsymmetric A."""
    rng = np.random.default_rng(3)
    n, nf = 300, 260
    T = sp.random(n, nf, density=0.02, random_state=rng, format="csr") + sp.eye(n, nf, format="csr")
    A = sp.random(n, n, density=0.05, random_state=rng, format="csr")
    A = A + sp.eye(n)
    _assert_bit_equal(congruence(T, A), _scipy(T, A))
    # exact cancellation: columns 0 and 1 of T are equal and A is antisymmetric on them
    A2 = sp.lil_matrix((4, 4))
    A2[0, 1], A2[1, 0], A2[2, 2], A2[3, 0] = 1.5, -1.5, 2.0, 0.25
    T2 = sp.csr_matrix(np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    got, ref = congruence(T2, A2), _scipy(T2, sp.csr_matrix(A2))
    _assert_bit_equal(got, ref)
    assert got[0, 0] == 0.0 and got.nnz == ref.nnz  # the cancelled entry is not stored


def test_unsorted_inputs_are_not_modified():
    rng = np.random.default_rng(5)
    A = sp.random(50, 50, density=0.2, random_state=rng, format="csr") + sp.eye(50)
    T = sp.random(50, 40, density=0.1, random_state=rng, format="csr") + sp.eye(50, 40)
    A, T = sp.csr_matrix(A), sp.csr_matrix(T)
    # reverse each row's entries: unsorted, still canonical otherwise
    for X in (A, T):
        for r in range(X.shape[0]):
            s = slice(X.indptr[r], X.indptr[r + 1])
            X.indices[s], X.data[s] = X.indices[s][::-1].copy(), X.data[s][::-1].copy()
        X.has_sorted_indices = False
    before = A.indices.copy()
    got = congruence(T, A)
    assert np.array_equal(A.indices, before)
    ref = _scipy(sp.csr_matrix(T.toarray()), sp.csr_matrix(A.toarray()))
    assert np.allclose(got.toarray(), ref.toarray(), rtol=1e-14, atol=0)


def test_shape_mismatch_is_one_line():
    with pytest.raises(ValueError, match=r"A must be \(5, 5\)"):
        congruence(sp.eye(5, 4, format="csr"), sp.eye(4, format="csr"))
