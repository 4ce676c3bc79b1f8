"""Nastran matrices (OP4, DMIG) as matrices models, against flexsid's own model of the same deck.

Fixtures (tests/data/matrices/nastran/make_nastran.py): flexsid's K and M of a hex8 bar deck
(``bar.bdf``, sparse unsorted GRID ids) written in Nastran's layouts: an ASCII OP4 (pyNastran's
writer), a binary OP4 (Fortran records written by the script), DMIG in large, free and small
field. The independent references: the deck's own model (frequencies, SID objects reduced with
the same mode set), pyNastran's readers of the same files (OP4 and BDF DMIG), and a small
binary-record reader here.
"""

from __future__ import annotations

import struct
from pathlib import Path

import importlib.util

import numpy as np
import pytest
import scipy.linalg as sl

from flexsid.errors import InputError
from flexsid.sid import GROUP_STIFFENING
from preprocess.matrix_formats import format_of
from preprocess.matrix_nastran import dmig_pair, read_dmig
from preprocess.model_file import load_model
from reducer.reduce import reduce

# OP4 needs pyNastran (the extra nastran, not in all: it pins numpy < 2); DMIG is flexsid's own parser
HAVE_PYNASTRAN = importlib.util.find_spec("pyNastran") is not None
needs_pynastran = pytest.mark.skipif(not HAVE_PYNASTRAN, reason="pyNastran (pip install 'flexsid[nastran]') not installed")

from mode_signs import align, mode_signs  # noqa: E402

DATA = Path(__file__).parent / "data" / "matrices" / "nastran"
MODESET = """name = "nastran_test"
frame = "buckens"
[[eigenmodes]]
support = "free"
count = 6
[[static]]
name = "tip forces"
support = "free"
load = "node_force"
node = "tip"
direction = "*"
"""
IMPORTS = ("op4_deck", "op4_csv", "dmig", "dmig_deck")
READABLE = tuple(n for n in IMPORTS if HAVE_PYNASTRAN or not n.startswith("op4"))
PARAMS = [pytest.param(n, marks=needs_pynastran) if n.startswith("op4") else n for n in IMPORTS]


def _elastic_hz(model, n=8):
    ns = model.ndof - 6 * len(model.named_nodes)
    w2 = sl.eigh(model.K[:ns, :ns].toarray(), model.M[:ns, :ns].toarray(), eigvals_only=True)
    return np.sqrt(np.abs(w2)) / (2 * np.pi)


@pytest.fixture(scope="module")
def native():
    return load_model(DATA / "deck_native.toml")


@pytest.fixture(scope="module")
def sids(tmp_path_factory, native):
    ms = tmp_path_factory.mktemp("ms") / "nastran_test.toml"
    ms.write_text(MODESET)
    out = {"native": reduce(native, ms)}
    for name in READABLE:
        out[name] = reduce(load_model(DATA / f"{name}.toml"), ms)
    return out


# -- the files are Nastran's layouts ----------------------------------------------------------

def _read_binary_op4(path: Path) -> dict[str, np.ndarray]:
    """Dense real double OP4 of little-endian Fortran records (a reader independent of pyNastran)."""
    raw, out, at = path.read_bytes(), {}, 0

    def record():
        nonlocal at
        (n,) = struct.unpack_from("<i", raw, at)
        body = raw[at + 4: at + 4 + n]
        assert struct.unpack_from("<i", raw, at + 4 + n)[0] == n
        at += n + 8
        return body

    while at < len(raw):
        ncol, nrow, form, typ, name = struct.unpack("<4i8s", record())
        assert typ == 2 and form == 6
        A = np.zeros((nrow, ncol))
        while True:
            body = record()
            icol, irow, nw = struct.unpack_from("<3i", body)
            if icol == ncol + 1:
                break
            A[irow - 1: irow - 1 + nw // 2, icol - 1] = np.frombuffer(body[12:], dtype="<f8")
        out[name.decode().strip()] = A
    return out


@needs_pynastran
def test_op4_files_read_in_pynastran_and_agree_with_the_dmig_punch():
    from pyNastran.op4.op4 import read_op4

    asc, binary = read_op4(str(DATA / "bar_free.op4")), read_op4(str(DATA / "bar_clamped.op4"))
    mine = _read_binary_op4(DATA / "bar_clamped.op4")
    for name in ("KAA", "MAA"):
        assert np.array_equal(np.asarray(binary[name].data), mine[name])  # two readers of the records
        assert asc[name].data.shape == (60, 60) and mine[name].shape == (48, 48)
    # the ASCII OP4 (E23.16) and the DMIG punch (KAAX 11 digits in large field, MAAX 17 in free field)
    # hold the same matrices in the same g-set order: 1e-10 of max |K| is the large field's rounding
    K, M, node, dof = dmig_pair(DATA / "bar.pch", DATA / "bar.pch", "KAAX", "MAAX")
    assert np.allclose(K.toarray(), asc["KAA"].data, rtol=0, atol=1e-10 * abs(asc["KAA"].data).max())
    assert np.allclose(M.toarray(), asc["MAA"].data, rtol=0, atol=1e-15 * abs(asc["MAA"].data).max())
    assert np.array_equal(node, np.loadtxt(DATA / "bar_dofs.csv", delimiter=",", skiprows=1, dtype=int)[:, 0])


@needs_pynastran
@pytest.mark.parametrize("file", ["bar.pch", "bar_small.pch"])
def test_dmig_parser_agrees_with_pynastran(file):
    from pyNastran.bdf.bdf import read_bdf

    bdf = read_bdf(str(DATA / file), punch=True, xref=False, debug=None)
    mine = read_dmig(DATA / file, "matrices.stiffness")
    assert sorted(mine) == sorted(bdf.dmig)
    for name, dm in bdf.dmig.items():
        A, rows, cols = dm.get_matrix(is_sparse=False, apply_symmetry=True)
        K, _, node, dof = dmig_pair(DATA / file, DATA / file, name, name)
        inv_r = {tuple(map(int, v)): k for k, v in rows.items()}
        inv_c = {tuple(map(int, v)): k for k, v in cols.items()}
        ri = [inv_r[(int(g), int(c))] for g, c in zip(node, dof)]
        ci = [inv_c[(int(g), int(c))] for g, c in zip(node, dof)]
        # the same decimal strings parsed: the same doubles
        assert np.array_equal(K.toarray(), np.asarray(A)[np.ix_(ri, ci)]), name


def test_formats_are_told_by_suffix_and_content(tmp_path):
    assert format_of(DATA / "bar_free.op4") == "nastran-op4"
    assert format_of(DATA / "bar.pch") == "nastran-dmig"
    deck = tmp_path / "k.bdf"
    deck.write_text("BEGIN BULK\n" + (DATA / "bar_small.pch").read_text() + "ENDDATA\n")
    assert format_of(deck) == "nastran-dmig"


# -- the models: frequencies, DOF maps, SID objects -----------------------------------------

@pytest.mark.parametrize("name", PARAMS)
def test_imported_frequencies_equal_the_deck_model(native, name):
    m = load_model(DATA / f"{name}.toml")
    assert m.family == "matrices" and m.ndof == native.ndof
    f0, f1 = _elastic_hz(native), _elastic_hz(m)
    # OP4 writes 17 digits: the dense solver's round-off (eps lambda_max / lambda_min ~ 1e-10, measured
    # 1e-13); DMIG KAAX 11 digits (large field): 1e-9 (measured 2e-12)
    assert np.allclose(f1[6:14], f0[6:14], rtol=1e-9, atol=0)


@needs_pynastran
def test_op4_gset_order_from_the_deck_removes_what_the_size_says(native):
    free, clamped = load_model(DATA / "op4_deck.toml"), load_model(DATA / "op4_clamped.toml")
    assert "AUTOSPC" in free.meta["matrix_notes"][0] and "SPC/SPC1" not in free.meta["matrix_notes"][0]
    assert "SPC/SPC1" in clamped.meta["matrix_notes"][0]
    ref = load_model(DATA / "op4_csv.toml")
    assert np.array_equal(free.K.toarray(), ref.K.toarray())  # the g-set rule gives the CSV's order
    # the binary OP4 of the root-held bar: the clamped frequencies of the deck's model (root DOFs removed)
    ns = native.ndof - 6
    x = native.dof_xy[:ns, 0]
    keep = np.flatnonzero(np.abs(x) > 1e-12)
    w2 = sl.eigh(native.K[keep][:, keep].toarray(), native.M[keep][:, keep].toarray(), eigvals_only=True)[:8]
    # the same doubles in another DOF order: a dense solver's round-off, eps lambda_max / lambda_min ~ 1e-10
    # of the lowest eigenvalue (measured 1.5e-11 in f)
    assert np.allclose(_elastic_hz(clamped)[:8], np.sqrt(w2) / (2 * np.pi), rtol=1e-9, atol=0)
    assert clamped.meta["deck_k_deviation"] == 0.0


@pytest.mark.parametrize("name", PARAMS)
def test_sid_mass_objects_equal_the_deck_sid(sids, name):
    a, b = sids["native"], sids[name]
    s = mode_signs(a, b)
    m, L = a.mass, 0.5
    assert abs(b.mass - m) <= 1e-10 * m
    scale = {"mdCM": m * L, "J": m * L**2, "Ct": m**0.5, "Cr": m**0.5 * L, "Oe": m**0.5 * L}
    for key in ("mdCM", "J", "Ct", "Cr", "Oe", "Me", "Ke"):
        A, B = getattr(a, key).M0, align(getattr(b, key).M0, s)
        assert np.allclose(B, A, rtol=0, atol=1e-8 * max(abs(A).max(), scale.get(key, 0.0))), key
    assert np.allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-8, atol=0)


@pytest.mark.parametrize("name", PARAMS)
def test_first_order_terms_come_with_the_deck_only(sids, name):
    a, b = sids["native"], sids[name]
    s = mode_signs(a, b)
    with_deck = name.endswith("_deck")
    assert b.conventions["geometric_stiffening"].startswith("none:") is not with_deck
    for key in ("Cr", "Oe"):
        A, B = np.asarray(a.groups[GROUP_STIFFENING][key]), align(b.groups[GROUP_STIFFENING][key], s)
        if with_deck:  # the deck's K_G of the same static solutions: 1e-8 of the object
            assert np.allclose(B, A, rtol=0, atol=1e-8 * abs(getattr(a, key).M1).max()), key
        else:
            assert not np.any(B)
    phi_a, phi_b = a.frames["tip"].phi.M1, align(b.frames["tip"].phi.M1, s)
    assert np.any(phi_a)
    if with_deck:
        assert np.allclose(phi_b, phi_a, rtol=0, atol=1e-8 * abs(phi_a).max())
    else:
        assert not np.any(phi_b)


# -- one-line errors ------------------------------------------------------------------------

def _model(tmp_path, body: str) -> Path:
    f = tmp_path / "m.toml"
    f.write_text(f'[model]\nfamily = "matrices"\n[matrices]\n{body}')
    return f


@pytest.mark.parametrize("body, pattern", [
    pytest.param(f'stiffness = "{DATA}/bar_free.op4"\nnodes = "{DATA}/bar.bdf"\n', "is required for an OP4 file",
                 marks=needs_pynastran),
    pytest.param(f'stiffness = "{DATA}/bar_free.op4"\nstiffness_name = "KGG"\ndeck = "{DATA}/bar.bdf"\n',
                 "holds no matrix 'KGG'; its matrices: KAA, MAA", marks=needs_pynastran),
    (f'stiffness = "{DATA}/bar.pch"\nmass_name = "MXX"\nnodes = "{DATA}/bar.bdf"\n',
     "holds no DMIG matrix 'MXX'; its DMIG matrices: KAAX, MAAX"),
    (f'stiffness = "{DATA}/bar.pch"\ndofs = "{DATA}/bar_dofs.csv"\nnodes = "{DATA}/bar.bdf"\n',
     "is not read for the nastran-dmig format"),
    pytest.param(f'stiffness = "{DATA}/bar_clamped.op4"\ndofs = "{DATA}/bar_dofs.csv"\nnodes = "{DATA}/bar.bdf"\n',
                 "maps 60 rows, but KAA of bar_clamped.op4 is 48 x 48", marks=needs_pynastran),
    (f'stiffness = "{DATA}/../hex20_K.mtx"\nmass = "{DATA}/../hex20_M.mtx"\ndofs = "{DATA}/../hex20_dofs.csv"\n'
     f'nodes = "{DATA}/../hex20_nodes.csv"\nstiffness_name = "K"\n', "is read for the nastran-op4 and nastran-dmig"),
])
def test_bad_nastran_input_is_one_line(tmp_path, body, pattern):
    with pytest.raises(InputError, match=pattern) as e:
        load_model(_model(tmp_path, body))
    assert "\n" not in str(e.value)


@needs_pynastran
def test_gset_size_that_fits_no_rule_lists_the_sizes(tmp_path):
    from pyNastran.op2.result_objects.matrix import Matrix
    from pyNastran.op4.op4 import write_op4

    A = np.eye(50)
    write_op4(str(tmp_path / "k.op4"), {"KAA": Matrix("KAA", 6, A), "MAA": Matrix("MAA", 6, A)}, is_binary=False)
    with pytest.raises(InputError, match=r"20 GRIDs: a g-set matrix has one of the sizes 120 .*, 60 .*, not 50") as e:
        load_model(_model(tmp_path, f'stiffness = "{tmp_path}/k.op4"\ndeck = "{DATA}/bar.bdf"\n'))
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("edit, pattern", [
    (lambda s: s.replace("DMIG,MAAX,0,6,2,", "DMIG,MAAX,0,6,4,"), "TIN = 4 .complex."),
    (lambda s: s.replace("DMIG,MAAX,0,6,2,", "DMIG,MAAX,0,2,2,"), "IFO = 2"),
    (lambda s: s + "DMIG,MAAX,157,2,,157,1,1.0\n", "both sides of the diagonal"),
    (lambda s: s.replace("DMIG,MAAX,0,6,2,0,,,60\n", ""), "column before its header"),
    (lambda s: s + "DMIG,MAAX,157,1,,157,1,abc\n", "A 'abc' is not a number"),
])
def test_bad_dmig_is_one_line(tmp_path, edit, pattern):
    pch = tmp_path / "bar.pch"
    pch.write_text(edit((DATA / "bar.pch").read_text()))
    with pytest.raises(InputError, match=pattern) as e:
        load_model(_model(tmp_path, f'stiffness = "{pch}"\nnodes = "{DATA}/bar.bdf"\n'))
    assert "\n" not in str(e.value)


@pytest.mark.skipif(HAVE_PYNASTRAN, reason="only without pyNastran")
def test_op4_without_pynastran_is_one_line(tmp_path):
    with pytest.raises(InputError, match=r"is an OP4 file, which needs pyNastran: pip install 'flexsid\[nastran\]'") as e:
        load_model(_model(tmp_path, f'stiffness = "{DATA}/bar_free.op4"\ndeck = "{DATA}/bar.bdf"\n'))
    assert "\n" not in str(e.value)
