"""Write the Nastran-matrix fixtures of tests/test_matrices_nastran.py (run from the repository root):

    .venv/bin/python tests/data/matrices/nastran/make_nastran.py

A steel bar 0.5 x 0.05 x 0.03 m (E = 2.1e11 Pa, nu = 0.3, rho = 7850 kg/m^3) of 4 x 1 x 1 hex8
bricks (tests/solid_meshes.py box_bar). ``bar.bdf``: the bulk-data deck (free field, full
precision): GRID ids 100 + 3 p for a fixed random permutation p of the points (so the ascending
grid order differs from the point order), CHEXA, PSOLID, MAT1, SPC1 1 123 on the root face x = 0,
SET1 2 of the tip face. flexsid's own K and M of that deck (``deck_native.toml``, family mesh) are
written, in Nastran's g-set order (GRIDs ascending, components 1..3: the rotations of solid-only
grids are absent, as Nastran's AUTOSPC removes them):

- ``bar_free.op4``: ASCII OP4 (pyNastran's ``write_op4``, 1P,3E23.16) with KAA, MAA of the free bar;
- ``bar_clamped.op4``: binary OP4 (little-endian Fortran records, written here: header NCOL NROW
  FORM=6 TYPE=2 NAME, one record ICOL IROW NW + doubles per column, a closing record ICOL = NCOL+1)
  with KAA, MAA less the SPC1 components (the root face held);
- ``bar_dofs.csv``: the g-set DOF map of ``bar_free.op4`` (node, dof);
- ``bar.pch``: DMIG KAAX in large field (16 characters, 11 digits) and MAAX in free field (17
  digits), IFO 6, the lower triangle, columns in descending grid order;
- ``bar_small.pch``: DMIG MAAX in small field (8 characters): the parser check against pyNastran.

The model files (``op4_deck.toml``, ``op4_csv.toml``, ``op4_clamped.toml``, ``dmig.toml``,
``dmig_deck.toml``) import them with a rigid named node ``tip`` on SET1_2.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[3]
sys.path.insert(0, str(ROOT / "tests"))  # solid_meshes
sys.path.insert(0, str(ROOT / "tests" / "data" / "nastran"))  # make_decks (card writer)
sys.path.insert(0, str(ROOT))

from make_decks import card  # noqa: E402
from solid_meshes import box_bar  # noqa: E402

E, NU, RHO = 2.1e11, 0.3, 7850.0
L, B, H = 0.5, 0.05, 0.03
HEADER = "# written by tests/data/matrices/nastran/make_nastran.py\n"
TIP = '[nodes]\ntip = { set = "SET1_2", interface = "rigid" }\n'


def deck_text(mesh, ids) -> str:
    pts, conn = mesh.points, mesh.cells[0].data
    out = ["$ flexsid test deck (tests/data/matrices/nastran/make_nastran.py)\nSOL 103\nCEND\nSPC = 1\nBEGIN BULK\n"]
    for k in np.argsort(-ids):  # GRID cards in descending id: the reader sorts
        out.append(card(["GRID", int(ids[k]), None, *map(float, pts[k])], "free"))
    for e, row in enumerate(conn):
        out.append(card(["CHEXA", e + 1, 7, *map(int, ids[row])], "free"))
    out.append(card(["PSOLID", 7, 3], "free"))
    out.append(card(["MAT1", 3, E, None, NU, RHO], "free"))
    out.append(card(["SPC1", 1, 123, *map(int, ids[mesh.point_sets["root"]])], "free"))
    out.append(card(["SET1", 2, *map(int, ids[mesh.point_sets["tip"]])], "free"))
    out.append("ENDDATA\n")
    return "".join(out)


def write_op4_binary(path: Path, mats: dict[str, np.ndarray]) -> None:
    """Dense real double OP4 in little-endian Fortran unformatted records (see the module doc)."""
    def rec(f, payload: bytes):
        f.write(struct.pack("<i", len(payload)) + payload + struct.pack("<i", len(payload)))

    with open(path, "wb") as f:
        for name, A in mats.items():
            nrow, ncol = A.shape
            rec(f, struct.pack("<4i8s", ncol, nrow, 6, 2, name.ljust(8).encode("ascii")))
            for j in range(ncol):
                nz = np.flatnonzero(A[:, j])
                if nz.size == 0:
                    continue
                v = np.ascontiguousarray(A[nz[0]:nz[-1] + 1, j], dtype="<f8")
                rec(f, struct.pack("<3i", j + 1, int(nz[0]) + 1, 2 * v.size) + v.tobytes())
            rec(f, struct.pack("<3i", ncol + 1, 1, 2) + struct.pack("<d", 1.0))


def dmig_text(name: str, A, node, dof, form: str) -> str:
    """DMIG ``name`` (IFO 6, TIN 2) of the symmetric A: the lower triangle, one column card per
    column with its terms (Gi, Ci, Ai, blank)."""
    import scipy.sparse as sp

    Lw = sp.csc_matrix(sp.tril(sp.csr_matrix(A)))
    out = [card(["DMIG", name, 0, 6, 2, 0, None, None, A.shape[0]], form)]
    for j in np.argsort(-(node * 8 + dof)):
        lo, hi = Lw.indptr[j], Lw.indptr[j + 1]
        if lo == hi:
            continue
        fields = ["DMIG", name, int(node[j]), int(dof[j]), None]
        for i, v in zip(Lw.indices[lo:hi], Lw.data[lo:hi]):
            fields += [int(node[i]), int(dof[i]), float(v), None]
        out.append(card(fields, form))
    return "".join(out)


def main() -> None:
    import scipy.sparse as sp
    from pyNastran.op2.result_objects.matrix import Matrix
    from pyNastran.op4.op4 import write_op4

    from preprocess.model_file import load_model

    mesh = box_bar("hexahedron", L, B, H, nx=4, ny=1, nz=1)
    n = len(mesh.points)
    perm = np.random.default_rng(7).permutation(n)
    ids = 100 + 3 * perm
    (HERE / "bar.bdf").write_text(deck_text(mesh, ids))
    (HERE / "deck_native.toml").write_text(HEADER + '[model]\nname = "bar_deck"\nfamily = "mesh"\n[mesh]\n'
                                           'file = "bar.bdf"\n' + TIP)
    model = load_model(HERE / "deck_native.toml")
    ns = 3 * n
    K, M = model.K[:ns, :ns].toarray(), model.M[:ns, :ns].toarray()
    # flexsid DOF 3 k + a is point k of the deck (GRID card order: every grid is used), component a + 1;
    # the g-set order: grid ids ascending
    from preprocess.deck_nastran import read_deck

    gid = np.asarray(read_deck(HERE / "bar.bdf").grid_ids)
    assert gid.size == n and np.allclose(model.mesh_points, mesh.points[np.argsort(perm)[(gid - 100) // 3]])
    order = np.argsort(gid)
    rows = (3 * order[:, None] + np.arange(3)).ravel()
    node, dof = np.repeat(gid[order], 3), np.tile([1, 2, 3], n)
    Kg, Mg = K[np.ix_(rows, rows)], M[np.ix_(rows, rows)]
    write_op4(str(HERE / "bar_free.op4"), {"KAA": Matrix("KAA", 6, Kg), "MAA": Matrix("MAA", 6, Mg)},
              name_order=["KAA", "MAA"], precision="double", is_binary=False)
    held = np.isin(node, ids[mesh.point_sets["root"]])
    keep = np.flatnonzero(~held)
    write_op4_binary(HERE / "bar_clamped.op4", {"KAA": Kg[np.ix_(keep, keep)], "MAA": Mg[np.ix_(keep, keep)]})
    (HERE / "bar_dofs.csv").write_text("node,dof\n" + "".join(f"{a},{b}\n" for a, b in zip(node, dof)))
    (HERE / "bar.pch").write_text("$ DMIG punch of flexsid's K, M of bar.bdf (make_nastran.py)\n"
                                  + dmig_text("KAAX", Kg, node, dof, "large") + dmig_text("MAAX", Mg, node, dof, "free"))
    (HERE / "bar_small.pch").write_text(dmig_text("MAAX", Mg, node, dof, "small"))
    files = {"op4_deck": 'stiffness = "bar_free.op4"\ndeck = "bar.bdf"\n',
             "op4_csv": 'stiffness = "bar_free.op4"\nmass = "bar_free.op4"\ndofs = "bar_dofs.csv"\nnodes = "bar.bdf"\n',
             "op4_clamped": 'stiffness = "bar_clamped.op4"\nstiffness_name = "KAA"\nmass_name = "MAA"\ndeck = "bar.bdf"\n',
             "dmig": 'stiffness = "bar.pch"\nstiffness_name = "KAAX"\nmass_name = "MAAX"\nnodes = "bar.bdf"\n',
             "dmig_deck": 'stiffness = "bar.pch"\ndeck = "bar.bdf"\n'}
    for name, body in files.items():
        (HERE / f"{name}.toml").write_text(HEADER + f'[model]\nname = "{name}"\nfamily = "matrices"\n[matrices]\n'
                                           + body + TIP)
    _ = sp  # scipy is used by dmig_text


if __name__ == "__main__":
    main()
