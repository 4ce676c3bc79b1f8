"""Nastran matrices: OUTPUT4 (``.op4``) files, DMIG entries, and the g-set DOF order of a deck.

- OP4 (ASCII or binary, through pyNastran's ``read_op4``, the optional extra ``nastran``): the
  matrices by name (KAA, MAA by default). An OP4 file carries no DOF map; it comes from a CSV
  file or from the bulk-data deck of the same model (:func:`gset_dof_map`).
- DMIG (in a bulk-data deck or a ``.pch`` punch file; small, large and free field, read by
  flexsid through :func:`preprocess.deck_nastran.read_cards`): a header card ``DMIG NAME 0 IFO
  TIN TOUT POLAR _ NCOL`` and column cards ``DMIG NAME GJ CJ _ G1 C1 A1 B1 G2 C2 A2 B2 ...``.
  Square (IFO 1, 9) and symmetric (IFO 6, one triangle given) real (TIN 1, 2) matrices; every
  row and column names its (grid, component 1..6): the DOF map.
- g-set order (MSC Nastran Quick Reference Guide, "Degree-of-Freedom Sets"): the GRIDs in
  ascending id, components 1..6 of each. A matrix of another size is matched against the sets
  Nastran removes: the rotations of grids that only solid elements connect (AUTOSPC) and the
  components of the deck's SPC / SPC1 cards (all set ids together); docs/matrices.md.

Units are the file's (flexsid takes them as SI: N/m, kg).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from flexsid.errors import InputError

DEFAULT_NAMES = {"nastran-op4": ("KAA", "MAA"), "nastran-dmig": ("KAAX", "MAAX")}
DMIG_IFO = {1: "square", 6: "symmetric", 9: "square"}
_REAL = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))(?:(?:[ED]([+-]?\d+))|([+-]\d+))?$", re.IGNORECASE)


def nastran_real(token: str, *, file: str, line: int, what: str) -> float:
    """The number of a Nastran real field (``1.5``, ``1.5E+3``, ``1.5D+3``, ``1.5+3``, ``-.5-2``)."""
    t = token.strip().replace(" ", "")
    m = _REAL.match(t)
    if not m:
        raise InputError(f"line {line}: {what} {token!r} is not a number", file=file)
    exp = m.group(2) or m.group(3) or "0"
    return float(f"{m.group(1)}e{int(exp)}")


def _int_field(token: str, *, file: str, line: int, what: str, low: int = 0) -> int:
    t = token.strip()
    if not re.fullmatch(r"[+-]?\d+", t) or int(t) < low:
        raise InputError(f"line {line}: {what} {token!r} is not an integer >= {low}", file=file)
    return int(t)


# -- OP4 -----------------------------------------------------------------------------------------

def read_op4(path: Path, name: str, field: str) -> sp.csr_matrix:
    """The real square matrix ``name`` of the OP4 file ``path`` (ASCII or binary), CSR."""
    try:
        from pyNastran.op4.op4 import read_op4 as _read
    except ImportError:
        raise InputError("is an OP4 file, which needs pyNastran: pip install 'flexsid[nastran]'", file=str(path),
                         field=field) from None
    if not path.is_file():
        raise InputError(f"names {path}, which is not a readable file", field=field)
    try:
        mats = _read(str(path), debug=False, log=_quiet_log())
    except Exception as exc:  # pyNastran raises many types on a damaged file
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"is not a readable OP4 file ({msg})", file=str(path), field=field) from None
    if name not in mats:
        raise InputError(f"holds no matrix {name!r}; its matrices: {', '.join(sorted(mats)) or 'none'} (give "
                         f"{field}_name)", file=str(path), field=field)
    data = mats[name].data
    A = sp.csr_matrix(data)
    if np.iscomplexobj(A.data):
        raise InputError(f"matrix {name} is complex; K and M must be real", file=str(path), field=field)
    if A.shape[0] != A.shape[1]:
        raise InputError(f"matrix {name} is {A.shape[0]} x {A.shape[1]}; K and M are square", file=str(path),
                         field=field)
    return A.astype(float)


def _quiet_log():
    try:
        from cpylog import SimpleLogger

        return SimpleLogger(level="error")
    except ImportError:  # pragma: no cover - cpylog comes with pyNastran
        return None


# -- DMIG ----------------------------------------------------------------------------------------

def read_dmig(path: Path, field: str) -> dict[str, dict]:
    """Every DMIG matrix of the deck or punch file ``path``: {name: {"ifo", "tin", "line", "gj", "cj",
    "gi", "ci", "value"}} (arrays of the entries as given, one per term)."""
    from .deck_nastran import read_cards

    if not path.is_file():
        raise InputError(f"names {path}, which is not a readable file", field=field)
    cards, file = read_cards(path)
    out: dict[str, dict] = {}
    terms: dict[str, list] = {}
    for c in cards:
        if c.name != "DMIG":
            continue
        name = c.get(1).upper()
        if not name:
            raise InputError(f"line {c.line}: DMIG without a matrix name (field 2)", file=file)
        if c.get(2).strip() == "0":  # the header
            if name in out:
                raise InputError(f"line {c.line}: a second DMIG header of {name}", file=file)
            ifo = _int_field(c.get(3), file=file, line=c.line, what="IFO")
            tin = _int_field(c.get(4), file=file, line=c.line, what="TIN")
            if ifo not in DMIG_IFO:
                raise InputError(f"line {c.line}: DMIG {name} has IFO = {ifo}; flexsid reads square (1, 9) and "
                                 "symmetric (6) matrices", file=file)
            if tin not in (1, 2):
                raise InputError(f"line {c.line}: DMIG {name} has TIN = {tin} (complex); K and M must be real "
                                 "(TIN 1 or 2)", file=file)
            out[name] = {"ifo": ifo, "tin": tin, "line": c.line}
            terms[name] = []
            continue
        if name not in out:
            raise InputError(f"line {c.line}: DMIG {name} column before its header (DMIG {name} 0 IFO TIN ...)",
                             file=file)
        gj = _int_field(c.get(2), file=file, line=c.line, what="GJ", low=1)
        cj = _int_field(c.get(3) or "0", file=file, line=c.line, what="CJ")
        rest = c.fields[4:]
        for k in range(0, len(rest), 4):
            g, comp, a, b = (rest[k:k + 4] + ["", "", "", ""])[:4]
            if not (g or comp or a or b):
                continue
            if not g or not a:
                raise InputError(f"line {c.line}: DMIG {name} column {gj},{cj}: a term needs G, C and A (got "
                                 f"{g!r}, {comp!r}, {a!r})", file=file)
            if b:
                raise InputError(f"line {c.line}: DMIG {name}: an imaginary part B = {b!r} in a real matrix", file=file)
            terms[name].append((gj, cj, _int_field(g, file=file, line=c.line, what="G", low=1),
                                _int_field(comp or "0", file=file, line=c.line, what="C"),
                                nastran_real(a, file=file, line=c.line, what="A")))
    for name, rows in terms.items():
        a = np.array(rows, dtype=float).reshape(-1, 5)
        gj, cj, gi, ci = (a[:, k].astype(np.int64) for k in range(4))
        bad = (cj < 1) | (cj > 6) | (ci < 1) | (ci > 6)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(f"DMIG {name}: term ({gi[k]},{ci[k]}) of column ({gj[k]},{cj[k]}) has a component "
                             "outside 1..6 (scalar points are not read)", file=file, field=field)
        out[name].update(gj=gj, cj=cj, gi=gi, ci=ci, value=a[:, 4])
    return out


def dmig_pair(path_k: Path, path_m: Path, k_name: str, m_name: str):
    """(K, M, node, dof) of the DMIG matrices ``k_name`` and ``m_name``: the DOF map is the (grid,
    component) pairs of both, ascending; symmetric (IFO 6) matrices from the triangle given."""
    mats = []
    for p, name, fld in ((path_k, k_name, "matrices.stiffness"), (path_m, m_name, "matrices.mass")):
        d = read_dmig(p, fld)
        if name not in d:
            raise InputError(f"holds no DMIG matrix {name!r}; its DMIG matrices: {', '.join(sorted(d)) or 'none'} "
                             f"(give {fld}_name)", file=str(p), field=fld)
        if "value" not in d[name]:
            raise InputError(f"DMIG {name} has a header and no column", file=str(p), field=fld)
        mats.append((d[name], str(p), fld, name))
    pairs = np.unique(np.vstack([np.column_stack([m["gj"], m["cj"]]) for m, *_ in mats]
                                + [np.column_stack([m["gi"], m["ci"]]) for m, *_ in mats]), axis=0)
    key = pairs[:, 0] * 8 + pairs[:, 1]
    out = []
    n = key.size
    for m, file, fld, name in mats:
        r = np.searchsorted(key, m["gi"] * 8 + m["ci"])
        c = np.searchsorted(key, m["gj"] * 8 + m["cj"])
        dup = np.unique(r * n + c, return_counts=True)[1]
        if np.any(dup > 1):
            raise InputError(f"DMIG {name} gives a term twice", file=file, field=fld)
        if m["ifo"] == 6:
            if np.any(r < c) and np.any(r > c):
                raise InputError(f"DMIG {name} is symmetric (IFO 6) and gives terms on both sides of the diagonal; "
                                 "Nastran takes one triangle", file=file, field=fld)
            off = r != c
            A = sp.coo_matrix((np.concatenate([m["value"], m["value"][off]]),
                               (np.concatenate([r, c[off]]), np.concatenate([c, r[off]]))), shape=(n, n))
        else:
            A = sp.coo_matrix((m["value"], (r, c)), shape=(n, n))
        out.append(A.tocsr())
    return out[0], out[1], pairs[:, 0], pairs[:, 1]


def has_dmig(path: Path) -> bool:
    """True if a line of the file starts a DMIG card."""
    pat = re.compile(r"^\s*DMIG\*?[\s,]", re.IGNORECASE)
    try:
        with open(path, errors="replace") as f:
            return any(pat.match(ln) for ln in f)
    except OSError:
        return False


# -- the g-set order of a deck -------------------------------------------------------------------

def spc_dofs(path: Path) -> set[tuple[int, int]]:
    """The (grid, component) pairs of every SPC and SPC1 card of the deck (all set ids)."""
    from .deck_nastran import read_cards

    cards, file = read_cards(path)
    out: set[tuple[int, int]] = set()

    def comps(tok: str, line: int) -> list[int]:
        t = tok.strip()
        if not re.fullmatch(r"[1-6]+", t):
            raise InputError(f"line {line}: SPC component {tok!r} is not digits 1..6", file=file)
        return sorted({int(ch) for ch in t})

    for c in cards:
        if c.name == "SPC":
            for g, k in ((2, 3), (5, 6)):
                if c.get(g):
                    gid = _int_field(c.get(g), file=file, line=c.line, what="G", low=1)
                    out.update((gid, d) for d in comps(c.get(k), c.line))
        elif c.name == "SPC1":
            cs = comps(c.get(2), c.line)
            toks = [t for t in c.fields[2:] if t]
            if len(toks) == 3 and toks[1].upper() == "THRU":
                a, b = (_int_field(toks[i], file=file, line=c.line, what="G", low=1) for i in (0, 2))
                grids = list(range(a, b + 1))
            else:
                grids = [_int_field(t, file=file, line=c.line, what="G", low=1) for t in toks]
            out.update((g, d) for g in grids for d in cs)
    return out


def gset_dof_map(deck, deck_path: Path, n: int, field: str = "matrices.deck") -> tuple[np.ndarray, np.ndarray, str]:
    """(node ids, dofs 1..6, which rule) of a matrix of size ``n`` in the g-set order of the Nastran
    deck ``deck`` (a :class:`preprocess.deck_nastran.NastranDeck`): GRIDs ascending, components
    1..6, less the sets the size says were removed (module doc). One-line error if none fits or
    two fit."""
    gids = np.sort(np.asarray(deck.grid_ids, dtype=np.int64))
    node, dof = np.repeat(gids, 6), np.tile(np.arange(1, 7), gids.size)
    key = node * 8 + dof
    solid_only = np.zeros(gids.size, dtype=bool)
    used_solid = np.unique(np.concatenate([np.asarray(deck.grid_ids)[c.ravel()] for _, c in deck.blocks])) \
        if deck.blocks else np.zeros(0, dtype=np.int64)
    used_bar = (np.unique(np.asarray(deck.grid_ids)[deck.bars["ends"].ravel()]) if deck.bars is not None
                else np.zeros(0, dtype=np.int64))
    solid_only[np.isin(gids, used_solid) & ~np.isin(gids, used_bar)] = True
    autospc = np.isin(node, gids[solid_only]) & (dof >= 4)
    spc = np.isin(key, np.array([g * 8 + d for g, d in spc_dofs(deck_path)], dtype=np.int64))
    rules = {"g-set (6 DOF per GRID)": np.zeros(key.size, dtype=bool),
             "g-set less the rotations of solid-only grids (AUTOSPC)": autospc,
             "g-set less the SPC/SPC1 components": spc,
             "g-set less the rotations of solid-only grids and the SPC/SPC1 components": autospc | spc}
    fits = {}
    for rule, drop in rules.items():
        if int(np.sum(~drop)) == n:
            fits.setdefault(tuple(np.flatnonzero(~drop)), rule)
    sizes = ", ".join(f"{int(np.sum(~d))} ({r})" for r, d in rules.items())
    if not fits:
        raise InputError(f"has {gids.size} GRIDs: a g-set matrix has one of the sizes {sizes}, not {n}; give "
                         "matrices.dofs (node, dof per row)", field=field, file=str(deck_path))
    if len(fits) > 1:
        raise InputError(f"gives two DOF orders of {n} rows ({' and '.join(fits.values())}); give matrices.dofs",
                         field=field, file=str(deck_path))
    keep, rule = next(iter(fits.items()))
    keep = np.asarray(keep, dtype=np.int64)
    return node[keep], dof[keep], rule


__all__ = ["read_op4", "read_dmig", "dmig_pair", "has_dmig", "spc_dofs", "gset_dof_map", "nastran_real",
           "DEFAULT_NAMES"]
