"""Nastran bulk-data decks read by flexsid's own reader (preprocess/deck_nastran.py).

References: flexsid's native models of the same geometry, built without the reader: the meshio
meshes of tests/solid_meshes.py the decks were written from (tests/data/nastran/make_decks.py,
which derives Nastran's node order from the MSC Nastran Quick Reference Guide's edge lists) and
data/models/space_frame.toml.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexsid.errors import InputError
from preprocess.deck_nastran import pbarl_section, read_deck
from preprocess.mesh3d import solid_model_from_mesh
from preprocess.model_file import load_model

ROOT = Path(__file__).parents[1]
DATA = Path(__file__).parent / "data" / "nastran"
_spec = importlib.util.spec_from_file_location("make_nastran_decks", DATA / "make_decks.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)
TWIN = 1e-10  # the same K and M up to a renumbering (and 16-digit coordinates): eigensolver round-off only
E, NU, RHO = gen.E, gen.NU, gen.RHO


def deck_model(tmp_path, deck, extra="", nodes=""):
    p = tmp_path / "m.toml"
    p.write_text(f'[model]\nname = "deck"\nfamily = "mesh"\n[mesh]\nfile = "{Path(deck).resolve().as_posix()}"\n'
                 f'{extra}\n' + (f"[nodes]\n{nodes}\n" if nodes else ""))
    return load_model(p)


def held_hz(K, M, held_dofs, k):
    """The k lowest frequencies [Hz] with ``held_dofs`` held (shift-invert about 0)."""
    free = np.setdiff1d(np.arange(K.shape[0]), held_dofs)
    lam = spla.eigsh(sp.csc_matrix(K[free][:, free]), k, sp.csc_matrix(M[free][:, free]), sigma=0.0, which="LM",
                     return_eigenvectors=False, tol=1e-12)
    return np.sort(np.sqrt(lam)) / (2 * np.pi)


def solid_hz(model, points, k=8):
    dofs = np.asarray(model.point_dofs)[:, :3]
    n = int(dofs.max()) + 1
    return held_hz(model.K[:n][:, :n], model.M[:n][:, :n], dofs[points].ravel(), k)


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1)))


def test_shipped_decks_are_the_generators():
    for name, text in gen.decks().items():
        assert (DATA / name).read_text() == text, name


# -- solids ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("deck,mesh", [("hex20_small.bdf", "hex20_mesh"), ("tet10_large.bdf", "tet10_mesh"),
                                       ("wedge_small.bdf", "wedge_mesh")])
def test_solid_deck_equals_native_mesh_model(deck, mesh, tmp_path):
    """Deck (material from MAT1, clamp = the SPC1 set SPC_1) against the meshio mesh it was
    written from (native model, root face held): element corner coordinates equal (node order
    converted), SPC_1 = the root face, 8 clamped frequencies to TWIN."""
    mio = getattr(gen, mesh)()
    model = deck_model(tmp_path, DATA / deck)
    assert model.meta["material_source"].startswith("deck MAT1 3")
    assert (model.material.youngs_modulus, model.material.poisson_ratio, model.material.density) == (E, NU, RHO)
    assert model.meta["deck_skipped_cards"] == {"PARAM": 1, "EIGRL": 1}
    assert model.meta["deck_spc_components"] == {"SPC_1": "123"}
    (blk,) = model.fe.mesh.blocks
    if not deck.startswith("wedge"):  # wedges may be re-oriented by the solid builder
        np.testing.assert_allclose(model.mesh_points[blk.conn], mio.points[mio.cells[0].data], rtol=0, atol=1e-13)  # 16-character fields: 14 digits of coordinates <= 1 m
    spc = model.fe.sets["SPC_1"]
    np.testing.assert_array_equal(np.sort(model.mesh_points[spc][:, 0]), np.zeros(len(mio.point_sets["root"])))
    assert len(model.fe.sets["SET1_2"]) == len(mio.point_sets["tip"])
    native = solid_model_from_mesh(mio, E, NU, RHO)
    assert rel(solid_hz(model, spc), solid_hz(native, mio.point_sets["root"])) < TWIN


def test_meshio_reads_the_same_hex20_cells():
    """meshio's own Nastran reader (an independent implementation of the CHEXA20 order) on the
    small-field deck: the coordinates of every cell's 20 nodes equal flexsid's reader's exactly."""
    import meshio

    m = meshio.read(DATA / "hex20_small.bdf")
    d = read_deck(DATA / "hex20_small.bdf")
    (blk,) = m.cells
    assert blk.type == d.blocks[0][0] == "hexahedron20"
    np.testing.assert_array_equal(m.points[blk.data], d.points[d.blocks[0][1]])


def test_small_large_free_field_give_identical_models(tmp_path):
    """The hex20 deck in the three field formats (coordinates exact in 8 characters): the same
    points, cells, sets and the same K and M, entry by entry."""
    a, b, c = (deck_model(tmp_path, DATA / f) for f in ("hex20_small.bdf", "hex20_large.nas", "hex20_free.dat"))
    for m in (b, c):
        np.testing.assert_array_equal(m.mesh_points, a.mesh_points)
        np.testing.assert_array_equal(m.fe.mesh.blocks[0].conn, a.fe.mesh.blocks[0].conn)
        assert {k: v.tolist() for k, v in m.fe.sets.items()} == {k: v.tolist() for k, v in a.fe.sets.items()}
        assert abs(m.K - a.K).max() == 0 and abs(m.M - a.M).max() == 0


def test_model_file_material_wins(tmp_path):
    """[material] with 4 E: frequencies x 2 (f ~ sqrt(E / rho))."""
    base = deck_model(tmp_path, DATA / "hex20_small.bdf")
    m = deck_model(tmp_path, DATA / "hex20_small.bdf",
                   f"[material]\nyoungs_modulus = {4 * E}\ndensity = {RHO}\npoisson_ratio = {NU}")
    assert m.meta["material_source"] == "model file [material]"
    assert rel(solid_hz(m, m.fe.sets["SPC_1"], 4), 2 * solid_hz(base, base.fe.sets["SPC_1"], 4)) < TWIN


def test_clamp_through_named_node_and_cantilever(tmp_path):
    """[nodes] root = { set = "SPC_1" } held by the cantilever support = SPC_1 held (rigid tie)."""
    from preprocess.eigen import solve_modes
    from preprocess.supports import make_support

    model = deck_model(tmp_path, DATA / "hex20_small.bdf", nodes='root = { set = "SPC_1" }')
    modes = solve_modes(model, make_support(model, "cantilever", root="root"), count=4)
    assert rel(modes.frequencies_hz, solid_hz(model, model.fe.sets["SPC_1"], 4)) < 1e-8


def test_wrong_node_order_shows(tmp_path):
    """CHEXA20 written in VTK's order (top edges before vertical ones) and CTETRA10 in Gmsh's
    (G9, G10 exchanged): every cell folds, refused as inverted (the reader's order conversion is
    what makes the shipped decks build)."""
    cases = [("hexahedron20", gen.hex20_mesh(), np.arange(20)),
             ("tetra10", gen.tet10_mesh(), np.r_[0:8, 9, 8])]
    for cell, mio, order in cases:
        p = tmp_path / f"{cell}.bdf"
        p.write_text(gen.solid_deck(mio, cell, "large", order=order))
        with pytest.raises(InputError, match=f"{cell} cell 0 .0-based. is inverted"):
            deck_model(tmp_path, p)


# -- frames ---------------------------------------------------------------------------------------

def frame_hz(model, held_points, k=10):
    return held_hz(model.K, model.M, (6 * np.asarray(held_points)[:, None] + np.arange(6)).ravel(), k)


def native_frame_hz(text):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "space_frame.toml"
        p.write_text(text)
        m = load_model(p)
    held = [int(m.named_nodes[n].dofs[0]) // 6 for n in ("A1", "A2", "A3", "A4")]
    return frame_hz(m, held)


def test_cbeam_pbeam_frame_equals_space_frame_toml(tmp_path):
    """frame_pbeam.bdf: 44 CBEAMs, PBEAM sections of space_frame.toml (K1 = K2 = 0: rigid in
    shear, as the Euler-Bernoulli model file), MAT1 E, NU (G = E / 2.6), brace oriented by G0;
    clamped at SPC_1 (A1..A4, 123456): the 10 lowest frequencies equal the native model's to TWIN."""
    model = deck_model(tmp_path, DATA / "frame_pbeam.bdf", nodes='T2 = { set = "SET1_11" }')
    assert model.family == "frame3d" and model.meta["elements"] == 44
    np.testing.assert_array_equal(model.named_nodes["T2"].position, [2.0, 0.0, 1.5])
    assert model.fe.G == E / (2 * (1 + NU))
    f = frame_hz(model, model.fe.sets["SPC_1"])
    assert rel(f, native_frame_hz((ROOT / "data/models/space_frame.toml").read_text())) < TWIN


def roark_rectangle_J(a, b):
    """St Venant J of an a x b rectangle, a >= b: Roark's Formulas for Stress and Strain, 7th ed.,
    Table 10.7 case 4 (written here independently of the reader)."""
    a, b = max(a, b), min(a, b)
    return a * b**3 * (1.0 / 3.0 - 0.21 * b / a * (1 - b**4 / (12 * a**4)))


def saint_venant_rectangle_J(a, b, terms=50):
    """The exact series (Timoshenko & Goodier, Theory of Elasticity, 3rd ed., sec. 109)."""
    a, b = max(a, b), min(a, b)
    n = np.arange(1, 2 * terms, 2)
    return a * b**3 / 3 * (1 - 192 / np.pi**5 * b / a * np.sum(np.tanh(n * np.pi * a / (2 * b)) / n**5))


def test_pbarl_bar_frame_equals_native_with_roark_torsion(tmp_path):
    """frame_pbarl.bdf: PBARL BAR 30 x 50 mm (brace 30 x 30): A, I1, I2 of the rectangle and J by
    Roark's formula; the native model file with those torsion constants: frequencies to TWIN.
    Roark's J is within 0.5 % of the exact St Venant series for these two rectangles."""
    J1, J2 = roark_rectangle_J(0.05, 0.03), roark_rectangle_J(0.03, 0.03)
    for (a, b), J in (((0.05, 0.03), J1), ((0.03, 0.03), J2)):
        assert abs(J / saint_venant_rectangle_J(a, b) - 1) < 5e-3
    text = (ROOT / "data/models/space_frame.toml").read_text()
    text = text.replace("torsion = 2.5e-7", f"torsion = {J1!r}").replace("torsion = 1.14e-7", f"torsion = {J2!r}")
    model = deck_model(tmp_path, DATA / "frame_pbarl.bdf")
    assert rel(frame_hz(model, model.fe.sets["SPC_1"]), native_frame_hz(text)) < TWIN


def test_pbarl_shapes_closed_forms():
    """ROD, TUBE, BOX against their closed forms (I = pi r^4 / 4; Bredt's J = 4 Am^2 / (ds/t))."""
    r = pbarl_section("ROD", [0.02])
    assert math.isclose(r["i1"], math.pi * 0.02**4 / 4) and math.isclose(r["J"], math.pi * 0.02**4 / 2)
    t = pbarl_section("TUBE", [0.02, 0.015])
    assert math.isclose(t["area"], math.pi * (0.02**2 - 0.015**2))
    w, h, t1, t2 = 0.1, 0.06, 0.004, 0.005
    b = pbarl_section("BOX", [w, h, t1, t2])
    Am = (w - t2) * (h - t1)
    assert math.isclose(b["J"], 4 * Am**2 / (2 * (w - t2) / t1 + 2 * (h - t1) / t2), rel_tol=1e-12)
    assert math.isclose(b["i2"], (w * h**3 - (w - 2 * t2) * (h - 2 * t1) ** 3) / 12)


def test_mixed_deck_refused(tmp_path):
    text = (DATA / "hex20_small.bdf").read_text().replace("ENDDATA", "CBAR    900     7       1000    1007    1.\nENDDATA")
    p = tmp_path / "mixed.bdf"
    p.write_text(text)
    with pytest.raises(InputError, match="either a solid or a frame model"):
        deck_model(tmp_path, p)


@pytest.mark.parametrize("mat1,nu,G", [("MAT1,3,2.1e11,8.0e10,,7850.", 2.1e11 / 1.6e11 - 1, 8.0e10),
                                        ("MAT1,3,2.1e11,,0.3,7850.", 0.3, 2.1e11 / 2.6),
                                        ("MAT1,3,,8.0e10,0.25,7850.", 0.25, 8.0e10)])
def test_mat1_blank_field_rule(mat1, nu, G, tmp_path):
    p = tmp_path / "d.bdf"
    p.write_text(f"BEGIN BULK\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,0.,1.,0.\nGRID,4,,0.,0.,1.\n"
                 f"CTETRA,1,7,1,2,3,4\nPSOLID,7,3\n{mat1}\nENDDATA\n")
    m = read_deck(p).materials[3]
    assert math.isclose(m.nu, nu) and math.isclose(m.G, G) and math.isclose(m.E, 2 * (1 + m.nu) * m.G)


# -- one-line errors ------------------------------------------------------------------------------
BASE = ("$ base\nBEGIN BULK\nGRID    1               0.      0.      0.\nGRID    2               1.      0.      0.\n"
        "GRID    3               0.      1.      0.\nGRID    4               0.      0.      1.\n"
        "CTETRA  1       7       1       2       3       4\nPSOLID  7       3\nMAT1    3       2.1+11          .3      7850.\n"
        "ENDDATA\n")
ERRORS = [
    ("GRID    2               1.      0.      0.", "GRID    2               1.x     0.      0.", "line 4: GRID: field 4 (X1) must be a number"),
    ("GRID    2               1.      0.      0.", "GRID    2               nan     0.      0.", "must be finite"),
    ("GRID    2 ", "GRID    2a", "must be an integer"),
    ("CTETRA  1       7       1       2       3       4", "CTETRA  1       7       1       2       3       9", "refers to grid 9, which no GRID defines"),
    ("GRID    4               0.      0.      1.", "GRID    4               0.      0.      1.\nGRID    4               1.      1.      1.", "grid 4 is defined twice"),
    ("PSOLID  7       3", "PSOLID  8       3", "names property 7, which the deck does not define"),
    ("MAT1    3 ", "MAT1    5 ", "names material 3, which no MAT1"),
    ("MAT1    3       2.1+11          .3      7850.", "MAT1    3       2.1+11          .3", "has no RHO"),
    ("MAT1    3       2.1+11          .3      7850.", "MAT1    3       2.1+11", "fewer than two of E, G, NU"),
    ("ENDDATA", "CQUAD4  9       7       1       2       3       4\nENDDATA", "line 10: CQUAD4: shell elements"),
    ("ENDDATA", "RBAR    9       1       2\nENDDATA", "RBAR: these rigid elements"),
    ("ENDDATA", "CONM2   9       1               1.\nENDDATA", "CONM2: concentrated masses"),
    ("ENDDATA", "FOOBAR  9\nENDDATA", "FOOBAR: is not a card"),
    ("BEGIN BULK", "BEGIN BULK\nINCLUDE 'other.bdf'", "line 3: INCLUDE"),
    ("GRID    1               0.", "GRID    1       5       0.", "coordinate systems other than the basic"),
    ("CTETRA  1       7       1       2       3       4", "CPENTA  1       7       1       2       3       4       5       6\n+       7       8       9       10      11      12      13      14\n+       15", "15-node CPENTA is not modelled"),
    ("CTETRA  1       7       1       2       3       4", "CTETRA  1       7       1       2       3", "has 3 grids"),
    ("ENDDATA", "SPC     1       1       123     .5\nENDDATA", "enforced displacement"),
    ("ENDDATA", "SPC1    1       127     1\nENDDATA", "components) must be digits 1 to 6"),
    ("ENDDATA", "SET1    2       1       THRU    9\nENDDATA", "set SET1_2 holds grid 5, which no GRID defines"),
    ("BEGIN BULK", "BEGIN BULK\n+       1       2", "continuation line before any card"),
    ("GRID    1               0.      0.      0.", "GRID,1,,0.,0.,0.,,,,,,,", "a free-field line holds"),
]


@pytest.mark.parametrize("old,new,msg", ERRORS, ids=[e[2][:30] for e in ERRORS])
def test_one_line_errors(old, new, msg, tmp_path):
    assert old in BASE
    p = tmp_path / "bad.bdf"
    p.write_text(BASE.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        deck_model(tmp_path, p)
    text = str(exc.value)
    assert msg in text and "\n" not in text and "bad.bdf" in text, text


BAR_BASE = ("BEGIN BULK\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,0.,1.,0.\nCBAR,1,7,1,2,0.,1.,0.\n"
            "PBAR,7,3,1.e-4,1.e-9,1.e-9,2.e-9\nMAT1,3,2.1e11,,0.3,7850.\nENDDATA\n")
BAR_ERRORS = [
    ("CBAR,1,7,1,2,0.,1.,0.", "CBAR,1,7,1,2,0.,1.,0.\n,1", "pin flags"),
    ("CBAR,1,7,1,2,0.,1.,0.", "CBAR,1,7,1,2,0.,1.,0.\n,,,0.1", "end offsets"),
    ("CBAR,1,7,1,2,0.,1.,0.", "CBAR,1,7,1,2", "has no orientation"),
    ("CBAR,1,7,1,2,0.,1.,0.", "CBAR,1,7,1,2,1.,0.,0.", "parallel to the axis"),
    ("CBAR,1,7,1,2,0.,1.,0.", "CBAR,1,7,1,2,9", "G0 = 9 is no GRID"),
    ("PBAR,7,3,1.e-4,1.e-9,1.e-9,2.e-9", "PBAR,7,3,1.e-4,1.e-9,1.e-9,2.e-9,0.5", "non-structural mass"),
    ("PBAR,7,3,1.e-4,1.e-9,1.e-9,2.e-9", "PBARL,7,3,,HAT\n,1.,1.,1.,1.", "TYPE = HAT"),
    ("PBAR,7,3,1.e-4,1.e-9,1.e-9,2.e-9", "PSOLID,7,3", "a PSOLID (a CBAR needs PBAR or PBARL or PBEAM)"),
]


@pytest.mark.parametrize("old,new,msg", BAR_ERRORS, ids=[e[2][:30] for e in BAR_ERRORS])
def test_bar_one_line_errors(old, new, msg, tmp_path):
    p = tmp_path / "bad.bdf"
    p.write_text(BAR_BASE.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        deck_model(tmp_path, p)
    text = str(exc.value)
    assert msg in text and "\n" not in text and "bad.bdf" in text, text


def test_bar_base_deck_builds(tmp_path):
    """The base of the bar error cases is itself a valid one-bar frame: 12 DOFs, free-free K with
    exactly 6 zero eigenvalues (the rigid motions)."""
    (tmp_path / "ok.bdf").write_text(BAR_BASE)
    m = deck_model(tmp_path, tmp_path / "ok.bdf")
    assert m.family == "frame3d" and m.K.shape == (12, 12)
    lam = np.linalg.eigvalsh(m.K.toarray())
    assert (np.abs(lam) < 1e-9 * np.abs(lam).max()).sum() == 6
