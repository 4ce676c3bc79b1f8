"""Abaqus / CalculiX input decks (``.inp``) with solid elements, read by flexsid itself.

A deck is data: nodes, elements, node and element sets, materials and solid sections. The reader
returns an :class:`AbaqusDeck` whose :meth:`AbaqusDeck.to_meshio` is the ``meshio.Mesh`` that
:func:`preprocess.mesh3d.build_solid_model` assembles (0-based points in *NODE order, meshio
cell types, node sets as point sets), and whose :meth:`AbaqusDeck.material` is the deck's
*MATERIAL (used where the model file gives no ``[material]``). ``*RIGID BODY``, ``*KINEMATIC
COUPLING`` and ``*COUPLING`` with ``*KINEMATIC`` / ``*DISTRIBUTING`` (on a ``*SURFACE``) are ties of
named nodes on their reference nodes (:mod:`preprocess.deck_ties`). docs/decks.md states what is
read, what is ignored and what is refused.

Keywords and parameters are case-insensitive; set and material names are matched
case-insensitively (kept as first written). Every malformed line is a one-line InputError naming
the file and the line.

Node order: Abaqus's C3D4, C3D10, C3D8 and C3D20 orders are VTK's (meshio's) tetra, tetra10,
hexahedron and hexahedron20 orders: corners, then C3D10 edges (1,2), (2,3), (3,1), (1,4), (2,4),
(3,4) and C3D20 edges (1,2), (2,3), (3,4), (4,1), (5,6), (6,7), (7,8), (8,5), (1,5), (2,6), (3,7),
(4,8) (Abaqus Analysis User's Guide, "Three-dimensional solid element library"; VTK
vtkQuadraticTetra, vtkQuadraticHexahedron), so ``ABAQUS_TO_MESHIO`` is the identity for them.
C3D6: triangle 1, 2, 3 counterclockwise seen from 4, 5, 6, flexsid's (Gmsh's) wedge order.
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

# Abaqus element type -> (meshio cell type, node count, how flexsid integrates it)
SOLID_TYPES = {
    "C3D4": ("tetra", 4, "linear tetrahedron"),
    "C3D10": ("tetra10", 10, "quadratic tetrahedron"),
    "C3D10M": ("tetra10", 10, "quadratic tetrahedron (standard, not Abaqus's modified formulation)"),
    "C3D10T": ("tetra10", 10, "quadratic tetrahedron (displacements only)"),
    "C3D8": ("hexahedron", 8, "trilinear brick, 2x2x2 Gauss"),
    "C3D8R": ("hexahedron", 8, "trilinear brick, full 2x2x2 Gauss (not reduced integration)"),
    "C3D8I": ("hexahedron", 8, "trilinear brick, full 2x2x2 Gauss (no incompatible modes)"),
    "C3D20": ("hexahedron20", 20, "serendipity brick, 3x3x3 Gauss"),
    "C3D20R": ("hexahedron20", 20, "serendipity brick, reduced 2x2x2 Gauss stiffness (the default of an all-C3D20R deck)"),
    "C3D6": ("wedge", 6, "linear wedge"),
}
# the deck's node order -> meshio's, per meshio cell type (identity: see the module doc)
ABAQUS_TO_MESHIO = {t: np.arange(n) for t, n in {v[0]: v[1] for v in SOLID_TYPES.values()}.items()}
# keywords read without effect on the model (loads, output, surfaces, boundary conditions outside steps)
IGNORED = {"HEADING", "PREPRINT", "AMPLITUDE", "ORIENTATION", "BOUNDARY", "CLOAD", "DLOAD",
           "INITIAL CONDITIONS", "PHYSICAL CONSTANTS", "RESTART", "NODE PRINT", "EL PRINT", "NODE FILE",
           "EL FILE", "NODE OUTPUT", "ELEMENT OUTPUT", "OUTPUT", "TRANSFORM", "SYSTEM"}
# material options that do not enter linear elastic modes
MATERIAL_IGNORED = {"EXPANSION", "CONDUCTIVITY", "SPECIFIC HEAT", "DAMPING", "PLASTIC"}
# keywords that change the mechanics and that flexsid does not model: refused
REFUSED = {"EQUATION", "MPC", "TIE", "SPRING", "DASHPOT",
           "MASS", "ROTARY INERTIA", "SHELL SECTION", "BEAM SECTION", "BEAM GENERAL SECTION", "MEMBRANE SECTION",
           "PART", "INSTANCE", "ASSEMBLY", "USER MATERIAL", "HYPERELASTIC", "NODAL THICKNESS", "NORMAL"}
MAX_ID = 2**31 - 1  # node and element ids (Abaqus's own limit is below)
DECK_READ_FACTOR = 12  # memory of the reader per byte of the deck (Python lists of the records; estimate)
_NAME = re.compile(r"^[A-Za-z_][\w\-.]*$")
# element faces S1.. of the solid types (corners, 1-based; Abaqus Analysis User's Guide, "Three-dimensional
# solid element library"); a quadratic face adds the mid-side nodes of its edges
FACES = {"hexahedron": [(1, 2, 3, 4), (5, 8, 7, 6), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 8, 4), (4, 8, 5, 1)],
         "tetra": [(1, 2, 3), (1, 4, 2), (2, 4, 3), (3, 4, 1)],
         "wedge": [(1, 2, 3), (4, 6, 5), (1, 4, 5, 2), (2, 5, 6, 3), (3, 6, 4, 1)]}
FACES.update(hexahedron20=FACES["hexahedron"], tetra10=FACES["tetra"])
# mid-side node (1-based) -> its edge's corners, in the module doc's order
EDGES = {"tetra10": [(1, 2), (2, 3), (3, 1), (1, 4), (2, 4), (3, 4)],
         "hexahedron20": [(1, 2), (2, 3), (3, 4), (4, 1), (5, 6), (6, 7), (7, 8), (8, 5), (1, 5), (2, 6), (3, 7), (4, 8)]}
CORNERS = {"tetra": 4, "tetra10": 4, "hexahedron": 8, "hexahedron20": 8, "wedge": 6}
RIGID_SETS = ("NSET", "ELSET", "PIN NSET", "TIE NSET")  # *RIGID BODY's sets of tied nodes


@dataclass
class DeckMaterial:
    """A *MATERIAL of the deck: E [Pa], nu [-], rho [kg/m^3] (None where not given) and its line."""

    name: str
    line: int
    youngs_modulus: float | None = None
    poisson_ratio: float | None = None
    density: float | None = None


@dataclass
class AbaqusDeck:
    """The model data of a deck (see the module doc).

    ``points`` (n, 3) [m] in *NODE order; ``node_ids`` (n,) the deck's ids; ``blocks`` [(meshio
    type, conn (nel, k) 0-based point indices)] in first-appearance order of the types;
    ``element_types`` {Abaqus type: element count}; ``node_sets`` {name: point indices};
    ``element_sets`` {name: [(block, rows)]}; ``materials`` {upper name: DeckMaterial};
    ``sections`` [(elset name, material name, line)]; ``ignored`` {keyword: count}.
    """

    file: str
    points: np.ndarray
    node_ids: np.ndarray
    blocks: list[tuple[str, np.ndarray]]
    element_types: dict[str, int]
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    element_sets: dict[str, list[tuple[int, np.ndarray]]] = field(default_factory=dict)
    materials: dict[str, DeckMaterial] = field(default_factory=dict)
    sections: list[tuple[str, str, int]] = field(default_factory=list)
    ignored: dict[str, int] = field(default_factory=dict)
    ties: list = field(default_factory=list)  # preprocess.deck_ties.DeckTie of the rigid bodies and couplings

    def point_sets(self) -> dict[str, np.ndarray]:
        """Named point sets: the node sets, and the nodes of each element set without a node set of
        its name (Abaqus keeps the two name spaces apart)."""
        out = dict(self.node_sets)
        have = {k.upper() for k in out}
        for name, parts in self.element_sets.items():
            if name.upper() not in have:
                ids = [self.blocks[b][1][rows].ravel() for b, rows in parts]
                out[name] = np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int64)
        out.update({t.name: t.dependents for t in self.ties})
        return out

    def to_meshio(self):
        """The ``meshio.Mesh`` of the deck (points, cells in meshio order, point sets)."""
        import meshio

        return meshio.Mesh(self.points, [(t, c) for t, c in self.blocks], point_sets=self.point_sets())

    def material(self):
        """(Material, description) of the deck's one solid material, or (None, why not)."""
        from .fe_model import Material

        names = {m.upper() for _, m, _ in self.sections}
        if not self.sections and len(self.materials) == 1:
            names = set(self.materials)
        if not names:
            return None, ("has no *MATERIAL" if not self.materials else
                          "has several *MATERIAL and no *SOLID SECTION that says which one is used")
        for elset, mname, line in self.sections:
            if mname.upper() not in self.materials:
                raise self._error(line, f"*SOLID SECTION names material {mname!r}, which the deck does not define; "
                                         f"its materials: {', '.join(m.name for m in self.materials.values()) or 'none'}")
            if elset.upper() not in {k.upper() for k in self.element_sets}:
                raise self._error(line, f"*SOLID SECTION names element set {elset!r}, which the deck does not define")
        mats = [self.materials[n] for n in sorted(names)]
        for m in mats:
            missing = [k for k, v in (("*ELASTIC", m.youngs_modulus), ("*DENSITY", m.density)) if v is None]
            if missing:
                raise self._error(m.line, f"*MATERIAL {m.name} has no {' and no '.join(missing)} (flexsid needs E, nu "
                                          "and the density; or give them in the model file's [material])")
        values = {(m.youngs_modulus, m.poisson_ratio, m.density) for m in mats}
        if len(values) > 1:
            raise self._error(mats[1].line, f"the solid sections use {len(values)} different materials "
                                            f"({', '.join(m.name for m in mats)}); flexsid models one material per body")
        m = mats[0]
        shown = " = ".join(x.name for x in mats)
        return (Material(youngs_modulus=m.youngs_modulus, density=m.density, poisson_ratio=m.poisson_ratio),
                f"deck *MATERIAL {shown} (line {m.line}): E = {m.youngs_modulus:g} Pa, nu = {m.poisson_ratio:g}, "
                f"rho = {m.density:g} kg/m^3")

    def _error(self, line: int, msg: str) -> InputError:
        return InputError(f"line {line}: {msg}", file=self.file)


def is_solid_deck(path: str | Path) -> bool:
    """True if the deck at ``path`` has an *ELEMENT block of a 3D continuum type (TYPE=C3D...):
    such decks are read by :func:`read_deck`; planar decks stay with meshio."""
    pat = re.compile(r"^\s*\*\s*element\s*,.*\btype\s*=\s*c3d", re.IGNORECASE)
    with open(path, errors="replace") as f:
        return any(pat.match(ln) for ln in f)


def _keyword(text: str):
    """(KEYWORD upper with single spaces, {PARAM upper: value or ''}) of a keyword line."""
    parts = text[1:].split(",")
    kw = " ".join(parts[0].split()).upper()
    params = {}
    for p in parts[1:]:
        if not p.strip():
            continue
        k, _, v = p.partition("=")
        params[" ".join(k.split()).upper()] = v.strip().strip('"')
    return kw, params


class _Reader:
    """The parser's state; one method per keyword (loops over the deck's lines, vectorised after)."""

    def __init__(self, path: Path):
        self.path = path
        self.file = str(path)
        self.node_ids: list[int] = []
        self.node_xyz: list[tuple[float, float, float]] = []
        self.node_line: dict[int, int] = {}
        self.elements: list[tuple[str, int, list[int], int]] = []  # (type, id, node ids, line)
        self.elem_line: dict[int, int] = {}
        self.nsets: dict[str, list] = {}  # upper name -> [name, [node ids], line]
        self.esets: dict[str, list] = {}
        self.materials: dict[str, DeckMaterial] = {}
        self.sections: list[tuple[str, str, int]] = []
        self.ignored: dict[str, int] = {}
        self.current_material: DeckMaterial | None = None
        self.surfaces: dict[str, list] = {}  # upper name -> [name, "NODE" | "ELEMENT", [(target, value, line)], line]
        self.couplings: list[dict] = []  # rigid bodies and couplings, resolved in finish
        self.pending: dict | None = None  # a *COUPLING waiting for its *KINEMATIC / *DISTRIBUTING

    def error(self, line: int, msg: str) -> InputError:
        return InputError(f"line {line}: {msg}", file=self.file)

    # -- values -----------------------------------------------------------------------------------
    def integer(self, tok: str, line: int, what: str) -> int:
        t = tok.strip()
        if not re.fullmatch(r"[+-]?\d+", t):
            raise self.error(line, f"{what} must be an integer, got {t!r}")
        v = int(t)
        if not 1 <= v <= MAX_ID:
            raise self.error(line, f"{what} must lie in 1 to {MAX_ID}, got {v}")
        return v

    def number(self, tok: str, line: int, what: str) -> float:
        t = tok.strip()
        try:
            v = float(t.replace("d", "e").replace("D", "E"))
        except ValueError:
            raise self.error(line, f"{what} must be a number, got {t!r}") from None
        if not math.isfinite(v):
            raise self.error(line, f"{what} must be finite, got {t!r}")
        return v

    def name(self, params: dict, key: str, line: int, kw: str) -> str:
        v = params.get(key, "")
        if not v or not _NAME.match(v):
            raise self.error(line, f"*{kw} needs {key}=<name> (letters, digits, _ - .), got {v!r}")
        return v

    # -- the deck ---------------------------------------------------------------------------------
    def read(self) -> AbaqusDeck:
        with open(self.path, errors="replace") as f:
            lines = f.read().splitlines()
        records = []  # (line number, text) of non-comment lines
        for i, raw in enumerate(lines, start=1):
            s = raw.strip()
            if s and not s.startswith("**"):
                records.append((i, s))
        k = 0
        handler, kw = None, None
        while k < len(records):
            line, text = records[k]
            if text.startswith("*"):
                kw, params = _keyword(text)
                if kw == "STEP":
                    k, handler = self.skip_step(records, k), None
                else:
                    handler = self.start(kw, params, line)
                k += 1
                continue
            if handler is None and kw is None:
                raise self.error(line, f"data line before any keyword: {text[:40]!r}")
            if handler is None:
                k += 1
                continue
            k = handler(records, k)
        return self.finish()

    def start(self, kw: str, p: dict, line: int):
        """The data-line handler of keyword ``kw`` (None: its data lines are skipped)."""
        if kw != "MATERIAL" and kw not in ("ELASTIC", "DENSITY") and kw not in MATERIAL_IGNORED:
            self.current_material = None
        if self.pending is not None and kw not in ("KINEMATIC", "DISTRIBUTING"):
            raise self.error(self.pending["line"], "*COUPLING needs *KINEMATIC or *DISTRIBUTING on the next keyword line")
        if kw in ("RIGID BODY", "KINEMATIC COUPLING", "COUPLING", "KINEMATIC", "DISTRIBUTING", "SURFACE"):
            return self.tie_keyword(kw, p, line)
        if kw == "INCLUDE":
            raise self.error(line, f"*INCLUDE, INPUT={p.get('INPUT', '?')}: flexsid reads a deck as one file; "
                                   "copy the included file's lines into the deck in place of this line")
        if kw == "NODE":
            nset = self.set_name(self.nsets, p, "NSET", line, kw) if "NSET" in p else None
            return lambda r, k: self.node_line_(r, k, nset)
        if kw == "ELEMENT":
            etype = p.get("TYPE", "").upper()
            if etype not in SOLID_TYPES:
                raise self.error(line, f"element type {etype or '(no TYPE=)'} is not supported; flexsid reads the "
                                       f"solid elements {', '.join(SOLID_TYPES)} (shells, beams and other types are "
                                       "refused)")
            eset = self.set_name(self.esets, p, "ELSET", line, kw) if "ELSET" in p else None
            return lambda r, k: self.element_line(r, k, etype, eset)
        if kw in ("NSET", "ELSET"):
            table = self.nsets if kw == "NSET" else self.esets
            target = self.set_name(table, p, kw, line, kw)
            gen = "GENERATE" in p
            return lambda r, k: self.set_line(r, k, table, target, gen, kw)
        if kw == "MATERIAL":
            name = self.name(p, "NAME", line, kw)
            if name.upper() in self.materials:
                raise self.error(line, f"*MATERIAL {name} is defined twice (first at line "
                                       f"{self.materials[name.upper()].line})")
            self.current_material = self.materials[name.upper()] = DeckMaterial(name, line)
            return None
        if kw in ("ELASTIC", "DENSITY"):
            if self.current_material is None:
                raise self.error(line, f"*{kw} outside a *MATERIAL block")
            typ = p.get("TYPE", "ISOTROPIC").upper()
            if kw == "ELASTIC" and typ not in ("ISOTROPIC", "ISO"):
                raise self.error(line, f"*ELASTIC, TYPE={typ}: flexsid models isotropic materials only")
            if "DEPENDENCIES" in p:
                raise self.error(line, f"*{kw} with DEPENDENCIES: flexsid takes one constant value")
            return lambda r, k: self.material_line(r, k, kw, line)
        if kw == "SOLID SECTION":
            elset = self.name(p, "ELSET", line, kw)
            mat = self.name(p, "MATERIAL", line, kw)
            self.sections.append((elset, mat, line))
            return None  # its optional data line (a 2D thickness) is skipped
        if kw in IGNORED or kw in MATERIAL_IGNORED:
            self.ignored[kw] = self.ignored.get(kw, 0) + 1
            return None
        if kw == "END STEP":
            raise self.error(line, "*END STEP without a *STEP")
        what = "is not modelled by flexsid" if kw in REFUSED else "is not a keyword flexsid's deck reader knows"
        raise self.error(line, f"*{kw} {what}; flexsid reads *NODE, *ELEMENT, *NSET, *ELSET, *MATERIAL, *ELASTIC, "
                               "*DENSITY, *SOLID SECTION and skips *STEP blocks (docs/decks.md)")

    # -- rigid bodies, couplings, surfaces ---------------------------------------------------------
    def ref_node(self, p: dict, line: int, kw: str, key: str = "REF NODE") -> int:
        if not p.get(key):
            raise self.error(line, f"*{kw} needs {key}=<node id>")
        return self.integer(p[key], line, key)

    def only(self, p: dict, allowed: tuple, line: int, kw: str) -> None:
        bad = [k for k in p if k not in allowed]
        if bad:
            raise self.error(line, f"*{kw}, {bad[0]}= is not modelled; flexsid reads {', '.join(allowed)}")

    def tie_keyword(self, kw: str, p: dict, line: int):
        """*RIGID BODY, *KINEMATIC COUPLING, *COUPLING + *KINEMATIC / *DISTRIBUTING, *SURFACE (the
        ties of :mod:`preprocess.deck_ties`)."""
        if kw == "SURFACE":  # read as data; checked where a *COUPLING uses it
            self.ignored[kw] = self.ignored.get(kw, 0) + 1
            name = p.get("NAME", "") or f"(unnamed, line {line})"
            typ = p.get("TYPE", "ELEMENT").upper()
            entry = self.surfaces.setdefault(name.upper(), [name, typ, [], line])
            return lambda r, k: self.pair_line(r, k, entry[2])
        if kw == "RIGID BODY":
            self.only(p, ("REF NODE", "ROT NODE") + RIGID_SETS, line, kw)
            sets = [(k, self.name(p, k, line, kw)) for k in RIGID_SETS if k in p]
            if not sets:
                raise self.error(line, "*RIGID BODY needs NSET=, ELSET=, PIN NSET= or TIE NSET= (the nodes it ties)")
            ref = self.ref_node(p, line, kw)
            rot = self.ref_node(p, line, kw, "ROT NODE") if "ROT NODE" in p else None
            self.couplings.append(dict(kw=kw, name=f"RIGID_{ref}", kind="rigid", ref=ref, rot=rot, sets=sets,
                                       line=line))
            return None
        if kw == "KINEMATIC COUPLING":
            self.only(p, ("REF NODE",), line, kw)
            ref = self.ref_node(p, line, kw)
            c = dict(kw=kw, name=f"KINEMATIC_{ref}", kind="rigid", ref=ref, targets=[], line=line)
            self.couplings.append(c)
            return lambda r, k: self.kinematic_line(r, k, c)
        if kw == "COUPLING":
            self.only(p, ("REF NODE", "SURFACE", "CONSTRAINT NAME"), line, kw)
            ref = self.ref_node(p, line, kw)
            surf = self.name(p, "SURFACE", line, kw)
            name = p.get("CONSTRAINT NAME") or f"COUPLING_{ref}"
            if not _NAME.match(name):
                raise self.error(line, f"*COUPLING, CONSTRAINT NAME={name!r} is not a name (letters, digits, _ - .)")
            self.pending = dict(kw=kw, name=name, ref=ref, surface=surf, line=line)
            return None
        # *KINEMATIC / *DISTRIBUTING
        if self.pending is None:
            raise self.error(line, f"*{kw} without a *COUPLING on the keyword line above")
        c, self.pending = self.pending, None
        allowed = ("WEIGHTING METHOD",) if kw == "DISTRIBUTING" else ()
        self.only(p, allowed, line, kw)
        if p.get("WEIGHTING METHOD", "UNIFORM").upper() != "UNIFORM":
            raise self.error(line, f"*DISTRIBUTING, WEIGHTING METHOD={p['WEIGHTING METHOD']}: only UNIFORM is modelled")
        c.update(kind="rigid" if kw == "KINEMATIC" else "averaging", dofs=[])
        self.couplings.append(c)
        return lambda r, k: self.dof_line(r, k, c, kw)

    def pair_line(self, records, k: int, out: list) -> int:
        line, text = records[k]
        tok = [t.strip() for t in text.split(",")]
        if tok and not tok[-1]:
            tok = tok[:-1]
        out.append((tok, line))
        return k + 1

    def dof_range(self, toks: list[str], line: int, kw: str) -> tuple[int, int]:
        a = self.integer(toks[0], line, "first DOF")
        b = self.integer(toks[1], line, "last DOF") if len(toks) > 1 and toks[1] else a
        if not (a == 1 and b in (3, 6)):
            raise self.error(line, f"*{kw}: DOFs {a} to {b}: flexsid ties the translations of solid nodes: give 1, 3 "
                                   "or 1, 6")
        return a, b

    def kinematic_line(self, records, k: int, c: dict) -> int:
        line, text = records[k]
        tok = [t.strip() for t in text.split(",")]
        if len(tok) < 2 or not tok[0]:
            raise self.error(line, f"*KINEMATIC COUPLING data must be 'node or set, first DOF[, last DOF]', got {text!r}")
        self.dof_range(tok[1:3], line, "KINEMATIC COUPLING")
        c["targets"].append((tok[0], line))
        return k + 1

    def dof_line(self, records, k: int, c: dict, kw: str) -> int:
        line, text = records[k]
        tok = [t.strip() for t in text.split(",")]
        c["dofs"].append(self.dof_range(tok, line, kw))
        return k + 1

    def node_target(self, tok: str, line: int, what: str) -> list[int]:
        """The node ids of a node id or a *NSET name."""
        if re.fullmatch(r"[+-]?\d+", tok):
            return [self.integer(tok, line, "node id")]
        if tok.upper() not in self.nsets:
            raise self.error(line, f"{what} names {tok!r}, which is no node id and no *NSET of the deck")
        return list(self.nsets[tok.upper()][1])

    def coupling_nodes(self, c: dict, elements: dict) -> tuple[list[int], list[float] | None]:
        """(node ids, weights or None) a rigid body or coupling ties."""
        line = c["line"]
        if c["kw"] == "RIGID BODY":
            ids = []
            for key, name in c["sets"]:
                table = self.esets if key == "ELSET" else self.nsets
                if name.upper() not in table:
                    raise self.error(line, f"*RIGID BODY, {key}={name}: the deck has no such set")
                members = table[name.upper()][1]
                ids += [n for e in members for n in elements[e][1]] if key == "ELSET" else list(members)
            return ids, None
        if c["kw"] == "KINEMATIC COUPLING":
            return [n for tok, ln in c["targets"] for n in self.node_target(tok, ln, "*KINEMATIC COUPLING")], None
        if not c.get("dofs"):
            raise self.error(line, "*COUPLING: its *KINEMATIC / *DISTRIBUTING has no DOF line ('1, 3' or '1, 6')")
        if c["surface"].upper() not in self.surfaces:
            raise self.error(line, f"*COUPLING, SURFACE={c['surface']}: the deck has no *SURFACE of that name")
        _, typ, raw, sline = self.surfaces[c["surface"].upper()]
        if typ not in ("NODE", "ELEMENT"):
            raise self.error(sline, f"*SURFACE, TYPE={typ}: a *COUPLING's surface is a node or element surface")
        rows = []
        for tok, ln in raw:
            if not 1 <= len(tok) <= 2 or not tok[0]:
                raise self.error(ln, f"*SURFACE data must be 'set or id[, face or weight]', got {', '.join(tok)!r}")
            rows.append((tok[0], tok[1] if len(tok) == 2 else "", ln))
        ids: list[int] = []
        if typ == "NODE":
            weights: list[float] = []
            for tok, val, ln in rows:
                n = self.node_target(tok, ln, "*SURFACE")
                ids += n
                w = self.number(val, ln, "weight") if val else 1.0
                if not w > 0:
                    raise self.error(ln, f"*SURFACE weight must be positive, got {val}")
                weights += [w] * len(n)
            return ids, (weights if c["kind"] == "averaging" else None)
        for tok, face, ln in rows:
            m = re.fullmatch(r"S(\d)", face.upper())
            if not m:
                raise self.error(ln, f"*SURFACE face {face or '(none)'}: a solid element's faces are S1 to S6")
            if re.fullmatch(r"[+-]?\d+", tok):
                eids = [self.integer(tok, ln, "element id")]
            elif tok.upper() in self.esets:
                eids = self.esets[tok.upper()][1]
            else:
                raise self.error(ln, f"*SURFACE names {tok!r}, which is no element id and no *ELSET of the deck")
            for e in eids:
                if e not in elements:
                    raise self.error(ln, f"*SURFACE holds element {e}, which no *ELEMENT defines")
                ctype, nodes = elements[e]
                faces = FACES[ctype]
                f = int(m.group(1))
                if not 1 <= f <= len(faces):
                    raise self.error(ln, f"*SURFACE face S{f}: element {e} ({ctype}) has faces S1 to S{len(faces)}")
                corners = set(faces[f - 1])
                mids = [j for j, (a, b) in enumerate(EDGES.get(ctype, []), start=CORNERS[ctype] + 1)
                        if a in corners and b in corners]
                ids += [nodes[j - 1] for j in sorted(corners) + mids]
        return ids, None

    def resolve_ties(self, index, used: np.ndarray, ids: np.ndarray, sets: dict) -> tuple[list, dict]:
        from .deck_ties import DeckTie, finish_ties

        elements = {eid: (SOLID_TYPES[t][0], nodes) for t, eid, nodes, _ in self.elements}
        out = []
        for c in self.couplings:
            nodes, weights = self.coupling_nodes(c, elements)
            g = np.asarray(nodes, dtype=np.int64)
            if not g.size:
                raise self.error(c["line"], f"*{c['kw']} ties no nodes")
            for key in ("ref", "rot"):
                if c.get(key) is not None and index(np.array([c[key]]))[0] < 0:
                    raise self.error(c["line"], f"*{c['kw']}: its {key.upper()} NODE {c[key]} is no *NODE of the deck")
            pos = index(g)
            if (pos < 0).any():
                raise self.error(c["line"], f"*{c['kw']} ties node {int(g[pos < 0][0])}, which no *NODE defines")
            uniq, first = np.unique(pos, return_index=True)
            if weights is not None and uniq.size != pos.size:
                raise self.error(c["line"], f"*{c['kw']}: its surface lists a node twice (one weight per node)")
            w = None if weights is None else np.asarray(weights, dtype=float)[first]
            ref = index(np.array([c["ref"]]))[0]
            out.append(DeckTie(c["name"], c["kind"], c["ref"], np.asarray(self.node_xyz[ref], dtype=float), uniq, w,
                               f"*{c['kw']}" + (f" {c['name']}" if c["kw"] == "COUPLING" else ""), c["line"]))
        return out, finish_ties(out, sets, used, ids, self.file, what="node")

    def set_name(self, table: dict, p: dict, key: str, line: int, kw: str) -> str:
        name = self.name(p, key, line, kw)
        table.setdefault(name.upper(), [name, [], line])
        return name.upper()

    def skip_step(self, records, k: int) -> int:
        """The index of the *END STEP record of the *STEP at ``k``."""
        start = records[k][0]
        for j in range(k + 1, len(records)):
            t = records[j][1]
            if t.startswith("*"):
                kw = _keyword(t)[0]
                if kw == "END STEP":
                    self.ignored["STEP"] = self.ignored.get("STEP", 0) + 1
                    return j
                if kw == "STEP":
                    raise self.error(records[j][0], f"*STEP inside the *STEP of line {start} (no *END STEP before it)")
        raise self.error(start, "*STEP has no *END STEP")

    # -- data lines -------------------------------------------------------------------------------
    def node_line_(self, records, k: int, nset: str | None) -> int:
        line, text = records[k]
        tok = [t for t in text.split(",")]
        if tok and not tok[-1].strip():
            tok = tok[:-1]
        if not 3 <= len(tok) <= 4:
            raise self.error(line, f"*NODE data must be 'id, x, y[, z]', got {len(tok)} values")
        nid = self.integer(tok[0], line, "node id")
        xyz = [self.number(t, line, "node coordinate") for t in tok[1:]] + [0.0] * (4 - len(tok))
        if nid in self.node_line:
            raise self.error(line, f"node {nid} is defined twice (first at line {self.node_line[nid]})")
        self.node_line[nid] = line
        self.node_ids.append(nid)
        self.node_xyz.append(tuple(xyz))
        if nset is not None:
            self.nsets[nset][1].append(nid)
        return k + 1

    def element_line(self, records, k: int, etype: str, eset: str | None) -> int:
        need = SOLID_TYPES[etype][1] + 1
        line, text = records[k]
        tok: list[str] = []
        j = k
        while True:
            t = records[j][1]
            parts = t.split(",")
            more = not parts[-1].strip()  # a trailing comma continues the record
            tok += parts[:-1] if more else parts
            # Abaqus writes at most 16 values a line: a full line of an element with more nodes continues
            full = len(parts) - more == 16 and len(tok) < need
            if not (more or full) or len(tok) >= need:
                break
            if j + 1 >= len(records) or records[j + 1][1].startswith("*"):
                break
            j += 1
        span = f"{line}" if j == k else f"{line}-{records[j][0]}"
        if len(tok) != need:
            raise self.error(line, f"{etype} element data must be 'id' and {need - 1} node ids, got {len(tok) - 1} "
                                   f"node ids (lines {span})")
        eid = self.integer(tok[0], line, "element id")
        nodes = [self.integer(t, line, f"node id of element {eid}") for t in tok[1:]]
        if eid in self.elem_line:
            raise self.error(line, f"element {eid} is defined twice (first at line {self.elem_line[eid]})")
        if len(set(nodes)) != len(nodes):
            raise self.error(line, f"element {eid} lists a node twice: {nodes}")
        self.elem_line[eid] = line
        self.elements.append((etype, eid, nodes, line))
        if eset is not None:
            self.esets[eset][1].append(eid)
        return j + 1

    def set_line(self, records, k: int, table: dict, target: str, gen: bool, kw: str) -> int:
        line, text = records[k]
        tok = [t.strip() for t in text.split(",")]
        if tok and not tok[-1]:
            tok = tok[:-1]
        ids = table[target][1]
        what = "node" if kw == "NSET" else "element"
        if gen:
            if len(tok) not in (2, 3):
                raise self.error(line, f"*{kw}, GENERATE data must be 'first, last[, step]', got {text!r}")
            a, b = (self.integer(t, line, f"{what} id") for t in tok[:2])
            step = self.integer(tok[2], line, "step") if len(tok) == 3 else 1
            if b < a:
                raise self.error(line, f"*{kw}, GENERATE: last {b} is below first {a}")
            check_count((b - a) // step + 1, "elements", file=self.file, field=f"line {line}:")
            ids.extend(range(a, b + 1, step))
            return k + 1
        for t in tok:
            if re.fullmatch(r"[+-]?\d+", t):
                ids.append(self.integer(t, line, f"{what} id"))
            elif t.upper() in table and t.upper() != target:
                ids.extend(table[t.upper()][1])
            else:
                raise self.error(line, f"*{kw} data must be {what} ids or names of {kw}s defined above, got {t!r}")
        return k + 1

    def material_line(self, records, k: int, kw: str, kw_line: int) -> int:
        line, text = records[k]
        if k + 1 < len(records) and not records[k + 1][1].startswith("*"):
            raise self.error(records[k + 1][0], f"*{kw} takes one data line (temperature tables are not modelled)")
        tok = [t for t in text.split(",") if t.strip()]
        m = self.current_material
        if kw == "ELASTIC":
            if len(tok) not in (2, 3):
                raise self.error(line, f"*ELASTIC data must be 'E, nu[, temperature]', got {text!r}")
            E, nu = (self.number(t, line, n) for t, n in zip(tok, ("E", "nu")))
            if not 1.0 <= E <= 1e20 or not -1.0 < nu < 0.5:
                raise self.error(line, f"*ELASTIC needs 1 <= E <= 1e20 Pa and -1 < nu < 0.5, got E = {E:g}, nu = {nu:g}")
            m.youngs_modulus, m.poisson_ratio = E, nu
        else:
            if len(tok) not in (1, 2):
                raise self.error(line, f"*DENSITY data must be 'density[, temperature]', got {text!r}")
            rho = self.number(tok[0], line, "density")
            if not 1e-6 <= rho <= 1e8:
                raise self.error(line, f"*DENSITY must lie in 1e-06 to 1e+08 kg/m^3, got {rho:g}")
            m.density = rho
        return k + 1

    # -- arrays -----------------------------------------------------------------------------------
    def finish(self) -> AbaqusDeck:
        if self.pending is not None:
            raise self.error(self.pending["line"], "*COUPLING needs *KINEMATIC or *DISTRIBUTING on the next keyword line")
        if not self.node_ids:
            raise InputError("has no *NODE data (a deck needs nodes and solid elements)", file=self.file)
        if not self.elements:
            raise InputError("has no *ELEMENT data of a solid type", file=self.file)
        check_count(len(self.elements), "elements", file=self.file, field="*ELEMENT")
        ids = np.asarray(self.node_ids, dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]

        def index(nodes: np.ndarray) -> np.ndarray:
            pos = np.clip(np.searchsorted(sorted_ids, nodes), 0, len(ids) - 1)
            ok = sorted_ids[pos] == nodes
            return np.where(ok, order[pos], -1)

        blocks: dict[str, list] = {}
        etypes: dict[str, int] = {}
        where: dict[int, tuple[str, int]] = {}
        for etype, eid, nodes, line in self.elements:  # one pass over the records, grouping by cell type
            ctype = SOLID_TYPES[etype][0]
            b = blocks.setdefault(ctype, [[], [], []])
            where[eid] = (ctype, len(b[0]))
            b[0].append(nodes)
            b[1].append(line)
            b[2].append(eid)
            etypes[etype] = etypes.get(etype, 0) + 1
        out_blocks = []
        for ctype, (conn, lines, eids) in blocks.items():
            c = index(np.asarray(conn, dtype=np.int64))
            if (c < 0).any():
                e, j = (int(a[0]) for a in np.nonzero(c < 0))
                raise self.error(lines[e], f"element {eids[e]} refers to node {conn[e][j]}, which no *NODE defines")
            out_blocks.append((ctype, c[:, ABAQUS_TO_MESHIO[ctype]]))
        names = list(blocks)
        node_sets = {}
        for name, members, line in self.nsets.values():
            m = np.asarray(members, dtype=np.int64)
            p = index(m)
            if (p < 0).any():
                raise self.error(line, f"*NSET {name} holds node {int(m[p < 0][0])}, which no *NODE defines")
            node_sets[name] = np.unique(p)
        element_sets = {}
        for name, members, line in self.esets.values():
            parts: dict[int, list[int]] = {}
            for eid in dict.fromkeys(members):
                if eid not in where:
                    raise self.error(line, f"*ELSET {name} holds element {eid}, which no *ELEMENT defines")
                ctype, row = where[eid]
                parts.setdefault(names.index(ctype), []).append(row)
            element_sets[name] = [(b, np.asarray(r, dtype=np.int64)) for b, r in parts.items()]
        deck = AbaqusDeck(file=self.file, points=np.asarray(self.node_xyz, dtype=float), node_ids=ids,
                          blocks=out_blocks, element_types=etypes, node_sets=node_sets, element_sets=element_sets,
                          materials=self.materials, sections=self.sections, ignored=self.ignored)
        if self.couplings:
            used = np.zeros(len(ids), dtype=bool)
            for _, conn in out_blocks:
                used[conn.ravel()] = True
            deck.ties, _ = self.resolve_ties(index, used, ids, deck.point_sets())
        return deck


def read_deck(path: str | Path) -> AbaqusDeck:
    """Read the Abaqus / CalculiX deck at ``path`` (see the module doc); any malformed line is a
    one-line InputError naming the file and the line."""
    p = Path(path)
    st = regular_input_file(p, "deck")
    check_memory(DECK_READ_FACTOR * st.st_size, f"reading a deck of {st.st_size} bytes", file=str(p))
    return _Reader(p).read()



def deck_integration(deck: AbaqusDeck) -> str:
    """The stiffness rule of the deck's 20-node bricks: "reduced" where they are C3D20R (2 x 2 x 2
    Gauss points, as Abaqus and CalculiX integrate them), "full" for C3D20; a deck with both is
    "full" unless the model file says ``[mesh] integration``."""
    types = {t.upper() for t in deck.element_types}
    return "reduced" if "C3D20R" in types and "C3D20" not in types else "full"


def build_deck_model(spec, path: Path):
    """The solid model of a solid Abaqus / CalculiX deck (the deck reader of :mod:`preprocess.decks`):
    the deck's material where the model file gives none."""
    from .mesh3d import build_solid_model
    from .mesh_import import material_of

    from .deck_ties import apply_weights, describe_ties, node_specs

    deck = read_deck(path)
    spec.material, source = material_of(spec, deck.material)
    spec.nodes, on_tie = node_specs(list(spec.nodes), deck.ties, spec.file)
    model = build_solid_model(spec, deck.to_meshio(), path, integration_default=deck_integration(deck))
    apply_weights(model, on_tie, spec.file)
    model.meta.update(material_source=source, deck_element_types=dict(deck.element_types),
                      deck_ignored_keywords=dict(deck.ignored), deck_ties=describe_ties(deck.ties, deck.node_ids, "node"))
    return model


def describe_deck(path: Path) -> DeckSummary:
    """What the deck holds (points, element types, node sets, its material) for ``flexsid import``."""
    from .deck_ties import TiedDeckSummary

    deck = read_deck(path)
    material, why = deck.material()
    tie_names = {t.name for t in deck.ties}
    used = np.zeros(len(deck.points), dtype=bool)
    for _, conn in deck.blocks:
        used[conn.ravel()] = True
    # points of a set that no element uses (a master node) are dropped from the mesh: not counted
    sets = {name: int(used[ids].sum()) for name, ids in deck.point_sets().items() if name not in tie_names}
    return TiedDeckSummary(len(deck.points), dict(deck.element_types), sets, why if material is not None else None,
                           ties=list(deck.ties), mesh_points=int(used.sum()))


register_deck_reader(DeckReader("Abaqus/CalculiX", (".inp",), is_solid_deck, build_deck_model, describe_deck))


__all__ = ["AbaqusDeck", "DeckMaterial", "read_deck", "is_solid_deck", "build_deck_model", "SOLID_TYPES", "ABAQUS_TO_MESHIO"]
