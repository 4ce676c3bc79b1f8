"""SIMPACK-style ``.SID_FEM`` text: export of a SID and a reader that gives the SID back exactly.

Layout (docs/sid.md#simpack-style-text): a header line ``<nodes> <modes> :No. nodes, No. modes:
<comment>``, then ``part`` / ``new modal =`` / ``refmod`` / ``frame`` with ``new node = <label>``
blocks / the body taylor blocks / ``end modal`` / ``end part``. In the text:

- numbers have 17 significant digits and Fortran ``D`` exponents (``-2.2958676275100000D+00``):
  every float64 survives the round trip; only nonzero entries are written;
- M1 entries are ``m1(row, mode, col)`` (1-based), the mode index in the middle;
- J is 6 x 1 with rows (xx, yy, zz, xy, xz, yz) of the inertia tensor (3 x 3 in the SID);
- Oe columns are (xx, yy, zz, xy, yz, xz): the SID's order (zx and xz are the same product);
- structure 0 and 4 blocks have no m0 entries, structure 2 only the lower triangle.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from flexsid import __version__
from flexsid.atomic import write_text
from flexsid.errors import InputError
from flexsid.sid import (BODY_OBJECTS, CONVENTIONS, NODE_OBJECTS, SID, STRUCTURE_DIAGONAL, STRUCTURE_SYMMETRIC,
                         STRUCTURE_UNIT, STRUCTURE_ZERO, Refmod, SIDNode, Taylor, structure_of)

J6 = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # rows of the 6 x 1 J: xx, yy, zz, xy, xz, yz
KEY_COLUMN = 48  # the '=' of every key line sits here, as in PY_SID files
HEADER_KEY = "sid_fem_header"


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

_ENTRY = re.compile(r"^(m0|m1)\s*\(([\d\s,]+)\)\s*=\s*(\S+)$")
_KEYVAL = re.compile(r"^([A-Za-z_][\w ]*?)\s*=\s*(.*)$")
_IELASTQ = re.compile(r"^ielastq\s*\(\s*(\d+)\s*\)\s*=\s?(.*)$")


def _float(s: str, file: str, lineno: int) -> float:
    try:
        return float(s.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise InputError(f"line {lineno}: {s!r} is not a number", file=file, field="SID_FEM") from None


class _Text:
    def __init__(self, text: str, file: str):
        self.lines = text.splitlines()
        self.file = file
        self.i = 0

    def fail(self, msg: str):
        raise InputError(f"line {self.i}: {msg}", file=self.file, field="SID_FEM")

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
            self.fail(f"expected {word!r}, got {s!r}")
        return s


def _read_taylor(tx: _Text, name: str) -> Taylor:
    ints: dict[str, int] = {}
    m0, m1 = [], []
    while True:
        s = tx.next()
        if s == f"end {name}" or s.split() == ["end", name]:
            break
        m = _ENTRY.match(s)
        if m:
            idx = [int(a) for a in m.group(2).replace(" ", "").split(",")]
            (m0 if m.group(1) == "m0" else m1).append((idx, _float(m.group(3), tx.file, tx.i)))
            continue
        kv = _KEYVAL.match(s)
        if not kv or kv.group(1) not in ("order", "nrow", "ncol", "nq", "nqn", "structure"):
            tx.fail(f"unexpected line in {name}: {s!r}")
        try:
            ints[kv.group(1)] = int(kv.group(2))
        except ValueError:
            tx.fail(f"{name}.{kv.group(1)} must be an integer, got {kv.group(2)!r}")
    for k in ("order", "nrow", "ncol", "nq", "structure"):
        if k not in ints:
            tx.fail(f"{name} lacks {k}")
    nrow, ncol, nq, st = ints["nrow"], ints["ncol"], ints["nq"], ints["structure"]
    M0 = np.eye(nrow, ncol) if st == STRUCTURE_UNIT else np.zeros((nrow, ncol))
    for (i, j), v in m0:
        if not (1 <= i <= nrow and 1 <= j <= ncol):
            tx.fail(f"{name}: m0({i}, {j}) lies outside {nrow} x {ncol}")
        M0[i - 1, j - 1] = v
        if st == STRUCTURE_SYMMETRIC:
            M0[j - 1, i - 1] = v
    M1 = None
    if ints["order"] >= 1:
        M1 = np.zeros((nrow, ncol, nq))
        for idx, v in m1:
            if len(idx) != 3:
                tx.fail(f"{name}: m1 needs 3 indices (row, mode, col), got {idx}")
            i, k, j = idx
            if not (1 <= i <= nrow and 1 <= j <= ncol and 1 <= k <= nq):
                tx.fail(f"{name}: m1({i}, {k}, {j}) lies outside {nrow} x {nq} x {ncol}")
            M1[i - 1, j - 1, k - 1] = v
    return Taylor(ints["order"], nrow, ncol, nq, ints.get("nqn", 0), st, M0, M1)


def _j_from_6(t: Taylor) -> Taylor:
    if (t.nrow, t.ncol) != (6, 1):
        raise ValueError("J must be 6 x 1 in SID_FEM text")
    J0 = np.zeros((3, 3))
    J1 = None if t.M1 is None else np.zeros((3, 3, t.nq))
    for r, (a, b) in enumerate(J6):
        J0[a, b] = J0[b, a] = t.M0[r, 0]
        if J1 is not None:
            J1[a, b] = J1[b, a] = t.M1[r, 0]
    return Taylor(t.order, 3, 3, t.nq, t.nqn, structure_of(J0, symmetric=True), J0, J1)


def from_sid_fem(text: str, file: str = "<text>") -> SID:
    """Parse .SID_FEM text into a SID (no extras beyond the standard; header kept in provenance)."""
    tx = _Text(text, file)
    head = tx.next()
    m = re.match(r"^\s*(\d+)\s+(\d+)\s*:No\. nodes, No\. modes:(.*)$", head)
    if not m:
        tx.fail("the first line must read '<nodes> <modes> :No. nodes, No. modes: ...'")
    nnodes, nmodes, comment = int(m.group(1)), int(m.group(2)), m.group(3)
    tx.expect("part")
    tx.expect("new modal")
    tx.expect("refmod")
    mass = nq = None
    names: dict[int, str] = {}
    while True:
        s = tx.next()
        if s.split() == ["end", "refmod"]:
            break
        im = _IELASTQ.match(s)
        if im:
            names[int(im.group(1))] = im.group(2).strip()
            continue
        kv = _KEYVAL.match(s)
        if kv and kv.group(1) == "mass":
            mass = _float(kv.group(2).strip(), file, tx.i)
        elif kv and kv.group(1) == "nelastq":
            nq = int(kv.group(2))
        else:
            tx.fail(f"unexpected line in refmod: {s!r}")
    if mass is None or nq is None:
        tx.fail("refmod needs mass and nelastq")
    if nq != nmodes:
        tx.fail(f"nelastq = {nq} but the header says {nmodes} modes")
    ielastq = [names.get(i, f"mode {i}") for i in range(1, nq + 1)]
    s = tx.next()
    if s not in ("frame", "new frame"):
        tx.fail(f"expected 'frame', got {s!r}")
    frames: dict[str, SIDNode] = {}
    while True:
        s = tx.next()
        if s.split() == ["end", "frame"]:
            break
        kv = _KEYVAL.match(s)
        if not kv or kv.group(1) != "new node":
            tx.fail(f"expected 'new node = <label>', got {s!r}")
        label = kv.group(2).strip()
        rframe, objs = "body ref", {}
        while True:
            s = tx.next()
            if s.split() == ["end", "node"]:
                break
            kv = _KEYVAL.match(s)
            if kv and kv.group(1) == "rframe":
                rframe = kv.group(2).strip()
            elif s in NODE_OBJECTS:
                objs[s] = _read_taylor(tx, s)
            else:
                tx.fail(f"unexpected line in node {label}: {s!r}")
        for need in ("origin", "phi", "psi", "AP"):
            if need not in objs:
                tx.fail(f"node {label} lacks {need}")
        frames[label] = SIDNode(label, rframe, **objs)
    if len(frames) != nnodes:
        tx.fail(f"the header says {nnodes} nodes, the frame has {len(frames)}")
    body = {}
    while True:
        s = tx.next()
        if s.split()[:2] == ["end", "modal"]:
            break
        if s not in BODY_OBJECTS:
            tx.fail(f"unexpected line {s!r}: expected one of {', '.join(BODY_OBJECTS)}")
        body[s] = _read_taylor(tx, s)
    missing = [n for n in BODY_OBJECTS if n not in body]
    if missing:
        tx.fail(f"missing objects: {', '.join(missing)}")
    try:
        body["J"] = _j_from_6(body["J"])
    except ValueError as exc:
        tx.fail(str(exc))
    fm = re.search(r"Frame: (\w+)\.", comment)
    conventions = {**CONVENTIONS, "frame_type": fm.group(1) if fm else "unknown",
                   "mode_normalisation": "unknown (read from SID_FEM text)",
                   "damping": "as De (read from SID_FEM text)"}
    sid = SID(Refmod(mass, nq, ielastq), frames, **body, conventions=conventions,
              provenance={HEADER_KEY: comment, "source": "SID_FEM text", "source_file": str(file)})
    from flexsid.sid import SIDSchemaError

    try:
        sid.check()
    except SIDSchemaError as exc:
        raise InputError(str(exc), file=file, field="SID_FEM") from None
    return sid


def read_sid_fem(path) -> SID:
    """Read a .SID_FEM file (flexsid's or a PY_SID-style one)."""
    p = Path(path)
    if not p.is_file():
        raise InputError("SID_FEM file not found", file=str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("is not a text file", file=str(p)) from None
    return from_sid_fem(text, str(p))
