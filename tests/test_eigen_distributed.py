"""The SLEPc route of preprocess/eigen_distributed.py against flexsid's own eigen solve.

Reference: :func:`preprocess.eigen.solve_modes` on the same model and support (a dense eigh below
800 reduced DOFs, block shift-invert Lanczos above), an independent algorithm and factorisation.
Models: the stocky strip (data/models/stocky_beam_2d.toml, h/L = 0.2: cond(K) about 1e9, so both
solvers reach 1e-12 in the eigenvalues; on the thin paper strip, cond(K) 2e13, flexsid's own
Lanczos and dense solves already differ by 2e-6 and no 1e-8 comparison is meaningful).

Tolerances: frequencies to 1e-8 relative (both converge omega^2 to 1e-10 or better; measured
1e-13 to 3e-12); shapes through phi_a^T M phi_b = +-1 to 1e-8 and entries to 1e-8 of the largest
after aligning the sign (flexsid's sign rule, largest translational entry positive, ties on the
symmetric modes of the strip where top and bottom nodes move alike: the sign there is not a
property of the mode). The engine runs on 2 local MPI ranks; skipped where SLEPc is not installed
(Debian 12: ``apt-get install python3-slepc4py openmpi-bin``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from flexsid.errors import InputError
from preprocess import eigen_distributed as ed
from preprocess.eigen import solve_modes
from preprocess.model_file import load_model

needs_engine = pytest.mark.skipif(not ed.engine_available(), reason="SLEPc (petsc4py, slepc4py, mpiexec) not installed")


def _agree(model, a, b, tol=1e-8):
    assert np.abs(b.frequencies_hz / a.frequencies_hz - 1).max() < tol
    G = a.shapes.T @ (model.M @ b.shapes)
    assert np.abs(np.abs(np.diag(G)) - 1).max() < tol
    assert np.abs(G - np.diag(np.diag(G))).max() < tol
    s = np.sign(np.diag(G))
    assert np.abs(b.shapes * s - a.shapes).max() < tol * np.abs(a.shapes).max()


@pytest.fixture(scope="module")
def strip():
    return load_model("stocky_beam_2d", {"discretisation.elements_x": 20, "discretisation.elements_y": 4})


@needs_engine
def test_cantilever_on_two_ranks_matches_own_solve(strip, tmp_path):
    a = solve_modes(strip, "cantilever", count=8)
    b = solve_modes_two_ranks(strip, "cantilever", tmp_path)
    _agree(strip, a, b)
    assert np.abs(b.shapes.T @ (strip.M @ b.shapes) - np.eye(8)).max() < 1e-10  # mass-normalised
    assert b.info["ranks"] == 2 and len(b.info["peak_rss_mb_per_rank"]) == 2
    assert b.kinds == a.kinds


@needs_engine
def test_free_strip_deflates_the_rigid_modes(strip, tmp_path):
    """Free: 3 rigid fields deflated in the M-inner product (SLEPc's deflation space); none of them comes
    back as a mode and every mode is M-orthogonal to them (measured 4e-11 on a 2.7e3-DOF strip)."""
    a = solve_modes(strip, "free", count=8)
    b = solve_modes_two_ranks(strip, "free", tmp_path)
    assert b.info["n_rigid"] == 3
    _agree(strip, a, b)
    assert np.abs(b.rigid.T @ (strip.M @ b.shapes)).max() < 1e-9


def solve_modes_two_ranks(model, support, folder):
    return ed.solve_modes_distributed(model, support, count=8, ranks=2, workdir=folder / "job", timeout=300)


@pytest.mark.slow
@needs_engine
def test_spatial_bracket_free_two_ranks(tmp_path):
    """A 3D solid (the hexahedron20 bracket), free: 6 rigid modes deflated."""
    model = load_model("bracket3d")
    a = solve_modes(model, "free", count=6)
    b = ed.solve_modes_distributed(model, "free", count=6, ranks=2, timeout=600)
    assert b.info["n_rigid"] == 6
    _agree(model, a, b)


def test_petsc_matrix_bytes_layout():
    """PETSc's binary AIJ layout (MatLoad): big-endian classid 1211216, rows, cols, nnz, row lengths,
    column indices, values; written here for a 2 x 3 matrix by hand."""
    A = sp.csr_matrix(np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 3.0]]))
    want = (np.array([1211216, 2, 3, 3, 2, 1, 0, 2, 2], dtype=">i4").tobytes()
            + np.array([1.0, 2.0, 3.0], dtype=">f8").tobytes())
    assert ed.petsc_matrix_bytes(A) == want
    assert ed.petsc_matrix_bytes(A, int_bytes=8)[:8] == np.array([1211216], dtype=">i8").tobytes()


def test_petsc_vectors_round_trip(tmp_path):
    X = np.random.default_rng(1).standard_normal((7, 3))
    for nb in (4, 8):
        ed.write_petsc_vectors(tmp_path / "x.petsc", X, int_bytes=nb)
        assert np.array_equal(ed.read_petsc_vectors(tmp_path / "x.petsc", 7, int_bytes=nb), X)
    with pytest.raises(InputError, match="length 6"):
        ed.read_petsc_vectors(tmp_path / "x.petsc", 6, int_bytes=8)


def test_missing_engine_is_one_line_with_the_install_command():
    with pytest.raises(InputError, match="apt-get install python3-slepc4py"):
        ed.find_engine("/nonexistent/python3")
