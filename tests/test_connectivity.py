"""preprocess.connectivity: the union-find parts of the DOF graph equal scipy's connected_components
on the matrix that check_connected used to form (|K| + the point-DOF pairs + |G|^T |G|), labels
numbered the same way (by each part's lowest DOF)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from preprocess.connectivity import component_labels
from preprocess.model_file import load_model


def _scipy_parts(K, G=None, pairs=()):
    A = abs(sp.csr_matrix(K))
    A.eliminate_zeros()
    for a, b in pairs:
        A = A + sp.csr_matrix((np.ones(len(a)), (a, b)), shape=A.shape)
    if G is not None:
        Ga = abs(sp.csr_matrix(G))
        A = A + Ga.T @ Ga
    return connected_components(A, directed=False)


@pytest.mark.parametrize("seed", range(6))
def test_random_graphs_with_zeros_ties_and_pairs(seed):
    rng = np.random.default_rng(seed)
    n = 200
    K = sp.random(n, n, density=0.004, random_state=rng, format="csr")
    K = K + K.T + sp.eye(n)
    K = sp.csr_matrix(K)
    K.data[rng.random(K.nnz) < 0.2] = 0.0  # explicit zeros: no edge
    G = sp.random(4, n, density=0.01, random_state=rng, format="csr")
    a = rng.integers(0, n, 5)
    pairs = [(a, rng.integers(0, n, 5))]
    ref_n, ref = _scipy_parts(K, G, pairs)
    got_n, got = component_labels(n, patterns=[K], groups=[G], pairs=pairs)
    assert got_n == ref_n > 1
    assert np.array_equal(got, ref)


@pytest.mark.parametrize("name", ["paper_beam_2d", "l_bracket", "bracket3d", "space_frame"])
def test_shipped_models_are_one_part(name):
    m = load_model(name)
    pairs = []
    if m.point_dofs is not None:
        pd = m.point_dofs
        for c in range(pd.shape[1] - 1):
            ok = (pd[:, c] >= 0) & (pd[:, c + 1] >= 0)
            pairs.append((pd[ok, c], pd[ok, c + 1]))
    G = m.constraints if m.constraints is not None and m.constraints.shape[0] else None
    n, labels = component_labels(m.ndof, patterns=[m.K], groups=[G] if G is not None else [], pairs=pairs)
    ref_n, ref = _scipy_parts(m.K, G, pairs)
    assert n == ref_n == 1 and np.array_equal(labels, ref)
