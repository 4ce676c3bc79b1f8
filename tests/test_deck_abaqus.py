"""Abaqus / CalculiX decks read by flexsid's own reader (preprocess/deck_abaqus.py).

References: the CalculiX 2.20 runs of tests/data/ccx/ (ccx_reference.json; the decks
``<case>_mesh.inp`` are the ones CalculiX solved) and flexsid's meshio path on the same meshes
(an independent route to the same points and cells: meshio's .vtu reader or tests/solid_meshes.py).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import meshio
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexsid.errors import InputError
from preprocess.deck_abaqus import read_deck
from preprocess.mesh3d import solid_model_from_mesh
from preprocess.model_file import load_model
from solid_meshes import box_bar

DATA = Path(__file__).parent / "data"
CCX = DATA / "ccx"
REF = json.loads((CCX / "ccx_reference.json").read_text())["cases"]
_spec = importlib.util.spec_from_file_location("make_decks", DATA / "abaqus" / "make_decks.py")
hand = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hand)
SAME = 1e-5  # as tests/test_ccx_reference.py: 7 printed digits of ccx plus the eigensolver, with margin
TWIN = 1e-10  # the same K and M up to a renumbering: round-off of the shift-invert eigensolver only
E, NU, RHO = 2.1e11, 0.3, 7850.0


def deck_model(tmp_path, deck, extra="", nodes='root = { set = "ROOT" }', name="m.toml"):
    """load_model of a model file naming ``deck`` (no [material] unless ``extra`` gives one)."""
    p = tmp_path / name
    p.write_text(f'[model]\nname = "deck"\nfamily = "mesh"\n[mesh]\nfile = "{Path(deck).as_posix()}"\n{extra}\n'
                 + (f"[nodes]\n{nodes}\n" if nodes else ""))
    return load_model(p)


def held_hz(model, held_points, k):
    """The k lowest frequencies [Hz] with ux, uy, uz of ``held_points`` held (named nodes left free)."""
    dofs = np.asarray(model.point_dofs)[:, :3]
    n_solid = int(dofs.max()) + 1
    free = np.setdiff1d(np.arange(n_solid), dofs[held_points].ravel())
    K, M = model.K[free][:, free], model.M[free][:, free]
    lam = spla.eigsh(sp.csc_matrix(K), k, sp.csc_matrix(M), sigma=0.0, which="LM", return_eigenvectors=False,
                     tol=1e-12)
    return np.sort(np.sqrt(lam)) / (2 * np.pi)


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1)))


# -- the CalculiX decks themselves --------------------------------------------------------------

@pytest.mark.parametrize("case", ["hex8", "hex20", "hex20_jitter", "tet10", "tet10_jitter"])
def test_ccx_deck_is_its_vtu_twin_and_matches_calculix(case, tmp_path):
    """The deck CalculiX solved, read as a model (material from its *MATERIAL, root = its NSET ROOT):
    (a) points and cells equal the .vtu twin's (node ids 1..n are the twin's order: no renumbering);
    (b) with ROOT held, the 12 clamped frequencies equal CalculiX's to SAME (C3D10 with the ccx mass
    rule, as in tests/test_ccx_reference.py)."""
    extra = 'mass_rule = "ccx"' if case.startswith("tet") else ""
    model = deck_model(tmp_path, CCX / f"{case}_mesh.inp", extra)
    assert model.meta["material_source"].startswith("deck *MATERIAL STEEL")
    assert (model.material.youngs_modulus, model.material.poisson_ratio, model.material.density) == (E, NU, RHO)
    twin = meshio.read(CCX / f"{case}.vtu")
    np.testing.assert_array_equal(model.mesh_points, twin.points)
    (blk,) = twin.cells
    (ctype, conn), = [(b.cell.name, b.conn) for b in model.fe.mesh.blocks]
    assert ctype == blk.type
    np.testing.assert_array_equal(conn, blk.data)
    root = model.fe.sets["ROOT"]
    np.testing.assert_array_equal(root, np.flatnonzero(np.abs(twin.points[:, 0]) < 1e-12))
    assert rel(held_hz(model, root, 12), REF[case]["clamped_hz"]) < SAME


def test_ccx_deck_cantilever_through_named_node(tmp_path):
    """`flexsid modes --bc cantilever` on the deck: the rigid tie of [nodes] root = { set = "ROOT" }
    held is ROOT held; the 6 lowest frequencies equal CalculiX's C3D20 run to SAME."""
    from preprocess.eigen import solve_modes
    from preprocess.supports import make_support

    model = deck_model(tmp_path, CCX / "hex20_mesh.inp")
    modes = solve_modes(model, make_support(model, "cantilever", root="root"), count=6)
    assert rel(modes.frequencies_hz, REF["hex20"]["clamped_hz"][:6]) < SAME


def test_model_file_material_wins(tmp_path):
    """A [material] in the model file replaces the deck's: E x 4 doubles every frequency (f ~ sqrt(E/rho))."""
    deck = CCX / "hex8_mesh.inp"
    model = deck_model(tmp_path, deck, f"[material]\nyoungs_modulus = {4 * E}\ndensity = {RHO}\npoisson_ratio = {NU}")
    assert model.meta["material_source"] == "model file [material]"
    f = held_hz(model, model.fe.sets["ROOT"], 4)
    assert rel(f, 2 * np.array(REF["hex8"]["clamped_hz"][:4])) < SAME


# -- hand-made decks ----------------------------------------------------------------------------

def test_hand_deck_sparse_ids_two_line_c3d20_sets_and_step(tmp_path):
    """hex20_sparse.inp (make_decks.py): sparse, unsorted ids, C3D20 over two lines, GENERATE sets,
    an *ELSET of *ELSETs in the section, a *STEP skipped. Against the meshio mesh it was written
    from: the same points (after the id renumbering), ROOT = the root face, clamped frequencies to TWIN."""
    deck_file = DATA / "abaqus" / "hex20_sparse.inp"
    assert deck_file.read_text() == hand.deck_text()  # the shipped deck is the generator's
    deck = read_deck(deck_file)
    mesh = hand.bar()
    ids = hand.node_ids(mesh)
    pos = {int(i): k for k, i in enumerate(deck.node_ids)}
    perm = np.array([pos[int(i)] for i in ids])  # meshio point -> deck point
    np.testing.assert_array_equal(deck.points[perm], mesh.points)
    np.testing.assert_array_equal(deck.blocks[0][1], perm[mesh.cells[0].data])
    assert set(deck.element_sets) == {"FIRST", "REST", "ALLE", "GEN"}
    assert [r.tolist() for _, r in deck.element_sets["ALLE"]] == [[0, 1, 2]]
    assert [r.tolist() for _, r in deck.element_sets["GEN"]] == [[1, 2]]
    assert deck.ignored == {"HEADING": 1, "STEP": 1}
    model = deck_model(tmp_path, deck_file)
    np.testing.assert_array_equal(np.sort(model.fe.sets["ROOT"]), np.sort(perm[mesh.point_sets["root"]]))
    ref = solid_model_from_mesh(mesh, E, NU, RHO)
    f_ref = held_hz(ref, mesh.point_sets["root"], 6)
    assert rel(held_hz(model, model.fe.sets["ROOT"], 6), f_ref) < TWIN


def _write_deck(path, points, conn, etype, ids=None, extra=""):
    ids = np.arange(1, len(points) + 1) if ids is None else ids
    rows = [f"{i}, {x!r}, {y!r}, {z!r}" for i, (x, y, z) in zip(ids, points.tolist())]
    els = [", ".join(map(str, [e + 1] + ids[c].tolist())) for e, c in enumerate(conn)]
    path.write_text("\n".join(["*NODE", *rows, f"*ELEMENT, TYPE={etype}, ELSET=EALL", *els,
                               "*MATERIAL, NAME=M", "*ELASTIC", f"{E}, {NU}", "*DENSITY", f"{RHO}",
                               "*SOLID SECTION, ELSET=EALL, MATERIAL=M", extra]) + "\n")


def test_c3d10_deck_in_abaqus_order_is_the_meshio_model(tmp_path):
    """A tetra10 bar written as C3D10 with Abaqus's node order (mid-side nodes 5..10 on the edges
    (1,2), (2,3), (3,1), (1,4), (2,4), (3,4): meshio's order) gives the meshio model's free-free
    elastic frequencies to TWIN; the Gmsh order (mid-nodes 9 and 10 swapped) put in its place is
    refused (the swapped mid-nodes fold every cell: det J < 0), so a wrong mid-node order shows."""
    mesh = box_bar("tetra10", 0.3, 0.04, 0.05, 4, 1, 1, sets=False, jitter=0.2, seed=1)
    conn = mesh.cells[0].data
    rng = np.random.default_rng(0)
    ids = rng.permutation(len(mesh.points)) * 3 + 10  # sparse, unsorted
    _write_deck(tmp_path / "t10.inp", mesh.points, conn, "C3D10", ids)
    ref = solid_model_from_mesh(mesh, E, NU, RHO)
    model = deck_model(tmp_path, tmp_path / "t10.inp", nodes="")

    def free12(m):
        v0 = np.random.default_rng(7).standard_normal(m.ndof)  # ARPACK's own start vector varies by process
        lam = spla.eigsh(sp.csc_matrix(m.K), 12, sp.csc_matrix(m.M), sigma=-1e4, which="LM",
                         return_eigenvectors=False, tol=1e-12, v0=v0)
        return np.sort(np.sqrt(np.abs(lam))) / (2 * np.pi)

    f_ref, f = free12(ref)[6:], free12(model)[6:]
    assert rel(f, f_ref) < TWIN
    swapped = conn[:, [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]]
    _write_deck(tmp_path / "gmsh.inp", mesh.points, swapped, "C3D10", ids)
    with pytest.raises(InputError, match="inverted: negative Jacobian"):  # measured: all 24 cells refused
        deck_model(tmp_path, tmp_path / "gmsh.inp", nodes="", name="g.toml")


def test_inverted_c3d8_refused(tmp_path):
    """C3D8 with the two corner faces exchanged (5-8 first): every cell has det J < 0, refused."""
    mesh = box_bar("hexahedron", 0.3, 0.05, 0.05, 3, 1, 1, sets=False)
    conn = mesh.cells[0].data[:, [4, 5, 6, 7, 0, 1, 2, 3]]
    _write_deck(tmp_path / "inv.inp", mesh.points, conn, "C3D8")
    with pytest.raises(InputError, match="inverted") as exc:
        deck_model(tmp_path, tmp_path / "inv.inp", nodes="")
    assert "\n" not in str(exc.value)


# -- one-line errors ----------------------------------------------------------------------------

GOOD = """** one tetrahedron
*NODE
1, 0, 0, 0
2, 1, 0, 0
3, 0, 1, 0
4, 0, 0, 1
*ELEMENT, TYPE=C3D4, ELSET=EALL
1, 1, 2, 3, 4
*NSET, NSET=ROOT
1, 2, 3
*MATERIAL, NAME=M
*ELASTIC
2.1e11, 0.3
*DENSITY
7850
*SOLID SECTION, ELSET=EALL, MATERIAL=M
"""
BAD = [  # (replace this, with that, the line and the words the message must hold)
    ("3, 0, 1, 0", "3, 0, one, 0", 5, "must be a number"),
    ("3, 0, 1, 0", "3, 0, nan, 0", 5, "must be finite"),
    ("3, 0, 1, 0", "2, 0, 1, 0", 5, "defined twice"),
    ("3, 0, 1, 0", "99999999999, 0, 1, 0", 5, "must lie in 1 to"),
    ("3, 0, 1, 0", "3, 0", 5, "id, x, y[, z]"),
    ("1, 1, 2, 3, 4", "1, 1, 2, 3, 9", 8, "node 9, which no *NODE defines"),
    ("1, 1, 2, 3, 4", "1, 1, 2, 3", 8, "3 node ids"),
    ("1, 1, 2, 3, 4", "1, 1, 2, 3, 3", 8, "lists a node twice"),
    ("*NSET", "*ELEMENT, TYPE=S4R\n2, 1, 2, 3, 4\n*NSET", 9, "element type S4R is not supported"),
    ("*NSET", "*Element, type=B31\n2, 1, 2\n*NSET", 9, "element type B31 is not supported"),
    ("1, 2, 3\n", "1, 2, 77\n", 9, "holds node 77"),
    ("1, 2, 3\n", "1, 2, TOP\n", 10, "got 'TOP'"),
    ("** one tetrahedron\n", "*INCLUDE, INPUT=nodes.inp\n", 1, "copy the included file"),
    ("** one tetrahedron\n", "*EQUATION\n", 1, "*EQUATION is not modelled"),
    ("** one tetrahedron\n", "*FOO\n", 1, "*FOO is not a keyword"),
    ("** one tetrahedron\n", "0.5\n", 1, "data line before any keyword"),
    ("7850\n", "7850\n*STEP\n*FREQUENCY\n", 16, "*STEP has no *END STEP"),
    ("2.1e11, 0.3", "2.1e11", 13, "'E, nu[, temperature]'"),
    ("2.1e11, 0.3", "2.1e11, 0.6", 13, "-1 < nu < 0.5"),
    ("MATERIAL=M\n", "MATERIAL=X\n", 16, "names material 'X'"),
    ("*DENSITY\n7850\n", "", 11, "has no *DENSITY"),
    ("*SOLID SECTION, ELSET=EALL, MATERIAL=M\n",
     "*SOLID SECTION, ELSET=EALL, MATERIAL=M\n*MATERIAL, NAME=N\n*ELASTIC\n1e9, 0.3\n*DENSITY\n1000\n"
     "*SOLID SECTION, ELSET=EALL, MATERIAL=N\n", 17, "2 different materials"),
]


@pytest.mark.parametrize("old, new, line, words", BAD, ids=[b[3][:24] for b in BAD])
def test_bad_deck_is_one_line_error(tmp_path, old, new, line, words):
    """Each malformed deck: one InputError line naming the deck, the line and what was expected."""
    assert old in GOOD
    (tmp_path / "bad.inp").write_text(GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        deck_model(tmp_path, tmp_path / "bad.inp")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("bad.inp: ") and f"line {line}:" in msg and words in msg, msg


def test_good_deck_and_missing_node_block(tmp_path):
    """The base deck of the error cases builds (so each case fails by its one change); a deck
    without *NODE says so."""
    (tmp_path / "ok.inp").write_text(GOOD)
    model = deck_model(tmp_path, tmp_path / "ok.inp")
    assert model.meta["deck_element_types"] == {"C3D4": 1} and abs(model.mass - RHO / 6) < 1e-9 * RHO
    (tmp_path / "nonode.inp").write_text("*ELEMENT, TYPE=C3D4\n1, 1, 2, 3, 4\n")
    with pytest.raises(InputError, match="has no \\*NODE data"):
        deck_model(tmp_path, tmp_path / "nonode.inp", nodes="")
