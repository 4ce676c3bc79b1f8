"""MBDyn's modal-element FEM file (``.fem``), the format ``mbdyn``: a writer and a reader.

The file is the one MBDyn's ``modal`` joint reads (MBDyn input manual, "FEM File Format";
``mbdyn/struct/modal.cc``): ``** RECORD GROUP <n>`` lines open the records, whose numbers are
read as free-format tokens. Records and their layout (all 1-based in MBDyn, 0-based here):

====  ==========================================================================================
RG    contents
====  ==========================================================================================
1     one comment line, then REV, nodes, normal, attachment, constraint, rejected modes
      (modes = normal + attachment + constraint - rejected)
2     the FEM node labels (strings without white space)
3, 4  initial modal amplitudes and rates (optional)
5-7   node X, Y, Z [m] in the frame of the modal node
8     per mode (rejected ones first, skipped): a comment line, then per node X Y Z RX RY RZ
9, 10 modal mass and stiffness, row by row (MBDyn reads row i = mode i)
11    lumped masses per node: m m m Jx Jy Jz (optional)
12    mass, centre of mass, 3 x 3 inertia tensor about the centre of mass, row by row
      (off-diagonals -int x y dm: MBDyn shifts it with J_O = J_cg - m x~ x~) (optional)
13    modal damping (optional)
14-18 invariants 3, 4, 8, 5, 9 (3 x nq; 3 x nq; 3 x 3 x nq; 3 x nq x nq; 3 x 3 x nq x nq)
19    stress stiffening: a count, then per matrix its index and nq x nq numbers; index 1..6
      K0w (omega products xx yy zz xy yz zx), 7..9 K0r (angular acceleration), 10..12 K0t
      (acceleration minus gravity), 12 + 6 (p - 1) + 1..3 K0F and + 4..6 K0M at interface node p
====  ==========================================================================================

Mapping to the SID (docs/sid.md; MBDyn tecman, "Invariants" and "Quasi static corrections"):
Inv3 = Ct.M0^T, Inv4 = Cr.M0^T, Inv8_j = Gr_j / 2 = -int c~ Phi_j~ dm, Inv5[:, j, k] =
int Phi_j x Phi_k dm = Ge[k, 3 j:3 j + 3] / 2, Inv9_jk = int Phi_j~ Phi_k~ dm (from the side group
inertia A), K0w_m = geometric part of Oe.M1[:, m, :], K0r_a = geometric part of Cr.M1[:, a, :],
K0t_a = Ct.M1[:, a, :], K0F_d = -phi.M1[d], K0M_d = -psi.M1[d] (MBDyn's interface load is the
force on the node from the body; the SID's the force on the body). The reader rebuilds every
mass-type object from these records, else from RG 11 (lumped masses, as MBDyn does), and RG 12.

Numbers are written with 17 significant digits, so every float64 reads back bit for bit. flexsid
adds comment lines before RG 1 (``** flexsid ...``, ignored by MBDyn) with the mode names, the
frame type and, where a node label is unfit for MBDyn's input, the original labels of the
integers written in RG 2. Every problem of a file read is one :class:`flexsid.errors.InputError`
naming the file, the line, the record group and what was expected; sizes are checked against
:mod:`flexsid.limits` before anything is allocated.
"""

from __future__ import annotations

import json
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .atomic import write_text
from .errors import InputError
from .limits import check_count, check_memory
from .schema import file_kind
from .sid import (CONVENTIONS, EXPORT_QUANTITIES, GROUP_INERTIA, GROUP_STIFFENING, OE_PAIRS, SID, Refmod, SIDNode,
                  SIDSchemaError, Taylor, oe_matrices, printable, register_format, skew)

SIGNIFICANT_DIGITS = 17  # of every number written: every float64 reads back bit for bit
REVISION = "REV0"
TEXT_BYTES_PER_BYTE = 16  # memory estimate [bytes] of the tokens and arrays per byte of text
MAX_RECORD = 19  # the highest record group MBDyn reads
N_RIGID_STIFF = 12  # RG 19 indices before the per-node ones: K0w 1..6, K0r 7..9, K0t 10..12
SAFE_LABEL = re.compile(r"[A-Za-z0-9_.+-]+")  # labels written as they are (MBDyn input strings)
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?")
_HEAD = re.compile(r"^\s*\*\*\s*RECORD\s+GROUP\s+(\S+?)\s*(,.*)?$", re.IGNORECASE)
_END = re.compile(r"^\s*\*\*\s*END\s+OF\s+FILE", re.IGNORECASE)
_META = re.compile(r"^\s*\*\*\s*flexsid\s+(node labels|mode names|frame)\s*=\s*(.*)$")


@dataclass
class FemData:
    """The records of one FEM file, 0-based arrays, SI units; None where a record is absent.

    shapes (n, 6, nq): X Y Z RX RY RZ per node and mode; lumped (n, 6); inertia (mass [kg],
    centre of mass (3,) [m], J about it (3, 3) [kg m^2]); inv3, inv4 (3, nq); inv8 (3, 3, nq) with
    inv8[:, :, j] = Inv8_j; inv5 (3, nq, nq) with inv5[:, j, k] = Inv5_jk; inv9 (3, 3, nq, nq);
    stiff: RG 19 index (1-based, as in the file) -> nq x nq matrix."""

    labels: list[str]
    xyz: np.ndarray
    shapes: np.ndarray
    Me: np.ndarray
    Ke: np.ndarray
    De: np.ndarray | None = None
    q0: np.ndarray | None = None
    qd0: np.ndarray | None = None
    lumped: np.ndarray | None = None
    inertia: tuple[float, np.ndarray, np.ndarray] | None = None
    inv3: np.ndarray | None = None
    inv4: np.ndarray | None = None
    inv8: np.ndarray | None = None
    inv5: np.ndarray | None = None
    inv9: np.ndarray | None = None
    stiff: dict[int, np.ndarray] = field(default_factory=dict)
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return int(self.Me.shape[0])


# ------------------------------------------------------------------------------------------
# the invariants: one place for the formulas
# ------------------------------------------------------------------------------------------

def j_shift(mass: float, c, J) -> np.ndarray:
    """J about the point at -c from the centre of mass: J + m (|c|^2 I - c c^T) (the parallel-axis
    shift MBDyn applies to RG 12, J_O = J_cg - m c~ c~); pass -m to shift back to the centre."""
    c = np.asarray(c, dtype=float)
    return np.asarray(J, dtype=float) + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


def inv9_from_a(A: np.ndarray) -> np.ndarray:
    """Inv9[:, :, j, k] = int Phi_j~ Phi_k~ dm = A[:, :, k, j] - tr A[:, :, j, k] I."""
    tr = np.einsum("aajk->jk", A)
    return A.transpose(0, 1, 3, 2) - np.einsum("ab,jk->abjk", np.eye(3), tr)


def a_from_inv9(inv9: np.ndarray) -> np.ndarray:
    """The inverse of :func:`inv9_from_a`: tr Inv9_jk = -2 tr A_jk, so A_kj = Inv9_jk + tr A_jk I."""
    tr = -0.5 * np.einsum("aajk->jk", inv9)
    return (inv9 + np.einsum("ab,jk->abjk", np.eye(3), tr)).transpose(0, 1, 3, 2)


def oe1_mass_from_a(A: np.ndarray) -> np.ndarray:
    """The mass part of Oe.M1, int Phi_k^T E_i Phi_l dm = sum_ab E_i[a, b] A[a, b, k, l]: (nq, 6, nq)."""
    E = np.stack(list(oe_matrices().values()))
    return np.einsum("iab,abkl->kil", E, A)


def lumped_invariants(xyz, shapes, lumped) -> dict[str, object]:
    """Mass [kg], static moment S (3,), J about the origin (3, 3) and Inv3, Inv4, Inv5, Inv8, A of
    lumped node masses (MBDyn's sums over the nodes; m_i is the first of the six entries, J_i =
    diag of the last three, as modal.cc takes them)."""
    xyz = np.asarray(xyz, dtype=float)
    m = np.asarray(lumped, dtype=float)[:, 0]
    Ji = np.asarray(lumped, dtype=float)[:, 3:6]
    U, V = shapes[:, 0:3, :], shapes[:, 3:6, :]
    xt = skew(xyz)
    J = np.einsum("i,iab->ab", m, -(xt @ xt)) + np.diag(Ji.sum(axis=0))
    A = np.einsum("i,iak,ibl->abkl", m, U, U)
    inv5 = _inv5(m, U)
    Ut = skew(U.transpose(0, 2, 1))  # (n, nq, 3, 3)
    inv8 = -np.einsum("i,iac,ijcb->abj", m, xt, Ut)
    inv4 = np.einsum("i,iac,ick->ak", m, xt, U) + np.einsum("ia,iak->ak", Ji, V)
    return {"mass": float(m.sum()), "S": m @ xyz, "J": J, "inv3": np.einsum("i,iak->ak", m, U), "inv4": inv4,
            "inv5": inv5, "inv8": inv8, "A": A}


def _inv5(m: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Inv5[:, j, k] = sum_i m_i U_ij x U_ik: (3, nq, nq)."""
    Uj = U.transpose(0, 2, 1)  # (n, nq, 3)
    cross = np.cross(Uj[:, :, None, :], Uj[:, None, :, :])  # (n, nq, nq, 3)
    return np.einsum("i,ijka->ajk", m, cross)


# ------------------------------------------------------------------------------------------
# SID -> records (the writer)
# ------------------------------------------------------------------------------------------

def _m1(t: Taylor, nq: int) -> np.ndarray:
    return t.M1 if t.order >= 1 and t.M1 is not None else np.zeros((t.nrow, t.ncol, nq))


def fem_labels(sid: SID) -> tuple[list[str], bool]:
    """The RG 2 labels of the SID's nodes and whether they were mapped to integers 1..n (done for
    all nodes when any label is unfit for an MBDyn input string: :data:`SAFE_LABEL`)."""
    labels = [str(lb) for lb in sid.frames]
    if all(SAFE_LABEL.fullmatch(lb) for lb in labels):
        return labels, False
    return [str(i) for i in range(1, len(labels) + 1)], True


def fem_from_sid(sid: SID) -> FemData:
    """The records of a SID: nodes, shapes, Me, Ke, De, RG 12 and the invariants RG 14-18, the
    stress-stiffening matrices RG 19 for every node taken as an interface node in frame order."""
    n = sid.nq
    nodes = list(sid.frames.values())
    labels, mapped = fem_labels(sid)
    xyz = np.array([nd.origin.M0[:, 0] for nd in nodes], dtype=float).reshape(-1, 3)
    shapes = np.array([np.vstack([nd.phi.M0, nd.psi.M0]) for nd in nodes], dtype=float).reshape(-1, 6, n)
    c = sid.mdCM.M0[:, 0] / sid.mass
    Jcg = j_shift(-sid.mass, c, sid.J.M0)
    gr = sid.Gr.M0.reshape(3, n, 3)  # [a, j, b] = Gr[a, 3 j + b]
    ge = sid.Ge.M0.reshape(n, n, 3)  # [k, j, a] = Ge[k, 3 j + a]
    inv8 = 0.5 * gr.transpose(0, 2, 1)
    inv5 = 0.5 * ge.transpose(2, 1, 0)
    cr1_mass = inv5.transpose(2, 0, 1)  # Cr1[k, a, l] = Inv5[a, l, k]
    A = (sid.groups.get(GROUP_INERTIA) or {}).get("A")
    inv9 = None
    oe1 = _m1(sid.Oe, n).copy()
    if A is not None and np.shape(A) == (3, 3, n, n):
        A = np.asarray(A, dtype=float)
        inv9 = inv9_from_a(A)
        oe1 -= oe1_mass_from_a(A)
    cr1_geo = _m1(sid.Cr, n) - cr1_mass
    ct1 = _m1(sid.Ct, n)
    stiff = {}
    for i in range(6):
        stiff[1 + i] = oe1[:, i, :]
    for a in range(3):
        stiff[7 + a] = cr1_geo[:, a, :]
        stiff[10 + a] = ct1[:, a, :]
    for p, nd in enumerate(nodes):
        ph1, ps1 = _m1(nd.phi, n), _m1(nd.psi, n)
        for d in range(3):
            stiff[N_RIGID_STIFF + 6 * p + 1 + d] = -ph1[d]
            stiff[N_RIGID_STIFF + 6 * p + 4 + d] = -ps1[d]
    meta = {"mode names": list(sid.refmod.ielastq), "frame": sid.frame_type}
    if mapped:
        meta["node labels"] = [str(lb) for lb in sid.frames]
    De = sid.De.M0 if np.any(sid.De.M0) else None
    return FemData(labels, xyz, shapes, sid.Me.M0, sid.Ke.M0, De, np.zeros(n), np.zeros(n), None,
                   (sid.mass, c, Jcg), sid.Ct.M0.T.copy(), sid.Cr.M0.T.copy(), inv8, inv5, inv9, stiff, meta)


def _num(v: float) -> str:
    return f"{v: .16e}"


def _rows(M: np.ndarray) -> list[str]:
    M = np.asarray(M, dtype=float).reshape(M.shape[0], -1)
    return [" ".join(_num(v) for v in row) for row in M]


def to_text(fem: FemData) -> str:
    """The text of a FEM file (records 1-19 where ``fem`` has them, ``** END OF FILE``)."""
    n, nq = len(fem.labels), fem.nq
    out = ["** MBDyn MODAL DATA FILE", f"** written by flexsid {__version__}: {n} nodes, {nq} modes, SI units "
           "(m, kg, s, N, rad); modal coordinates as the SID's (Me in RECORD GROUP 9)"]
    for key, value in fem.meta.items():
        out.append(f"** flexsid {key} = {json.dumps(value, ensure_ascii=True)}")
    out += ["** RECORD GROUP 1, HEADER", "**   REVISION,  NODE,  NORMAL, ATTACHMENT, CONSTRAINT, REJECTED MODES.",
            f"      {REVISION} {n:9d} {nq:9d} {0:9d} {0:9d} {0:9d}", "**",
            "** RECORD GROUP 2, FINITE ELEMENT NODE LIST", " ".join(fem.labels), "**"]

    def record(num: int, title: str, lines: list[str]) -> None:
        out.extend([f"** RECORD GROUP {num}, {title}", *lines, "**"])

    record(3, "INITIAL MODAL DISPLACEMENTS", _rows((np.zeros(nq) if fem.q0 is None else fem.q0)[None, :]))
    record(4, "INITIAL MODAL VELOCITIES", _rows((np.zeros(nq) if fem.qd0 is None else fem.qd0)[None, :]))
    for i, axis in enumerate("XYZ"):
        record(5 + i, f"NODAL {axis} COORDINATES", [_num(v) for v in fem.xyz[:, i]])
    shapes = []
    for j in range(nq):
        shapes.append(f"**    NORMAL MODE SHAPE #  {j + 1}")
        shapes += _rows(fem.shapes[:, :, j])
    record(8, "MODE SHAPES", shapes)
    record(9, "MODAL MASS MATRIX", _rows(fem.Me))
    record(10, "MODAL STIFFNESS MATRIX", _rows(fem.Ke))
    if fem.lumped is not None:
        record(11, "DIAGONAL OF LUMPED MASS MATRIX", _rows(fem.lumped))
    if fem.inertia is not None:
        m, c, J = fem.inertia
        record(12, "GLOBAL INERTIA PROPERTIES (MASS, CENTRE OF MASS, INERTIA ABOUT IT)",
               [_num(m), *_rows(np.asarray(c)[None, :]), *_rows(J)])
    if fem.De is not None:
        record(13, "MODAL DAMPING MATRIX", _rows(fem.De))
    if fem.inv3 is not None:
        record(14, "INVARIANT 3", _rows(fem.inv3))
    if fem.inv4 is not None:
        record(15, "INVARIANT 4", _rows(fem.inv4))
    if fem.inv8 is not None:
        record(16, "INVARIANT 8", _rows(fem.inv8.transpose(0, 2, 1)))
    if fem.inv5 is not None:
        record(17, "INVARIANT 5", _rows(fem.inv5))
    if fem.inv9 is not None:
        record(18, "INVARIANT 9", _rows(fem.inv9.transpose(0, 2, 3, 1)))
    if fem.stiff:
        lines = [str(len(fem.stiff))]
        for idx in sorted(fem.stiff):
            lines += [str(idx), *_rows(fem.stiff[idx])]
        record(19, "MODAL STRESS STIFFENING MATRIX", lines)
    out.append("** END OF FILE")
    return "\n".join(out) + "\n"


def write_mbdyn(sid: SID, path) -> Path:
    """Write the MBDyn FEM file of ``sid`` to ``path`` atomically."""
    for label, node in sid.frames.items():
        if not np.array_equal(node.AP.M0, np.eye(3)):
            raise InputError(f"node {printable(label, 80)} has axes AP0 other than the body axes; MBDyn FEM nodes "
                             "have no axes of their own (give them to the interface node in the MBDyn input)",
                             field=f"frame/{printable(label, 80)}/AP")
    return write_text(path, to_text(fem_from_sid(sid)))


# ------------------------------------------------------------------------------------------
# text -> records (the reader)
# ------------------------------------------------------------------------------------------

class _Record:
    """The tokens of one record group and the line of each (1-based), for messages."""

    def __init__(self, rg: int, line: int):
        self.rg, self.line = rg, line
        self.tokens: list[str] = []
        self.lines: list[int] = []
        self.comments: list[tuple[int, str]] = []  # comment lines inside the record (RG 1, 8)
        self.pos = 0


class _Fem:
    """Parse state of one file: every refusal names the file, the line and the record group."""

    def __init__(self, file: str):
        self.file = file
        self.ignored: list[str] = []

    def fail(self, line: int | None, rg: int | None, msg: str):
        at = f"line {line}: " if line else ""
        where = f"RECORD GROUP {rg}: " if rg else ""
        raise InputError(f"{at}{where}{printable(msg, 400)}", file=self.file, field="MBDyn FEM")

    def take(self, rec: _Record, count: int, what: str) -> list[str]:
        """The next ``count`` tokens of ``rec``; one error naming what was expected if too few."""
        if rec.pos + count > len(rec.tokens):
            last = rec.lines[-1] if rec.lines else rec.line
            self.fail(last, rec.rg, f"expected {count} numbers for {what}, the record ends after "
                                    f"{len(rec.tokens) - rec.pos}")
        out = rec.tokens[rec.pos:rec.pos + count]
        rec.pos += count
        return out

    def numbers(self, rec: _Record, count: int, what: str, shape=None) -> np.ndarray:
        start = rec.pos
        toks = self.take(rec, count, what)
        try:
            arr = np.array([t.replace("D", "E").replace("d", "e") for t in toks], dtype=float)
            bad = None if np.all(np.isfinite(arr)) else int(np.flatnonzero(~np.isfinite(arr))[0])
        except ValueError:
            arr, bad = None, next(i for i, t in enumerate(toks) if not _NUMBER.fullmatch(t))
        if bad is None:
            bad = next((i for i, t in enumerate(toks) if not _NUMBER.fullmatch(t)), None)
        if bad is not None:
            self.fail(rec.lines[start + bad], rec.rg,
                      f"{_shown(toks[bad])} is not a finite number ({what}, expected one such as -1.25e-03)")
        return arr if shape is None else arr.reshape(shape)

    def integer(self, rec: _Record, what: str, lo: int = 0, hi: int | None = None) -> int:
        line = rec.lines[rec.pos] if rec.pos < len(rec.lines) else rec.line
        t = self.take(rec, 1, what)[0]
        if not re.fullmatch(r"[+-]?\d{1,12}", t):
            self.fail(line, rec.rg, f"{what} must be an integer, got {_shown(t)}")
        v = int(t)
        if v < lo or (hi is not None and v > hi):
            self.fail(line, rec.rg, f"{what} must be in {lo}..{hi}, got {v}" if hi is not None
                      else f"{what} must be >= {lo}, got {v}")
        return v

    def done(self, rec: _Record, what: str) -> None:
        """Tokens after a record's data are left, as MBDyn leaves them (its records are read by
        count); they are listed in ``ignored`` (the SID's provenance)."""
        if rec.pos < len(rec.tokens):
            self.ignored.append(f"RECORD GROUP {rec.rg}: {len(rec.tokens) - rec.pos} tokens after {what} "
                                f"(line {rec.lines[rec.pos]})")


def _shown(s: str, limit: int = 60) -> str:
    return printable(repr(s), limit)


def _split(text: str, fx: _Fem) -> tuple[dict[int, _Record], dict[str, object]]:
    """The records of the text by number, and the flexsid comment lines before RG 1."""
    records: dict[int, _Record] = {}
    meta: dict[str, object] = {}
    cur: _Record | None = None
    for ln, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if _END.match(s):
            break
        m = _HEAD.match(s)
        if m:
            num = m.group(1).rstrip(",")
            if not re.fullmatch(r"\d{1,3}", num):
                fx.fail(ln, None, f"cannot read the record group number {_shown(num)} of {_shown(s)}")
            rg = int(num)
            if not 1 <= rg <= MAX_RECORD:
                fx.fail(ln, rg, f"is not a record group MBDyn reads (1..{MAX_RECORD})")
            if rg in records:
                fx.fail(ln, rg, f"is given twice (first at line {records[rg].line})")
            if rg != 1 and 1 not in records:
                fx.fail(ln, rg, "comes before RECORD GROUP 1 (the header), which must be first")
            cur = records[rg] = _Record(rg, ln)
            continue
        if s.startswith("**"):
            mm = _META.match(s)
            if mm and cur is None:
                try:
                    meta[mm.group(1)] = json.loads(mm.group(2))
                except ValueError:
                    fx.fail(ln, None, f"flexsid {mm.group(1)}: is not JSON: {_shown(mm.group(2))}")
            elif cur is not None:
                cur.comments.append((ln, s))
            continue
        if cur is None or not s:
            continue
        toks = s.split()
        cur.tokens.extend(toks)
        cur.lines.extend([ln] * len(toks))
    return records, meta


def _header(fx: _Fem, rec: _Record) -> tuple[int, int, int]:
    """RG 1: (nodes, modes, rejected modes)."""
    fx.take(rec, 1, "the revision")
    n = fx.integer(rec, "the number of nodes", 0)
    counts = [fx.integer(rec, what, 0) for what in ("normal modes", "attachment modes", "constraint modes",
                                                     "rejected modes")]
    if rec.pos < len(rec.tokens):
        fx.fail(rec.lines[rec.pos], 1, f"expected REV and 5 counts, got {len(rec.tokens)} tokens: "
                                       f"{_shown(' '.join(rec.tokens[:10]))}")
    check_count(n, "nodes", file=fx.file, field="MBDyn FEM RECORD GROUP 1")
    check_count(counts[0] + counts[1] + counts[2], "modes", file=fx.file, field="MBDyn FEM RECORD GROUP 1")
    nq = counts[0] + counts[1] + counts[2] - counts[3]
    if nq < 0:
        fx.fail(rec.line, 1, f"{counts[3]} rejected modes exceed the {nq + counts[3]} modes")
    return n, nq, counts[3]


def parse(text: str, file: str = "<text>") -> FemData:
    """The records of FEM text (:class:`FemData`); every problem one InputError naming ``file``."""
    fx = _Fem(file)
    check_memory(float(len(text)) * TEXT_BYTES_PER_BYTE, f"the tokens of {len(text)} characters of text", file=file)
    records, meta = _split(text, fx)
    if 1 not in records:
        fx.fail(None, None, "has no '** RECORD GROUP 1' line (the header); not an MBDyn FEM file")
    n, nq, nrej = _header(fx, records[1])
    big = 8.0 * (6 * n * (nq + nrej) + 9 * nq * nq + (N_RIGID_STIFF + 6 * n) * nq * nq * (19 in records))
    check_memory(big, f"the records of {n} nodes and {nq} modes", file=file, field="MBDyn FEM RECORD GROUP 1")
    missing = [rg for rg in (2, 5, 6, 7, 8, 9, 10) if rg not in records]
    if missing:
        fx.fail(None, None, f"lacks RECORD GROUP {', '.join(map(str, missing))} (MBDyn needs 1, 2 and 5-10)")

    def rec(rg: int) -> _Record | None:
        return records.get(rg)

    r2 = rec(2)
    labels = fx.take(r2, n, f"the {n} node labels")
    fx.done(r2, "the node labels")
    seen: dict[str, int] = {}
    for i, lb in enumerate(labels):
        if lb in seen:
            fx.fail(r2.lines[i], 2, f"node label {_shown(lb)} is given twice")
        seen[lb] = i

    def vector(rg: int, count: int, what: str, shape=None):
        r = rec(rg)
        if r is None:
            return None
        v = fx.numbers(r, count, what, shape)
        fx.done(r, what)
        return v

    q0 = vector(3, nq, f"{nq} initial modal amplitudes")
    qd0 = vector(4, nq, f"{nq} initial modal rates")
    xyz = np.stack([vector(5 + i, n, f"{n} node {a} coordinates") for i, a in enumerate("XYZ")], axis=1)
    shapes = vector(8, (nrej + nq) * n * 6, f"{nrej + nq} modes x {n} nodes x 6 components", (nrej + nq, n, 6))
    shapes = shapes[nrej:].transpose(1, 2, 0)
    Me = vector(9, nq * nq, f"the {nq} x {nq} modal mass matrix", (nq, nq))
    Ke = vector(10, nq * nq, f"the {nq} x {nq} modal stiffness matrix", (nq, nq))
    lumped = vector(11, n * 6, f"{n} nodes x 6 lumped masses", (n, 6))
    inertia = None
    r12 = rec(12)
    if r12 is not None:
        v = fx.numbers(r12, 13, "mass, 3 centre of mass coordinates and the 3 x 3 inertia tensor")
        fx.done(r12, "the global inertia")
        J = v[4:].reshape(3, 3)
        scale = max(float(np.abs(J).max()), 1e-300)
        if float(np.abs(J - J.T).max()) > 1e-9 * scale:
            fx.fail(r12.line, 12, f"the inertia tensor is not symmetric (J - J^T up to {np.abs(J - J.T).max():.3g})")
        inertia = (float(v[0]), v[1:4], 0.5 * (J + J.T))
    De = vector(13, nq * nq, f"the {nq} x {nq} modal damping matrix", (nq, nq))
    inv3 = vector(14, 3 * nq, f"invariant 3 (3 x {nq})", (3, nq))
    inv4 = vector(15, 3 * nq, f"invariant 4 (3 x {nq})", (3, nq))
    inv8 = vector(16, 9 * nq, f"invariant 8 (3 x 3 x {nq})", (3, nq, 3))
    inv8 = None if inv8 is None else inv8.transpose(0, 2, 1)
    inv5 = vector(17, 3 * nq * nq, f"invariant 5 (3 x {nq} x {nq})", (3, nq, nq))
    inv9 = vector(18, 9 * nq * nq, f"invariant 9 (3 x 3 x {nq} x {nq})", (3, nq, nq, 3))
    inv9 = None if inv9 is None else inv9.transpose(0, 3, 1, 2)
    stiff = _stress_stiffening(fx, rec(19), n, nq)
    if fx.ignored:
        meta["ignored"] = fx.ignored
    return FemData(labels, xyz, shapes, Me, Ke, De, q0, qd0, lumped, inertia, inv3, inv4, inv8, inv5, inv9, stiff,
                   meta)


def _stress_stiffening(fx: _Fem, r: _Record | None, n: int, nq: int) -> dict[int, np.ndarray]:
    if r is None:
        return {}
    top = N_RIGID_STIFF + 6 * n
    count = fx.integer(r, "the number of stress-stiffening matrices", 0, top)
    out: dict[int, np.ndarray] = {}
    for _ in range(count):
        line = r.lines[r.pos] if r.pos < len(r.lines) else r.line
        idx = fx.integer(r, f"a stress-stiffening index (1..{top}: 12 + 6 per node)", 1, top)
        if idx in out:
            fx.fail(line, 19, f"stress-stiffening index {idx} is given twice")
        out[idx] = fx.numbers(r, nq * nq, f"the {nq} x {nq} matrix of index {idx}", (nq, nq))
    fx.done(r, f"{count} matrices")
    return out


# ------------------------------------------------------------------------------------------
# records -> SID
# ------------------------------------------------------------------------------------------

def _taylor(M0, M1=None, symmetric: bool = False) -> Taylor:
    M0 = np.array(M0, dtype=float, ndmin=2)
    return Taylor.make(M0, M1, nq=None if M1 is None else M1.shape[2], symmetric=symmetric)


def mass_objects(fem: FemData) -> dict[str, object]:
    """Mass, centre of mass, J about the origin and the invariants the SID needs: from RG 12 and
    RG 14-18 where the file has them, else from the lumped masses (RG 11) as MBDyn computes them;
    ``source`` says which (None: neither). Missing invariants are zero."""
    nq = fem.nq
    lump = None if fem.lumped is None else lumped_invariants(fem.xyz, fem.shapes, fem.lumped)
    out: dict[str, object] = {"source": {}}
    if fem.inertia is not None:
        m, c, Jcg = fem.inertia
        out.update(mass=m, c=np.asarray(c, dtype=float), J=j_shift(m, c, Jcg))
        out["source"]["inertia"] = "RECORD GROUP 12"
    elif lump is not None and lump["mass"] > 0:
        out.update(mass=lump["mass"], c=lump["S"] / lump["mass"], J=lump["J"])
        out["source"]["inertia"] = "RECORD GROUP 11"
    zeros = {"inv3": np.zeros((3, nq)), "inv4": np.zeros((3, nq)), "inv8": np.zeros((3, 3, nq)),
             "inv5": np.zeros((3, nq, nq))}
    for key, rg in (("inv3", 14), ("inv4", 15), ("inv8", 16), ("inv5", 17)):
        given = getattr(fem, key)
        if given is not None:
            out[key], out["source"][key] = given, f"RECORD GROUP {rg}"
        elif lump is not None:
            out[key], out["source"][key] = lump[key], "RECORD GROUP 11"
        else:
            out[key], out["source"][key] = zeros[key], "none (zero)"
    if fem.inv9 is not None:
        out["A"], out["source"]["A"] = a_from_inv9(fem.inv9), "RECORD GROUP 18"
    elif lump is not None:
        out["A"], out["source"]["A"] = lump["A"], "RECORD GROUP 11"
    else:
        out["A"], out["source"]["A"] = None, "none"
    return out


def sid_from_fem(fem: FemData, file: str = "<text>") -> SID:
    """The SID of the records: nodes (phi, psi from RG 8, their M1 from RG 19 K0F, K0M), the
    mass-type objects (:func:`mass_objects`), Me, Ke, De, and the stiffening of RG 19."""
    fx = _Fem(file)
    nq, n = fem.nq, len(fem.labels)
    mo = mass_objects(fem)
    if "mass" not in mo or not (mo["mass"] > 0):
        fx.fail(None, 12, "the body needs a positive mass: the file has neither RECORD GROUP 12 (mass, centre "
                          "of mass, inertia) nor RECORD GROUP 11 (lumped masses) with mass; MBDyn reads such a "
                          "file only for a clamped modal joint, a flexible body needs one of them")
    labels = fem.labels
    mapped = fem.meta.get("node labels")
    if isinstance(mapped, list) and len(mapped) == n and all(isinstance(s, str) for s in mapped):
        labels = mapped
    for lb in labels:
        if not lb or "/" in lb or lb in (".", "..") or "\0" in lb:
            fx.fail(None, 2, f"{_shown(lb)} is not a node label (empty, '/', '.', NUL)")
    if len(set(labels)) != n:
        fx.fail(None, 2, "the flexsid node labels repeat a label")
    zero = np.zeros((nq, nq))
    stiff = fem.stiff
    frames: dict[str, SIDNode] = {}
    eye = np.eye(3)
    for p, lb in enumerate(labels):
        phi0, psi0 = fem.shapes[p, 0:3, :], fem.shapes[p, 3:6, :]
        base = N_RIGID_STIFF + 6 * p
        phi1 = -np.stack([stiff.get(base + 1 + d, zero) for d in range(3)])
        psi1 = -np.stack([stiff.get(base + 4 + d, zero) for d in range(3)])
        ap1 = np.stack([skew(psi0[:, k]) for k in range(nq)], axis=2) if nq else np.zeros((3, 3, 0))
        frames[lb] = SIDNode(lb, "body ref", _taylor(fem.xyz[p][:, None], phi0[:, None, :]), _taylor(phi0, phi1),
                             _taylor(psi0, psi1), _taylor(eye, ap1))
    m, c, J0 = mo["mass"], mo["c"], mo["J"]
    inv8, inv5 = mo["inv8"], mo["inv5"]
    J1 = inv8 + inv8.transpose(1, 0, 2)
    Gr = 2.0 * inv8.transpose(0, 2, 1).reshape(3, 3 * nq)
    Ge = 2.0 * inv5.transpose(2, 1, 0).reshape(nq, 3 * nq)
    k0w = np.stack([stiff.get(1 + i, zero) for i in range(6)], axis=1)  # (nq, 6, nq)
    k0r = np.stack([stiff.get(7 + a, zero) for a in range(3)], axis=1)
    k0t = np.stack([stiff.get(10 + a, zero) for a in range(3)], axis=1)
    cr1 = inv5.transpose(2, 0, 1) + k0r
    oe0 = np.stack([(-0.5 if a == b else -1.0) * J1[a, b, :] for a, b in OE_PAIRS], axis=1)
    A = mo["A"]
    oe1 = k0w + (0.0 if A is None else oe1_mass_from_a(A))
    body = {
        "mdCM": _taylor((m * c)[:, None], mo["inv3"][:, None, :]),
        "J": _taylor(J0, J1, symmetric=True),
        "Ct": _taylor(mo["inv3"].T, k0t),
        "Cr": _taylor(mo["inv4"].T, cr1),
        "Me": _taylor(fem.Me, symmetric=True),
        "Gr": _taylor(Gr), "Ge": _taylor(Ge),
        "Oe": _taylor(oe0, oe1),
        "ksigma": _taylor(np.zeros((nq, 1))),
        "Ke": _taylor(fem.Ke, symmetric=True),
        "De": _taylor(np.zeros((nq, nq)) if fem.De is None else fem.De, symmetric=True),
    }
    for t in body.values():
        t.nq = nq
    names = fem.meta.get("mode names")
    if not (isinstance(names, list) and len(names) == nq and all(isinstance(s, str) for s in names)):
        names = [f"mode {i}" for i in range(1, nq + 1)]
    frame = fem.meta.get("frame") if isinstance(fem.meta.get("frame"), str) else "unknown"
    groups = {}
    if A is not None:  # the split of Cr.M1 and Oe.M1 into mass and geometric parts is known
        groups[GROUP_STIFFENING] = {"Cr": k0r, "Oe": k0w, "loads": [],
                                    "description": "from MBDyn RECORD GROUP 19 (K0r, K0w); phi, psi, Ct M1 from "
                                                   "K0F, K0M, K0t"}
        groups[GROUP_INERTIA] = {"A": A, "index_order": "a, b, k, l",
                                 "description": f"A[a, b, k, l] = int Phi_k,a Phi_l,b dm from {mo['source']['A']}"}
    conventions = {**CONVENTIONS, "frame_type": frame,
                   "mode_normalisation": "as in the MBDyn FEM file (Me from RECORD GROUP 9)",
                   "damping": "De from RECORD GROUP 13" if fem.De is not None else "none (no RECORD GROUP 13)",
                   "geometric_stiffening": ("first-order terms from RECORD GROUP 19" if stiff
                                            else "none (no RECORD GROUP 19)"),
                   "mass_objects": "; ".join(f"{k}: {v}" for k, v in mo["source"].items())}
    d = np.diag(fem.Me)
    freq = np.sqrt(np.maximum(np.diag(fem.Ke), 0.0) / d) / (2 * np.pi) if nq and np.all(d > 0) else None
    sid = SID(Refmod(float(m), nq, list(names)), frames, **body, frequencies_hz=freq, conventions=conventions,
              groups=groups, provenance={"source": "MBDyn FEM file", "source_file": str(file)})
    try:
        sid.check()
    except SIDSchemaError as exc:
        raise InputError(str(exc).split(": ", 1)[1], file=file, field=printable(exc.where, 200)) from None
    return sid


def from_text(text: str, file: str = "<text>") -> SID:
    """Parse MBDyn FEM text into a SID; every problem one InputError naming ``file``."""
    return sid_from_fem(parse(text, file), file)


def read_text_file(path) -> str:
    """The text of a FEM file, refused (InputError) when missing, not a regular file, too big or not text."""
    p = Path(path)
    try:
        st = os.stat(p)
    except (OSError, ValueError):
        raise InputError("MBDyn FEM file not found", file=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"MBDyn FEM file is {file_kind(st.st_mode)}, not a regular file", file=str(p))
    check_memory(float(st.st_size) * TEXT_BYTES_PER_BYTE, f"the tokens of a {st.st_size}-byte text", file=str(p))
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        try:
            return p.read_text(encoding="latin-1")
        except UnicodeDecodeError:
            raise InputError("is not a text file", file=str(p)) from None


def read_fem(path) -> FemData:
    """The records of a FEM file (:class:`FemData`)."""
    return parse(read_text_file(path), str(path))


def read_mbdyn(path) -> SID:
    """Read an MBDyn FEM file (flexsid's, Code_Aster's, femgen's, mboct-fem-pkg's) as a SID."""
    return from_text(read_text_file(path), str(path))


register_format("mbdyn", (".fem",), reader=read_mbdyn, writer=write_mbdyn, checksum=None,
                carries=tuple(q for q in EXPORT_QUANTITIES if q != "modal_stresses"),
                description=f"MBDyn modal-element FEM file, records 1-19, {SIGNIFICANT_DIGITS} significant digits "
                            "(docs/sid-formats.md)")
