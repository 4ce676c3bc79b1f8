"""SIMPACK-style ``.SID_FEM`` text, the format ``sid_fem``: a writer and a reader that gives the SID back exactly.

Layout (docs/sid.md#simpack-style-text): a header line ``<nodes> <modes> :No. nodes, No. modes:
<comment>``, then ``part`` / ``new modal =`` / ``refmod`` / ``frame`` with ``new node = <label>``
blocks / the body taylor blocks / ``end modal`` / ``end part``. In the text:

- numbers have 17 significant digits and Fortran ``D`` exponents (``-2.2958676275100000D+00``):
  every float64 survives the round trip; only nonzero entries are written;
- M1 entries are ``m1(row, mode, col)`` (1-based), the mode index in the middle;
- J is 6 x 1 with rows (xx, yy, zz, xy, xz, yz) of the inertia tensor (3 x 3 in the SID);
- Oe columns are (xx, yy, zz, xy, yz, xz): the SID's order (zx and xz are the same product);
- structure 0 and 4 blocks have no m0 entries, structure 2 only the lower triangle.

The reader also takes the text other tools write (docs/sid-formats.md): PY_SID / FEMBS files as they
are, and welib's ``str(SID)`` text (``welib.yams.sid``), which has no header line. A file without the
header line is read in welib's layout: ``m1(row, col, mode)`` (the mode index last), node and mode
counts taken from the blocks; in every file J may be 3 x 3 (structure 2 lists its lower triangle),
and zero blocks (structure 0) may list zero m0 entries.

The text keeps the standard's objects only: no checksum, mesh, full-field shapes, side groups
(stiffening, section forces, mode kinds, frequencies) or conventions beyond the frame type
(docs/sid-formats.md). The reader treats a file as data from elsewhere: every problem is one
:class:`flexsid.errors.InputError` naming the file, the line, the field and what was expected;
sizes are checked against :mod:`flexsid.limits` before anything is allocated; the SID read is
checked as the HDF5 reader checks it (:meth:`flexsid.sid.SID.check`).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import numpy as np

from . import __version__
from .atomic import write_text
from .errors import InputError
from .limits import check_count, check_memory
from .schema import file_kind
from .sid import (BODY_OBJECTS, CONVENTIONS, NODE_OBJECTS, SID, STRUCTURE_DIAGONAL, STRUCTURE_SYMMETRIC,
                  EXPORT_QUANTITIES, STRUCTURE_UNIT, STRUCTURE_ZERO, Refmod, SIDNode, SIDSchemaError, Taylor, printable, register_format,
                  structure_of)

J6 = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # rows of the 6 x 1 J: xx, yy, zz, xy, xz, yz
KEY_COLUMN = 48  # the '=' of every key line sits here, as in PY_SID files
HEADER_KEY = "sid_fem_header"
SIGNIFICANT_DIGITS = 17  # of every number written: enough that every float64 reads back bit for bit
TAYLOR_KEYS = ("order", "nrow", "ncol", "nq", "nqn", "structure")
TEXT_BYTES_PER_BYTE = 8  # memory estimate [bytes] of the lines and parsed entries per byte of text


def _num(v: float) -> str:
    return f"{v: .16E}".replace("E", "D")


def _line(indent: int, key: str, value: str = "") -> str:
    return f"{' ' * indent}{key:<{KEY_COLUMN - indent}}={value}"


def _taylor_lines(name: str, t: Taylor, indent: int, as_j6: bool = False) -> list[str]:
    M0, M1, structure = t.M0, t.M1, t.structure
    if as_j6:
        M0 = np.array([[t.M0[a, b]] for a, b in J6])
        M1 = None if t.M1 is None else np.stack([t.M1[a, b, :] for a, b in J6])[:, None, :]
        structure = structure_of(M0)
    nrow, ncol = M0.shape
    ind = indent + 10
    out = [" " * indent + name]
    for key, val in (("order", t.order), ("nrow", nrow), ("ncol", ncol), ("nq", t.nq), ("nqn", t.nqn),
                     ("structure", structure)):
        out.append(_line(ind, key, f"{val:5d}"))
    if structure not in (STRUCTURE_ZERO, STRUCTURE_UNIT):
        keep = M0 != 0.0
        if structure == STRUCTURE_DIAGONAL:
            keep &= np.eye(nrow, ncol, dtype=bool)
        elif structure == STRUCTURE_SYMMETRIC:
            keep &= np.tri(nrow, ncol, dtype=bool)  # lower triangle, j <= i
        for i, j in zip(*np.nonzero(keep)):  # row-major
            out.append(_line(ind, f"m0({i + 1:2d},{j + 1:2d})", _num(M0[i, j])))
    if t.order >= 1 and M1 is not None:
        M1c = M1.transpose(1, 2, 0)  # (col, mode, row): the order of the entries in the text
        for j, k, i in zip(*np.nonzero(M1c)):
            out.append(_line(ind, f"m1({i + 1:2d},{k + 1:2d},{j + 1:2d})", _num(M1c[j, k, i])))
    out.append(" " * indent + "end " + name)
    return out


def header_comment(sid: SID) -> str:
    """The free comment of the first line (kept from a file the SID was read from)."""
    if HEADER_KEY in sid.provenance:
        return sid.provenance[HEADER_KEY]
    c = sid.conventions
    return (f"File created using flexsid {__version__}! Frame: {c.get('frame_type', 'unknown')}. "
            f"Geometric stiffening in the first-order terms. Damping: {c.get('damping', 'none')}. "
            "m1(row, mode, col); J rows xx yy zz xy xz yz; Oe columns xx yy zz xy yz xz")


def to_sid_fem(sid: SID) -> str:
    """The SID as SIMPACK-style .SID_FEM text."""
    comment = header_comment(sid).replace("\n", " ")
    lines = [f"{len(sid.frames):5d}{sid.nq:4d}    :No. nodes, No. modes:{comment}", " part",
             _line(6, "new modal"), " " * 11 + "refmod",
             _line(16, "mass", _num(sid.refmod.mass)), _line(16, "nelastq", f"{sid.nq:6d}")]
    for i, name in enumerate(sid.refmod.ielastq, start=1):
        if "\n" in name:
            raise InputError(f"mode name {i} holds a line break; the text format cannot hold it",
                             field="refmod.ielastq")
        lines.append(_line(16, f"ielastq ({i:4d})", " " + name))
    lines += [" " * 11 + "end refmod", " " * 11 + "frame"]
    for label, node in sid.frames.items():
        if not re.fullmatch(r"\S+", str(label)):
            raise InputError(f"node label {label!r} holds white space; the text format cannot hold it", field="frame")
        lines.append(_line(16, "new node", f"{label:>7}"))
        lines.append(_line(21, "rframe", f"    {node.rframe}"))
        for oname, t in node.objects().items():
            lines += _taylor_lines(oname, t, 21)
        lines.append(" " * 16 + "end node")
    lines.append(" " * 11 + "end frame")
    for name in BODY_OBJECTS:
        lines += _taylor_lines(name, getattr(sid, name), 11, as_j6=name == "J")
    lines += [" " * 6 + "end modal", " end part"]
    return "\n".join(lines) + "\n"


def write_sid_fem(sid: SID, path) -> Path:
    """Write the .SID_FEM text of ``sid`` to ``path`` atomically."""
    return write_text(path, to_sid_fem(sid))


# ------------------------------------------------------------------------------------------
# reader
# ------------------------------------------------------------------------------------------

_ENTRY = re.compile(r"^(m0|m1)\s*\(([^)]*)\)\s*=\s*(\S*)$")
_KEYVAL = re.compile(r"^([A-Za-z_][\w ]*?)\s*=\s*(.*)$")
_IELASTQ = re.compile(r"^ielastq\s*\(\s*(\d+)\s*\)\s*=\s?(.*)$")
_HEADER = re.compile(r"^\s*(\d{1,9})\s+(\d{1,9})\s*:No\. nodes, No\. modes:(.*)$")
_INT = re.compile(r"^[+-]?\d{1,12}$")
M1_ROW_MODE_COL = "row, mode, col"  # SIMPACK / PY_SID / FEMBS / flexsid text
M1_ROW_COL_MODE = "row, col, mode"  # welib's str(SID) text (no header line)
FRAME_WORDS = {"Tangentensystem": "tangent"}  # PY_SID's German header words -> flexsid's frame_type


class _Text:
    """The lines of one SID_FEM text; every refusal names the file, the line and the field."""

    def __init__(self, text: str, file: str):
        self.lines = text.splitlines()
        self.file = file
        self.i = 0

    def fail(self, msg: str, where: str | None = None):
        at = f"{printable(where, 200)}: " if where else ""
        raise InputError(f"line {self.i}: {at}{printable(msg, 400)}", file=self.file, field="SID_FEM")

    def next(self) -> str:
        while self.i < len(self.lines):
            s = self.lines[self.i].strip()
            self.i += 1
            if s:
                return s
        self.fail("unexpected end of file")

    def expect(self, word: str) -> str:
        s = self.next()
        if not s.startswith(word):
            self.fail(f"expected {word!r}, got {_shown(s)}")
        return s

    def integer(self, text: str, where: str, lo: int = 0, hi: int | None = None) -> int:
        """An integer field in lo..hi."""
        t = text.strip()
        if not _INT.match(t):
            self.fail(f"must be an integer, got {_shown(t)}", where)
        v = int(t)
        if v < lo or (hi is not None and v > hi):
            self.fail(f"must be >= {lo}, got {v}" if hi is None else f"must be in {lo}..{hi}, got {v}", where)
        return v

    def number(self, text: str, where: str) -> float:
        """A number field (Fortran D or E exponent)."""
        try:
            return float(text.replace("D", "E").replace("d", "e"))
        except ValueError:
            self.fail(f"{_shown(text)} is not a number, expected one such as -2.2958676275100000D+00", where)


def _shown(s: str, limit: int = 80) -> str:
    return printable(repr(s), limit)


def _indices(tx: _Text, text: str, count: int, where: str) -> list[int]:
    parts = text.replace(" ", "").split(",")
    if len(parts) != count:
        names = "(row, col)" if count == 2 else "(row, mode, col)"
        tx.fail(f"needs {count} indices {names}, got ({text.strip()})", where)
    return [tx.integer(a, where, 1) for a in parts]


def _read_taylor(tx: _Text, name: str, where: str | None = None, m1_order: str = M1_ROW_MODE_COL) -> Taylor:
    """The object ``name`` (its header line read), up to its ``end`` line; ``where`` names it in
    messages (``frame/<label>/phi``; default ``name``); ``m1_order`` is the order of the three m1
    indices in the text."""
    ints: dict[str, int] = {}
    m0, m1 = {}, {}
    obj = name
    name = where or name
    while True:
        s = tx.next()
        if s == f"end {obj}" or s.split() == ["end", obj]:
            break
        m = _ENTRY.match(s)
        if m:
            kind = m.group(1)
            where = f"{name}.{kind}({m.group(2).strip()})"
            idx = tuple(_indices(tx, m.group(2), 2 if kind == "m0" else 3, where))
            if kind == "m1" and m1_order == M1_ROW_COL_MODE:
                idx = (idx[0], idx[2], idx[1])  # stored as (row, mode, col)
            entries = m0 if kind == "m0" else m1
            if idx in entries:
                tx.fail("is given twice", where)
            entries[idx] = tx.number(m.group(3), where)
            continue
        kv = _KEYVAL.match(s)
        if not kv or kv.group(1) not in TAYLOR_KEYS:
            tx.fail(f"unexpected line {_shown(s)}: expected one of {', '.join(TAYLOR_KEYS)}, m0(...), m1(...) "
                    f"or 'end {obj}'", name)
        key = kv.group(1)
        if key in ints:
            tx.fail("is given twice", f"{name}.{key}")
        ints[key] = tx.integer(kv.group(2), f"{name}.{key}", 0, {"order": 1, "structure": 4, "nqn": 0}.get(key))
        if key == "nq":
            check_count(ints[key], "modes", file=tx.file, field=f"{name}.{key}")
    for k in ("order", "nrow", "ncol", "nq", "structure"):
        if k not in ints:
            tx.fail(f"lacks {k}", name)
    nrow, ncol, nq, st = ints["nrow"], ints["ncol"], ints["nq"], ints["structure"]
    size = float(nrow) * ncol * (1 + (nq if ints["order"] >= 1 else 0)) * 8
    check_memory(size, f"the object {name} declared {nrow} x {ncol} x {nq}", file=tx.file, field=name)
    if st == STRUCTURE_SYMMETRIC and nrow != ncol:
        tx.fail(f"structure 2 (symmetric) needs a square matrix, got {nrow} x {ncol}", name)
    if st == STRUCTURE_ZERO and any(v != 0.0 for v in m0.values()):
        tx.fail(f"structure 0 (zero) has no nonzero m0 entries, got {sum(v != 0.0 for v in m0.values())}", name)
    if st == STRUCTURE_UNIT and m0:
        tx.fail(f"structure 4 (unit) has no m0 entries, got {len(m0)}", name)
    if ints["order"] == 0 and m1:
        tx.fail(f"order 0 has no m1 entries, got {len(m1)}", name)
    M0 = np.eye(nrow, ncol) if st == STRUCTURE_UNIT else np.zeros((nrow, ncol))
    for (i, j), v in m0.items():
        if not (1 <= i <= nrow and 1 <= j <= ncol):
            tx.fail(f"m0({i}, {j}) lies outside {nrow} x {ncol}", name)
        if st == STRUCTURE_SYMMETRIC and j > i:
            tx.fail(f"m0({i}, {j}) lies above the diagonal; structure 2 (symmetric) lists the lower triangle", name)
        M0[i - 1, j - 1] = v
        if st == STRUCTURE_SYMMETRIC:
            M0[j - 1, i - 1] = v
    M1 = None
    if ints["order"] >= 1:
        M1 = np.zeros((nrow, ncol, nq))
        for (i, k, j), v in m1.items():
            if not (1 <= i <= nrow and 1 <= j <= ncol and 1 <= k <= nq):
                tx.fail(f"m1({i}, {k}, {j}) lies outside {nrow} x {nq} x {ncol}", name)
            M1[i - 1, j - 1, k - 1] = v
    return Taylor(ints["order"], nrow, ncol, nq, ints.get("nqn", 0), st, M0, M1)


def _j_from_6(t: Taylor) -> Taylor:
    """J from its 6 x 1 rows (xx, yy, zz, xy, xz, yz), or as it is when given 3 x 3 (welib's text)."""
    if (t.nrow, t.ncol) == (3, 3):
        if not np.array_equal(t.M0, t.M0.T) or (t.M1 is not None and not np.array_equal(t.M1, t.M1.transpose(1, 0, 2))):
            raise ValueError("3 x 3 must be symmetric (M0 and every M1[:, :, k])")
        return Taylor(t.order, 3, 3, t.nq, t.nqn, structure_of(t.M0, symmetric=True), t.M0, t.M1)
    if (t.nrow, t.ncol) != (6, 1):
        raise ValueError(f"must be 6 x 1 (rows xx, yy, zz, xy, xz, yz) or 3 x 3 in SID_FEM text, got {t.nrow} x {t.ncol}")
    J0 = np.zeros((3, 3))
    J1 = None if t.M1 is None else np.zeros((3, 3, t.nq))
    for r, (a, b) in enumerate(J6):
        J0[a, b] = J0[b, a] = t.M0[r, 0]
        if J1 is not None:
            J1[a, b] = J1[b, a] = t.M1[r, 0]
    return Taylor(t.order, 3, 3, t.nq, t.nqn, structure_of(J0, symmetric=True), J0, J1)


def _refmod(tx: _Text, nmodes: int | None) -> Refmod:
    """refmod; ``nmodes`` from the header line (None: no header, nelastq counts)."""
    mass = nq = None
    names: dict[int, str] = {}
    while True:
        s = tx.next()
        if s.split() == ["end", "refmod"]:
            break
        im = _IELASTQ.match(s)
        if im:
            i = tx.integer(im.group(1), "refmod.ielastq", 1, nmodes)
            if i in names:
                tx.fail(f"name {i} is given twice", "refmod.ielastq")
            names[i] = im.group(2).strip()
            continue
        kv = _KEYVAL.match(s)
        if kv and kv.group(1) == "mass" and mass is None:
            mass = tx.number(kv.group(2).strip(), "refmod.mass")
        elif kv and kv.group(1) == "nelastq" and nq is None:
            nq = tx.integer(kv.group(2), "refmod.nelastq")
        else:
            tx.fail(f"unexpected line {_shown(s)}: expected mass, nelastq, ielastq (i) or 'end refmod'", "refmod")
    if mass is None or nq is None:
        tx.fail("needs mass and nelastq", "refmod")
    if nmodes is None:
        check_count(nq, "modes", file=tx.file, field="refmod.nelastq")
        if names and max(names) > nq:
            tx.fail(f"name {max(names)} is given, but nelastq = {nq}", "refmod.ielastq")
    elif nq != nmodes:
        tx.fail(f"nelastq = {nq} but the header says {nmodes} modes", "refmod.nelastq")
    return Refmod(mass, nq, [names.get(i, f"mode {i}") for i in range(1, nq + 1)])


def _node(tx: _Text, label: str, m1_order: str) -> SIDNode:
    if not label or "/" in label or label in (".", "..") or "\0" in label:
        tx.fail(f"{_shown(label)} is not a node label (empty, '/', '.', NUL)", "frame.new node")
    rframe, objs = "body ref", {}
    while True:
        s = tx.next()
        if s.split() == ["end", "node"]:
            break
        kv = _KEYVAL.match(s)
        if kv and kv.group(1) == "rframe":
            rframe = kv.group(2).strip()
        elif s in NODE_OBJECTS:
            if s in objs:
                tx.fail(f"{s} is given twice", f"frame/{label}")
            objs[s] = _read_taylor(tx, s, f"frame/{label}/{s}", m1_order)
        else:
            tx.fail(f"unexpected line {_shown(s)}: expected rframe, one of {', '.join(NODE_OBJECTS)} or 'end node'",
                    f"frame/{label}")
    for need in ("origin", "phi", "psi", "AP"):
        if need not in objs:
            tx.fail(f"lacks {need}", f"frame/{label}")
    return SIDNode(label, rframe, **objs)


def _frames(tx: _Text, nnodes: int | None, m1_order: str) -> dict[str, SIDNode]:
    """The frame block; ``nnodes`` from the header line (None: no header, the blocks count)."""
    s = tx.next()
    if s not in ("frame", "new frame"):
        tx.fail(f"expected 'frame', got {_shown(s)}")
    frames: dict[str, SIDNode] = {}
    while True:
        s = tx.next()
        if s.split() == ["end", "frame"]:
            break
        kv = _KEYVAL.match(s)
        if not kv or kv.group(1) != "new node":
            tx.fail(f"expected 'new node = <label>', got {_shown(s)}", "frame")
        label = kv.group(2).strip()
        if label in frames:
            tx.fail(f"node {_shown(label)} is given twice", "frame")
        if nnodes is not None and len(frames) >= nnodes:
            tx.fail(f"holds more nodes than the {nnodes} of the header", "frame")
        if nnodes is None:
            check_count(len(frames) + 1, "nodes", file=tx.file, field="frame")
        frames[label] = _node(tx, label, m1_order)
    if nnodes is not None and len(frames) != nnodes:
        tx.fail(f"the header says {nnodes} nodes, the frame has {len(frames)}")
    return frames


def from_sid_fem(text: str, file: str = "<text>") -> SID:
    """Parse .SID_FEM text into a SID (no extras beyond the standard; header kept in provenance).

    Every problem is one InputError naming ``file``, the line and the field."""
    check_memory(float(len(text)) * TEXT_BYTES_PER_BYTE, f"the parsed entries of {len(text)} characters of text",
                 file=file)
    tx = _Text(text, file)
    head = tx.next()
    m = _HEADER.match(head)
    if m:
        nnodes, nmodes, comment, m1_order = int(m.group(1)), int(m.group(2)), m.group(3), M1_ROW_MODE_COL
        check_count(nnodes, "nodes", file=file, field="SID_FEM header")
        check_count(nmodes, "modes", file=file, field="SID_FEM header")
        tx.expect("part")
    elif head.split() == ["part"]:  # welib's str(SID): no header line, m1(row, col, mode)
        nnodes = nmodes = None
        comment, m1_order = "", M1_ROW_COL_MODE
    else:
        tx.fail("the first line must read '<nodes> <modes> :No. nodes, No. modes: ...' (or 'part', welib's text)")
    tx.expect("new modal")
    tx.expect("refmod")
    refmod = _refmod(tx, nmodes)
    frames = _frames(tx, nnodes, m1_order)
    body = {}
    while True:
        s = tx.next()
        if s.split()[:2] == ["end", "modal"]:
            break
        if s not in BODY_OBJECTS:
            tx.fail(f"unexpected line {_shown(s)}: expected one of {', '.join(BODY_OBJECTS)} or 'end modal'")
        if s in body:
            tx.fail(f"{s} is given twice")
        body[s] = _read_taylor(tx, s, m1_order=m1_order)
    missing = [n for n in BODY_OBJECTS if n not in body]
    if missing:
        tx.fail(f"missing objects: {', '.join(missing)}")
    try:
        body["J"] = _j_from_6(body["J"])
    except ValueError as exc:
        tx.fail(str(exc), "J")
    fm = re.search(r"Frame: (\w+)\.", comment)
    frame = fm.group(1) if fm else next((v for k, v in FRAME_WORDS.items() if re.search(rf"\b{k}\b", comment)),
                                        "unknown")
    conventions = {**CONVENTIONS, "frame_type": frame,
                   "mode_normalisation": "unknown (read from SID_FEM text)",
                   "damping": "as De (read from SID_FEM text)"}
    sid = SID(refmod, frames, **body, conventions=conventions,
              provenance={**({HEADER_KEY: comment} if m else {}), "source": "SID_FEM text",
                          "source_file": str(file), "sid_fem_m1_order": m1_order})
    try:
        sid.check()
    except SIDSchemaError as exc:
        raise InputError(str(exc).split(": ", 1)[1], file=file, field=printable(exc.where, 200)) from None
    return sid


def read_sid_fem(path) -> SID:
    """Read a .SID_FEM file (flexsid's or a PY_SID-style one); every problem one InputError."""
    p = Path(path)
    try:
        st = os.stat(p)
    except (OSError, ValueError):
        raise InputError("SID_FEM file not found", file=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"SID_FEM file is {file_kind(st.st_mode)}, not a regular file", file=str(p))
    check_memory(float(st.st_size) * TEXT_BYTES_PER_BYTE, f"the parsed entries of a {st.st_size}-byte text",
                 file=str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("is not a text file (not UTF-8)", file=str(p)) from None
    return from_sid_fem(text, str(p))


register_format("sid_fem", (".sid_fem",), reader=read_sid_fem, writer=write_sid_fem, checksum=None,
                carries=tuple(q for q in EXPORT_QUANTITIES if q != "inertia_second_order"),
                description=f"SIMPACK-style text, the standard's objects only, {SIGNIFICANT_DIGITS} significant "
                            "digits (docs/sid-formats.md)")
