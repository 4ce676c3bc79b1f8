"""The vectorised plane2d section cuts, K_G projections and scalar assembly against the loops and
the scipy assembly they replaced (preprocess/plane2d.py, reducer/frames.py, reducer/stress.py).

The vectorised cuts make the same floating-point operations in the same order as the reference
below (kept here as it was in preprocess/plane2d.py), so those numbers must agree bit for bit; the
compiled K_G projections sum in their own order and agree to round-off. A tip-loaded cantilever checks the cut's
physics against statics (the nodal cut is in equilibrium with the load to round-off).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from preprocess.model_file import load_model
from preprocess.supports import make_support
from reducer import stress
from reducer.frames import frame_origin, stiffening_loads, stiffening_projections
from preprocess.statics import StaticSolver


def cut_nodal_loop(fam, U, xq, side):
    """The station-by-station free-body cut that :meth:`PlaneFamily._cut_nodal` replaced."""
    space = fam.space
    out = np.zeros((3, xq.size, U.shape[1]))
    for i, x0 in enumerate(xq):
        cut = space.dofs_near_x(x0)
        right, left = space.cells_touching(x0)
        if side == "right":
            use, sign = (right, -1.0) if right.size else (left, 1.0)
        else:
            use, sign = (left, 1.0) if left.size else (right, -1.0)
        fx, fy = space.element_forces(U, use, fam.lam, fam.mu, fam.t)
        ed = space.element_dofs[:, use]
        on = np.isin(ed, cut)[:, :, None]
        dxs = (space.doflocs[0, ed] - x0)[:, :, None]
        dys = (space.doflocs[1, ed] - space.cut_centroid_y(x0))[:, :, None]
        out[0, i] = sign * (on * fx).sum(axis=(0, 1))
        out[1, i] = sign * (on * fy).sum(axis=(0, 1))
        out[2, i] = sign * (on * (dxs * fy - dys * fx)).sum(axis=(0, 1))
    return out


def scipy_scalar_csr(space, local):
    """The COO to CSR assembly that :meth:`PlaneSpace.scalar_csr` replaced."""
    ed = space.element_dofs
    nel, nb = ed.shape[1], ed.shape[0]
    rows = np.broadcast_to(ed.T[:, :, None], (nel, nb, nb)).ravel()
    cols = np.broadcast_to(ed.T[:, None, :], (nel, nb, nb)).ravel()
    return sp.csr_matrix((np.asarray(local).ravel(), (rows, cols)), shape=(space.N, space.N))


MODELS = {
    "quad9": ("paper_beam_2d", {"discretisation.elements_x": 24, "discretisation.elements_y": 2}),
    "quad8": ("paper_beam_2d", {"discretisation.elements_x": 16, "discretisation.elements_y": 4,
                                "discretisation.element": "quad8"}),
    "tri6": ("paper_beam_2d", {"discretisation.elements_x": 16, "discretisation.element": "tri6"}),
    "stocky": ("stocky_beam_2d", {}),
    "l_bracket": ("l_bracket", {}),  # an imported mesh: cells of several sizes meet at the cuts
}


@pytest.fixture(scope="module", params=list(MODELS))
def model(request):
    name, over = MODELS[request.param]
    return load_model(name, over) if over else load_model(name)


def _fields(model, k=5, seed=3):
    return np.random.default_rng(seed).standard_normal((model.ndof, k))


def test_nodal_cuts_equal_the_station_loop_bit_for_bit(model):
    fe = model.fe
    U = _fields(model)[: 2 * fe.N]
    x = fe.stations()
    xq = x[fe.space.is_cut_line(x)]
    assert xq.size >= 3
    for side in ("right", "left"):
        got = np.array(fe._cut_nodal(U, xq, side))
        assert np.array_equal(got, cut_nodal_loop(fe, U, xq, side)), side


def test_nodal_cuts_in_small_chunks_equal_the_loop(model, monkeypatch):
    """Chunks of a few stations (as on a 1e6-DOF strip) change nothing."""
    import preprocess.plane2d as p2

    monkeypatch.setattr(p2, "CUT_CHUNK_CELLS", 7)
    fe = model.fe
    U = _fields(model, 3)[: 2 * fe.N]
    x = fe.stations()
    xq = x[fe.space.is_cut_line(x)]
    got = fe._cut_nodal_sides(U, xq, ("left", "right"))
    for side in ("left", "right"):
        assert np.array_equal(np.array(got[side]), cut_nodal_loop(fe, U, xq, side)), side


def test_both_sides_at_once_equal_one_side_at_a_time(model):
    Se = _fields(model)
    x = stress.stations(model)
    both = model.fe.section_forces_sides(Se, x)
    for side in ("left", "right"):
        one = model.section_forces(Se, xq=x, side=side)
        for k in ("N", "Q", "M"):
            assert np.array_equal(both[side][k], one[k]), (side, k)


def test_geometric_projections_equal_the_assembled_product(model):
    rng = np.random.default_rng(5)
    U, Se = rng.standard_normal((model.ndof, 2)), rng.standard_normal((model.ndof, 6))
    got = model.fe.geometric_projections(U, Se)
    for j in range(2):
        KG = model.geometric_stiffness(u=U[:, j])
        want = Se.T @ (KG @ Se)
        bound = 1e-12 * (abs(Se).T @ (abs(KG) @ abs(Se)))  # round-off of sums in another order
        assert np.all(np.abs(got[j] - want) <= bound)


def test_stiffening_projections_take_the_family_path_unchanged(model, monkeypatch):
    """reducer.frames.stiffening_projections gives the same G with and without the family's
    projection (the generic path assembles K_G per load), to round-off."""
    solver = StaticSolver(model, make_support(model, "cantilever"))
    loads = stiffening_loads(model, frame_origin(model, "root"))
    Se = _fields(model, 4, seed=8)
    fast, _ = stiffening_projections(model, solver, Se, loads)
    monkeypatch.setattr(model.fe, "geometric_projections", None, raising=False)  # frames: no family path
    slow, _ = stiffening_projections(model, solver, Se, loads)
    # the two paths form the strains of the static solutions in other orders: a slender strip's
    # strains lose about eps (L / h) (L / h_e) of |u| / h_e (here 1e-12 to 1e-11 of G's largest entry)
    for a, b in zip(fast, slow):
        assert np.abs(a - b).max() <= 1e-10 * max(np.abs(b).max(), 1e-300)


def test_scalar_assembly_equals_scipy_coo_conversion_bit_for_bit(model):
    space = model.fe.space
    nel, nb = space.element_dofs.shape[1], space.element_dofs.shape[0]
    rng = np.random.default_rng(11)
    local = rng.standard_normal((nel, nb, nb)) * 10.0 ** rng.integers(-6, 6, (nel, 1, 1))
    local[rng.random(local.shape) < 0.2] = -0.0  # signed zeros sum as scipy sums them
    a, b = space.scalar_csr(local), scipy_scalar_csr(space, local)
    assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
    assert a.data.tobytes() == b.data.tobytes()


@pytest.mark.parametrize("present", [(True, True, True, True), (True, False, False, True)])
def test_interleaved_blocks_equal_the_permuted_block_matrix(model, present):
    """PlaneSpace.interleave (compiled copies) against scipy: the block matrix [[uu, uv], [vu, vv]]
    with rows and columns permuted to (u_0, v_0, u_1, v_1, ...): same pattern and values exactly."""
    space = model.fe.space
    nel, nb = space.element_dofs.shape[1], space.element_dofs.shape[0]
    rng = np.random.default_rng(7)
    blocks = [space.scalar_csr(rng.standard_normal((nel, nb, nb))) if p else None for p in present]
    got = space.interleave(*blocks)
    N = space.N
    zero = sp.csr_matrix((N, N))
    ref = sp.bmat([[blocks[0], blocks[1] if blocks[1] is not None else zero],
                   [blocks[2] if blocks[2] is not None else zero, blocks[3]]], format="csr")
    perm = np.empty(2 * N, dtype=int)
    perm[0::2], perm[1::2] = np.arange(N), N + np.arange(N)
    ref = ref[perm][:, perm].tocsr()
    ref.sort_indices()
    assert np.array_equal(got.indptr, ref.indptr) and np.array_equal(got.indices, ref.indices)
    assert np.array_equal(got.data, ref.data)


def test_nodal_cut_of_a_tip_loaded_cantilever_is_statics():
    """Unit tip force y at x = L on the clamped stocky strip: N = 0, Q = 1 N and M = (L - x) N m at
    every inner element boundary (free body of the part x+ of the cut; the paper's convention
    M = EI v'', dM/dx = -Q), whatever the shear deformation. The nodal cut is the resultant of the
    element forces on the cut nodes, so it balances the load up to the solve's residual: measured
    4e-11 (N, N m) on this well-conditioned strip; bound 1e-9. (On the thin paper strip the same
    check is only good to 2e-4: its bending response is a near-cancellation of stiffnesses 1e9
    times larger, so the solve carries that much round-off.)"""
    m = load_model("stocky_beam_2d")
    f = np.zeros(m.ndof)
    f[m.named_nodes["3"].dofs[1]] = 1.0
    u = StaticSolver(m, make_support(m, "cantilever")).solve(f)  # one step of iterative refinement
    x = stress.stations(m)
    sf = stress.element_end_forces(m, u[:, None])
    L = m.length
    inner = (x > 1e-9 * L) & (x < L - 1e-9 * L)  # the ends: the support's reaction and the load's own node
    for side in ("left", "right"):
        assert np.abs(sf[f"N_{side}"][inner, 0]).max() < 1e-9
        assert np.abs(sf[f"Q_{side}"][inner, 0] - 1.0).max() < 1e-9
        assert np.abs(sf[f"M_{side}"][inner, 0] - (L - x[inner])).max() < 1e-9 * L
