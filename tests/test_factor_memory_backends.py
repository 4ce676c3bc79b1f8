"""The factor memory estimate per backend (preprocess/factor_memory.py): SuperLU's laws as they were,
PARDISO's and CHOLMOD's (METIS) smaller, and the backend an estimate is for the one
preprocess.linalg's "auto" would take (availability monkeypatched: no PARDISO needed)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import preprocess.factor_memory as fm
import preprocess.linalg as la
from flexsid.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from solid_meshes import box_bar, clamped_bar_stiffness  # noqa: E402

BAR = (1.0, 0.2, 0.2)


@pytest.fixture(autouse=True)
def _no_memory_env(monkeypatch):
    monkeypatch.delenv("FLEXSID_MAX_MEMORY", raising=False)


def installed(monkeypatch, *names):
    """Make exactly ``names`` (and superlu) the installed backends."""
    for b in ("pardiso", "cholmod"):
        monkeypatch.setitem(la._AVAILABLE, b, (lambda: True) if b in names else (lambda: False))


def test_superlu_laws_unchanged():
    """SuperLU keeps tetra10 8 ndof^1.5 and hexahedron20 3.6 ndof^1.6 entries of 11 B."""
    assert fm.factor_entries(1e5, "hexahedron20", BAR, "superlu") == 3.6 * 1e5**1.6
    assert fm.factor_entries(1e5, "tetra10", BAR, "superlu") == 8.0 * 1e5**1.5
    assert fm.factor_bytes(1e5, "tetra10", BAR, "superlu") == 11.0 * 8.0 * 1e5**1.5


def test_superlu_only_is_the_default(monkeypatch):
    """With only SuperLU installed (the plain environment) the default estimate is SuperLU's, bit for bit."""
    installed(monkeypatch)
    assert fm.estimate_backend() == "superlu" and fm.estimate_backend("auto") == "superlu"
    for cell in ("hexahedron20", "tetra10", "wedge"):
        assert fm.factor_bytes(3e5, cell, BAR) == fm.factor_bytes(3e5, cell, BAR, "superlu")


@pytest.mark.parametrize("names,expected", [((), "superlu"), (("cholmod",), "cholmod"),
                                            (("pardiso",), "pardiso"), (("pardiso", "cholmod"), "pardiso")])
def test_estimate_follows_the_auto_order(monkeypatch, names, expected):
    installed(monkeypatch, *names)
    assert fm.estimate_backend() == expected == la.available_backends()[0]
    assert fm.factor_bytes(2e5, "tetra10", BAR) == fm.factor_bytes(2e5, "tetra10", BAR, expected)


@pytest.mark.parametrize("backend", ["pardiso", "cholmod"])
@pytest.mark.parametrize("cell", ["hexahedron20", "tetra10"])
def test_metis_backends_estimate_less(backend, cell):
    """From 1e4 to 1e6 DOFs PARDISO's and CHOLMOD's estimates are below SuperLU's (2.4-3.5x at 3e5)."""
    for ndof in (1e4, 1e5, 3e5, 1e6):
        assert fm.factor_bytes(ndof, cell, BAR, backend) < fm.factor_bytes(ndof, cell, BAR, "superlu")


def test_unknown_backend_refused():
    with pytest.raises(ValueError, match="backend must be one of"):
        fm.factor_bytes(1e4, "tetra10", BAR, "mumps")


def test_refusal_names_the_backend(monkeypatch):
    """A 3e5-DOF hex20 bar against 12 GiB: SuperLU's estimate (23.9 GiB) is refused in one line
    naming superlu; with PARDISO installed the default estimate (7.8 GiB) passes."""
    installed(monkeypatch)
    with pytest.raises(InputError) as e:
        fm.check_factor_memory(321_300, "hexahedron20", BAR, available=lambda: 12 * 2**30)
    text = str(e.value)
    assert "\n" not in text and "hexahedron20; superlu fill estimate 3.6 ndof^1.6" in text
    assert "would need about 23.9 GiB" in text
    installed(monkeypatch, "pardiso")
    assert fm.check_factor_memory(321_300, "hexahedron20", BAR, available=lambda: 12 * 2**30) < 8.5 * 2**30
    with pytest.raises(InputError, match="pardiso fill estimate 9 ndof"):
        fm.check_factor_memory(321_300, "hexahedron20", BAR, available=lambda: 4 * 2**30)


def test_mesh_load_checks_with_the_auto_backend(monkeypatch):
    """preprocess.mesh3d's check at model load takes the backend "auto" would: a memory between
    PARDISO's and SuperLU's estimates refuses the mesh with SuperLU only and passes it with PARDISO."""
    from preprocess.mesh3d import checked_solid_arrays

    m = box_bar("hexahedron20", 1.0, 0.2, 0.2, 10, 2, 2, sets=False)
    ndof = 3 * len(m.points)
    lo, hi = (fm.factor_bytes(ndof, "hexahedron20", BAR, b) for b in ("pardiso", "superlu"))
    assert lo < hi
    monkeypatch.setattr(fm, "available_memory", lambda: int(np.sqrt(lo * hi)))
    installed(monkeypatch)
    with pytest.raises(InputError, match="superlu fill estimate"):
        checked_solid_arrays(m, "bar.vtu")
    installed(monkeypatch, "pardiso")
    pts, blocks = checked_solid_arrays(m, "bar.vtu")
    assert pts.shape == (len(m.points), 3)


def test_sid_scaling_refusal_uses_the_backend(monkeypatch):
    """benchmarks/sid_scaling.py's solid_refusal at 3e5 tet10: against 24 GiB refused for SuperLU
    (2.3 x 12.4 GiB) in one line naming it and the estimate, passed for PARDISO (2.0 x 5.0 GiB)."""
    monkeypatch.setenv("FLEXSID_MAX_MEMORY", "24G")
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import fe_scaling as fs
    import sid_scaling
    from flexsid.limits import _human

    why = sid_scaling.solid_refusal("tet10", 3e5, "superlu")
    _, ndof = fs.solid_mesh_for("tet10", 3e5)
    est = sid_scaling.SID_FACTOR_MULTIPLE["superlu"] * fm.factor_bytes(ndof, "tetra10", (fs.L3, fs.B3, fs.B3), "superlu")
    assert est > 24 * 2**30
    assert why and "\n" not in why and f"about {_human(est)}" in why and "for superlu" in why
    assert sid_scaling.solid_refusal("tet10", 3e5, "pardiso") is None


@pytest.mark.skipif(not la.pardiso_available(), reason="PARDISO (pypardiso + mkl) not installed")
@pytest.mark.parametrize("cell,nx,n", [("hexahedron20", 25, 5), ("tetra10", 20, 4)])
def test_estimate_bounds_the_pardiso_factor(cell, nx, n):
    """On the clamped 5:1:1 bar (about 1e4 DOFs) PARDISO's stored entries (iparm(18)) are below
    its law's estimate and above 0.8 of it (measured 0.97-0.99 from 1e4 to 1e5 DOFs)."""
    from preprocess.linalg import Factorization
    K = clamped_bar_stiffness(cell, nx, n)
    actual = Factorization(K, backend="pardiso").nnz
    est = fm.factor_entries(K.shape[0], cell, BAR, "pardiso")
    assert 0.8 * est < actual < est
