"""3D meshes from files (meshio) as solid FE models: ``family = "mesh"`` model files with 3D cells.

Any format meshio reads; cells among ``preprocess.solid3d.SUPPORTED_CELLS_3D`` in meshio's node
order (meshio converts Gmsh's on reading); several 3D cell types may be mixed; lower-dimensional
cells only carry named sets. Named nodes are 6-DOF master nodes tied to point sets, boxes or
planes of boundary points by :mod:`preprocess.interface3d`. docs/solids.md states the schema,
the checks and the DOF layout. Units SI; frame: the mesh's.

Stress points: an optional table ``[stress_points]`` names points of the body, ``"P1" = { xyz =
[x, y, z] }`` [m, model frame], where the reducer evaluates the modal stresses inside the cell that
contains each point (:func:`locate_points`); the model keeps them in ``meta["stress_points"]``
(labels, xyz, and per point its cell block, cell and reference coordinates xi). A point outside
the mesh is a one-line InputError.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from flexsid.errors import InputError

from .constraints import stack
from .fe_model import SPATIAL_DOF_KINDS, TRANSLATION_KINDS, FEModel, NamedNode
from .factor_memory import check_factor_memory
from .interface3d import Tie3D, check_tie_3d, select_nodes, tie_rows_3d
from .mesh_import import _named_sets, check_coordinates
from .model_file import assembly_check
from .solid3d import CELL_TYPES, SUPPORTED_CELLS_3D, Block, SolidFamily, SolidMesh, _pad, _tensor_rule, min_jacobian

MASS_RULES = ("exact", "ccx")
# stiffness integration: "full" (every cell's own rule), "reduced" (hexahedron20: 2 x 2 x 2 Gauss
# points instead of 3 x 3 x 3, the rule of Abaqus's / CalculiX's C3D20R and of Ansys's SOLID186 by
# default; the mass keeps its exact rule, or with mass_rule = "ccx" CalculiX's C3D20R 2 x 2 x 2)
INTEGRATIONS = ("full", "reduced")
REDUCED_CELLS = ("hexahedron20",)
MESH_KEYS = ("file", "mass_rule", "integration")
STRESS_POINTS = "stress_points"  # the model file's table of named stress points
INSIDE_TOL = 1e-8  # slack of "inside a cell" in reference coordinates (a point on a shared face is in both)
NEWTON_STEPS = 25  # of the inverse isoparametric map; quadratic convergence from the cell's centre


def checked_solid_arrays(mio, file: str, field: str = "mesh.file"):
    """(points (n, 3) float, [(cell type, conn (nel, k) int64), ...]) of the 3D cells, checked:
    supported types, element count, assembly memory and the stiffness factor's memory
    (preprocess.factor_memory) within the limits, 3D points, finite coordinates within the position
    range, point indices in range."""
    solid = [b for b in mio.cells if b.dim == 3]
    bad = sorted({b.type for b in solid if b.type not in CELL_TYPES})
    if bad:
        raise InputError(f"has unsupported 3D cell type(s) {', '.join(bad)}; supported: "
                         f"{', '.join(SUPPORTED_CELLS_3D)}", file=file, field=field)
    nel = sum(len(b.data) for b in solid)
    npts = len(mio.points)
    kmax = max(CELL_TYPES[b.type].nodes for b in solid)
    assembly_check(nel, 3 * npts, 3 * kmax, file=file, field=field)
    try:
        pts = np.asarray(mio.points, dtype=float)
        blocks = [(b.type, np.asarray(b.data, dtype=np.int64).reshape(len(b.data), CELL_TYPES[b.type].nodes))
                  for b in solid]
    except (TypeError, ValueError):
        raise InputError("has points or cells that are not numeric arrays of one shape", file=file,
                         field=field) from None
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] == 0:
        raise InputError(f"has points of shape {pts.shape}; a 3D mesh needs (n, 3) coordinates", file=file,
                         field=field)
    check_coordinates(pts, file, field)
    check_factor_memory(3 * npts, max(blocks, key=lambda b: len(b[1]))[0], np.ptp(pts, axis=0), file=file,
                        field=field)
    for ctype, conn in blocks:
        out = (conn < 0) | (conn >= npts)
        if out.any():
            e, j = (int(a[0]) for a in np.nonzero(out))
            raise InputError(f"{ctype} cell {e} (0-based) refers to point {int(conn[e, j])}, but the mesh has "
                             f"points 0 to {npts - 1}", file=file, field=field)
    return pts, blocks


# VTK orients a wedge the other way round (triangle 0, 1, 2 clockwise seen from 3, 4, 5; Gmsh and
# flexsid: counterclockwise); meshio passes either on unchanged. A mesh whose wedges are all
# inverted in flexsid's order is read in VTK's: this permutation converts it.
WEDGE_FROM_VTK = [0, 2, 1, 3, 5, 4]


def orient_wedges(points: np.ndarray, blocks: list[tuple[str, np.ndarray]]):
    """Blocks with VTK-oriented wedges (every cell inverted in the Gmsh order) converted; and
    whether any was."""
    out, flipped = [], False
    for ctype, conn in blocks:
        if ctype == "wedge" and len(conn) and (min_jacobian(CELL_TYPES[ctype], points[conn]) < 0).all():
            conn, flipped = conn[:, WEDGE_FROM_VTK], True
        out.append((ctype, conn))
    return out, flipped


def check_jacobians(points: np.ndarray, blocks: list[tuple[str, np.ndarray]], file: str, field: str = "mesh.file"):
    """Refuse inverted cells (det J < 0 at an integration point) and zero-volume ones."""
    for ctype, conn in blocks:
        cell = CELL_TYPES[ctype]
        dmin = np.concatenate([min_jacobian(cell, points[conn[s:s + 20000]]) for s in range(0, len(conn), 20000)])
        size = np.ptp(points[conn], axis=1).max(axis=1)  # (nel,) cell extent
        zero = np.abs(dmin) <= 1e-12 * size**3
        if zero.any():
            k = int(np.flatnonzero(zero)[0])
            raise InputError(f"{ctype} cell {k} (0-based) has zero volume (det J = 0 at an integration point; "
                             f"coincident or flat nodes); {int(zero.sum())} of {len(conn)} cells", file=file,
                             field=field)
        neg = dmin < 0
        if neg.any():
            k = int(np.flatnonzero(neg)[0])
            hint = (f"all {neg.size} cells: mirrored mesh or another node order (meshio's is VTK's; "
                    "docs/solids.md)" if neg.all() else f"{int(neg.sum())} of {neg.size} cells")
            raise InputError(f"{ctype} cell {k} (0-based) is inverted: negative Jacobian at an integration point "
                             f"({hint})", file=file, field=field)


def compact(points, blocks, sets):
    """Drop the points no 3D cell uses: (points, blocks, sets) renumbered."""
    used = np.unique(np.concatenate([c.ravel() for _, c in blocks]))
    new = -np.ones(len(points), dtype=np.int64)
    new[used] = np.arange(used.size)
    blocks = [(t, new[c]) for t, c in blocks]
    out = {}
    for name, ids in sets.items():
        ids = np.asarray(ids, dtype=np.int64)
        ids = ids[(ids >= 0) & (ids < len(points))]
        m = new[ids]
        out[name] = np.unique(m[m >= 0])
    return points[used], blocks, out


def averaging_weights(mesh: SolidMesh, ids: np.ndarray) -> np.ndarray:
    """Weights (n,) summing to 1 of the points ``ids``: their shares of the area of the boundary
    faces whose nodes all lie in the set (HRZ-lumped on quadratic faces), equal where no face."""
    faces = mesh.faces_within(ids)
    if faces:
        w = mesh.face_integrals(faces, lumped=True)[ids]
        if w.sum() > 0:
            return w / w.sum()
    return np.full(ids.size, 1.0 / ids.size)


def _reference_centre(cell) -> np.ndarray:
    return cell.poly.nodes[: cell.corners].mean(axis=0)


def inside_reference(cell, xi: np.ndarray, tol: float = INSIDE_TOL) -> np.ndarray:
    """(m,) True where reference coordinates xi (m, 3) lie in ``cell``'s reference cell (with slack
    ``tol``): the cube [-1, 1]^3 of hexahedra, the unit tetrahedron, the unit triangle x [-1, 1] of wedges."""
    xi = np.asarray(xi, dtype=float)
    ok = np.all(np.isfinite(xi), axis=1)
    xi = np.where(np.isfinite(xi), xi, 9.0)
    if cell.name.startswith("hexahedron"):
        return ok & np.all(np.abs(xi) <= 1 + tol, axis=1)
    if cell.name.startswith("tetra"):
        return ok & np.all(xi >= -tol, axis=1) & (xi.sum(axis=1) <= 1 + tol)
    return ok & np.all(xi[:, :2] >= -tol, axis=1) & (xi[:, :2].sum(axis=1) <= 1 + tol) & (np.abs(xi[:, 2]) <= 1 + tol)


def invert_map(cell, X: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Reference coordinates xi (m, 3) with x(xi) = x (m, 3) [m] in the cells X (m, n, 3) [m], by
    Newton's method on the isoparametric map from the cell's centre (nan where it fails)."""
    xi = np.tile(_reference_centre(cell), (len(x), 1))
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_STEPS):
            r = x - np.einsum("mn,mnj->mj", cell.poly.values(xi), X)
            J = np.einsum("mnj,mnk->mjk", X, cell.poly.grads(xi))  # dx_j / dxi_k
            bad = ~np.isfinite(np.linalg.cond(J))
            J[bad] = np.eye(3)
            step = np.linalg.solve(J, r[..., None])[..., 0]
            step[bad] = np.nan
            xi = np.clip(xi + step, -3.0, 3.0)  # a far iterate stays finite (and outside)
            if not np.any(np.abs(step) > 1e-14):
                break
    return xi


def locate_points(mesh: SolidMesh, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For points xyz (p, 3) [m]: the cell block (p,) int, the cell in it (p,) int and the reference
    coordinates xi (p, 3) of the cell that contains each point (the first one, for a point on a
    face shared by several cells); block -1 where no cell contains the point.

    Candidates are the cells whose bounding box holds the point; each is tested by inverting its
    isoparametric map (:func:`invert_map`), all candidates of a block at once.
    """
    xyz = np.atleast_2d(np.asarray(xyz, dtype=float))
    p = len(xyz)
    block, cell, xi = -np.ones(p, dtype=np.int64), -np.ones(p, dtype=np.int64), np.full((p, 3), np.nan)
    for ib, b in enumerate(mesh.blocks):
        Xall = mesh.points[b.conn]  # (nel, n, 3)
        lo, hi = Xall.min(axis=1), Xall.max(axis=1)
        slack = 1e-9 * (hi - lo).max(axis=1, initial=0.0)[:, None]
        todo = np.flatnonzero(block < 0)
        pairs = [(k, e) for k in todo  # a loop over the few named points; each test vectorised over cells
                 for e in np.flatnonzero(np.all((xyz[k] >= lo - slack) & (xyz[k] <= hi + slack), axis=1))]
        if not pairs:
            continue
        pk, pe = np.array(pairs).T
        r = invert_map(b.cell, Xall[pe], xyz[pk])
        hit = inside_reference(b.cell, r)
        for k in np.unique(pk[hit]):
            j = np.flatnonzero(hit & (pk == k))[0]
            block[k], cell[k], xi[k] = ib, pe[j], r[j]
    return block, cell, xi


def read_stress_points(spec, mesh: SolidMesh) -> dict | None:
    """The ``[stress_points]`` table of the model file located in ``mesh``: {"labels": [str],
    "xyz": (p, 3) [m], "block": (p,), "cell": (p,), "xi": (p, 3)}; None without the table."""
    from flexsid.schema import Table

    raw = getattr(spec, "raw", None) or {}
    if STRESS_POINTS not in raw:
        return None
    file = str(spec.file)
    t = Table(raw[STRESS_POINTS], file, STRESS_POINTS)
    labels, xyz = [], []
    for label in list(t.keys()):
        pt = t.table(label)
        v = pt.vector("xyz", 3)
        pt.finish()
        labels.append(str(label))
        xyz.append(v)
    if not labels:
        raise InputError("names no point; give points as \"P1\" = { xyz = [x, y, z] } (m, model frame)",
                         file=file, field=STRESS_POINTS)
    xyz = np.array(xyz, dtype=float)
    block, cell, xi = locate_points(mesh, xyz)
    if np.any(block < 0):
        k = int(np.flatnonzero(block < 0)[0])
        raise InputError(f"lies outside the mesh: no cell contains ({xyz[k, 0]:g}, {xyz[k, 1]:g}, {xyz[k, 2]:g}) m",
                         file=file, field=t.field(labels[k]))
    return {"labels": labels, "xyz": xyz, "block": block, "cell": cell, "xi": xi}


def cell_type(name: str, integration: str = "full"):
    """The CellType of meshio cell ``name``; with ``integration = "reduced"`` a hexahedron20 integrates
    its stiffness (and stresses, geometric stiffness) with 2 x 2 x 2 Gauss points."""
    ct = CELL_TYPES[name]
    if integration == "reduced" and name in REDUCED_CELLS:
        return dataclasses.replace(ct, stiffness_rule=_tensor_rule(2, 3), reduced=True)
    return ct


def build_solid_model(spec, mio, path, integration_default: str = "full") -> FEModel:
    """The solid FE model of a ``family = "mesh"`` spec whose mesh ``mio`` (read from ``path``) has
    3D cells (see the module doc and docs/solids.md); ``integration_default``: the stiffness rule
    when ``[mesh] integration`` is not given (a deck reader passes its element's: C3D20R reduced)."""
    mt = spec.mesh
    mt.allow(*MESH_KEYS)
    mass_rule = mt.string("mass_rule", "exact", choices=MASS_RULES)
    integration = mt.string("integration", integration_default, choices=INTEGRATIONS)
    mt.finish()
    spec.discretisation.finish()
    file = str(path)
    pts, blocks = checked_solid_arrays(mio, file)
    if integration == "reduced" and not any(t in REDUCED_CELLS for t, _ in blocks):
        raise InputError(f"integration = \"reduced\" is for {', '.join(REDUCED_CELLS)} cells (2 x 2 x 2 Gauss points); "
                         f"this mesh has {', '.join(dict.fromkeys(t for t, _ in blocks))}", file=spec.file,
                         field="mesh.integration")
    sets = _named_sets(mio)
    pts, blocks, sets = compact(pts, blocks, sets)
    blocks, wedges_from_vtk = orient_wedges(pts, blocks)
    check_jacobians(pts, blocks, file)

    mat = spec.material
    mesh = SolidMesh(pts, [Block(cell_type(t, integration), c) for t, c in blocks])
    ns_all = list(spec.nodes)
    n_solid = mesh.ndof
    ndof = n_solid + 6 * len(ns_all)

    ties: dict[str, Tie3D] = {}
    named: dict[str, NamedNode] = {}
    rows = []
    for k, ns in enumerate(ns_all):
        fld = f"nodes.{ns.label}"
        ids, how = select_nodes(ns, pts, sets, mesh.boundary_nodes, file=spec.file)
        w = averaging_weights(mesh, ids)
        position = np.asarray(ns.xyz, dtype=float) if ns.xyz is not None else w @ pts[ids]
        tie = Tie3D(str(ns.label), position, ns.interface or "rigid", ids, pts[ids], w, how)
        check_tie_3d(tie, file=spec.file, field=fld)
        master = n_solid + 6 * k + np.arange(6)
        rows.append(tie_rows_3d(tie, master, 3 * ids[:, None] + np.arange(3), ndof))
        ties[tie.label] = tie
        named[tie.label] = NamedNode(tie.label, position, master, tie.kind)

    K = _pad(mesh.stiffness(mat.youngs_modulus, mat.poisson_ratio), ndof)
    M = _pad(mesh.mass(mat.density, mass_rule), ndof)
    dof_kind = np.concatenate([np.tile(TRANSLATION_KINDS, mesh.npoints),
                               np.tile(SPATIAL_DOF_KINDS, len(ns_all))]).astype(int)
    dof_xy = np.zeros((ndof, 3))
    dof_xy[:n_solid] = np.repeat(pts, 3, axis=0)
    for k, nn in enumerate(named.values()):
        dof_xy[nn.dofs] = nn.position
    fe = SolidFamily(mesh, E=mat.youngs_modulus, nu=mat.poisson_ratio, rho=mat.density, ndof=ndof, ties=ties,
                     mass_rule=mass_rule)
    fe.sets = sets  # named point sets of the mesh file (point ids), for face loads
    fe.assembled_stiffness = K
    stress_points = read_stress_points(spec, mesh)
    points, cells, point_dofs = fe.geometry()
    types = [t for t, _ in blocks]
    return FEModel(
        name=spec.name, source=str(spec.file), family=fe.name, K=K, M=M, dof_kind=dof_kind, dof_xy=dof_xy,
        named_nodes=named, material=mat, section=None, constraints=stack(*rows, n=ndof),
        length=float(np.ptp(pts[:, 0])), mesh_points=points, mesh_cells=cells, point_dofs=point_dofs,
        meta={"mesh_file": str(path), "source_family": "mesh", "cell_type": "+".join(dict.fromkeys(types)),
              "cell_types": list(dict.fromkeys(types)), "mesh_sets": sorted(sets), "elements": int(mesh.nel),
              "points": int(mesh.npoints), "mass_rule": mass_rule, "integration": integration,
              **({"wedge_order": "converted from VTK's orientation"} if wedges_from_vtk else {}),
              **({STRESS_POINTS: stress_points} if stress_points is not None else {})},
        fe=fe,
    )


def solid_model_from_mesh(mio, E: float, nu: float, rho: float, *, name: str = "solid", mass_rule: str = "exact",
                          file: str = "<mesh>", stress_points: dict | None = None,
                          integration: str = "full") -> FEModel:
    """The free solid model (no named nodes) of a meshio Mesh, for scripts and tests;
    ``stress_points``: {label: (x, y, z)} [m] as a ``[stress_points]`` table names them;
    ``integration``: as ``[mesh] integration``."""
    from types import SimpleNamespace

    from flexsid.schema import Table

    from .fe_model import Material

    spec = SimpleNamespace(mesh=Table({"file": file, "mass_rule": mass_rule, "integration": integration}, file, "mesh"),
                           discretisation=Table({}, file, "discretisation"), material=Material(E, rho, nu), nodes=[],
                           name=name, file=file,
                           raw={STRESS_POINTS: {k: {"xyz": list(map(float, v))} for k, v in stress_points.items()}}
                           if stress_points else {})
    spec.mesh.string("file")
    return build_solid_model(spec, mio, Path(file))


__all__ = ["build_solid_model", "solid_model_from_mesh", "checked_solid_arrays", "check_jacobians", "locate_points",
           "read_stress_points", "MASS_RULES", "STRESS_POINTS"]
