"""The SID contract: Standard Input Data of one flexible body, its files, and its identities.

This module is all that the multibody solver needs of a flexible body; it imports numpy only (the
format modules it loads on first use import h5py). Files: :func:`read` and :func:`write` look the
format up by name or file suffix in one registry (:func:`register_format`; built in: hdf5 in
:mod:`flexsid.sid_hdf5`, sid_fem in :mod:`flexsid.sid_fem`, vtu in :mod:`flexsid.sid_vtu`;
docs/sid-formats.md). Every matrix of the SID is a :class:`Taylor` object M(q) = M0 + sum_k M1[:, :, k] q_k,
resolved in the body frame (tangent, chord or Buckens), SI units. Objects and formulas:
docs/sid.md (the glossary); the file layout: docs/sid-hdf5.md.

Conventions (also written into every file, see :data:`CONVENTIONS`):
- M1 is stored nrow x ncol x nq, the mode index last.
- AP: the columns of AP are the node axes in body coordinates, AP(q) = (I + psi~ q) AP0.
- Oe columns: products of omega (xx, yy, zz, xy, yz, zx) = (w1^2, w2^2, w3^2, w1 w2, w2 w3, w1 w3).
- J: the 3 x 3 inertia tensor about the body frame origin (off-diagonals -int x y dm).
- Gr, Ge: block k (columns 3k..3k+2, 0-based k) belongs to qdot_k.

Side groups (docs/sid.md#side-groups), coordinates and shapes:
- ``section_forces`` of a planar beam: x (ns,) [m] along the body axis, N/Q/M _left/_right (ns, nq)
  [N, N m per unit q], EA, EI (ns,); of a space frame (:data:`SECTION_FORCE_KEYS_3D`): member (ns,)
  int, s (ns,) [m] from the member's ``from`` node, xyz (ns, 3) [m, body axes = model axes],
  N, Qy, Qz, T, My, Mz _left/_right (ns, nq) in the member's local axes.
- ``inertia``: A (3, 3, nq, nq) [kg per unit q^2], A[a, b, k, l] = int Phi_k,a Phi_l,b dm in body axes
  (a, b = x, y, z): the second-order mass integrals that the first-order objects leave out (every
  mass-type object of any order follows from A, the rigid fields and the node positions; exports to
  codes that keep the quadratic inertia terms, such as Exudyn's ObjectFFRFreducedOrder, need them).
- ``stress_points``: labels (np,) str, xyz (np, 3) [m], sigma (np, 6, nq) [Pa per unit q], Voigt
  order :data:`VOIGT` (xx, yy, zz, yz, xz, xy) in body axes.
- :attr:`SID.dim`: 2 where every out-of-plane entry is zero (a planar SID), else 3.
"""

from __future__ import annotations

import importlib
import os
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError

SCHEMA_FORMAT = "flexsid SID"
SCHEMA_VERSION = 1
M1_INDEX_ORDER = "row, col, mode"
OE_COLUMNS = ("xx", "yy", "zz", "xy", "yz", "zx")  # the Oe column order, defined here only
OE_PAIRS = tuple(("xyz".index(c[0]), "xyz".index(c[1])) for c in OE_COLUMNS)  # (a, b): column w_a w_b
# side groups of a SID file beside the standard's objects (docs/sid.md#side-groups): the names that
# the reducer writes and mbs reads, defined here only
GROUP_MODES = "modes"                    # per-column names, kinds, types, frequencies
GROUP_STIFFENING = "stiffening"          # geometric parts of Cr.M1 and Oe.M1, the load names
GROUP_SECTION_FORCES = "section_forces"  # beam section forces per unit q at the element ends
GROUP_STRESS_POINTS = "stress_points"    # solid stresses per unit q at points the model names
GROUP_INERTIA = "inertia"                # second-order mass integrals A[a, b, k, l] = int Phi_k,a Phi_l,b dm
GROUP_MESH = "mesh"                      # points and cells of the FE mesh
GROUP_FIELDS = "fields"                  # full-field mode shapes on the mesh points
SIDE_GROUPS = (GROUP_MODES, GROUP_STIFFENING, GROUP_SECTION_FORCES, GROUP_STRESS_POINTS, GROUP_INERTIA)
BODY_OBJECTS = ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De")
NODE_OBJECTS = ("origin", "phi", "psi", "AP", "sigma")
REQUIRED_CONVENTIONS = ("units", "frame_type", "mode_normalisation", "ap_convention", "oe_column_order",
                        "m1_index_order", "damping")
CONVENTIONS = {
    "units": "SI (m, kg, s, N, rad)",
    "m1_index_order": M1_INDEX_ORDER,
    "ap_convention": "columns = node axes in body coordinates; AP(q) = AP0 + sum_k skew(psi0[:, k]) AP0 q_k",
    "oe_column_order": ", ".join(OE_COLUMNS),
    "j_convention": "3x3 inertia tensor about the body frame origin, off-diagonals -int x_a x_b dm",
    "gyroscopic_blocks": "Gr, Ge: columns 3k..3k+2 (0-based k) multiply qdot_k",
}
# the datasets of the side group section_forces (stations x nq each, x: the stations [m])
SECTION_FORCE_KEYS = ("x", "N_left", "N_right", "Q_left", "Q_right", "M_left", "M_right")
# ... of a space frame: member (ns,) int, s (ns,) [m] along it, xyz (ns, 3) [m], the six section
# forces of the member's local axes on each side (ns, nq) [N, N m]
FRAME3D_FORCES = ("N", "Qy", "Qz", "T", "My", "Mz")
SECTION_FORCE_KEYS_3D = ("member", "s", "xyz", *(f"{k}_{side}" for k in FRAME3D_FORCES for side in ("left", "right")))
# the datasets of the side group stress_points: labels (np,) str, xyz (np, 3) [m], sigma (np, 6, nq) [Pa]
STRESS_POINT_KEYS = ("labels", "xyz", "sigma")
VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")  # the order of solid stress components (node sigma, stress points)
# structure codes of a taylor object's M0 (docs/sid.md#taylor-objects)
STRUCTURE_ZERO, STRUCTURE_DIAGONAL, STRUCTURE_SYMMETRIC, STRUCTURE_FULL, STRUCTURE_UNIT = 0, 1, 2, 3, 4


class SIDSchemaError(ValueError):
    """A SID object or file that does not meet the schema (``where``: the object's path)."""

    def __init__(self, where: str, message: str):
        self.where = where
        super().__init__(f"{where}: {message}")


def skew(v) -> np.ndarray:
    """x~ with x~ y = x cross y; v (..., 3) -> (..., 3, 3) (the one skew of flexsid)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def omega_products(w) -> np.ndarray:
    """The Oe column products of angular velocities w (..., 3) [rad/s] -> (..., 6) [rad^2/s^2], in the
    order :data:`OE_COLUMNS` (w1^2, w2^2, w3^2, w1 w2, w2 w3, w1 w3)."""
    w = np.asarray(w, dtype=float)
    return np.stack([w[..., a] * w[..., b] for a, b in OE_PAIRS], axis=-1)


def oe_matrices() -> dict[str, np.ndarray]:
    """E_i with omega~ omega~ = sum_i Omega_i E_i (Omega = :func:`omega_products`), by column name:
    e_a e_a^T - I for a square, e_a e_b^T + e_b e_a^T for a product of two components."""
    eye = np.eye(3)
    out = {}
    for name, (a, b) in zip(OE_COLUMNS, OE_PAIRS):
        out[name] = np.outer(eye[a], eye[a]) - eye if a == b else np.outer(eye[a], eye[b]) + np.outer(eye[b], eye[a])
    return out


def structure_of(M0: np.ndarray, symmetric: bool = False) -> int:
    """The structure code of M0, by exact tests: 0 zero, 4 unit, 1 diagonal, 2 symmetric
    (only when ``symmetric`` says the object is of a symmetric kind), else 3 full."""
    M0 = np.asarray(M0)
    if not np.any(M0):
        return STRUCTURE_ZERO
    if M0.shape[0] == M0.shape[1]:
        if np.array_equal(M0, np.eye(M0.shape[0])):
            return STRUCTURE_UNIT
        if np.array_equal(M0, np.diag(np.diag(M0))):
            return STRUCTURE_DIAGONAL
        if symmetric and np.array_equal(M0, M0.T):
            return STRUCTURE_SYMMETRIC
    return STRUCTURE_FULL


@dataclass
class Taylor:
    """M(q) = M0 + M1 @ q: M0 (nrow, ncol), M1 (nrow, ncol, nq) when order >= 1, else None."""

    order: int
    nrow: int
    ncol: int
    nq: int
    nqn: int
    structure: int
    M0: np.ndarray
    M1: np.ndarray | None = None

    @classmethod
    def make(cls, M0, M1=None, nq: int | None = None, structure: int | None = None,
             symmetric: bool = False) -> "Taylor":
        """A Taylor object with its sizes and structure derived from M0 (and M1)."""
        M0 = np.array(M0, dtype=float, ndmin=2)
        M1 = None if M1 is None else np.array(M1, dtype=float)
        if nq is None:
            nq = 0 if M1 is None else M1.shape[2]
        st = structure_of(M0, symmetric) if structure is None else int(structure)
        return cls(0 if M1 is None else 1, M0.shape[0], M0.shape[1], int(nq), 0, st, M0, M1)

    def evaluate(self, q=None) -> np.ndarray:
        """M0 + M1 @ q for the elastic coordinates q (nq,); M0 when order is 0 or q is None."""
        if q is None or self.order < 1 or self.M1 is None:
            return self.M0.copy()
        return self.M0 + self.M1 @ np.asarray(q, dtype=float)

    def check(self, where: str, shape: tuple[int, int] | None = None, nq: int | None = None) -> None:
        """Raise SIDSchemaError where sizes, order, structure or values are inconsistent."""
        if self.order not in (0, 1):
            raise SIDSchemaError(where, f"order must be 0 or 1, got {self.order}")
        if self.structure not in (0, 1, 2, 3, 4):
            raise SIDSchemaError(where, f"structure must be 0..4, got {self.structure}")
        if self.nqn != 0:
            raise SIDSchemaError(where, f"nqn must be 0 (no higher-order terms), got {self.nqn}")
        if self.M0.shape != (self.nrow, self.ncol):
            raise SIDSchemaError(where, f"M0 has shape {self.M0.shape}, nrow x ncol is {(self.nrow, self.ncol)}")
        if shape is not None and (self.nrow, self.ncol) != tuple(shape):
            raise SIDSchemaError(where, f"must be {shape[0]} x {shape[1]}, got {self.nrow} x {self.ncol}")
        if nq is not None and self.nq not in (nq, 0 if self.order == 0 else nq):
            raise SIDSchemaError(where, f"nq is {self.nq}, the body has {nq} elastic coordinates")
        if self.order >= 1:
            if self.M1 is None:
                raise SIDSchemaError(where, "order is 1 but M1 is missing")
            if self.M1.shape != (self.nrow, self.ncol, self.nq):
                raise SIDSchemaError(where, f"M1 has shape {self.M1.shape}, expected {(self.nrow, self.ncol, self.nq)}")
        if not np.all(np.isfinite(self.M0)) or (self.M1 is not None and not np.all(np.isfinite(self.M1))):
            raise SIDSchemaError(where, "holds non-finite values")
        if self.structure == STRUCTURE_ZERO and np.any(self.M0):
            raise SIDSchemaError(where, "structure 0 (zero) but M0 is not zero")
        if self.structure == STRUCTURE_UNIT and not np.array_equal(self.M0, np.eye(self.nrow, self.ncol)):
            raise SIDSchemaError(where, "structure 4 (unit) but M0 is not the unit matrix")
        if self.structure == STRUCTURE_DIAGONAL and not np.array_equal(self.M0, np.diag(np.diag(self.M0))):
            raise SIDSchemaError(where, "structure 1 (diagonal) but M0 has off-diagonal entries")
        if self.structure == STRUCTURE_SYMMETRIC and not np.array_equal(self.M0, self.M0.T):
            raise SIDSchemaError(where, "structure 2 (symmetric) but M0 is not symmetric")


@dataclass
class SIDNode:
    """A node frame: position origin (3x1), modes phi/psi (3 x nq), orientation AP (3x3), stress sigma (6x1)."""

    label: str
    rframe: str
    origin: Taylor
    phi: Taylor
    psi: Taylor
    AP: Taylor
    sigma: Taylor | None = None

    def objects(self) -> dict[str, Taylor]:
        out = {"origin": self.origin, "phi": self.phi, "psi": self.psi, "AP": self.AP}
        if self.sigma is not None:
            out["sigma"] = self.sigma
        return out


@dataclass
class Refmod:
    """Body mass [kg], the number of elastic coordinates and a name per coordinate."""

    mass: float
    nelastq: int
    ielastq: list[str]


@dataclass
class SID:
    """The Standard Input Data of one flexible body (docs/sid.md) plus flexsid's extras.

    extras beyond the standard: frequencies_hz (per column, sqrt(Ke_ii/Me_ii)/2pi), mode_kinds
    ("axial", "bending", "other" on beams; "x-dominant", "y-dominant", "mixed" elsewhere), mode_names,
    conventions and provenance (str -> str; provenance ``interface_ties`` is a JSON list), mesh
    ({"points": (n, 3), "cells": {meshio type: conn}}), fields (full-field shapes on the mesh
    points, arrays with the mode index first) and groups (group -> {dataset -> array}) such as
    the element-end section forces and the geometric parts of the first-order terms.
    """

    refmod: Refmod
    frames: dict[str, SIDNode]
    mdCM: Taylor
    J: Taylor
    Ct: Taylor
    Cr: Taylor
    Me: Taylor
    Gr: Taylor
    Ge: Taylor
    Oe: Taylor
    ksigma: Taylor
    Ke: Taylor
    De: Taylor
    frequencies_hz: np.ndarray | None = None
    mode_kinds: list[str] | None = None
    mode_names: list[str] | None = None
    conventions: dict[str, str] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    mesh: dict | None = None
    fields: dict[str, np.ndarray] | None = None
    groups: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return int(self.refmod.nelastq)

    @property
    def mass(self) -> float:
        return float(self.refmod.mass)

    @property
    def frame_type(self) -> str:
        return self.conventions.get("frame_type", "unknown")

    @property
    def dim(self) -> int:
        """2 where every out-of-plane entry vanishes (M0 and M1), else 3: mdCM z; J xz, yz; Ct
        column z; Cr columns x, y; Oe columns yz, zx; node origin z, phi row z, psi rows x, y
        (docs/sid.md#planar-and-spatial-sids)."""
        def zero(t: Taylor, idx) -> bool:
            return not np.any(t.M0[idx]) and (t.M1 is None or not np.any(t.M1[idx]))

        body = (zero(self.mdCM, (2,)) and zero(self.J, ([0, 1], [2, 2])) and zero(self.J, ([2, 2], [0, 1]))
                and zero(self.Ct, (slice(None), 2)) and zero(self.Cr, (slice(None), slice(0, 2)))
                and zero(self.Oe, (slice(None), slice(4, 6))))
        nodes = all(zero(n.origin, (2,)) and zero(n.phi, (2,)) and zero(n.psi, (slice(0, 2),))
                    for n in self.frames.values())
        return 2 if body and nodes else 3

    def body_objects(self) -> dict[str, Taylor]:
        return {name: getattr(self, name) for name in BODY_OBJECTS}

    def expected_shapes(self) -> dict[str, tuple[int, int]]:
        n = self.nq
        return {"mdCM": (3, 1), "J": (3, 3), "Ct": (n, 3), "Cr": (n, 3), "Me": (n, n), "Gr": (3, 3 * n),
                "Ge": (n, 3 * n), "Oe": (n, 6), "ksigma": (n, 1), "Ke": (n, n), "De": (n, n)}

    def check(self) -> None:
        """Raise SIDSchemaError where any object's shape, order or values break the schema."""
        n = self.nq
        if not (np.isfinite(self.refmod.mass) and self.refmod.mass > 0):
            raise SIDSchemaError("refmod.mass", f"must be a positive number, got {self.refmod.mass}")
        if len(self.refmod.ielastq) != n:
            raise SIDSchemaError("refmod.ielastq", f"has {len(self.refmod.ielastq)} names for {n} coordinates")
        for name, shape in self.expected_shapes().items():
            getattr(self, name).check(name, shape, n)
        node_shapes = {"origin": (3, 1), "phi": (3, n), "psi": (3, n), "AP": (3, 3), "sigma": (6, 1)}
        for label, node in self.frames.items():
            for oname, t in node.objects().items():
                t.check(f"frame/{label}/{oname}", node_shapes[oname], n)
        for what, v in (("frequencies_hz", self.frequencies_hz), ("mode_kinds", self.mode_kinds),
                        ("mode_names", self.mode_names)):
            if v is not None and len(v) != n:
                raise SIDSchemaError(f"{GROUP_MODES}/{what}", f"has {len(v)} entries for {n} coordinates")


# ------------------------------------------------------------------------------------------
# files: one registry of formats (docs/sid-formats.md), each format a module that registers itself
# ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SIDFormat:
    """A file format of SIDs: its name, file suffixes (lower case, with the dot), a reader
    ``path -> SID`` and a writer ``(sid, path) -> Path`` (None where the format cannot do that),
    ``checked_reader`` ``path -> (SID, checksum problem or None)`` for formats that seal their files,
    ``checksum``: what seals a file, None where the format has no checksum, and ``magic``: the first
    bytes of every file of the format (recognises a file whose suffix names no format).

    For exports (``flexsid export``): ``model_writer`` ``(sid, model, path) -> Path`` writes a body
    from the SID together with its FE model (a format that carries the FE matrices; None: the SID
    alone is written), and ``carries`` names the quantities a file of the format keeps (the keys of
    :data:`EXPORT_QUANTITIES`; None: all of them): ``flexsid export --check`` compares those and
    lists the others as not carried."""

    name: str
    suffixes: tuple[str, ...]
    reader: Callable[..., SID] | None = None
    writer: Callable[..., Path] | None = None
    checked_reader: Callable[..., tuple[SID, str | None]] | None = None
    checksum: str | None = None
    description: str = ""
    magic: bytes | None = None
    model_writer: Callable[..., Path] | None = None
    carries: tuple[str, ...] | None = None


# what ``flexsid export --check`` compares between a SID and the file written from it (key: what)
EXPORT_QUANTITIES = {
    "mass": "body mass [kg]",
    "center_of_mass": "centre of mass in body axes [m]",
    "inertia": "J, inertia tensor about the body origin [kg m^2]",
    "modal_mass": "Me, modal mass matrix",
    "modal_stiffness": "Ke, modal stiffness matrix",
    "frequencies": "eigenfrequencies of (Ke, Me) [Hz]",
    "modal_damping": "De, modal damping matrix",
    "node_positions": "node origins [m]",
    "mode_shapes": "phi at the nodes, translations per unit q [m]",
    "mode_rotations": "psi at the nodes, rotations per unit q [rad]",
    "first_order_mass": "Ct, Cr, mdCM, J first-order (mass) terms and Ct0, Cr0",
    "gyroscopic": "Gr, Ge",
    "centrifugal": "Oe, zeroth and first order",
    "stiffening": "geometric first-order terms (node phi, psi M1)",
    "modal_stresses": "sigma at the nodes",
    "inertia_second_order": "side group inertia: A[a, b, k, l] = int Phi_k,a Phi_l,b dm",
}


_FORMATS: dict[str, SIDFormat] = {}
BUILTIN_FORMATS = {"hdf5": "flexsid.sid_hdf5", "sid_fem": "flexsid.sid_fem", "vtu": "flexsid.sid_vtu",
                   "exudyn": "flexsid.sid_exudyn", "mbdyn": "flexsid.sid_mbdyn"}  # name: module


def register_format(name: str, suffixes, reader=None, writer=None, *, checked_reader=None,
                    checksum: str | None = None, description: str = "", magic: bytes | None = None,
                    model_writer=None, carries=None) -> SIDFormat:
    """Register (or replace) the SID file format ``name`` for files ending in ``suffixes``
    (matched without regard to case); returns its :class:`SIDFormat`.

    Parameters
    ----------
    name : str
        The format's name, as ``flexsid export --format`` takes it (``hdf5``, ``sid_fem``).
    suffixes : iterable of str
        File suffixes with the dot (``.h5``); :func:`read` and :func:`write` look a file's last
        suffix up here when no format is named.
    reader : callable, optional
        ``reader(path) -> SID``; every problem of the file an :class:`flexsid.errors.InputError`.
    writer : callable, optional
        ``writer(sid, path) -> Path``, writing atomically.
    checked_reader : callable, optional
        ``checked_reader(path) -> (SID, problem)``: as ``reader``, except that a checksum problem is
        returned instead of raised (``flexsid validate`` reports it beside the other checks).
    checksum : str, optional
        What seals a file of the format (for ``flexsid info`` and ``validate``); None: no checksum.
    description : str, optional
        One line for help texts.
    magic : bytes, optional
        The bytes every file of the format starts with: a file whose suffix names no format is read
        in the format whose ``magic`` it starts with (a SID in HDF5 written under any name).
    model_writer : callable, optional
        ``model_writer(sid, model, path) -> Path`` for formats that carry the FE model's matrices
        beside the reduced body (``flexsid export MODEL --modeset ...``).
    carries : iterable of str, optional
        The keys of :data:`EXPORT_QUANTITIES` a file of the format keeps; None: all.
    """
    if carries is not None:
        unknown = sorted(set(carries) - set(EXPORT_QUANTITIES))
        if unknown:
            raise ValueError(f"format {name}: unknown quantities {unknown}; known: {sorted(EXPORT_QUANTITIES)}")
    fmt = SIDFormat(str(name), tuple(str(s).lower() for s in suffixes), reader, writer, checked_reader, checksum,
                    description, None if magic is None else bytes(magic), model_writer,
                    None if carries is None else tuple(carries))
    _FORMATS[fmt.name] = fmt
    return fmt


def _load_builtin_formats() -> None:
    # the format modules import this module (a cycle), so they are imported on first use
    for module in BUILTIN_FORMATS.values():
        importlib.import_module(module)


def formats() -> dict[str, SIDFormat]:
    """Every registered format by name: the built-in ones first (hdf5, sid_fem, vtu), then the others
    in the order they were registered."""
    _load_builtin_formats()
    first = [name for name in BUILTIN_FORMATS if name in _FORMATS]
    return {name: _FORMATS[name] for name in first + [n for n in _FORMATS if n not in first]}


def _known(can: str) -> str:
    return "; ".join(f"{f.name} ({', '.join(f.suffixes)})" for f in formats().values()
                     if getattr(f, can) is not None)


def format_for(path, format: str | None = None, can: str = "reader") -> SIDFormat:
    """The format of ``path``: the one named ``format``, else the one of its last suffix; one
    :class:`flexsid.errors.InputError` naming the file, the suffix and the known formats where none
    fits or the format cannot do ``can`` ("reader" or "writer")."""
    known = formats()
    verb = "read" if can == "reader" else "written"
    if format is not None:
        fmt = known.get(str(format).lower())
        if fmt is None or getattr(fmt, can) is None:
            raise InputError(f"format {format!r} is not a SID format that can be {verb}; known: {_known(can)}",
                             file=str(path))
        return fmt
    suffix = Path(str(path)).suffix.lower()
    for fmt in known.values():
        if suffix in fmt.suffixes and getattr(fmt, can) is not None:
            return fmt
    if can == "reader":
        head = _head(path, max((len(f.magic) for f in known.values() if f.magic), default=0))
        for fmt in known.values():
            if fmt.magic and fmt.reader is not None and head.startswith(fmt.magic):
                return fmt
    shown = f"suffix {suffix!r}" if suffix else "no suffix"
    raise InputError(f"has {shown}, which names no SID format that can be {verb}; known: {_known(can)}",
                     file=str(path))


def _head(path, n: int) -> bytes:
    """The first ``n`` bytes of a regular file; b"" for anything else (missing, a folder, a FIFO)."""
    try:
        if n <= 0 or not stat.S_ISREG(os.stat(path).st_mode):
            return b""
        with open(path, "rb") as fh:
            return fh.read(n)
    except (OSError, ValueError):
        return b""


def read(path, format: str | None = None) -> SID:
    """Read the SID of ``path`` in the format named ``format`` or given by its suffix (:func:`format_for`)."""
    return format_for(path, format, "reader").reader(path)


def read_checked(path, format: str | None = None) -> tuple[SID, str | None, SIDFormat]:
    """:func:`read`, except that a checksum problem is returned (second item) instead of raised;
    the third item is the format. A format without a checksum returns None as the problem."""
    fmt = format_for(path, format, "reader")
    if fmt.checked_reader is not None:
        sid, problem = fmt.checked_reader(path)
        return sid, problem, fmt
    return fmt.reader(path), None, fmt


def write(sid: SID, path, format: str | None = None) -> Path:
    """Write ``sid`` to ``path`` in the format named ``format`` or given by its suffix; returns the path."""
    return format_for(path, format, "writer").writer(sid, path)


def write_sid_hdf5(sid: SID, path) -> Path:
    """Write ``sid`` to ``path`` (HDF5, schema docs/sid-hdf5.md, sealed with a SHA-256 digest)
    atomically; returns the path. See :func:`flexsid.sid_hdf5.write_sid_hdf5`."""
    return write(sid, path, "hdf5")


def read_sid_hdf5(path) -> SID:
    """Read and validate a SID file; a damaged, truncated, foreign, hostile or wrong-version file
    raises :class:`flexsid.errors.InputError` naming the file and what is wrong.
    See :func:`flexsid.sid_hdf5.read_sid_hdf5`."""
    return read(path, "hdf5")


def read_sid_hdf5_checked(path) -> tuple[SID, str | None]:
    """:func:`read_sid_hdf5`, except that a checksum problem is returned (second item) instead of
    raised. See :func:`flexsid.sid_hdf5.read_sid_hdf5_checked`."""
    sid, problem, _ = read_checked(path, "hdf5")
    return sid, problem


def printable(text, limit: int | None = None) -> str:
    """``text`` safe for a terminal: control and other non-printable characters escaped as
    Python does in repr (``\\n``, ``\\x1b``, ``\\u202e``); cut to ``limit`` characters (with ...)."""
    s = str(text)
    if not s.isprintable():
        s = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in s)
    if limit is not None and len(s) > limit:
        s = s[: max(limit - 3, 0)] + "..."
    return s


# ------------------------------------------------------------------------------------------
# identities (docs/sid.md#identities)
# ------------------------------------------------------------------------------------------

def _close(a, b, rtol: float = 1e-8, scale: float | None = None) -> tuple[bool, float]:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if scale is None:
        scale = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)), 1e-300)
    s = scale
    err = float(np.abs(a - b).max(initial=0.0))
    return err <= rtol * s, err / s


def _m1(t: Taylor, nq: int) -> np.ndarray:
    return t.M1 if t.order >= 1 and t.M1 is not None else np.zeros((t.nrow, t.ncol, nq))


def _matrix_checks(sid: SID, rtol: float = 1e-8) -> list[tuple[str, bool, str]]:
    """Symmetry of Me, Ke, De; Me positive definite, Ke positive semi-definite: (name, ok, detail)."""
    out = []
    n = sid.nq
    Me, Ke, De = sid.Me.M0, sid.Ke.M0, sid.De.M0
    for name, A, scale in (("Me", Me, None), ("Ke", Ke, None), ("De", De, max(np.abs(De).max(initial=0), 1e-300))):
        ok, e = _close(A, A.T, rtol, scale)
        out.append((f"{name} symmetric", bool(ok), f"{name} - {name}^T: max relative difference {e:.2e}"))
    lam_m = np.linalg.eigvalsh(0.5 * (Me + Me.T)) if n else np.ones(1)
    out.append(("Me positive definite", bool(lam_m.min() > 1e-12 * max(lam_m.max(), 1e-300)),
                f"smallest/largest eigenvalue {lam_m.min():.3e} / {lam_m.max():.3e}"))
    lam_k = np.linalg.eigvalsh(0.5 * (Ke + Ke.T)) if n else np.zeros(1)
    out.append(("Ke positive semi-definite", bool(lam_k.min() >= -1e-9 * max(abs(lam_k).max(), 1e-300)),
                f"smallest eigenvalue {lam_k.min():.3e}"))
    return out


def _side_group_problems(sid: SID) -> list[tuple[str, str]]:
    """Side groups whose shapes disagree with nq: [(where, message)]."""
    n = sid.nq
    out = []
    geo = sid.groups.get(GROUP_STIFFENING) or {}
    for key, cols in (("Cr", 3), ("Oe", 6)):
        if key in geo and np.shape(geo[key]) != (n, cols, n):
            out.append((f"{GROUP_STIFFENING}/{key}", f"has shape {np.shape(geo[key])}, expected {(n, cols, n)}"))
    out.extend(_section_force_problems(sid.groups.get(GROUP_SECTION_FORCES) or {}, n))
    out.extend(_stress_point_problems(sid.groups.get(GROUP_STRESS_POINTS) or {}, n))
    inertia = sid.groups.get(GROUP_INERTIA) or {}
    if "A" in inertia and np.shape(inertia["A"]) != (3, 3, n, n):
        out.append((f"{GROUP_INERTIA}/A", f"has shape {np.shape(inertia['A'])}, expected {(3, 3, n, n)}"))
    for key, v in (sid.fields or {}).items():
        if np.ndim(v) < 2 or np.shape(v)[0] != n:
            out.append((f"{GROUP_FIELDS}/{key}", f"has shape {np.shape(v)}, expected ({n}, npoints, ...)"))
    return out


def is_frame3d_group(sf: dict) -> bool:
    """Whether a section_forces group is a space frame's (keys member, s, xyz, N/Qy/.../Mz) rather
    than a planar body's (x, N/Q/M)."""
    return "member" in sf or "Qy_left" in sf


def _numeric(v) -> bool:
    return not isinstance(v, (str, list)) and np.asarray(v).dtype.kind in "fiu" and bool(np.all(np.isfinite(v)))


def _section_force_problems(sf: dict, n: int) -> list[tuple[str, str]]:
    """The section_forces group against nq: planar keys SECTION_FORCE_KEYS (x (ns,), the rest (ns,)
    or (ns, nq)); frame3d keys SECTION_FORCE_KEYS_3D (member, s (ns,), xyz (ns, 3), the rest (ns, nq))."""
    if not sf:
        return []
    g = GROUP_SECTION_FORCES
    spatial = is_frame3d_group(sf)
    keys, axis = (SECTION_FORCE_KEYS_3D, "s") if spatial else (SECTION_FORCE_KEYS, "x")
    out = []
    ns = np.shape(sf[axis])[0] if axis in sf and np.ndim(sf[axis]) == 1 and _numeric(sf[axis]) else None
    if ns is None:
        out.append((f"{g}/{axis}", "is missing or not a list of stations"))
    lacking = [k for k in keys if k not in sf]
    if lacking:
        out.append((g, f"lacks {', '.join(lacking)}"))
    for key, v in sf.items():
        if ns is None or isinstance(v, str) or key == axis:
            continue
        if spatial:
            want = [(ns,)] if key == "member" else [(ns, 3)] if key == "xyz" else [(ns, n)]
        else:
            want = [(ns,), (ns, n)]
        if np.shape(v) not in want:
            shown = " or ".join(str(w) for w in want)
            out.append((f"{g}/{key}", f"has shape {np.shape(v)}, expected {shown}"))
        elif not _numeric(v):
            out.append((f"{g}/{key}", "holds non-finite or non-numeric values"))
        elif key == "member" and np.asarray(v).dtype.kind not in "iu":
            out.append((f"{g}/{key}", "must hold member indices (integers)"))
    return out


def _stress_point_problems(sp: dict, n: int) -> list[tuple[str, str]]:
    """The stress_points group: labels (np,) strings, xyz (np, 3) [m], sigma (np, 6, nq) [Pa]."""
    if not sp:
        return []
    g = GROUP_STRESS_POINTS
    lacking = [k for k in STRESS_POINT_KEYS if k not in sp]
    if lacking:
        return [(g, f"lacks {', '.join(lacking)}")]
    labels = sp["labels"]
    if isinstance(labels, str) or not all(isinstance(a, str) for a in labels):
        return [(f"{g}/labels", "must be a list of point names (strings)")]
    npt = len(labels)
    out = []
    if len(set(labels)) != npt:
        out.append((f"{g}/labels", "names a point twice"))
    for key, want in (("xyz", (npt, 3)), ("sigma", (npt, 6, n))):
        v = sp[key]
        if isinstance(v, str) or np.shape(v) != want:
            out.append((f"{g}/{key}", f"has shape {np.shape(v)}, expected {want}"))
        elif not _numeric(v):
            out.append((f"{g}/{key}", "holds non-finite or non-numeric values"))
    return out


def physics_problems(sid: SID, rtol: float = 1e-8) -> list[tuple[str, str]]:
    """What makes a SID unfit to simulate, as [(where, message)]; empty when it is fit.

    Finite values, mass > 0 [kg], Me symmetric positive definite, Ke symmetric positive
    semi-definite, De symmetric, side groups of shapes consistent with nq.
    """
    out = []
    if not (np.isfinite(sid.mass) and sid.mass > 0):
        out.append(("refmod.mass", f"must be a positive number, got {sid.mass!r}"))
    taylors = dict(sid.body_objects())
    for label, node in sid.frames.items():
        taylors.update({f"frame/{label}/{k}": t for k, t in node.objects().items()})
    bad = [name for name, t in taylors.items()
           if not np.all(np.isfinite(t.M0)) or (t.M1 is not None and not np.all(np.isfinite(t.M1)))]
    out.extend((name, "holds non-finite values") for name in bad)
    shapes = sid.expected_shapes()
    for name in ("Me", "Ke", "De"):
        if getattr(sid, name).M0.shape != shapes[name]:
            out.append((name, f"has shape {getattr(sid, name).M0.shape}, expected {shapes[name]}"))
    if out:
        return out
    out.extend((name.split()[0], f"is not {name.split(' ', 1)[1]} ({detail})")
               for name, ok, detail in _matrix_checks(sid, rtol) if not ok)
    out.extend(_side_group_problems(sid))
    return out


def _element_equilibrium(sf: dict, rtol: float) -> list[tuple[str, bool, str]]:
    """frame3d section forces: between two consecutive stations j, j + 1 of a member (one element,
    length h = s[j+1] - s[j]) the forces after station j carry to the forces before j + 1 by the
    statics of an unloaded element, N, Qy, Qz, T unchanged, My + h Qz, Mz - h Qy: exact for end
    forces K_e u_e of any beam element (its stiffness holds the rigid motions in its null space)."""
    member, s = np.asarray(sf["member"]), np.asarray(sf["s"], dtype=float)
    j = np.flatnonzero(member[1:] == member[:-1])
    if j.size == 0:
        return []
    h = (s[j + 1] - s[j])[:, None]
    R = {k: np.asarray(sf[f"{k}_right"], dtype=float)[j] for k in FRAME3D_FORCES}
    L = {k: np.asarray(sf[f"{k}_left"], dtype=float)[j + 1] for k in FRAME3D_FORCES}
    want = {**{k: R[k] for k in ("N", "Qy", "Qz", "T")}, "My": R["My"] + h * R["Qz"], "Mz": R["Mz"] - h * R["Qy"]}
    span = max(float(np.abs(s).max(initial=0.0)), float(h.max(initial=0.0)), 1e-300)  # the longest member [m]

    def colmax(keys, A):  # (nq,) the largest |entry| of each mode among ``keys``
        return np.max([np.abs(A[k]).max(axis=0, initial=0.0) for k in keys], axis=0)

    f0, m0 = colmax(("N", "Qy", "Qz"), R), colmax(("T", "My", "Mz"), R)
    fs, ms = np.maximum(np.maximum(f0, m0 / span), 1e-300), np.maximum(np.maximum(m0, f0 * span), 1e-300)
    D = {k: L[k] - want[k] for k in FRAME3D_FORCES}  # each mode against its own scale: a force of M / span counts
    err_f = float((colmax(("N", "Qy", "Qz"), D) / fs).max(initial=0.0))
    err_m = float((colmax(("T", "My", "Mz"), D) / ms).max(initial=0.0))
    return [("section forces: element equilibrium (frame3d)", err_f <= rtol and err_m <= rtol,
             f"left of station j+1 - statics of right of j: max relative difference {max(err_f, err_m):.2e} "
             f"(forces {err_f:.2e}, moments {err_m:.2e})")]


def check_identities(sid: SID, rtol: float = 1e-8) -> list[tuple[str, bool, str]]:
    """Check what must hold between the SID objects; a list of (name, ok, detail).

    Every identity holds exactly (to round-off) for any FE body, planar or spatial, of any mass
    matrix and frame (docs/sid.md#identities): Me, Ke, De symmetric, Me positive definite, Ke
    positive semi-definite; J symmetric positive semi-definite, and about the centre of mass
    (J0 - m (|c|^2 I - c c^T), c = mdCM / m: the rotation fields about the centre in a positive
    semi-definite mass matrix); mdCM.M1 = Ct.M0^T; the mass parts of Ge = 2 Cr.M1, Cr.M1
    antisymmetric and the Oe.M1 trace -2 Me; Oe.M1, Ct.M1, J.M1 symmetric; Gr + Gr^T = 2 J.M1;
    Oe.M0 = -J.M1; per node origin.M1 = phi.M0, AP0 orthonormal and right-handed, AP.M1 = psi~ AP0,
    phi.M1 symmetric; the element equilibrium of frame3d section forces; the frequencies. Not
    checked, being not exact for every body: the antisymmetric part of Gr against Cr.M0 (rotary
    inertia of beam sections breaks it), triangle inequalities of J (section inertias as given).

    The mass parts of Cr.M1 and Oe.M1 are their totals less the geometric parts stored in the
    group ``stiffening`` (when a file has none, the totals are used).
    """
    out: list[tuple[str, bool, str]] = []
    n = sid.nq

    def add(name, ok, detail):
        out.append((name, bool(ok), detail))

    def rel(name, a, b, what, scale=None):
        ok, e = _close(a, b, rtol, scale)
        add(name, ok, f"{what}: max relative difference {e:.2e}")

    Me, Ke = sid.Me.M0, sid.Ke.M0
    out.extend(_matrix_checks(sid, rtol))
    J0 = sid.J.M0
    rel("J symmetric", J0, J0.T, "J0 - J0^T")
    lam_j = np.linalg.eigvalsh(0.5 * (J0 + J0.T))
    add("J positive semi-definite", lam_j.min() >= -1e-9 * max(abs(lam_j).max(), 1e-300), f"eigenvalues {lam_j}")
    add("mass positive", sid.mass > 0, f"mass {sid.mass:.6g} kg")
    c = sid.mdCM.M0[:, 0] / sid.mass if sid.mass > 0 else np.zeros(3)
    Jc = 0.5 * (J0 + J0.T) - sid.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
    lam_c = np.linalg.eigvalsh(Jc)
    add("J about the centre of mass positive semi-definite", lam_c.min() >= -1e-10 * max(abs(lam_j).max(), 1e-300),
        f"J0 - m (|c|^2 I - c c^T), c = mdCM / m: eigenvalues {lam_c}")

    mdcm1 = _m1(sid.mdCM, n)
    rel("mdCM.M1 = Ct.M0^T", mdcm1[:, 0, :], sid.Ct.M0.T, "mdCM.M1[:, 0, k] - Ct.M0[k, :]")
    geo = sid.groups.get(GROUP_STIFFENING)
    side = _side_group_problems(sid)
    for where, message in side:
        add(f"side group {where}", False, message)
    if side:
        geo = None
    if geo is not None and "Cr" in geo and "Oe" in geo:
        cr1 = _m1(sid.Cr, n) - np.asarray(geo["Cr"])
        oe1 = _m1(sid.Oe, n) - np.asarray(geo["Oe"])
        ge = sid.Ge.M0.reshape(n, n, 3).transpose(0, 2, 1) if n else np.zeros((0, 3, 0))
        small = 1e-12 * max(np.abs(Me).max(initial=0), 1.0)
        rel("Ge_l = 2 Cr.M1_l (mass part)", ge, 2 * cr1, "Ge block l - 2 Cr.M1[:, :, l]",
            scale=max(np.abs(ge).max(initial=0), np.abs(cr1).max(initial=0), small))
        rel("Cr.M1 antisymmetric in (k, l) (mass part)", cr1, -cr1.transpose(2, 1, 0),
            "Cr.M1[k, a, l] + Cr.M1[l, a, k]", scale=max(np.abs(cr1).max(initial=0), small))
        trace = oe1[:, 0, :] + oe1[:, 1, :] + oe1[:, 2, :]
        rel("Oe.M1 xx + yy + zz = -2 Me (mass part)", trace, -2 * Me, "sum of the diagonal Oe.M1 columns + 2 Me")
    else:
        add("mass parts of Cr.M1 and Oe.M1", True, f"not checked: the file has no '{GROUP_STIFFENING}' group to split them")
    oe1t, ct1 = _m1(sid.Oe, n), _m1(sid.Ct, n)
    rel("Oe.M1 symmetric in (k, l)", oe1t, oe1t.transpose(2, 1, 0), "Oe.M1[k, i, l] - Oe.M1[l, i, k]")
    rel("Ct.M1 symmetric in (k, l)", ct1, ct1.transpose(2, 1, 0), "Ct.M1[k, a, l] - Ct.M1[l, a, k]",
        scale=max(np.abs(ct1).max(initial=0), 1e-300))

    J1 = _m1(sid.J, n)
    rel("J.M1 symmetric", J1, J1.transpose(1, 0, 2), "J.M1[a, b, k] - J.M1[b, a, k]")
    gr = sid.Gr.M0.reshape(3, n, 3).transpose(0, 2, 1) if n else np.zeros((3, 3, 0))
    rel("Gr_k + Gr_k^T = 2 J.M1_k", gr + gr.transpose(1, 0, 2), 2 * J1, "Gr block k + its transpose - 2 J.M1[:, :, k]",
        scale=max(np.abs(J1).max(initial=0), np.abs(gr).max(initial=0), 1e-300))
    pairs = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "yz": (1, 2), "zx": (2, 0)}
    want = np.stack([(-0.5 if a == b else -1.0) * J1[a, b, :] for a, b in pairs.values()], axis=1)
    rel("Oe.M0 = -J.M1 (aa/2, ab)", sid.Oe.M0, want, "Oe.M0[k, aa] + J.M1[a, a, k] / 2, Oe.M0[k, ab] + J.M1[a, b, k]",
        scale=max(np.abs(sid.Oe.M0).max(initial=0), np.abs(want).max(initial=0), 1e-300))

    for label, node in sid.frames.items():
        rel(f"frame {label}: origin.M1 = phi.M0", _m1(node.origin, n)[:, 0, :], node.phi.M0, "origin.M1 - phi.M0",
            scale=max(np.abs(node.phi.M0).max(initial=0), 1e-300))
        ap0 = node.AP.M0
        rel(f"frame {label}: AP0 orthonormal", ap0.T @ ap0, np.eye(3), "AP0^T AP0 - I", scale=1.0)
        det = float(np.linalg.det(ap0))
        add(f"frame {label}: AP0 right-handed", det > 0, f"det AP0 = {det:.12g}")
        ap1 = _m1(node.AP, n)
        want_ap = np.stack([skew(node.psi.M0[:, k]) @ ap0 for k in range(n)], axis=2) if n else ap1
        rel(f"frame {label}: AP.M1 = psi~ AP0", ap1, want_ap, "AP.M1[:, :, k] - skew(psi.M0[:, k]) AP0",
            scale=max(np.abs(node.psi.M0).max(initial=0), 1e-300))
        ph1 = _m1(node.phi, n)
        rel(f"frame {label}: phi.M1 symmetric in (k, l)", ph1, ph1.transpose(0, 2, 1),
            "phi.M1[d, k, l] - phi.M1[d, l, k]", scale=max(np.abs(ph1).max(initial=0), 1e-300))

    sf = sid.groups.get(GROUP_SECTION_FORCES) or {}
    if sf and is_frame3d_group(sf) and not any(w.startswith(GROUP_SECTION_FORCES) for w, _ in side):
        out.extend(_element_equilibrium(sf, rtol))

    if sid.frequencies_hz is not None and n:
        d = np.diag(Me)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.sqrt(np.maximum(np.diag(Ke), 0.0) / d) / (2 * np.pi)
        rel("frequencies = sqrt(Ke_ii / Me_ii) / 2 pi", f, sid.frequencies_hz, "stored - computed")
    return out
