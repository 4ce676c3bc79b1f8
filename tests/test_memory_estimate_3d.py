"""The memory estimate of a 3D solid's stiffness factor (preprocess/factor_memory.py): it bounds the
factor SuperLU really stores, and a model whose factor would not fit is refused in one line
before anything is assembled (a tiny available-memory figure injected, no large model built)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import preprocess.factor_memory as fm
from flexsid.cli import main
from flexsid.errors import InputError
from preprocess.linalg import Factorization

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from solid_meshes import clamped_bar_stiffness  # noqa: E402


@pytest.fixture(autouse=True)
def _no_memory_env(monkeypatch):
    monkeypatch.delenv("FLEXSID_MAX_MEMORY", raising=False)


@pytest.mark.parametrize("cell,nx,n", [("hexahedron20", 15, 3), ("tetra10", 15, 3)])
def test_estimate_bounds_the_superlu_factor(cell, nx, n):
    """The estimate is an upper envelope of the measured fill: on the clamped 5:1:1 bar (2520 and
    4410 DOFs here) SuperLU's stored entries are below it and above half of it (measured ratio
    estimate / actual 1.3 (hex20) and 1.5 (tet10) at these sizes, 1.0-1.2 from 1e4 to 3e5 DOFs,
    docs/solvers.md)."""
    K = clamped_bar_stiffness(cell, nx, n)
    actual = Factorization(K, backend="superlu").nnz
    est = fm.factor_entries(K.shape[0], cell, (1.0, 0.2, 0.2))
    assert actual < est < 2.0 * actual


def test_shape_factor_slender_and_compact():
    """Relative to the 5:1:1 bar: a 20:1:1 bar fills less (measured 0.55 for tetra10), a cube a
    little more (measured 1.16)."""
    assert fm.shape_factor((1.0, 0.2, 0.2)) == pytest.approx(1.0)
    assert fm.shape_factor((1.0, 0.05, 0.05)) == pytest.approx(0.55, rel=0.05)
    assert fm.shape_factor((1.0, 1.0, 1.0)) == pytest.approx(1.16, rel=0.05)


def test_one_million_dof_hex20_refused_in_one_line():
    """A 1e6-DOF hex20 bar against 24 GiB available: refused, the line naming the estimate (about
    150 GiB: 3.6 x (1e6)^1.6 entries of 11 B) and what is available."""
    with pytest.raises(InputError) as e:
        fm.check_factor_memory(1_008_600, "hexahedron20", (1.0, 0.2, 0.2), file="bar.toml", field="mesh.file",
                               available=lambda: 24 * 2**30)
    text = str(e.value)
    assert "\n" not in text
    assert "would need about 149 GiB" in text and "24 GiB available on this machine" in text
    assert "bar.toml" in text and "mesh.file" in text
    assert fm.check_factor_memory(1_008_600, "hexahedron20", (1.0, 0.2, 0.2), available=lambda: 2**40) > 1e11


def test_env_limit_names_the_variable(monkeypatch):
    monkeypatch.setenv("FLEXSID_MAX_MEMORY", "2G")
    with pytest.raises(InputError, match="above the 2 GiB limit of FLEXSID_MAX_MEMORY"):
        fm.check_factor_memory(3e5, "tetra10", (1.0, 0.2, 0.2))


def test_cli_refuses_a_solid_model_when_memory_is_short(monkeypatch, capsys):
    """flexsid modes on the shipped blade3d_hex20 (1.7k DOFs, a factor of a few MB) with 1 MB
    available: exit 1 and one line naming the mesh file, before anything is assembled."""
    monkeypatch.setattr(fm, "available_memory", lambda: 2**20)
    assert main(["modes", "blade3d_hex20", "--bc", "cantilever", "--count", "2"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "blade3d_hex20" in err and "to factorise the stiffness of this 3D solid" in err
    assert "1 MiB available" in err


def test_fe_scaling_refuses_1e6_hex20():
    """benchmarks/fe_scaling.py --solid hex20 --sizes 1e6 with a 24 GiB limit prints one JSON line
    "refused" and builds nothing (exit 1)."""
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fe_scaling.py"), "--solid", "hex20",
                        "--sizes", "1e6"], capture_output=True, text=True, timeout=60,
                       env={"PATH": "/usr/bin:/bin", "FLEXSID_MAX_MEMORY": "24G"})
    assert r.returncode == 1
    (line,) = r.stdout.strip().splitlines()
    assert '"refused"' in line and "would need about" in line and "24 GiB available (FLEXSID_MAX_MEMORY)" in line
