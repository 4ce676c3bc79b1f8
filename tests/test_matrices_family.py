"""family = "matrices": assembled K and M read back as models, against flexsid's own models of the same meshes.

The fixtures (tests/data/matrices/make_matrices.py) are flexsid's K and M of a hex20 and a tet10
bar written as Matrix Market + CSV and as Abaqus coordinate .mtx, and CalculiX 2.20's own
matrices (*FREQUENCY, SOLVER=MATRIXSTORAGE) of the hex20 bar as a C3D20 deck with its ccx
*FREQUENCY output. The independent references: the native models (the SID objects reduced from
the mesh with the same mode set) and ccx's eigenvalues.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl

from flexsid.errors import InputError
from flexsid.sid import GROUP_STIFFENING
from preprocess.model_file import load_model
from reducer.reduce import reduce

DATA = Path(__file__).parent / "data" / "matrices"
MODESET = Path(__file__).parent / "data" / "matrices" / "buckens_tip.toml"
IMPORTS = [("hex20", "hex20_mm"), ("hex20", "hex20_abaqus"), ("tet10", "tet10_mm")]


def _free_hz(model, n):
    ns = int(np.sum(model.dof_kind < 9)) if model.constraints is None else model.ndof - 6 * len(model.named_nodes)
    K, M = model.K[:ns, :ns].toarray(), model.M[:ns, :ns].toarray()
    w2 = sl.eigh(K, M, eigvals_only=True)[: 6 + n]
    return np.sqrt(np.abs(w2)) / (2 * np.pi)


@pytest.mark.parametrize("case,name", IMPORTS)
def test_imported_frequencies_equal_the_native_models(case, name):
    native, imported = load_model(DATA / f"{case}_native.toml"), load_model(DATA / f"{name}.toml")
    assert imported.family == "matrices" and imported.dim == 3 and imported.ndof == native.ndof
    f0, f1 = _free_hz(native, 12), _free_hz(imported, 12)
    # 17 significant digits written: the elastic frequencies agree to round-off of the eigensolver (~1e-13)
    assert np.allclose(f1[6:], f0[6:], rtol=1e-10, atol=0)
    assert abs(imported.mass - 7850.0 * 0.5 * 0.05 * 0.03) < 1e-12 * imported.mass  # rho V


@pytest.fixture(scope="module")
def sids(tmp_path_factory):
    ms = MODESET
    out = {}
    for case in ("hex20", "tet10"):
        out[case] = reduce(load_model(DATA / f"{case}_native.toml"), ms)
    for _, name in IMPORTS:
        out[name] = reduce(load_model(DATA / f"{name}.toml"), ms)
    return out


@pytest.mark.parametrize("case,name", IMPORTS)
def test_sid_of_imported_matrices_equals_the_native_sid(sids, case, name):
    a, b = sids[case], sids[name]
    # eigenmodes carry no sign of their own (a symmetric bar ties the largest translation of some
    # modes between DOFs of opposite sign): line b's columns up with a's from the nodes' phi and psi
    pa = np.concatenate([np.vstack([n.phi.M0, n.psi.M0]) for n in a.frames.values()])
    pb = np.concatenate([np.vstack([b.frames[k].phi.M0, b.frames[k].psi.M0]) for k in a.frames])
    sgn = np.where(np.einsum("ik,ik->k", pa, pb) < 0, -1.0, 1.0)
    # same basis (eigenmodes + static modes at the same rigid tie), mass-normalised: the mass-type
    # objects are the same numbers to the round-off of the solves; 1e-8 of each object's scale
    assert abs(a.mass - b.mass) <= 1e-10 * a.mass
    # each object's natural scale (a Buckens frame makes Ct and mdCM vanish: their scale is sqrt(m) and m L)
    m, L = a.mass, 0.5
    scale = {"mdCM": m * L, "J": m * L**2, "Ct": m**0.5, "Cr": m**0.5 * L, "Oe": m**0.5 * L}
    for key in ("mdCM", "J", "Ct", "Cr", "Me", "Ke", "Oe"):
        A, B = getattr(a, key).M0, getattr(b, key).M0
        if key in ("Ct", "Cr", "Oe"):
            B = sgn[:, None] * B
        elif key in ("Me", "Ke"):
            B = sgn[:, None] * B * sgn[None, :]
        assert np.allclose(B, A, rtol=0, atol=1e-8 * max(abs(A).max(), scale.get(key, 0.0))), key
    assert np.allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-8, atol=0)
    # the mass parts of the first-order terms (Cr1, Oe1 from the component masses) agree too
    for key in ("Cr", "Oe"):
        mass_a = a.__dict__[key].M1 - a.groups[GROUP_STIFFENING][key]
        mass_b = (b.__dict__[key].M1 - b.groups[GROUP_STIFFENING][key]) * sgn[:, None, None] * sgn[None, None, :]
        assert np.allclose(mass_b, mass_a, rtol=0, atol=1e-8 * max(abs(mass_a).max(), 1.0)), key


@pytest.mark.parametrize("name", [n for _, n in IMPORTS])
def test_imported_sid_has_no_stiffening_terms_and_says_so(sids, name):
    b, native = sids[name], sids["hex20"]
    assert "no geometric stiffness" in b.conventions["geometric_stiffening"]
    assert "no geometric stiffness" not in native.conventions["geometric_stiffening"]
    assert not np.any(b.groups[GROUP_STIFFENING]["Cr"]) and not np.any(b.groups[GROUP_STIFFENING]["Oe"])
    assert not np.any(b.Ct.M1 if b.Ct.M1 is not None else 0)
    node = b.frames["tip"]
    assert not np.any(node.phi.M1) and not np.any(node.psi.M1)
    assert np.any(native.frames["tip"].phi.M1)  # the native body has them: the check can fail


def test_geometric_stiffness_is_refused_in_one_line():
    m = load_model(DATA / "hex20_mm.toml")
    with pytest.raises(InputError, match="no geometric stiffness") as e:
        m.geometric_stiffness(u=np.zeros(m.ndof))
    assert "\n" not in str(e.value)


def _ccx_frequencies(dat: Path) -> np.ndarray:
    text = dat.read_text()
    block = text.split("E I G E N V A L U E   O U T P U T")[1].split("P A R T I C I P A T I O N")[0]
    rows = re.findall(r"^\s+\d+\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$", block, re.M)
    return np.array([float(r[2]) for r in rows])


def test_calculix_matrices_give_ccx_frequencies(tmp_path):
    f = tmp_path / "ccx.toml"
    f.write_text(f'[model]\nfamily = "matrices"\n[matrices]\nstiffness = "{DATA}/ccx_hex20_matrices.sti"\n'
                 f'mass = "{DATA}/ccx_hex20_matrices.mas"\ndofs = "{DATA}/ccx_hex20_matrices.dof"\n'
                 f'nodes = "{DATA}/ccx_hex20_mesh.inp"\n')
    m = load_model(f)
    assert m.meta["matrix_format"] == "calculix"
    ref = _ccx_frequencies(DATA / "ccx_hex20_clamped.dat")
    w2 = sl.eigh(m.K.toarray(), m.M.toarray(), eigvals_only=True)[: ref.size]
    hz = np.sqrt(w2) / (2 * np.pi)
    # ccx prints 7 significant digits: 1e-6 is its print precision; the held ROOT DOFs are absent from the
    # matrices (the lowest mode is a clamped bending mode, the first clamped bending mode, not a rigid one)
    assert np.allclose(hz, ref, rtol=1e-6, atol=0)
    # and flexsid's own assembly of the same mesh (the same C3D20 3^3 rules) clamped at x = 0
    native = load_model(DATA / "hex20_native.toml")
    ns = native.ndof - 6
    x = native.dof_xy[:ns, 0]
    free = np.flatnonzero(np.abs(x) > 1e-12)
    w2n = sl.eigh(native.K[free][:, free].toarray(), native.M[free][:, free].toarray(), eigvals_only=True)[: ref.size]
    # measured 5.3e-9: ccx writes 14 significant digits and carries its Gauss abscissae to 15
    assert np.allclose(np.sqrt(w2n) / (2 * np.pi), hz, rtol=1e-8, atol=0)
    # flexsid's own eigen solver with the free support: K holds the rigid motions already (ccx removed
    # the held DOFs), so no rigid mode is removed and the clamped frequencies come out
    from preprocess.eigen import solve_modes
    from preprocess.supports import make_support

    res = solve_modes(m, make_support(m, "free"), count=ref.size)
    assert res.rigid_names == []
    assert np.allclose(res.frequencies_hz, ref, rtol=1e-6, atol=0)


# -- one-line errors -------------------------------------------------------------------------------
def _case(tmp_path, matrices: str = "", nodes: str = "", edit=None):
    for p in DATA.glob("hex20_*"):
        shutil.copy(p, tmp_path / p.name)
    if edit:
        edit(tmp_path)
    f = tmp_path / "m.toml"
    f.write_text('[model]\nfamily = "matrices"\n[matrices]\n' + (matrices or 'stiffness = "hex20_K.mtx"\n'
                 'mass = "hex20_M.mtx"\ndofs = "hex20_dofs.csv"\nnodes = "hex20_nodes.csv"\n') + nodes)
    return f


def _asym(d: Path):
    lines = (d / "hex20_K.mtx").read_text().splitlines()
    lines[1:1] = []
    txt = "\n".join(lines).replace("symmetric", "general")
    (d / "hex20_K.mtx").write_text(txt + "\n")


def _neg_mass(d: Path):
    lines = (d / "hex20_M.mtx").read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if not ln.startswith("%"))
    j = next(k for k in range(i + 1, len(lines)) if lines[k].split()[0] == lines[k].split()[1])
    r, c, v = lines[j].split()
    lines[j] = f"{r} {c} {-float(v)!r}"
    (d / "hex20_M.mtx").write_text("\n".join(lines) + "\n")


def _short_dofs(d: Path):
    (d / "hex20_dofs.csv").write_text("\n".join((d / "hex20_dofs.csv").read_text().splitlines()[:-1]) + "\n")


@pytest.mark.parametrize("matrices,nodes,edit,pattern", [
    ('stiffness = "nope.mtx"\nmass = "hex20_M.mtx"\ndofs = "hex20_dofs.csv"\nnodes = "hex20_nodes.csv"\n', "", None,
     "not a readable file"),
    ("", "", _short_dofs, "maps 167 rows, but hex20_K.mtx is 168 x 168"),
    ("", "", _asym, "is not symmetric"),
    ("", "", _neg_mass, "is not positive"),
    ("", "[nodes]\ntip = { node = 999 }\n", None, "names node 999, which no matrix row carries"),
    ("", "[nodes]\ntip = { node = 1 }\n", None, "has DOFs ux, uy, uz only"),
    ("", "[nodes]\ntip = { nodes = [1, 2, 999], interface = \"rigid\" }\n", None, "names node 999"),
    ('stiffness = "hex20_K.mtx"\nmass = "hex20_M.mtx"\ndofs = "hex20_dofs.csv"\nnodes = "hex20_nodes.csv"\n'
     'held = [[1, 7]]\n', "", None, "expected \\[node id, dof 1..6\\]"),
])
def test_bad_input_is_one_line(tmp_path, matrices, nodes, edit, pattern):
    f = _case(tmp_path, matrices, nodes, edit)
    with pytest.raises(InputError, match=pattern) as e:
        load_model(f)
    assert "\n" not in str(e.value)


def test_missing_node_coordinates_are_named(tmp_path):
    def drop(d):
        lines = (d / "hex20_nodes.csv").read_text().splitlines()
        (d / "hex20_nodes.csv").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(InputError, match="gives no coordinates of node 56"):
        load_model(_case(tmp_path, edit=drop))


def test_held_dofs_are_removed(tmp_path):
    f = _case(tmp_path, 'stiffness = "hex20_K.mtx"\nmass = "hex20_M.mtx"\ndofs = "hex20_dofs.csv"\n'
                        'nodes = "hex20_nodes.csv"\nheld = [[1, 1], [1, 2], [1, 3]]\n')
    m = load_model(f)
    assert m.ndof == 165 and m.meta["held_dofs"] == 3


def no_stiffness_warnings(sid, tmp_path, caplog) -> list[str]:
    """The 'no geometric stiffness' warnings of a static run of ``sid`` clamped at its tip under
    gravity (tests/data/matrices/hanging_clamped.toml, copied beside the SID)."""
    import logging
    import shutil

    from flexsid.sid import write
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    write(sid, tmp_path / "bar.sid.h5")
    shutil.copy(DATA / "hanging_clamped.toml", tmp_path / "sys.toml")
    with caplog.at_level(logging.WARNING, logger="mbs"):
        run_analyses(load_system_file(tmp_path / "sys.toml"), progress=False)
    return [r.getMessage() for r in caplog.records if "no geometric stiffness" in r.getMessage()]


@pytest.mark.parametrize("name, warns", [("hex20_mm", True), ("hex20", False)])
def test_run_warns_when_a_body_without_geometric_stiffness_carries_loads(sids, tmp_path, caplog, name, warns):
    hits = no_stiffness_warnings(sids[name], tmp_path, caplog)
    assert len(hits) == (1 if warns else 0), hits
    if warns:
        assert "body 'bar' carries loads" in hits[0]
