"""Readers of assembled stiffness and mass matrices written by FE codes, with their DOF maps.

Every reader returns a :class:`MatrixSet`: K and M (ndof, ndof) sparse CSR in the file's units
(flexsid takes them as SI: N/m, kg), and per row the node id and the DOF number 1..6 (ux, uy, uz,
rx, ry, rz, the Abaqus / CalculiX / Nastran numbering). docs/matrices.md states the formats.

- Matrix Market (``.mtx`` with the ``%%MatrixMarket`` banner, ``scipy.io.mmread``): coordinate or
  array, general or symmetric; the DOF map from a CSV file (columns node, dof; one row per matrix
  row, dof as ux uy uz rx ry rz or 1..6).
- Abaqus ``*MATRIX GENERATE`` / ``*SUBSTRUCTURE MATRIX OUTPUT`` in the coordinate form: one entry
  per line ``node_i, dof_i, node_j, dof_j, value`` (comment lines ``**``), one triangle stored; the
  DOF map is the (node, dof) pairs of both files in ascending order.
- CalculiX 2.20 ``*FREQUENCY, SOLVER=MATRIXSTORAGE`` (or ``*STATIC, SOLVER=MATRIXSTORAGE``):
  ``job.sti`` and ``job.mas`` hold ``row column value`` (1-based, the upper triangle) and ``job.dof``
  one ``node.direction`` per row. ccx removes the DOFs held by ``*BOUNDARY`` before it writes them.
- Nastran OUTPUT4 (``.op4``) and DMIG entries (``.pch``, or a bulk-data deck holding DMIG):
  :mod:`preprocess.matrix_nastran`.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from flexsid.errors import InputError

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")  # DOF numbers 1..6
FORMATS = ("matrix-market", "abaqus", "calculix", "ansys-full", "nastran-op4", "nastran-dmig")
NASTRAN_DECK_SUFFIXES = (".bdf", ".dat", ".nas")


@dataclass
class MatrixSet:
    """K, M (ndof, ndof) CSR; ``node`` (ndof,) node id and ``dof`` (ndof,) 1..6 of each row."""

    K: sp.csr_matrix
    M: sp.csr_matrix
    node: np.ndarray
    dof: np.ndarray
    notes: list[str] = field(default_factory=list)


def _open_text(path: Path, field: str):
    if not path.is_file():
        raise InputError(f"names {path}, which is not a readable file", field=field)
    try:
        return path.read_text(errors="replace")
    except OSError as exc:
        raise InputError(f"cannot be read: {exc.strerror or exc}", file=str(path), field=field) from None


def dof_number(token: str, *, file: str, line: int) -> int:
    """DOF number 1..6 of ``token`` (1..6 or ux, uy, uz, rx, ry, rz, any case)."""
    t = str(token).strip().lower()
    if t in DOF_NAMES:
        return DOF_NAMES.index(t) + 1
    try:
        v = int(float(t))
    except ValueError:
        v = 0
    if v < 1 or v > 6 or str(v) != t.split(".")[0]:
        raise InputError(f"line {line}: dof {token!r} is not one of 1..6 or {', '.join(DOF_NAMES)}", file=file)
    return v


def read_dof_csv(path: Path, field: str = "matrices.dofs") -> tuple[np.ndarray, np.ndarray]:
    """(node ids, dof numbers 1..6) of a CSV DOF map: columns node, dof; a header line optional."""
    text = _open_text(path, field)
    nodes, dofs = [], []
    for k, row in enumerate(csv.reader(text.splitlines()), start=1):
        row = [c.strip() for c in row]
        if not row or not row[0] or row[0].startswith("#"):
            continue
        if k == 1 and row[0].lower() == "node":
            continue
        if len(row) < 2:
            raise InputError(f"line {k}: expected node, dof; got {','.join(row)!r}", file=str(path))
        try:
            nodes.append(int(row[0]))
        except ValueError:
            raise InputError(f"line {k}: node {row[0]!r} is not an integer id", file=str(path)) from None
        dofs.append(dof_number(row[1], file=str(path), line=k))
    if not nodes:
        raise InputError("holds no DOF row (expected lines node, dof)", file=str(path))
    return np.asarray(nodes, dtype=np.int64), np.asarray(dofs, dtype=np.int64)


def read_nodes(path: Path, field: str = "matrices.nodes") -> tuple[np.ndarray, np.ndarray, dict]:
    """(node ids (n,), xyz (n, 3) [m], node sets {name: ids}) of a CSV file (id, x, y, z; header
    optional; no sets), of an Abaqus / CalculiX deck (``.inp``: its *NODE and *NSET), of an Ansys
    archive (``.cdb``: its nodes and components) or of a Nastran bulk-data deck (``.bdf``, ``.dat``,
    ``.nas``: its GRIDs, SPC/SPC1 and SET1 sets)."""
    suffix = path.suffix.lower()
    if suffix in (".cdb", ".inp") + NASTRAN_DECK_SUFFIXES:  # a deck: its nodes and node sets
        if not path.is_file():
            raise InputError(f"names {path}, which is not a readable file", field=field)
        if suffix in NASTRAN_DECK_SUFFIXES:
            from .deck_nastran import read_deck as read_bulk

            deck = read_bulk(path)
            ids = np.asarray(deck.grid_ids, dtype=np.int64)
            return ids, np.asarray(deck.points, dtype=float), {k: ids[np.asarray(v, dtype=np.int64)]
                                                              for k, v in deck.point_sets.items()}
        if suffix == ".cdb":
            from .deck_ansys import read_archive

            deck = read_archive(path)
            sets = deck.components
        else:
            from .deck_abaqus import read_deck

            deck = read_deck(path)
            sets = deck.node_sets
        ids = np.asarray(deck.node_ids, dtype=np.int64)
        return ids, np.asarray(deck.points, dtype=float), {k: ids[np.asarray(v, dtype=np.int64)] for k, v in sets.items()}
    text = _open_text(path, field)
    ids, xyz = [], []
    for k, row in enumerate(csv.reader(text.splitlines()), start=1):
        row = [c.strip() for c in row]
        if not row or not row[0] or row[0].startswith("#"):
            continue
        if k == 1 and not re.match(r"^[+-]?\d+$", row[0]):
            continue  # header
        try:
            if len(row) < 4:
                raise ValueError
            ids.append(int(row[0]))
            xyz.append([float(v) for v in row[1:4]])
        except ValueError:
            raise InputError(f"line {k}: expected id, x, y, z (m); got {','.join(row)!r}", file=str(path)) from None
    if not ids:
        raise InputError("holds no node (expected lines id, x, y, z)", file=str(path))
    ids = np.asarray(ids, dtype=np.int64)
    u, c = np.unique(ids, return_counts=True)
    if np.any(c > 1):
        raise InputError(f"gives node {int(u[c > 1][0])} twice", file=str(path))
    xyz = np.asarray(xyz, dtype=float)
    if not np.all(np.isfinite(xyz)):
        raise InputError("has coordinates that are not finite numbers", file=str(path))
    return ids, xyz, {}


def read_matrix_market(path: Path, field: str) -> sp.csr_matrix:
    """A sparse matrix of a Matrix Market file (scipy.io.mmread; symmetric storage expanded)."""
    from scipy.io import mmread

    if not path.is_file():
        raise InputError(f"names {path}, which is not a readable file", field=field)
    try:
        A = mmread(str(path))
    except (ValueError, OSError, IndexError, TypeError) as exc:
        raise InputError(f"is not a readable Matrix Market file: {str(exc).splitlines()[0] if str(exc) else exc}",
                         file=str(path), field=field) from None
    A = sp.csr_matrix(A)
    if np.iscomplexobj(A.data):
        raise InputError("holds a complex matrix; K and M must be real", file=str(path), field=field)
    return A.astype(float)


def _mirror(rows, cols, vals, n) -> sp.csr_matrix:
    """The full matrix of one stored triangle (diagonal once)."""
    off = rows != cols
    A = sp.coo_matrix((np.concatenate([vals, vals[off]]), (np.concatenate([rows, cols[off]]),
                       np.concatenate([cols, rows[off]]))), shape=(n, n))
    return A.tocsr()


def _one_triangle(rows, cols, file: str, field: str) -> None:
    if np.any(rows < cols) and np.any(rows > cols):
        raise InputError("stores entries on both sides of the diagonal; expected one triangle of a symmetric matrix",
                         file=file, field=field)


def _abaqus_entries(path: Path, field: str):
    text = _open_text(path, field)
    out = []
    for k, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("*"):
            continue
        parts = [p for p in re.split(r"[,\s]+", s) if p]
        if len(parts) != 5:
            raise InputError(f"line {k}: expected node, dof, node, dof, value (the coordinate form of *MATRIX "
                             f"GENERATE); got {len(parts)} fields", file=str(path), field=field)
        try:
            out.append((int(parts[0]), int(parts[1]), int(parts[2]), int(parts[3]), float(parts[4])))
        except ValueError:
            raise InputError(f"line {k}: expected integers node, dof, node, dof and a number", file=str(path),
                             field=field) from None
        if not (1 <= out[-1][1] <= 6 and 1 <= out[-1][3] <= 6):
            raise InputError(f"line {k}: dof outside 1..6", file=str(path), field=field)
    if not out:
        raise InputError("holds no matrix entry", file=str(path), field=field)
    return np.array(out, dtype=float)


def read_abaqus(k_path: Path, m_path: Path) -> MatrixSet:
    """K and M of two Abaqus coordinate-form .mtx files, the DOF map their (node, dof) pairs sorted."""
    ek, em = _abaqus_entries(k_path, "matrices.stiffness"), _abaqus_entries(m_path, "matrices.mass")
    pairs = np.unique(np.vstack([e[:, [0, 1]] for e in (ek, em)] + [e[:, [2, 3]] for e in (ek, em)]).astype(np.int64),
                      axis=0)
    key = pairs[:, 0] * 8 + pairs[:, 1]
    mats = []
    for e, p, fld in ((ek, k_path, "matrices.stiffness"), (em, m_path, "matrices.mass")):
        r = np.searchsorted(key, e[:, 0].astype(np.int64) * 8 + e[:, 1].astype(np.int64))
        c = np.searchsorted(key, e[:, 2].astype(np.int64) * 8 + e[:, 3].astype(np.int64))
        _one_triangle(r, c, str(p), fld)
        mats.append(_mirror(r, c, e[:, 4], len(key)))
    return MatrixSet(mats[0], mats[1], pairs[:, 0], pairs[:, 1], ["DOF map: the (node, dof) pairs of the files"])


def _calculix_entries(path: Path, field: str):
    text = _open_text(path, field)
    try:
        a = np.loadtxt(text.splitlines(), ndmin=2)
    except ValueError:
        raise InputError("is not a CalculiX matrix file (lines: row column value)", file=str(path),
                         field=field) from None
    if a.size == 0 or a.shape[1] != 3:
        raise InputError("is not a CalculiX matrix file (lines: row column value)", file=str(path), field=field)
    return a


def read_calculix(k_path: Path, m_path: Path, dof_path: Path) -> MatrixSet:
    """K, M of CalculiX's job.sti, job.mas (MATRIXSTORAGE) and the DOF map of job.dof."""
    text = _open_text(dof_path, "matrices.dofs")
    node, dof = [], []
    for k, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        m = re.fullmatch(r"(\d+)\.(\d)", s)
        if not m:
            raise InputError(f"line {k}: expected node.direction (CalculiX .dof), got {s!r}", file=str(dof_path))
        node.append(int(m.group(1)))
        dof.append(dof_number(m.group(2), file=str(dof_path), line=k))
    n = len(node)
    mats = []
    for p, fld in ((k_path, "matrices.stiffness"), (m_path, "matrices.mass")):
        a = _calculix_entries(p, fld)
        r, c = a[:, 0].astype(np.int64) - 1, a[:, 1].astype(np.int64) - 1
        if r.min() < 0 or max(r.max(), c.max()) >= n:
            raise InputError(f"refers to row {int(max(r.max(), c.max())) + 1}, but {dof_path.name} maps {n} rows",
                             file=str(p), field=fld)
        _one_triangle(r, c, str(p), fld)
        mats.append(_mirror(r, c, a[:, 2], n))
    return MatrixSet(mats[0], mats[1], np.asarray(node, dtype=np.int64), np.asarray(dof, dtype=np.int64),
                     ["CalculiX MATRIXSTORAGE: the DOFs held by *BOUNDARY are not in the matrices"])


def read_ansys_full_set(path: Path) -> MatrixSet:
    """K, M and the DOF map of an Ansys ``.full`` file (through ansys-mapdl-reader:
    :func:`preprocess.deck_ansys.read_ansys_full`); the DOFs Ansys constrained (zero rows there)
    are removed, as the analysis removed them."""
    from .deck_ansys import read_ansys_full

    K, M, dof_map, _, constrained = read_ansys_full(path)
    keep = np.flatnonzero(~np.asarray(constrained, dtype=bool))
    sel = lambda A: sp.csr_matrix(A)[keep][:, keep].tocsr()  # noqa: E731
    return MatrixSet(sel(K), sel(M), np.asarray(dof_map[keep, 0], dtype=np.int64),
                     np.asarray(dof_map[keep, 1], dtype=np.int64) + 1,
                     [f"Ansys .full: {int(np.sum(constrained))} constrained DOFs removed as Ansys applied them"])


def format_of(path: Path) -> str:
    """The format of a stiffness file by its suffix and first line: Matrix Market (banner), CalculiX
    (.sti), Ansys (.full), Nastran OP4 (.op4), Nastran DMIG (.pch, or a .bdf / .dat / .nas with a
    DMIG card), Abaqus (other .mtx)."""
    suffix = path.suffix.lower()
    if suffix == ".sti":
        return "calculix"
    if suffix == ".full":
        return "ansys-full"
    if suffix == ".op4":
        return "nastran-op4"
    if suffix == ".pch" or suffix in NASTRAN_DECK_SUFFIXES:
        from .matrix_nastran import has_dmig

        if suffix == ".pch" or has_dmig(path):
            return "nastran-dmig"
    try:
        with open(path, errors="replace") as f:
            head = f.readline()
    except OSError:
        head = ""
    if head.lower().startswith("%%matrixmarket"):
        return "matrix-market"
    if suffix == ".mtx":
        return "abaqus"
    raise InputError(f"has suffix {suffix!r}, from which the format cannot be told; give matrices.format = one of "
                     f"{', '.join(FORMATS)}", file=str(path), field="matrices.stiffness")


def write_matrix_market(path: Path, A: sp.spmatrix, comment: str = "") -> None:
    """Write the symmetric sparse A as Matrix Market coordinate real symmetric (17 digits)."""
    from scipy.io import mmwrite

    mmwrite(str(path), sp.coo_matrix(A), comment=comment, field="real", precision=17, symmetry="symmetric")


def write_abaqus(path: Path, A: sp.spmatrix, node: np.ndarray, dof: np.ndarray, comment: str = "") -> None:
    """Write the lower triangle of the symmetric A in Abaqus' coordinate form (node, dof, node, dof, value)."""
    L = sp.coo_matrix(sp.tril(A))
    lines = [f"** {comment}"] if comment else []
    lines += [f"{node[i]},{dof[i]}, {node[j]},{dof[j]}, {v:.17e}" for i, j, v in zip(L.row, L.col, L.data)]
    Path(path).write_text("\n".join(lines) + "\n")


__all__ = ["MatrixSet", "FORMATS", "NASTRAN_DECK_SUFFIXES", "DOF_NAMES", "read_dof_csv", "read_nodes", "read_matrix_market", "read_abaqus", "read_ansys_full_set",
           "read_calculix", "format_of", "write_matrix_market", "write_abaqus"]
