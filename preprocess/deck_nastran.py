"""Nastran bulk data decks (``.bdf``, ``.dat``, ``.nas``) read by flexsid itself.

A deck is data: grids, solid or bar elements, their properties and materials, single-point
constraints and grid sets. The reader returns a :class:`NastranDeck`; :func:`build_deck_model`
makes a solid model of a deck of solids (CTETRA, CHEXA, CPENTA with PSOLID) through
:func:`preprocess.mesh3d.build_solid_model`, or a frame3d model of a deck of bars (CBAR, CBEAM
with PBAR, PBEAM, PBARL) through :meth:`preprocess.frame3d.Frame3DFamily.from_members` (one
member of one element per bar). RBE2 and RBE3 cards of a solid deck are ties of named nodes on
their masters (:mod:`preprocess.deck_ties`); a frame deck's named nodes are grids (``set =
"GRID_<id>"`` or a set of one grid). docs/decks.md ("Nastran bulk data") states what is read,
skipped and refused.

Formats: small field (8-character fields), large field (``NAME*``, 16-character fields, ``*``
continuation lines) and free field (comma-separated), continuation lines starting with ``+``,
``*`` or a blank name field, ``$`` comments; executive and case control before ``BEGIN BULK``
skipped, reading stops at ``ENDDATA``. Every malformed card is a one-line InputError naming the
deck, the card and its line.

Node order (MSC Nastran Quick Reference Guide, CTETRA, CHEXA): CTETRA's G5..G10 lie on the edges
(1,2), (2,3), (3,1), (1,4), (2,4), (3,4), meshio's (VTK's) tetra10 order; CHEXA's G9..G12 on the
bottom edges (1,2), (2,3), (3,4), (4,1), G13..G16 on the vertical edges (1,5), (2,6), (3,7), (4,8),
G17..G20 on the top edges (5,6), (6,7), (7,8), (8,5): VTK puts the top edges before the vertical
ones, hence ``NASTRAN_TO_MESHIO["hexahedron20"]``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.limits import check_count, check_memory
from flexsid.schema import regular_input_file

from .decks import DeckReader, DeckSummary, register_deck_reader

# card -> {node count: meshio cell type}
SOLID_CARDS = {"CTETRA": {4: "tetra", 10: "tetra10"}, "CHEXA": {8: "hexahedron", 20: "hexahedron20"},
               "CPENTA": {6: "wedge"}}
SOLID_MAX = {"CTETRA": 10, "CHEXA": 20, "CPENTA": 15}
# meshio cell type -> the deck's node of each meshio node (see the module doc)
NASTRAN_TO_MESHIO = {"tetra": np.arange(4), "tetra10": np.arange(10), "hexahedron": np.arange(8),
                     "hexahedron20": np.r_[0:12, 16:20, 12:16], "wedge": np.arange(6)}
BAR_CARDS = ("CBAR", "CBEAM")
# cards that do not enter flexsid's model (loads, output, solution control): skipped and counted
SKIPPED = {"PARAM", "EIGRL", "EIGR", "EIGC", "EIGB", "FREQ", "FREQ1", "FREQ2", "TSTEP", "TSTEPNL", "NLPARM",
           "MDLPRM", "FORCE", "FORCE1", "FORCE2", "MOMENT", "MOMENT1", "MOMENT2", "LOAD", "PLOAD", "PLOAD1",
           "PLOAD2", "PLOAD4", "GRAV", "RFORCE", "TEMP", "TEMPD", "SPCD", "DLOAD", "RLOAD1", "RLOAD2", "TLOAD1",
           "TLOAD2", "DAREA", "TABLED1", "TABLED2", "CORD2R", "CORD2C", "CORD2S", "CORD1R", "CORD1C", "CORD1S",
           "DTI", "MAT4", "MAT5", "MATT1", "NSM", "NSM1", "NSMADD"}
# cards that change the mechanics and that flexsid does not model: refused with this reason
REFUSED = {c: "shell elements are not modelled" for c in ("CQUAD4", "CQUAD8", "CQUADR", "CTRIA3", "CTRIA6",
                                                          "CTRIAR", "CSHEAR", "PSHELL", "PCOMP", "PCOMPG")}
REFUSED.update({c: "these rigid elements and multipoint constraints are not modelled (RBE2 and RBE3 are read; "
                "or use flexsid's named-node ties)" for c in ("RBE1", "RBAR", "RROD", "MPC", "MPCADD")})
REFUSED.update({c: "concentrated masses are not modelled" for c in ("CONM1", "CONM2", "CMASS1", "CMASS2")})
REFUSED.update({c: "springs, dampers and bushings are not modelled"
                for c in ("CELAS1", "CELAS2", "CBUSH", "PBUSH", "CDAMP1", "CDAMP2", "CVISC", "PELAS")})
REFUSED.update({c: "rods are not modelled (use CBAR or CBEAM)" for c in ("CROD", "CONROD", "CTUBE", "PROD")})
REFUSED.update({"CPYRAM": "pyramid elements are not modelled", "PBEAML": "PBEAML is not read (use PBARL or PBEAM)",
                "BAROR": "BAROR defaults are not read (give each CBAR its orientation)",
                "BEAMOR": "BEAMOR defaults are not read (give each CBEAM its orientation)",
                "MAT2": "anisotropic materials are not modelled", "MAT8": "anisotropic materials are not modelled",
                "MAT9": "anisotropic materials are not modelled", "DMIG": "DMIG matrices are not read by the deck "
                "reader", "SUPORT": "SUPORT is not read (flexsid's supports come from its own files)",
                "SPCADD": "SPCADD is not read (give the SPC and SPC1 cards their set ids)"})
MAX_ID = 99_999_999  # Nastran's largest grid, element and property id
DECK_READ_FACTOR = 16  # memory of the reader per byte of the deck (Python lists of the cards; estimate)
_REAL = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))(?:[ED]?([+-]?\d+))?$")
_IMPLICIT = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))([+-]\d+)$")


@dataclass
class Card:
    """One bulk-data card: its name (upper case), fields 1.. (str, '' where blank) and first line."""

    name: str
    fields: list[str]
    line: int

    def get(self, i: int) -> str:
        """Field ``i`` (1-based after the name, continuation markers dropped); '' beyond the end."""
        return self.fields[i - 1] if 0 < i <= len(self.fields) else ""


@dataclass
class DeckMaterial:
    """A MAT1 card completed by Nastran's rule: E, G [Pa], nu, rho [kg/m^3] (None if blank)."""

    mid: int
    line: int
    E: float
    G: float
    nu: float
    rho: float | None


@dataclass
class NastranDeck:
    """The model data of a deck (see the module doc).

    ``points`` (n, 3) [m] in GRID order; ``grid_ids`` (n,); ``blocks`` [(meshio type, conn (nel, k)
    0-based, meshio order)]; ``solid_pids`` per block (nel,); ``bars``: dict of arrays (``ends``
    (nb, 2) point indices, ``v`` (nb, 3) orientation vectors, ``pid`` (nb,)) or None;
    ``point_sets`` {name: point indices}; ``materials`` {mid: DeckMaterial}; ``properties``
    {pid: (card, mid, section dict or None, line)}; ``cards`` {card: count}; ``skipped`` {card: count}.
    """

    file: str
    points: np.ndarray
    grid_ids: np.ndarray
    blocks: list[tuple[str, np.ndarray]]
    solid_pids: list[np.ndarray]
    bars: dict | None
    point_sets: dict[str, np.ndarray]
    materials: dict[int, DeckMaterial]
    properties: dict[int, tuple]
    cards: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    spc_components: dict[str, str] = field(default_factory=dict)
    ties: list = field(default_factory=list)  # preprocess.deck_ties.DeckTie of the RBE2 / RBE3 cards

    def error(self, line: int, msg: str) -> InputError:
        return InputError(f"line {line}: {msg}", file=self.file)

    def to_meshio(self):
        """The ``meshio.Mesh`` of a solid deck (points, cells in meshio order, point sets)."""
        import meshio

        return meshio.Mesh(self.points, [(t, c) for t, c in self.blocks], point_sets=dict(self.point_sets))

    def used_material(self, pids) -> DeckMaterial:
        """The one MAT1 of the properties ``pids`` (each checked to exist)."""
        mats = {}
        for pid in sorted({int(p) for p in pids}):
            card, mid, _, line = self.properties[pid]
            if mid not in self.materials:
                raise self.error(line, f"{card} {pid} names material {mid}, which no MAT1 of the deck defines")
            mats.setdefault((self.materials[mid].E, self.materials[mid].G, self.materials[mid].nu,
                             self.materials[mid].rho), []).append(self.materials[mid])
        if len(mats) > 1:
            m = [v[0] for v in mats.values()]
            raise self.error(m[1].line, f"the elements use {len(mats)} different MAT1 materials ("
                                        f"{', '.join(str(x.mid) for x in m)}); flexsid models one material per body")
        return next(iter(mats.values()))[0]

    def material(self, pids, solid: bool):
        """(Material, description) of the MAT1 the properties ``pids`` use."""
        from .fe_model import Material

        m = self.used_material(pids)
        if m.rho is None:
            raise self.error(m.line, f"MAT1 {m.mid} has no RHO (field 5); flexsid needs the density (or give the "
                                     "model file's [material])")
        nu = m.nu if solid else m.E / (2 * m.G) - 1.0
        if not -1.0 < nu < 0.5:
            raise self.error(m.line, f"MAT1 {m.mid} gives nu = {nu:g}, outside (-1, 0.5)")
        return (Material(youngs_modulus=m.E, density=m.rho, poisson_ratio=nu),
                f"deck MAT1 {m.mid} (line {m.line}): E = {m.E:g} Pa, G = {m.G:g} Pa, nu = {m.nu:g}, "
                f"rho = {m.rho:g} kg/m^3")


# -- fields and cards ---------------------------------------------------------------------------

def _fixed(body: str, width: int, count: int) -> list[str]:
    return [body[8 + width * i: 8 + width * (i + 1)].strip() for i in range(count)]


def _split_line(text: str, line: int, file: str):
    """(name field, data fields, large) of one bulk-data line (comment removed, tabs expanded)."""
    if "," in text:
        parts = [p.strip() for p in text.split(",")]
        name = parts[0]
        large = name.endswith("*") or name.startswith("*")
        n = 4 if large else 8
        data = parts[1:]
        if len(data) > n + 1:
            raise InputError(f"line {line}: a free-field line holds the name, {n} fields and a continuation "
                             f"field, got {len(data)} fields after the name", file=file)
        data = (data[:n] + [""] * n)[:n]
        return name, data, large
    name = text[:8].strip()
    large = name.endswith("*") or name.startswith("*")
    return name, _fixed(text, 16 if large else 8, 4 if large else 8), large


def read_cards(path: Path):
    """The bulk-data cards of the deck at ``path`` (continuations joined) and the file name."""
    file = str(path)
    with open(path, errors="replace") as f:
        lines = f.read().splitlines()
    starts = [i for i, ln in enumerate(lines) if re.match(r"^\s*BEGIN\s+(SUPER\s*=\s*\d+\s+)?BULK", ln, re.I)]
    for i, ln in enumerate(lines):
        if re.match(r"^\s*INCLUDE\b", ln, re.I):
            raise InputError(f"line {i + 1}: INCLUDE: flexsid reads a deck as one file (a deck is data, not a "
                             "pointer to other files); copy the included file's lines in place of this line",
                             file=file)
    if len(starts) > 1:
        raise InputError(f"line {starts[1] + 1}: a second BEGIN BULK (superelement decks are not read)", file=file)
    first = starts[0] + 1 if starts else 0
    cards: list[Card] = []
    for i in range(first, len(lines)):
        raw = lines[i].split("$", 1)[0].expandtabs(8).rstrip()
        if not raw.strip():
            continue
        line = i + 1
        if re.match(r"^\s*ENDDATA\b", raw, re.I):
            break
        name, data, large = _split_line(raw, line, file)
        if not name or name[0] in "+*":
            if not cards:
                raise InputError(f"line {line}: a continuation line before any card", file=file)
            cards[-1].fields.extend(data)
            continue
        cname = name.rstrip("*").upper()
        if not re.fullmatch(r"[A-Z][A-Z0-9]*", cname):
            raise InputError(f"line {line}: {name!r} is not a card name (a bulk-data line starts with a card "
                             "name, '+', '*' or a blank field)", file=file)
        cards.append(Card(cname, list(data), line))
    return cards, file


class _Reader:
    """The parser's state: one method per card type (loops over cards, vectorised after)."""

    def __init__(self, path: Path):
        self.cards, self.file = read_cards(path)
        self.grids: dict[int, tuple[tuple[float, float, float], int]] = {}
        self.solids: list[tuple[str, int, int, list[int], int]] = []  # (card, eid, pid, grids, line)
        self.bars: list[tuple[str, int, int, int, int, tuple, int]] = []  # (card, eid, pid, ga, gb, v/g0, line)
        self.elem_line: dict[int, int] = {}
        self.properties: dict[int, tuple] = {}
        self.materials: dict[int, DeckMaterial] = {}
        self.sets: dict[str, list] = {}  # name -> [grid ids, line]
        self.spc_comp: dict[str, set] = {}
        self.rigid: list[tuple] = []  # (card, eid, kind, master grid, dependent grids, weights or None, line)
        self.counts: dict[str, int] = {}
        self.skipped: dict[str, int] = {}

    def error(self, c: Card, msg: str) -> InputError:
        return InputError(f"line {c.line}: {c.name}: {msg}", file=self.file)

    # -- values -----------------------------------------------------------------------------------
    def integer(self, c: Card, i: int, what: str, default=None, lo=1) -> int:
        t = c.get(i)
        if not t and default is not None:
            return default
        if not re.fullmatch(r"[+-]?\d+", t):
            raise self.error(c, f"field {i + 1} ({what}) must be an integer, got {t!r}")
        v = int(t)
        if not lo <= v <= MAX_ID:
            raise self.error(c, f"field {i + 1} ({what}) must lie in {lo} to {MAX_ID}, got {v}")
        return v

    def real(self, c: Card, i: int, what: str, default: float | None = None, blank_ok=False):
        t = c.get(i).upper().replace("D", "E")
        if not t:
            if default is not None or blank_ok:
                return default
            raise self.error(c, f"field {i + 1} ({what}) is blank; a number is needed")
        m = _IMPLICIT.match(t)
        if m:
            t = f"{m.group(1)}E{m.group(2)}"
        try:
            v = float(t)
        except ValueError:
            raise self.error(c, f"field {i + 1} ({what}) must be a number, got {c.get(i)!r}") from None
        if not math.isfinite(v):
            raise self.error(c, f"field {i + 1} ({what}) must be finite, got {c.get(i)!r}")
        return v

    def components(self, c: Card, i: int) -> str:
        t = c.get(i)
        if not re.fullmatch(r"[1-6]+|0", t) or len(set(t)) != len(t):
            raise self.error(c, f"field {i + 1} (components) must be digits 1 to 6 without repeats, got {t!r}")
        return "".join(sorted(t))

    def id_list(self, c: Card, start: int, what: str, toks: list[str] | None = None) -> list[int]:
        """Integers from field ``start`` on (or of the tokens ``toks``), with 'a THRU b' ranges."""
        if toks is None:
            toks = [t for t in c.fields[start - 1:] if t]
        out: list[int] = []
        k = 0
        while k < len(toks):
            if k + 2 < len(toks) + 0 and toks[k + 1].upper() == "THRU":
                a, b = (self._int_token(c, toks[j], what) for j in (k, k + 2))
                if b < a:
                    raise self.error(c, f"{a} THRU {b}: the last {what} is below the first")
                check_count(b - a + 1, "elements", file=self.file, field=f"line {c.line}:")
                out.extend(range(a, b + 1))
                k += 3
            else:
                out.append(self._int_token(c, toks[k], what))
                k += 1
        if not out:
            raise self.error(c, f"lists no {what}")
        return out

    def _int_token(self, c: Card, t: str, what: str) -> int:
        if not re.fullmatch(r"[+-]?\d+", t) or not 1 <= int(t) <= MAX_ID:
            raise self.error(c, f"{what} ids must be integers in 1 to {MAX_ID} ('a THRU b' for ranges), got {t!r}")
        return int(t)

    # -- the deck ---------------------------------------------------------------------------------
    def read(self) -> NastranDeck:
        for c in self.cards:
            self.counts[c.name] = self.counts.get(c.name, 0) + 1
            handler = getattr(self, f"card_{c.name.lower()}", None)
            if handler is not None:
                handler(c)
            elif c.name in SKIPPED:
                self.skipped[c.name] = self.skipped.get(c.name, 0) + 1
            elif c.name in REFUSED:
                raise self.error(c, f"{REFUSED[c.name]} by flexsid (docs/decks.md)")
            else:
                raise self.error(c, "is not a card flexsid's Nastran reader knows; it reads GRID, CTETRA, CHEXA, "
                                    "CPENTA, PSOLID, CBAR, CBEAM, PBAR, PBEAM, PBARL, MAT1, SPC, SPC1, SET1, RBE2, RBE3 "
                                    "(docs/decks.md)")
        return self.finish()

    def card_grid(self, c: Card) -> None:
        gid = self.integer(c, 1, "ID")
        for i, what in ((2, "CP"), (6, "CD")):
            if self.integer(c, i, what, default=0, lo=0) != 0:
                raise self.error(c, f"grid {gid} has {what} = {c.get(i)}: coordinate systems other than the basic "
                                    "one (0 or blank) are not read; give the coordinates in the basic system")
        if c.get(7):
            raise self.error(c, f"grid {gid} has PS = {c.get(7)}: permanent constraints on GRID are not read; "
                                "use an SPC1 card (it becomes a named set)")
        xyz = tuple(self.real(c, i, f"X{i - 2}", default=0.0) for i in (3, 4, 5))
        if gid in self.grids:
            raise self.error(c, f"grid {gid} is defined twice (first at line {self.grids[gid][1]})")
        self.grids[gid] = (xyz, c.line)

    def element_id(self, c: Card) -> int:
        eid = self.integer(c, 1, "EID")
        if eid in self.elem_line:
            raise self.error(c, f"element {eid} is defined twice (first at line {self.elem_line[eid]})")
        self.elem_line[eid] = c.line
        return eid

    def _solid(self, c: Card) -> None:
        eid = self.element_id(c)
        pid = self.integer(c, 2, "PID")
        nmax = SOLID_MAX[c.name]
        toks = c.fields[2:2 + nmax]
        extra = [t for t in c.fields[2 + nmax:] if t]
        n = len(toks) - next((k for k, t in enumerate(reversed(toks)) if t), len(toks))
        if extra or any(not t for t in toks[:n]):
            raise self.error(c, f"element {eid}: grid fields must be filled from G1 on without gaps, at most {nmax}")
        if n not in SOLID_CARDS[c.name]:
            ok = " or ".join(str(k) for k in SOLID_CARDS[c.name])
            more = " (15-node CPENTA is not modelled)" if c.name == "CPENTA" and n == 15 else ""
            raise self.error(c, f"element {eid} has {n} grids; flexsid reads {ok}{more}")
        grids = [self.integer(c, 3 + k, f"G{k + 1}") for k in range(n)]
        if len(set(grids)) != n:
            raise self.error(c, f"element {eid} lists a grid twice: {grids}")
        self.solids.append((c.name, eid, pid, grids, c.line))

    card_ctetra = card_chexa = card_cpenta = _solid

    def _bar(self, c: Card) -> None:
        eid = self.element_id(c)
        pid = self.integer(c, 2, "PID", default=eid)
        ga, gb = self.integer(c, 3, "GA"), self.integer(c, 4, "GB")
        if ga == gb:
            raise self.error(c, f"element {eid} has GA = GB = {ga}")
        x1, x2, x3 = c.get(5), c.get(6), c.get(7)
        if re.fullmatch(r"\d+", x1) and not x2 and not x3:
            v = ("G0", self.integer(c, 5, "G0"))
        elif x1 or x2 or x3:
            v = ("X", tuple(self.real(c, i, f"X{i - 4}", default=0.0) for i in (5, 6, 7)))
        else:
            raise self.error(c, f"element {eid} has no orientation (X1-X3 or G0 blank; BAROR/BEAMOR defaults are "
                                "not read)")
        off = c.get(8).upper()
        if off and not re.fullmatch(r"[GB][GO][GO]", off):  # with CD = 0 and no offsets all OFFT codes agree
            raise self.error(c, f"element {eid} has OFFT/BIT = {c.get(8)}: only an OFFT code (GGG, BGG, ...) is read")
        if c.get(9) or c.get(10):
            raise self.error(c, f"element {eid} has pin flags PA/PB = {c.get(9)!r}/{c.get(10)!r}: released end DOFs "
                                "are not modelled")
        w = [self.real(c, i, "offset", default=0.0) for i in range(11, 17)]
        if any(w):
            raise self.error(c, f"element {eid} has end offsets W1A-W3B = {w}: offsets are not modelled")
        if c.name == "CBEAM" and (c.get(17) or c.get(18)):
            raise self.error(c, f"element {eid} has warping scalar points SA/SB: warping is not modelled")
        self.bars.append((c.name, eid, pid, ga, gb, v, c.line))

    card_cbar = card_cbeam = _bar

    def new_property(self, c: Card, section: dict | None) -> None:
        pid = self.integer(c, 1, "PID")
        if pid in self.properties:
            raise self.error(c, f"property {pid} is defined twice (first at line {self.properties[pid][3]})")
        mid = self.integer(c, 2, "MID")
        self.properties[pid] = (c.name, mid, section, c.line)

    def card_psolid(self, c: Card) -> None:
        self.new_property(c, None)

    def _section_value(self, c: Card, i: int, what: str, positive=True) -> float:
        v = self.real(c, i, what, default=0.0)
        if positive and not v > 0:
            raise self.error(c, f"field {i + 1} ({what}) must be positive, got {c.get(i) or 'blank'}")
        return v

    def card_pbar(self, c: Card) -> None:
        a, i1, i2, j = (self._section_value(c, k, n) for k, n in ((3, "A"), (4, "I1"), (5, "I2"), (6, "J")))
        self._no_nsm(c, self.real(c, 7, "NSM", default=0.0))
        if self.real(c, 19, "I12", default=0.0):
            raise self.error(c, "I12 is not zero: sections with a product of inertia are not modelled")
        k1, k2 = (self.real(c, i, n, blank_ok=True) for i, n in ((17, "K1"), (18, "K2")))
        self.new_property(c, dict(area=a, i1=i1, i2=i2, J=j, k1=k1, k2=k2))  # PBAR: K blank = rigid in shear

    def card_pbeam(self, c: Card) -> None:
        a, i1, i2, j = (self._section_value(c, k, n) for k, n in ((3, "A"), (4, "I1"), (5, "I2"), (7, "J")))
        if self.real(c, 6, "I12", default=0.0):
            raise self.error(c, "I12 is not zero: sections with a product of inertia are not modelled")
        self._no_nsm(c, self.real(c, 8, "NSM", default=0.0))
        # continuations: stress points (9-16), stations (SO in the first field: 8 fields each), then K1 K2 ...
        k = 17
        while c.get(k).upper() in ("YES", "YESA", "NO"):
            so = c.get(k).upper()
            vals = [self.real(c, k + m, n, blank_ok=True) for m, n in ((2, "A"), (3, "I1"), (4, "I2"), (6, "J"))]
            if so != "YESA" and any(v is not None and v != w for v, w in zip(vals, (a, i1, i2, j))):
                raise self.error(c, "tapered PBEAM (a station with another section) is not modelled")
            k += 8
        k1, k2 = (self.real(c, k + m, n, default=1.0) for m, n in ((0, "K1"), (1, "K2")))
        rest = [t for t in c.fields[k + 1:] if t and t not in ("0.", "0.0")]
        if rest:
            raise self.error(c, f"PBEAM fields after K1, K2 (shear relief, warping, offsets) are not modelled: {rest}")
        self.new_property(c, dict(area=a, i1=i1, i2=i2, J=j, k1=k1, k2=k2))  # PBEAM: K blank = 1.0

    def _no_nsm(self, c: Card, nsm: float) -> None:
        if nsm:
            raise self.error(c, f"non-structural mass NSM = {nsm:g} is not modelled")

    def card_pbarl(self, c: Card) -> None:
        group = c.get(3).upper() or "MSCBML0"
        if group != "MSCBML0":
            raise self.error(c, f"GROUP = {c.get(3)}: only the standard MSCBML0 shapes are read")
        shape = c.get(4).upper()
        need = {"BAR": 2, "ROD": 1, "TUBE": 2, "BOX": 4}
        if shape not in need:
            raise self.error(c, f"TYPE = {c.get(4) or 'blank'}: flexsid reads the PBARL shapes BAR, ROD, TUBE, BOX")
        d = [self._section_value(c, 9 + k, f"DIM{k + 1}") for k in range(need[shape])]
        self._no_nsm(c, self.real(c, 9 + need[shape], "NSM", default=0.0))
        if any(t for t in c.fields[9 + need[shape]:]):
            raise self.error(c, f"{shape} takes {need[shape]} dimensions and NSM, got more fields")
        try:
            sec = pbarl_section(shape, d)
        except ValueError as exc:
            raise self.error(c, str(exc)) from None
        self.new_property(c, dict(sec, k1=None, k2=None))

    def card_mat1(self, c: Card) -> None:
        mid = self.integer(c, 1, "MID")
        E, G, nu = (self.real(c, i, n, blank_ok=True) for i, n in ((2, "E"), (3, "G"), (4, "NU")))
        rho = self.real(c, 5, "RHO", blank_ok=True)
        if mid in self.materials:
            raise self.error(c, f"material {mid} is defined twice (first at line {self.materials[mid].line})")
        # Nastran's rule (MSC QRG, MAT1 remarks): the blank one of E, G, NU from the other two
        if E is not None and G is not None and nu is None:
            nu = E / (2 * G) - 1.0
        elif E is not None and nu is not None and G is None:
            G = E / (2 * (1 + nu))
        elif G is not None and nu is not None and E is None:
            E = 2 * (1 + nu) * G
        elif sum(v is None for v in (E, G, nu)) > 1:
            raise self.error(c, f"material {mid} gives fewer than two of E, G, NU; flexsid needs two (the third "
                                "follows by G = E / (2 (1 + NU)))")
        if not (1.0 <= E <= 1e20 and 1.0 <= G <= 1e20) or not -1.0 < nu < 0.5:
            raise self.error(c, f"material {mid} needs 1 <= E, G <= 1e20 Pa and -1 < NU < 0.5, got E = {E:g}, "
                                f"G = {G:g}, NU = {nu:g}")
        if rho is not None and not 1e-6 <= rho <= 1e8:
            raise self.error(c, f"material {mid}: RHO must lie in 1e-06 to 1e+08 kg/m^3 (SI units), got {rho:g}")
        self.materials[mid] = DeckMaterial(mid, c.line, E, G, nu, rho)

    def add_set(self, c: Card, name: str, grids: list[int], comp: str | None = None) -> None:
        entry = self.sets.setdefault(name, [[], c.line])
        entry[0].extend(grids)
        if comp is not None:
            self.spc_comp.setdefault(name, set()).add(comp)

    def card_spc(self, c: Card) -> None:
        sid = self.integer(c, 1, "SID")
        for g, comp, d in ((2, 3, 4), (5, 6, 7)):
            if not c.get(g):
                continue
            if self.real(c, d, "D", default=0.0) != 0.0:
                raise self.error(c, f"enforced displacement D = {c.get(d)} is not modelled (SPC sets hold grids)")
            self.add_set(c, f"SPC_{sid}", [self.integer(c, g, "G")], self.components(c, comp))

    def card_spc1(self, c: Card) -> None:
        sid = self.integer(c, 1, "SID")
        comp = self.components(c, 2)
        self.add_set(c, f"SPC_{sid}", self.id_list(c, 3, "grid"), comp)

    def card_set1(self, c: Card) -> None:
        sid = self.integer(c, 1, "SID")
        toks = [t.upper() for t in c.fields[1:] if t]
        if toks and toks[0] == "SKIN":
            raise self.error(c, "SKIN sets are not read")
        self.add_set(c, f"SET1_{sid}", self.id_list(c, 2, "grid"))

    def card_rbe2(self, c: Card) -> None:
        """RBE2 EID GN CM GM1 ... (THRU ranges; a trailing ALPHA / TREF is a thermal field: ignored)."""
        eid = self.element_id(c)
        gn = self.integer(c, 2, "GN")
        cm = self.components(c, 3)
        if not set("123") <= set(cm):
            raise self.error(c, f"element {eid}: CM = {cm}: a solid grid's translations 123 must all be dependent "
                                "(partial rigid elements are not modelled)")
        toks = [t for t in c.fields[3:] if t]
        while toks and not re.fullmatch(r"[+-]?\d+|THRU", toks[-1], re.I):  # ALPHA, TREF (reals)
            toks.pop()
        grids = self.id_list(c, 4, "grid", toks)
        if len(set(grids)) != len(grids) or gn in grids:
            raise self.error(c, f"element {eid} lists a dependent grid twice or its GN {gn} among them")
        self.rigid.append((c.name, eid, "rigid", gn, grids, None, c.line))

    def card_rbe3(self, c: Card) -> None:
        """RBE3 EID blank REFGRID REFC WT1 C1 G1,1 ... WT2 C2 G2,1 ... (ALPHA and after ignored, UM refused)."""
        eid = self.element_id(c)
        ref = self.integer(c, 3, "REFGRID")
        if self.components(c, 4) != "123456":
            raise self.error(c, f"element {eid}: REFC = {c.get(4)}: the reference grid's components must be 123456 "
                                "(flexsid's averaging node has all six)")
        toks = [t for t in c.fields[4:] if t]
        grids: list[int] = []
        weights: list[float] = []
        k = 0
        while k < len(toks):
            t = toks[k].upper()
            if t in ("ALPHA", "TREF"):
                break
            if t == "UM":
                raise self.error(c, f"element {eid}: UM (other dependent DOFs) is not modelled")
            if re.fullmatch(r"[+-]?\d+", t) or k + 1 >= len(toks):
                raise self.error(c, f"element {eid}: a weight WTi (a real) and components Ci must start each group "
                                    f"of grids, got {toks[k]!r}")
            w = self._weight(c, toks[k], eid)
            ci = toks[k + 1]
            if ci != "123":
                raise self.error(c, f"element {eid}: C = {ci}: the components of a solid grid are 123 (a solid grid "
                                    "has no rotations)")
            k += 2
            n0 = len(grids)
            while k < len(toks) and re.fullmatch(r"[+-]?\d+", toks[k]):
                grids.append(self._int_token(c, toks[k], "grid"))
                k += 1
            if len(grids) == n0:
                raise self.error(c, f"element {eid}: weight {toks[k - 2]} has no grids")
            weights += [w] * (len(grids) - n0)
        if not grids:
            raise self.error(c, f"element {eid} lists no grids")
        if len(set(grids)) != len(grids) or ref in grids:
            raise self.error(c, f"element {eid} lists a grid twice or its REFGRID {ref} among them")
        self.rigid.append((c.name, eid, "averaging", ref, grids, weights, c.line))

    def _weight(self, c: Card, t: str, eid: int) -> float:
        u = t.upper().replace("D", "E")
        m = _IMPLICIT.match(u)
        try:
            w = float(f"{m.group(1)}E{m.group(2)}" if m else u)
        except ValueError:
            raise self.error(c, f"element {eid}: weight {t!r} is not a number") from None
        if not (math.isfinite(w) and w > 0):
            raise self.error(c, f"element {eid}: weight {t!r} must be positive and finite")
        return w

    def ties(self, index, used: np.ndarray, ids: np.ndarray, sets: dict) -> tuple[list, dict]:
        """The DeckTies of the RBE2 / RBE3 cards and their point sets."""
        from .deck_ties import DeckTie, finish_ties

        out = []
        for card, eid, kind, gn, grids, weights, line in self.rigid:
            if gn not in self.grids:
                raise InputError(f"line {line}: {card} {eid}: its master grid {gn} is no GRID", file=self.file)
            g = np.asarray(grids, dtype=np.int64)
            p = index(g)
            if (p < 0).any():
                raise InputError(f"line {line}: {card} {eid} refers to grid {int(g[p < 0][0])}, which no GRID "
                                 "defines", file=self.file)
            order = np.argsort(p)
            w = None if weights is None else np.asarray(weights, dtype=float)[order]
            out.append(DeckTie(f"{card}_{eid}", kind, gn, np.asarray(self.grids[gn][0], dtype=float), p[order], w,
                               f"{card} {eid}", line))
        return out, finish_ties(out, sets, used, ids, self.file)

    # -- arrays -----------------------------------------------------------------------------------
    def finish(self) -> NastranDeck:
        if not self.grids:
            raise InputError("has no GRID cards (a deck needs grids and elements; is BEGIN BULK missing a "
                             "bulk-data section?)", file=self.file)
        if not self.solids and not self.bars:
            raise InputError("has no CTETRA, CHEXA, CPENTA, CBAR or CBEAM elements", file=self.file)
        if self.solids and self.bars:
            raise InputError(f"line {self.bars[0][6]}: {self.bars[0][0]} in a deck of solid elements (line "
                             f"{self.solids[0][4]}): a deck builds either a solid or a frame model, not both",
                             file=self.file)
        check_count(len(self.solids) + len(self.bars), "elements", file=self.file, field="elements")
        ids = np.fromiter(self.grids, dtype=np.int64, count=len(self.grids))
        xyz = np.array([v[0] for v in self.grids.values()], dtype=float)
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]

        def index(g: np.ndarray) -> np.ndarray:
            pos = np.clip(np.searchsorted(sorted_ids, g), 0, len(ids) - 1)
            return np.where(sorted_ids[pos] == g, order[pos], -1)

        blocks, pids = [], []
        groups: dict[str, list] = {}
        for card, eid, pid, grids, line in self.solids:
            groups.setdefault(SOLID_CARDS[card][len(grids)], []).append((eid, pid, grids, line))
        for ctype, rows in groups.items():
            g = np.array([r[2] for r in rows], dtype=np.int64)
            conn = index(g)
            self._check_grids(conn, g, rows, "element")
            blocks.append((ctype, conn[:, NASTRAN_TO_MESHIO[ctype]]))
            pids.append(np.array([r[1] for r in rows], dtype=np.int64))
        for card, eid, pid, *_, line in self.solids + self.bars:
            if pid not in self.properties:
                raise InputError(f"line {line}: {card} {eid} names property {pid}, which the deck does not define",
                                 file=self.file)
            want = ("PSOLID",) if card in SOLID_CARDS else ("PBAR", "PBARL", "PBEAM")
            if self.properties[pid][0] not in want:
                raise InputError(f"line {line}: {card} {eid} names property {pid}, a {self.properties[pid][0]} "
                                 f"(a {card} needs {' or '.join(want)})", file=self.file)
        bars = None
        if self.bars:
            g = np.array([[b[3], b[4]] for b in self.bars], dtype=np.int64)
            ends = index(g)
            self._check_grids(ends, g, [(b[1], b[2], None, b[6]) for b in self.bars], "element")
            v = np.zeros((len(self.bars), 3))
            for k, (card, eid, pid, ga, gb, (kind, val), line) in enumerate(self.bars):
                if kind == "G0":
                    if val not in self.grids:
                        raise InputError(f"line {line}: {card} {eid} orientation grid G0 = {val} is no GRID",
                                         file=self.file)
                    v[k] = np.subtract(self.grids[val][0], self.grids[ga][0])
                else:
                    v[k] = val
            bars = dict(ends=ends, v=v, pid=np.array([b[2] for b in self.bars], dtype=np.int64),
                        eid=np.array([b[1] for b in self.bars], dtype=np.int64),
                        line=np.array([b[6] for b in self.bars], dtype=np.int64))
        point_sets = {}
        for name, (members, line) in self.sets.items():
            m = np.asarray(members, dtype=np.int64)
            p = index(m)
            if (p < 0).any():
                raise InputError(f"line {line}: set {name} holds grid {int(m[p < 0][0])}, which no GRID defines",
                                 file=self.file)
            point_sets[name] = np.unique(p)
        comps = {k: "+".join(sorted(v)) for k, v in self.spc_comp.items()}
        ties = []
        if self.rigid:
            if bars is not None:
                r = self.rigid[0]
                raise InputError(f"line {r[6]}: {r[0]} {r[1]} in a deck of bars: rigid elements of frames are not "
                                 "modelled (RBE2 and RBE3 tie solid grids)", file=self.file)
            used = np.zeros(len(ids), dtype=bool)
            for _, conn in blocks:
                used[conn.ravel()] = True
            ties, tie_sets = self.ties(index, used, ids, point_sets)
            point_sets.update(tie_sets)
        return NastranDeck(file=self.file, points=xyz, grid_ids=ids, blocks=blocks, solid_pids=pids, bars=bars,
                           point_sets=point_sets, materials=self.materials, properties=self.properties,
                           cards=self.counts, skipped=self.skipped, spc_components=comps, ties=ties)

    def _check_grids(self, conn, g, rows, what) -> None:
        if (conn < 0).any():
            e, j = (int(a[0]) for a in np.nonzero(conn < 0))
            raise InputError(f"line {rows[e][3]}: {what} {rows[e][0]} refers to grid {int(g[e, j])}, which no GRID "
                             "defines", file=self.file)


def pbarl_section(shape: str, d: list[float]) -> dict:
    """area [m^2], I1 = int y^2 dA, I2 = int z^2 dA, J [m^4] of a PBARL shape with dimensions ``d``
    (MSC QRG, PBARL: DIM1 along the element's y axis, DIM2 along z). J: BAR Roark's rectangle
    a b^3 (1/3 - 0.21 (b/a) (1 - b^4 / (12 a^4))), a >= b (Young & Budynas, Roark's Formulas for
    Stress and Strain, 7th ed., Table 10.7 case 4); ROD, TUBE the polar moment; BOX Bredt's
    thin-walled tube 2 t1 t2 (a - t2)^2 (b - t1)^2 / (a t2 + b t1 - t2^2 - t1^2) (ibid. case 16)."""
    if shape == "BAR":
        w, h = d
        a, b = max(w, h), min(w, h)
        J = a * b**3 * (1 / 3 - 0.21 * (b / a) * (1 - b**4 / (12 * a**4)))
        return dict(area=w * h, i1=h * w**3 / 12, i2=w * h**3 / 12, J=J)
    if shape == "ROD":
        (r,) = d
        return dict(area=math.pi * r**2, i1=math.pi * r**4 / 4, i2=math.pi * r**4 / 4, J=math.pi * r**4 / 2)
    if shape == "TUBE":
        ro, ri = d
        if not ri < ro:
            raise ValueError(f"TUBE needs DIM2 (inner radius) < DIM1 (outer radius), got {ri:g} >= {ro:g}")
        i = math.pi * (ro**4 - ri**4) / 4
        return dict(area=math.pi * (ro**2 - ri**2), i1=i, i2=i, J=2 * i)
    w, h, t1, t2 = d  # BOX: width (y), height (z), t1 of the walls normal to z, t2 of the walls normal to y
    if not (2 * t2 < w and 2 * t1 < h):
        raise ValueError(f"BOX needs 2 DIM4 < DIM1 and 2 DIM3 < DIM2, got DIM1..4 = {d}")
    wi, hi = w - 2 * t2, h - 2 * t1
    J = 2 * t1 * t2 * (w - t2) ** 2 * (h - t1) ** 2 / (w * t2 + h * t1 - t2**2 - t1**2)
    return dict(area=w * h - wi * hi, i1=(h * w**3 - hi * wi**3) / 12, i2=(w * h**3 - wi * hi**3) / 12, J=J)


def read_deck(path: str | Path) -> NastranDeck:
    """Read the Nastran bulk data deck at ``path`` (see the module doc)."""
    p = Path(path)
    st = regular_input_file(p, "deck")
    check_memory(DECK_READ_FACTOR * st.st_size, f"reading a deck of {st.st_size} bytes", file=str(p))
    return _Reader(p).read()


def is_bulk_deck(path: str | Path) -> bool:
    """True if the file has a BEGIN BULK or GRID line (a .dat file may be another format's)."""
    pat = re.compile(r"^\s*(BEGIN\s+BULK|GRID\*?\s*,|GRID\*?(\s|$))", re.IGNORECASE)
    with open(path, errors="replace") as f:
        return any(pat.match(ln) for ln in f)


def build_deck_model(spec, path: Path):
    """The model of a Nastran deck: solid or frame3d (see the module doc); the deck's MAT1 where the
    model file gives no [material]."""
    from .mesh_import import material_of

    deck = read_deck(path)
    if deck.bars is None:
        from .deck_ties import apply_weights, describe_ties, node_specs
        from .mesh3d import build_solid_model

        spec.material, source = material_of(spec, lambda: deck.material(np.concatenate(deck.solid_pids), True))
        spec.nodes, on_tie = node_specs(list(spec.nodes), deck.ties, spec.file)
        model = build_solid_model(spec, deck.to_meshio(), path)
        apply_weights(model, on_tie, spec.file)
        model.meta["deck_ties"] = describe_ties(deck.ties, deck.grid_ids)
    else:
        model, source = _frame_model(spec, deck, path)
    model.meta.update(material_source=source, deck_cards=dict(deck.cards), deck_skipped_cards=dict(deck.skipped),
                      deck_spc_components=dict(deck.spc_components))
    return model


GRID_SET = re.compile(r"GRID_(\d+)", re.IGNORECASE)  # a frame deck's node by grid id: { set = "GRID_6" }


def frame_grid(deck: NastranDeck, ns, spec_file, path: Path) -> int:
    """The point index of a frame deck's named node ``ns``: ``set = "GRID_<id>"`` (any grid an element
    uses) or a set of one grid."""
    fld = f"nodes.{ns.label}"
    m = GRID_SET.fullmatch(ns.set) if ns.set is not None and ns.set not in deck.point_sets else None
    if m is not None:
        gid = int(m.group(1))
        k = np.flatnonzero(deck.grid_ids == gid)
        if not k.size or not np.isin(k[0], deck.bars["ends"]):
            raise InputError(f"names grid {gid}, which {'no GRID defines' if not k.size else 'no bar uses'}",
                             file=spec_file, field=f"{fld}.set")
        return int(k[0])
    if ns.set is None:
        raise InputError("a node of a bar deck is { set = \"GRID_<id>\" } (a grid) or { set = \"NAME\" }, a set of "
                         "one grid", file=spec_file, field=fld)
    if ns.set not in deck.point_sets:
        have = ", ".join(sorted(deck.point_sets)) or "none"
        raise InputError(f"names set {ns.set!r}, which {path.name} does not have (a grid: \"GRID_<id>\"); its sets: "
                         f"{have}", file=spec_file, field=f"{fld}.set")
    sel = deck.point_sets[ns.set]
    if sel.size != 1:
        gids = ", ".join(f"GRID_{g}" for g in deck.grid_ids[sel[:3]])
        raise InputError(f"set {ns.set!r} holds {sel.size} grids; a node of a bar deck is one grid: name each "
                         f"({gids}, ...)", file=spec_file, field=f"{fld}.set")
    return int(sel[0])


def _frame_model(spec, deck: NastranDeck, path: Path):
    """The frame3d model of a bar deck: one member of one element per CBAR / CBEAM."""
    from .frame3d import BeamSection3D, Frame3DFamily

    b = deck.bars
    spec.material, source = material_of_frame(spec, deck)
    mat = spec.material
    m = deck.used_material(b["pid"])
    G = m.G if source.startswith("deck") else mat.shear_modulus
    mt = spec.mesh
    mt.allow("file")
    mt.finish()
    spec.discretisation.finish()
    # named nodes: a grid (GRID_<id>) or a set of one grid; they become mesh nodes 0 .. k-1
    named = []
    for ns in spec.nodes:
        fld = f"nodes.{ns.label}"
        for key in ("interface", "box", "plane", "xyz"):
            if getattr(ns, key) is not None:
                raise InputError("is for solid meshes; a node of a bar deck is { set = \"GRID_6\" } (a grid, with its "
                                 "six DOFs) or a set of one grid", file=spec.file, field=f"{fld}.{key}")
        k = frame_grid(deck, ns, spec.file, path)
        if k in named:
            other = spec.nodes[named.index(k)].label
            raise InputError(f"names grid {int(deck.grid_ids[k])}, which node {other!r} names already", file=spec.file,
                             field=f"{fld}.set")
        named.append(k)
    used = np.unique(b["ends"])
    rest = np.setdiff1d(used, named)
    order = np.concatenate([np.asarray(named, dtype=np.int64), rest])
    new = np.full(len(deck.points), -1)
    new[order] = np.arange(order.size)
    sections = []
    for pid in b["pid"]:
        _, _, s, _ = deck.properties[int(pid)]
        # Nastran: I1 bends in plane 1 (x-y, about z) = flexsid's iz; shear area K A (K None: rigid in shear)
        sy = s["k1"] * s["area"] if s["k1"] else None
        sz = s["k2"] * s["area"] if s["k2"] else None
        sections.append(BeamSection3D(s["area"], s["i2"], s["i1"], s["J"], s["i1"] + s["i2"], sy, sz))
    ends = new[b["ends"]]
    axis = deck.points[b["ends"][:, 1]] - deck.points[b["ends"][:, 0]]
    ex = axis / np.linalg.norm(axis, axis=1)[:, None]
    vn = np.linalg.norm(b["v"], axis=1)
    perp = np.linalg.norm(b["v"] - (b["v"] * ex).sum(axis=1)[:, None] * ex, axis=1)
    bad = ~(perp > 1e-6 * vn)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(f"line {b['line'][k]}: element {b['eid'][k]}: its orientation vector {b['v'][k].tolist()} is "
                         "zero or parallel to the axis GA-GB", file=deck.file)
    fe = Frame3DFamily.from_members(deck.points[order], ends, b["v"], [1] * len(ends), sections,
                                    E=mat.youngs_modulus, G=G, rho=mat.density, source=str(path))
    model = fe.model([ns.label for ns in spec.nodes], name=spec.name, material=mat)
    fe.sets = {k: new[v][new[v] >= 0] for k, v in deck.point_sets.items()}
    fe.grid_ids = deck.grid_ids[order]
    model.meta.update(mesh_file=str(path), source_family="mesh", mesh_sets=sorted(deck.point_sets))
    return model, source


def material_of_frame(spec, deck: NastranDeck):
    from .mesh_import import material_of

    return material_of(spec, lambda: deck.material(deck.bars["pid"], False))


def describe_deck(path: Path) -> DeckSummary:
    """What a deck holds (points, element cards, point sets, its MAT1, its RBE2 / RBE3 ties) for
    ``flexsid import``; for a bar deck the grids of its SPC / SPC1 / SET1 sets as named grids
    (``grid_nodes``)."""
    from .deck_ties import TiedDeckSummary

    deck = read_deck(path)
    frame = deck.bars is not None
    try:
        _, why = deck.material(deck.bars["pid"] if frame else np.concatenate(deck.solid_pids), not frame)
    except InputError:
        why = None
    cards = BAR_CARDS if frame else ("CTETRA", "CHEXA", "CPENTA")
    elements = {card: n for card, n in deck.cards.items() if card in cards}
    tie_names = {t.name for t in deck.ties}
    sets = {k: int(len(v)) for k, v in deck.point_sets.items() if k not in tie_names}
    if not frame:
        used = np.zeros(len(deck.points), dtype=bool)
        for _, conn in deck.blocks:
            used[conn.ravel()] = True
        sets = {k: int(used[deck.point_sets[k]].sum()) for k in sets}
        return TiedDeckSummary(len(deck.points), elements, sets, why, ties=list(deck.ties), mesh_points=int(used.sum()))
    used = set(np.unique(deck.bars["ends"]).tolist())
    grid_nodes, named = [], set()
    for name in sorted(deck.point_sets):
        members = [int(k) for k in deck.point_sets[name] if int(k) in used]
        comp = deck.spc_components.get(name)
        what = f"{name}" + (f", components {comp}" if comp else "")
        for k in members:
            gid = int(deck.grid_ids[k])
            label = f"{name}_{gid}".lower() if len(deck.point_sets[name]) > 1 else name.lower()
            if k in named:
                grid_nodes.append((label, f"GRID_{gid}", f"grid {gid} of {what}: named above", True))
                continue
            named.add(k)
            grid_nodes.append((label, f"GRID_{gid}", f"grid {gid} of {what}", False))
    return TiedDeckSummary(len(deck.points), elements, sets, why, grid_nodes=grid_nodes)


register_deck_reader(DeckReader("Nastran", (".bdf", ".dat", ".nas"), is_bulk_deck, build_deck_model, describe_deck))


__all__ = ["NastranDeck", "Card", "read_cards", "read_deck", "build_deck_model", "pbarl_section", "NASTRAN_TO_MESHIO",
           "SOLID_CARDS"]
