"""Assembled matrices as models (``family = "matrices"``): K and M of another FE code with their
DOF map and node coordinates.

Model file::

    [model]    family = "matrices"
    [matrices] stiffness = "K.mtx", mass = "M.mtx", format = "matrix-market" | "abaqus" | "calculix"
               | "ansys-full" | "nastran-op4" | "nastran-dmig" (default by suffix and banner),
               stiffness_name = "KAA", mass_name = "MAA" (OP4, DMIG: the matrix names),
               dofs = "dofs.csv" (Matrix Market, OP4: node, dof per row; CalculiX: job.dof),
               nodes = "nodes.csv" (id, x, y, z [m]) or a deck ``.inp`` / ``.cdb`` / ``.bdf`` (nodes,
               sets), held = [[node, dof], ...] (DOFs to remove: the supports the code did not apply),
               deck = "part.inp" | ".bdf" | ".cdb" (the mesh the matrices came from: flexsid's model
               of it gives the geometric stiffness; the g-set DOF order of an OP4 file)
    [nodes]    tip = { node = 42 } (a node with 6 DOFs), or
               tip = { nodes = [1, 2, 3], interface = "rigid" | "averaging", xyz = [x, y, z] }, or
               tip = { set = "TIP", interface = ... } (a node set of the deck given as nodes)

The model's DOFs are the matrix rows in file order, then 6 master DOFs per tied named node
(:mod:`preprocess.interface3d`). The rigid fields of a node are its translations (e_a) and
rotations (e_a x c on translation DOFs, delta on rotation DOFs, where the node has them). The
shape integrals the reducer needs (:mod:`reducer.fields3d`) follow the rule "component a of a
translation DOF of axis a": exact for solid-element matrices (M couples equal components only);
rotation DOFs enter M, Me, Ct, Cr, J directly but not the component masses (docs/matrices.md).
The matrices carry no geometric stiffness: ``meta["geometric_stiffness"] = False``, unless
``deck`` names the mesh they came from (:class:`DeckStiffening`: same node ids and coordinates,
the deck's K equal to the matrices' K to :data:`DECK_K_RTOL`); then K_G(u) is the deck model's,
mapped onto the matrix rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from flexsid.errors import InputError
from flexsid.schema import Table

from .constraints import stack
from .family import ElementFamily, register_family
from .fe_model import DOF_RX, DOF_RY, DOF_RZ, DOF_UX, DOF_UY, DOF_UZ, FEModel, Material, NamedNode
from .interface3d import INTERFACES_3D, Tie3D, check_tie_3d, tie_rows_3d
from .nodal_masses import nodal_component_masses
from .matrix_formats import (FORMATS, MatrixSet, format_of, read_abaqus, read_ansys_full_set, read_calculix, read_dof_csv,
                             read_matrix_market, read_nodes)
from .matrix_nastran import DEFAULT_NAMES, dmig_pair, gset_dof_map, read_op4

MATRICES_KEYS = ("stiffness", "mass", "format", "dofs", "nodes", "held", "deck", "stiffness_name", "mass_name")
NASTRAN_FORMATS = ("nastran-op4", "nastran-dmig")
# max |K_deck - K| / max |K| where the deck's model and the matrices share a DOF: CalculiX prints 14
# significant digits, an OP4 in single precision 7; 1e-6 admits both and refuses another material or rule
DECK_K_RTOL = 1e-6
# |xyz_nodes - xyz_deck| / (bounding-box diagonal of the deck): coordinates printed with >= 8 digits
DECK_XYZ_RTOL = 1e-6
NODE_KEYS = ("node", "nodes", "set", "interface", "xyz")
# DOF number 1..6 (ux, uy, uz, rx, ry, rz) -> flexsid DOF kind
KIND_OF_DOF = np.array([-1, DOF_UX, DOF_UY, DOF_UZ, DOF_RX, DOF_RY, DOF_RZ])
SYMMETRY_RTOL = 1e-10  # |A - A^T| / max |A|: round-off of a symmetric matrix written with >= 12 digits
NO_KG = ("assembled matrices carry no geometric stiffness: the SID of a matrices model has no first-order "
         "(stiffening) terms")


def _path(spec, t: Table, key: str, required: bool = True) -> Path | None:
    v = t.string(key) if required else t.string(key, None)
    if v is None:
        return None
    p = Path(v)
    return p if p.is_absolute() else Path(spec.file).parent / p


def _check_matrices(ms: MatrixSet, k_file: str, m_file: str) -> None:
    n = ms.node.size
    for A, f, fld in ((ms.K, k_file, "matrices.stiffness"), (ms.M, m_file, "matrices.mass")):
        if A.shape != (n, n):
            raise InputError(f"holds a {A.shape[0]} x {A.shape[1]} matrix, but the DOF map has {n} rows",
                             file=f, field=fld)
        if not np.all(np.isfinite(A.data)):
            raise InputError("holds entries that are not finite numbers", file=f, field=fld)
        scale = abs(A).max()
        if not scale > 0:
            raise InputError("is all zeros", file=f, field=fld)
        asym = abs(A - A.T).max()
        if asym > SYMMETRY_RTOL * scale:
            raise InputError(f"is not symmetric: max |A - A^T| = {asym:.3g} of max |A| = {scale:.3g} (tolerance "
                             f"{SYMMETRY_RTOL:g}); flexsid takes symmetric K and M", file=f, field=fld)
    d = ms.M.diagonal()
    trans = ms.dof <= 3
    bad = (d < 0) | (trans & (d <= 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"is not positive: M[{i}, {i}] = {d[i]:g} at node {int(ms.node[i])} dof {int(ms.dof[i])} "
                         f"({int(bad.sum())} such rows); a mass matrix has positive translation diagonals",
                         file=m_file, field="matrices.mass")
    key = ms.node * 8 + ms.dof
    u, c = np.unique(key, return_counts=True)
    if np.any(c > 1):
        raise InputError(f"maps node {int(u[c > 1][0] // 8)} dof {int(u[c > 1][0] % 8)} to two rows",
                         field="matrices.dofs")


def _held(t: Table, ms: MatrixSet, file: str) -> tuple[MatrixSet, int]:
    """Remove the rows and columns of ``held = [[node, dof], ...]`` (homogeneous supports)."""
    raw = t.raw("held", None)
    if raw is None:
        return ms, 0
    if not isinstance(raw, list) or not all(isinstance(r, list) and len(r) == 2 for r in raw):
        raise t.error("held", "must be a list of [node, dof] pairs (dof 1..6)")
    key = ms.node * 8 + ms.dof
    drop = []
    for nd, dof in raw:
        if not (isinstance(nd, int) and isinstance(dof, int) and 1 <= dof <= 6):
            raise t.error("held", f"has {[nd, dof]!r}; expected [node id, dof 1..6]")
        hit = np.flatnonzero(key == nd * 8 + dof)
        if hit.size == 0:
            raise t.error("held", f"holds node {nd} dof {dof}, which no matrix row carries")
        drop.append(int(hit[0]))
    keep = np.setdiff1d(np.arange(ms.node.size), drop)
    sel = lambda A: A[keep][:, keep].tocsr()  # noqa: E731
    return MatrixSet(sel(ms.K), sel(ms.M), ms.node[keep], ms.dof[keep], ms.notes), len(set(drop))


def _nastran_names(t: Table, fmt: str) -> tuple[str, str]:
    if fmt not in NASTRAN_FORMATS:
        for key in ("stiffness_name", "mass_name"):
            if key in t:
                raise t.error(key, f"is read for the {' and '.join(NASTRAN_FORMATS)} formats, not {fmt}")
        return "", ""
    dk, dm = DEFAULT_NAMES[fmt]
    return t.string("stiffness_name", dk).upper(), t.string("mass_name", dm).upper()


def _read_nastran(t: Table, fmt: str, kp: Path, mp: Path, dp: Path | None, deck: Path | None) -> MatrixSet:
    """The MatrixSet of an OP4 file (DOF map from ``dofs`` or the g-set order of the Nastran ``deck``)
    or of DMIG entries (their own DOF map)."""
    kn, mn = _nastran_names(t, fmt)
    if fmt == "nastran-dmig":
        if dp is not None:
            raise t.error("dofs", "is not read for the nastran-dmig format (every DMIG term names its grid and "
                                  "component)")
        K, M, node, dof = dmig_pair(kp, mp, kn, mn)
        return MatrixSet(K, M, node, dof, [f"DMIG {kn}, {mn}: the DOF map is their (grid, component) pairs"])
    K, M = read_op4(kp, kn, "matrices.stiffness"), read_op4(mp, mn, "matrices.mass")
    if K.shape != M.shape:
        raise InputError(f"matrix {mn} is {M.shape[0]} x {M.shape[1]}, {kn} of {kp.name} {K.shape[0]} x "
                         f"{K.shape[1]}", file=str(mp), field="matrices.mass")
    if dp is not None:
        node, dof = read_dof_csv(dp)
        if node.size != K.shape[0]:
            raise InputError(f"maps {node.size} rows, but {kn} of {kp.name} is {K.shape[0]} x {K.shape[1]}",
                             file=str(dp), field="matrices.dofs")
        return MatrixSet(K, M, node, dof, [f"OP4 {kn}, {mn} with a CSV DOF map"])
    if deck is None or deck.suffix.lower() not in (".bdf", ".dat", ".nas"):
        raise t.error("dofs", "is required for an OP4 file (it has no DOF map): give dofs = \"dofs.csv\" (node, dof "
                              "per row) or deck = \"model.bdf\" (the g-set order of its GRIDs)")
    from .deck_nastran import read_deck

    node, dof, rule = gset_dof_map(read_deck(deck), deck, K.shape[0])
    return MatrixSet(K, M, node, dof, [f"OP4 {kn}, {mn}; DOF map: {rule} of {deck.name}"])


def read_matrix_set(spec) -> tuple[MatrixSet, dict]:
    """The matrices, DOF map, node coordinates of the ``[matrices]`` table (checked), and meta."""
    file = str(spec.file)
    t = Table((spec.raw or {}).get("matrices") or {}, file, "matrices")
    if "matrices" not in (spec.raw or {}):
        raise InputError("is required for family = 'matrices' (stiffness, mass, dofs, nodes)", file=file,
                         field="matrices")
    t.allow(*MATRICES_KEYS)
    kp = _path(spec, t, "stiffness")
    if not kp.is_file():
        raise InputError(f"names {kp}, which is not a readable file", file=file, field="matrices.stiffness")
    fmt = t.string("format", None, choices=FORMATS) or format_of(kp)
    # a .full file holds both; an OP4 or punch file may hold both
    mp = _path(spec, t, "mass", required=fmt not in ("ansys-full",) + NASTRAN_FORMATS) or kp
    if not mp.is_file():
        raise InputError(f"names {mp}, which is not a readable file", file=file, field="matrices.mass")
    dp = _path(spec, t, "dofs", required=fmt in ("matrix-market", "calculix"))
    deck = _path(spec, t, "deck", required=False)
    if deck is not None and not deck.is_file():
        raise InputError(f"names {deck}, which is not a readable file", file=file, field="matrices.deck")
    np_ = _path(spec, t, "nodes", required=deck is None)
    if fmt not in NASTRAN_FORMATS:
        _nastran_names(t, fmt)  # refuses the names
    if fmt == "matrix-market":
        K, M = read_matrix_market(kp, "matrices.stiffness"), read_matrix_market(mp, "matrices.mass")
        node, dof = read_dof_csv(dp)
        if node.size != K.shape[0]:
            raise InputError(f"maps {node.size} rows, but {kp.name} is {K.shape[0]} x {K.shape[1]}", file=str(dp),
                             field="matrices.dofs")
        ms = MatrixSet(K, M, node, dof, ["Matrix Market with a CSV DOF map"])
    elif fmt in NASTRAN_FORMATS:
        ms = _read_nastran(t, fmt, kp, mp, dp, deck)
    elif fmt == "abaqus":
        if dp is not None:
            raise t.error("dofs", "is not read for the abaqus format (the .mtx entries name node and dof)")
        ms = read_abaqus(kp, mp)
    elif fmt == "ansys-full":
        if dp is not None or mp != kp:
            raise t.error("dofs" if dp is not None else "mass", "is not read for the ansys-full format (the "
                          ".full file holds K, M and the DOF map)")
        ms = read_ansys_full_set(kp)
    else:
        ms = read_calculix(kp, mp, dp)
    _check_matrices(ms, str(kp), str(mp))
    ms, nheld = _held(t, ms, file)
    ids, xyz, sets = read_nodes(np_ if np_ is not None else deck, "matrices.nodes" if np_ is not None else "matrices.deck")
    t.finish()
    meta = {"matrix_format": fmt, "stiffness_file": str(kp), "mass_file": str(mp), "held_dofs": nheld,
            "node_sets": sets, "node_ids": ids, "node_xyz": xyz, "notes": ms.notes,
            "nodes_file": str(np_ if np_ is not None else deck), "deck": deck}
    return ms, meta


class DeckStiffening:
    """The geometric stiffness of assembled matrices from flexsid's own model of the deck they came
    from: ``P`` (n_deck, n_rows) maps the matrix rows onto the deck model's DOFs (same node id, same
    DOF number); K_G(u) = P^T K_G,deck(P u) P. The deck's DOFs without a matrix row are held (u = 0)."""

    def __init__(self, spec, deck: Path, ms: MatrixSet, ids, xyz, file: str):
        from types import SimpleNamespace

        from .decks import deck_reader_for
        from .matrix_formats import read_nodes as nodes_of

        reader = deck_reader_for(deck)
        if reader is None:
            raise InputError(f"names {deck.name}, which is not a solid deck flexsid reads (Abaqus/CalculiX .inp, "
                             "Nastran .bdf/.dat/.nas, Ansys .cdb)", file=file, field="matrices.deck")
        dspec = SimpleNamespace(mesh=Table({"file": str(deck)}, file, "matrices.deck"),
                                discretisation=Table({}, file, "discretisation"), material=spec.material, nodes=[],
                                name=f"{spec.name}_deck", file=file, raw={})
        dspec.mesh.string("file")
        self.model = reader.build(dspec, deck)
        self.deck = deck
        d_ids, d_xyz, _ = nodes_of(deck, "matrices.deck")
        pid = self._point_ids(d_ids, d_xyz)
        # the matrices' nodes: in the deck, at the same place
        where = {int(v): k for k, v in enumerate(d_ids)}
        miss = [int(v) for v in np.unique(ms.node) if int(v) not in where]
        if miss:
            raise InputError(f"names a deck without node {miss[0]}, which the matrices' DOF map names ({len(miss)} such nodes)",
                             file=str(deck), field="matrices.deck")
        tol = DECK_XYZ_RTOL * float(np.linalg.norm(np.ptp(d_xyz, axis=0)))
        at = {int(v): k for k, v in enumerate(ids)}
        un = np.unique(ms.node)
        dev = np.linalg.norm(xyz[[at[int(v)] for v in un]] - d_xyz[[where[int(v)] for v in un]], axis=1)
        if dev.max() > tol:
            k = int(np.argmax(dev))
            raise InputError(f"names a deck that places node {int(un[k])} {dev[k]:.3g} m from the matrices' node file (tolerance "
                             f"{tol:.3g} m = {DECK_XYZ_RTOL:g} of the deck's size)", file=str(deck), field="matrices.deck")
        # matrix row -> deck model DOF
        kpt = {int(v): k for k, v in enumerate(pid)}
        pd = self.model.point_dofs
        cols = np.array([pd[kpt[int(n)], d - 1] if int(n) in kpt and d - 1 < pd.shape[1] else -1
                         for n, d in zip(ms.node, ms.dof)], dtype=np.int64)
        if np.any(cols < 0):
            i = int(np.flatnonzero(cols < 0)[0])
            raise InputError(f"names a deck whose model has no DOF {int(ms.dof[i])} at node {int(ms.node[i])}, which matrix row {i} "
                             f"carries ({int(np.sum(cols < 0))} such rows; solid elements carry ux, uy, uz only)",
                             file=str(deck), field="matrices.deck")
        n = ms.node.size
        self.P = sp.csr_matrix((np.ones(n), (cols, np.arange(n))), shape=(self.model.ndof, n))
        Kd = (self.P.T @ self.model.K @ self.P).tocsr()
        scale = abs(ms.K).max()
        self.k_deviation = float(abs(Kd - ms.K).max() / scale)
        if not self.k_deviation <= DECK_K_RTOL:
            raise InputError(f"names a deck whose model's K differs from the matrices' K by {self.k_deviation:.3g} of max |K| "
                             f"(tolerance {DECK_K_RTOL:g}): not the mesh, material or integration rule the matrices "
                             "came from", file=str(deck), field="matrices.deck")

    def _point_ids(self, d_ids, d_xyz) -> np.ndarray:
        """The deck node id of each point of the deck's model (the model keeps the points its cells
        use, at the deck's coordinates)."""
        pts = np.asarray(self.model.mesh_points, dtype=float)
        grid = getattr(self.model.fe, "grid_ids", None)
        if grid is not None:
            return np.asarray(grid, dtype=np.int64)
        index: dict[tuple, int] = {}
        for k, p in enumerate(map(tuple, np.asarray(d_xyz, dtype=float))):
            index[p] = -2 if p in index else k
        out = np.array([index.get(tuple(p), -1) for p in pts], dtype=np.int64)
        if np.any(out < 0):
            k = int(np.flatnonzero(out < 0)[0])
            why = "two deck nodes lie" if out[k] == -2 else "no deck node lies"
            raise InputError(f"names a deck whose model has point {k} at {pts[k].tolist()}, where {why}", file=str(self.deck),
                             field="matrices.deck")
        return np.asarray(d_ids, dtype=np.int64)[out]

    def matrix(self, u_rows: np.ndarray) -> sp.csr_matrix:
        """K_G (n_rows, n_rows) [N/m] of the displacement u_rows (n_rows,) of the matrix rows."""
        KG = self.model.geometric_stiffness(u=self.P @ np.asarray(u_rows, dtype=float))
        return (self.P.T @ KG @ self.P).tocsr()


def _tied_node(label, nt: Table, ids_of: dict, sets: dict, pts_ids, pts_xyz, file):
    """(point indices, position, kind, selection) of a named node tied to several nodes."""
    fld = nt.field("nodes")
    if "set" in nt:
        name = nt.string("set")
        if name not in sets:
            raise nt.error("set", f"names set {name!r}, which the node file does not have; its sets: "
                                  f"{', '.join(sorted(sets)) or 'none'}")
        req = np.asarray(sets[name], dtype=np.int64)
        how = f"set {name!r}"
    else:
        raw = nt.raw("nodes")
        if not isinstance(raw, list) or not raw or not all(isinstance(v, int) for v in raw):
            raise nt.error("nodes", "must be a non-empty list of node ids")
        req = np.asarray(raw, dtype=np.int64)
        how = f"{req.size} listed nodes"
    miss = [int(v) for v in req if int(v) not in ids_of]
    if miss:
        raise InputError(f"names node {miss[0]}, which carries no translation DOFs of the matrices", file=file,
                         field=fld)
    pidx = np.array([ids_of[int(v)] for v in np.unique(req)])
    return pidx, how


def _point_layout(ms: MatrixSet, ids, xyz, file):
    """Points = the nodes that carry DOFs (ascending id): ids (np,), xyz (np, 3), point_dofs (np, 6)."""
    pid = np.unique(ms.node)
    where = {int(v): k for k, v in enumerate(ids)}
    miss = [int(v) for v in pid if int(v) not in where]
    if miss:
        raise InputError(f"gives no coordinates of node {miss[0]}, which the matrices' DOF map names "
                         f"({len(miss)} such nodes)", file=file, field="matrices.nodes")
    pxyz = xyz[[where[int(v)] for v in pid]]
    p = np.searchsorted(pid, ms.node)
    pd = -np.ones((pid.size, 6), dtype=np.int64)
    pd[p, ms.dof - 1] = np.arange(ms.node.size)
    return pid, pxyz, pd


@register_family
class MatricesFamily(ElementFamily):
    """Assembled K, M of another code (module doc); no elements: the points are the nodes."""

    name = "matrices"
    # K may already hold rigid motions (the code removed its held DOFs): supports keep only the rigid
    # fields K does not resist (preprocess.supports.remaining_rigid_fields)
    rigid_by_energy = True
    needs_section = False
    needs_geometry = False
    dim = 3
    nodes_optional = True
    own_nodes = True
    material_optional = True
    extra_tables = ("matrices",)

    def __init__(self, point_ids, points, point_dofs, ndof, ties, source):
        self.point_ids, self.points, self.point_dofs = point_ids, points, point_dofs
        self.ndof, self._ties, self.source = ndof, ties, source
        self.deck: DeckStiffening | None = None  # the deck's model, where [matrices] deck names one

    @classmethod
    def build(cls, spec) -> FEModel:
        file = str(spec.file)
        ms, meta = read_matrix_set(spec)
        n0 = ms.node.size
        pid, pxyz, pd = _point_layout(ms, meta["node_ids"], meta["node_xyz"], meta.get("nodes_file", file))
        full = np.all(pd[:, :3] >= 0, axis=1)
        ids_of = {int(v): k for k, v in enumerate(pid) if full[k]}
        nodes_raw = (spec.raw or {}).get("nodes") or {}
        nt_all = Table(nodes_raw, file, "nodes")
        named, ties, rows = {}, {}, []
        labels = list(nt_all.keys())
        ndof = n0 + 6 * sum(1 for lb in labels if not isinstance(nodes_raw[lb], dict) or "node" not in nodes_raw[lb])
        master_at = n0
        for label in labels:
            nt = nt_all.table(label)
            nt.allow(*NODE_KEYS)
            if "node" in nt:
                nid = int(nt.number("node"))
                k = int(np.searchsorted(pid, nid))
                if k >= pid.size or pid[k] != nid:
                    raise nt.error("node", f"names node {nid}, which no matrix row carries")
                if np.any(pd[k] < 0):
                    have = ", ".join(n for n, d in zip(("ux", "uy", "uz", "rx", "ry", "rz"), pd[k]) if d >= 0)
                    raise nt.error("node", f"names node {nid}, which has DOFs {have} only: a named node needs all six "
                                           "(translations and rotations); tie it to nodes around it with "
                                           "{ nodes = [...], interface = \"rigid\" }")
                nt.finish()
                named[str(label)] = NamedNode(str(label), pxyz[k].copy(), pd[k].copy(), "node")
                continue
            kind = nt.string("interface", "rigid", choices=INTERFACES_3D)
            pidx, how = _tied_node(label, nt, ids_of, meta["node_sets"], pid, pxyz, file)
            w = np.full(pidx.size, 1.0 / pidx.size)
            xyz = nt.vector("xyz", 3, None)
            nt.finish()
            position = np.asarray(xyz, dtype=float) if xyz is not None else w @ pxyz[pidx]
            tie = Tie3D(str(label), position, kind, pid[pidx], pxyz[pidx], w, how)
            check_tie_3d(tie, file=file, field=f"nodes.{label}")
            master = master_at + np.arange(6)
            master_at += 6
            rows.append(tie_rows_3d(tie, master, pd[pidx, :3], ndof))
            ties[tie.label] = tie
            named[tie.label] = NamedNode(tie.label, position, master, kind)
        nt_all.finish()
        pad = lambda A: sp.block_diag([A, sp.csr_matrix((ndof - n0, ndof - n0))]).tocsr() if ndof > n0 else A  # noqa: E731
        K, M = pad(ms.K), pad(ms.M)
        dof_kind = np.concatenate([KIND_OF_DOF[ms.dof], np.tile([DOF_UX, DOF_UY, DOF_UZ, DOF_RX, DOF_RY, DOF_RZ],
                                                                 (ndof - n0) // 6)]).astype(int)
        dof_xy = np.zeros((ndof, 3))
        dof_xy[:n0] = pxyz[np.searchsorted(pid, ms.node)]
        for nn in named.values():
            dof_xy[nn.dofs] = nn.position
        fe = cls(pid, pxyz, pd, ndof, ties, file)
        if meta["deck"] is not None:
            fe.deck = DeckStiffening(spec, meta["deck"], ms, meta["node_ids"], meta["node_xyz"], file)
        material = spec.material or Material(youngs_modulus=1.0, density=1.0)  # not used: K and M are given
        pts, cells, point_dofs = fe.geometry()
        meta_out = {"source_family": "matrices", "matrix_format": meta["matrix_format"],
                    "stiffness_file": meta["stiffness_file"], "mass_file": meta["mass_file"],
                    "held_dofs": meta["held_dofs"], "matrix_notes": meta["notes"], "points": int(pid.size),
                    "geometric_stiffness": fe.deck is not None,
                    **({"geometric_stiffness_source": f"deck {fe.deck.deck}: flexsid's model of it (K equal to "
                        f"{fe.deck.k_deviation:.2g} of max |K|)", "deck_k_deviation": fe.deck.k_deviation}
                       if fe.deck is not None else {}),
                    "material_source": "none: K and M are given (the [material] is not used)"}
        return FEModel(name=spec.name, source=file, family=cls.name, K=K, M=M, dof_kind=dof_kind, dof_xy=dof_xy,
                       named_nodes=named, material=material, section=None,
                       constraints=stack(*rows, n=ndof) if rows else None,
                       length=float(np.ptp(pxyz[:, 0])), mesh_points=pts, mesh_cells=cells, point_dofs=point_dofs,
                       meta=meta_out, fe=fe)

    # -- geometry ----------------------------------------------------------------------------
    @property
    def ties(self) -> dict:
        return self._ties

    def geometry(self):
        """(points (np, 3) [m], {"vertex": (np, 1)}, point_dofs (np, 6) ux..rz, -1 where none)."""
        return self.points, {"vertex": np.arange(self.points.shape[0])[:, None]}, self.point_dofs

    def stations(self):
        raise NotImplementedError("a matrices model has no stations along a beam axis")

    def force_stations(self, n):
        raise NotImplementedError("a matrices model has no section-force stations")

    def section_forces(self, u, xq=None, side="right", recovery=None):
        raise NotImplementedError("a matrices model has no section forces (no elements)")

    def mass_cross(self, model, Mxx):
        raise NotImplementedError("mass_cross is a planar SID term")

    def geometric_stiffness(self, u=None, normal_force=None):
        """K_G (ndof, ndof) [N/m] of the displacement u (ndof,): the deck's (:class:`DeckStiffening`);
        without a deck an InputError (assembled matrices carry none)."""
        if self.deck is None:
            raise InputError(f"has no geometric stiffness: {NO_KG}; [matrices] deck = the mesh they came from "
                             "gives it", file=self.source)
        if normal_force is not None or u is None:
            raise InputError("a matrices model's geometric stiffness comes from a displacement u", file=self.source)
        n0 = self.deck.P.shape[1]
        KG = self.deck.matrix(np.asarray(u, dtype=float).reshape(-1)[:n0])
        return sp.block_diag([KG, sp.csr_matrix((self.ndof - n0, self.ndof - n0))]).tocsr() if self.ndof > n0 else KG

    # -- shape integrals ("component a of DOF i"; module doc) ---------------------------------
    def _linear_fields(self, model: FEModel, B: np.ndarray, a0, origin) -> np.ndarray:
        """The field u(c) = a0 + B c on every DOF: translations its components, rotation DOFs its
        rotation, the axial vector of (B - B^T) / 2."""
        c = model.dof_xyz - np.asarray(origin, dtype=float)
        u = np.asarray(a0, dtype=float) + c @ np.asarray(B, dtype=float).T
        W = 0.5 * (B - B.T)
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        out = np.zeros(model.ndof)
        for a, k in enumerate((DOF_UX, DOF_UY, DOF_UZ)):
            on = model.dof_kind == k
            out[on] = u[on, a]
        for a, k in enumerate((DOF_RX, DOF_RY, DOF_RZ)):
            out[model.dof_kind == k] = w[a]
        return out

    def body_load(self, model, a0, B, origin) -> np.ndarray:
        """M f of the field f = a0 + B c (the consistent load of rho (a0 + B c) for any M whose
        interpolation holds linear fields: exact for solid elements)."""
        return model.M @ self._linear_fields(model, np.asarray(B, dtype=float), a0, origin)

    def moment_loads(self, model, origin) -> np.ndarray:
        """W (ndof, 3, 3) [kg m], u^T W[:, a, b] = int u_a c_b dm: M times the field e_a c_b."""
        F = np.zeros((model.ndof, 9))
        for a in range(3):
            for b in range(3):
                E = np.zeros((3, 3))
                E[a, b] = 1.0
                F[:, 3 * a + b] = self._linear_fields(model, E, np.zeros(3), origin)
        return (model.M @ F).reshape(model.ndof, 3, 3)

    def component_mass_matrices(self, model) -> dict:
        """{(a, b): M_ab} (ndof, ndof), u^T M_ab v = int u_a v_b dm: one scalar mass of the points
        (preprocess.nodal_masses); the mass on rotation DOFs stays out of them (it is in M)."""
        try:
            return nodal_component_masses(model.M, self.point_dofs, model.ndof)
        except ValueError as exc:
            raise InputError(f"{exc}: flexsid's shape integrals of assembled matrices need ux, uy, uz at every node "
                             "and one scalar mass per node pair coupling equal components only (solid elements)",
                             file=self.source) from None


__all__ = ["MatricesFamily", "DeckStiffening", "read_matrix_set", "NO_KG", "DECK_K_RTOL", "DECK_XYZ_RTOL"]
