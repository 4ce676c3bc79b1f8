"""The SID format ``exudyn``: a flexible body for Exudyn's ObjectFFRFreducedOrder as a plain .npz.

Every array of the file is numeric or a fixed-width string (no pickles, ``np.load`` without
``allow_pickle``). Keys named as Exudyn's ObjectFFRFreducedOrder parameters hold them ready to pass
(body axes = the SID's body frame, SI units, q in kg^1/2 m):

- ``referencePositions`` (3 n,) [m]: the nodes' positions from the body origin, node i at 3 i..3 i + 2;
  the nodes are the mesh points of the SID (where it holds ``mesh`` and ``fields``), then its interface
  (named) nodes as extra massless nodes (only the interface nodes where the SID has no mesh);
- ``modeBasis`` (3 n, nq) [kg^-1/2]: the translations of every node per unit q;
- ``massMatrixReduced`` = Me, ``stiffnessMatrixReduced`` = Ke, ``dampingMatrixReduced`` = De (nq, nq);
- ``mass`` [kg], ``inertia`` (3, 3) = J about the body origin [kg m^2], ``centerOfMass`` (3,) [m],
  ``centerOfMassTilde`` (3, 3); ``mPsiTildePsi`` (3 nq, nq), ``mPsiTildePsiTilde`` (3 nq, 3 nq),
  ``mPhitTPsi`` (3, nq), ``mPhitTPsiTilde`` (3, 3 nq), ``mXRefTildePsi`` (3, nq),
  ``mXRefTildePsiTilde`` (3, 3 nq): Exudyn's mass integrals, from the SID alone (:func:`invariants`);
- ``triangleMesh`` (nt, 3) int: node indices of the boundary triangles (for drawing; (0, 3) without mesh).

flexsid's extras (snake case): ``format``, ``version``, ``mesh_node_count`` (the first nodes that carry
mass), ``interface_labels`` (ni,) str, ``interface_nodes`` (ni,) int (node i: rows 3 i..3 i + 2 of
``modeBasis``), ``interface_psi`` (ni, 3, nq) [rad per unit q] (the SID's psi, not used by Exudyn),
``frequencies_hz``, ``mode_names``, ``frame_type``, ``body_origin`` (3,) [m, model axes], ``note``.
From a model (``flexsid export MODEL --modeset ...``) also the tie sets of the interface nodes
(``tie_offsets`` (ni + 1,), ``tie_nodes``, ``tie_weights``: mesh nodes and weights of interface i at
tie_offsets[i]:tie_offsets[i + 1], for MarkerSuperElementRigid) and the FE matrices on the mesh points,
for Exudyn's FEMinterface: ``full_mass_data``, ``full_mass_indices``, ``full_mass_indptr``,
``full_mass_shape`` (CSR; the same for ``full_stiffness``), ``full_dofs_per_node`` (3; 2 for a planar
model), ``full_mode_basis`` (ndof, nq) and ``full_node_positions`` (N, 3) [m, body axes].

Bodies refused (one InputError line): nodes with rotational DOFs (frame1d, frame3d: Exudyn's
object carries three translations per node), and SIDs without the side group ``inertia``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .atomic import atomic_open
from .errors import InputError
from .sid import GROUP_INERTIA, SID, Refmod, SIDNode, Taylor, register_format, skew

FORMAT = "flexsid exudyn body"
VERSION = 1
EXUDYN_KEYS = ("referencePositions", "modeBasis", "massMatrixReduced", "stiffnessMatrixReduced",
               "dampingMatrixReduced", "mass", "inertia", "centerOfMass", "centerOfMassTilde", "mPsiTildePsi",
               "mPsiTildePsiTilde", "mPhitTPsi", "mPhitTPsiTilde", "mXRefTildePsi", "mXRefTildePsiTilde")
INVARIANT_KEYS = ("mass", "inertia", "centerOfMass", "centerOfMassTilde", "mPsiTildePsi", "mPsiTildePsiTilde",
                  "mPhitTPsi", "mPhitTPsiTilde", "mXRefTildePsi", "mXRefTildePsiTilde", "massMatrixReduced",
                  "stiffnessMatrixReduced")
ROTATION_FAMILIES = ("frame1d", "frame3d")
CARRIES = ("mass", "center_of_mass", "inertia", "modal_mass", "modal_stiffness", "frequencies", "modal_damping",
           "node_positions", "mode_shapes", "mode_rotations", "gyroscopic", "inertia_second_order")

EPS = np.zeros((3, 3, 3))  # the Levi-Civita symbol eps_abc
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0

# boundary faces of 3D cells by their corners, VTK node order, outward normals (right-hand rule)
CELL_FACES = {
    "hexahedron": ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)),
    "tetra": ((0, 2, 1), (0, 1, 3), (1, 2, 3), (2, 0, 3)),
    "wedge": ((0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)),
}
CELL_FACES.update({"hexahedron20": CELL_FACES["hexahedron"], "hexahedron27": CELL_FACES["hexahedron"],
                   "tetra10": CELL_FACES["tetra"], "wedge15": CELL_FACES["wedge"]})
PLANE_CELLS = {"triangle": 3, "triangle6": 3, "quad": 4, "quad8": 4, "quad9": 4}  # corners of 2D cells


# ------------------------------------------------------------------------------------------
# what Exudyn needs, from the SID alone
# ------------------------------------------------------------------------------------------

def _refuse_rotations(sid: SID) -> None:
    family = sid.provenance.get("model_family", "")
    if family in ROTATION_FAMILIES or "rotation" in (sid.fields or {}):
        raise InputError(f"has nodes with rotational DOFs (model family {family or 'with rotation fields'}): "
                         "Exudyn's ObjectFFRFreducedOrder carries three translations per node, so a beam's node "
                         "rotations and rotary inertia cannot be exported; export a solid or plane-stress model")


def _inertia_group(sid: SID) -> np.ndarray:
    A = (sid.groups.get(GROUP_INERTIA) or {}).get("A")
    if A is None:
        raise InputError(f"has no side group '{GROUP_INERTIA}' (A[a, b, k, l] = int Phi_k,a Phi_l,b dm, which "
                         "Exudyn's mPsiTildePsi and mPsiTildePsiTilde need): reduce the model again with this "
                         "flexsid to write it")
    return np.asarray(A, dtype=float)


def moment_integrals(sid: SID) -> np.ndarray:
    """P (nq, 3, 3) [kg^1/2 m], P_k[a, b] = int Phi_k,a c_b dm, from Gr (block k = -2 (P_k - tr(P_k) I))."""
    n = sid.nq
    G = np.asarray(sid.Gr.M0, dtype=float).reshape(3, n, 3).transpose(1, 0, 2)  # block k
    tr = np.trace(G, axis1=1, axis2=2)
    return -0.5 * G + 0.25 * tr[:, None, None] * np.eye(3)


def invariants(sid: SID) -> dict[str, np.ndarray]:
    """Exudyn's ObjectFFRFreducedOrder mass integrals from the SID alone (body axes, SI, q in kg^1/2 m).

    With A[a, b, k, l] = int Phi_k,a Phi_l,b dm (side group inertia), P_k (:func:`moment_integrals`),
    Ct0[k, a] = int Phi_k,a dm and the skew rule skew(u)[d, c] = eps_dec u_e:
    mPsiTildePsi[3k+c, l] = eps_dec A[e, d, k, l]; mPsiTildePsiTilde[3k+c, 3l+f] = delta_cf tr A_kl - A[f, c, k, l];
    mPhitTPsi = Ct0^T; mPhitTPsiTilde[a, 3l+f] = eps_aef Ct0[l, e]; mXRefTildePsi[c, l] = eps_dec P_l[d, e];
    mXRefTildePsiTilde[c, 3l+f] = delta_cf tr P_l - P_l[c, f]; inertia = J0; centerOfMass = mdCM0 / m.
    """
    _refuse_rotations(sid)
    A = _inertia_group(sid)
    n = sid.nq
    m = sid.mass
    P = moment_integrals(sid)
    ct0 = np.asarray(sid.Ct.M0, dtype=float)
    eye = np.eye(3)
    trA = np.einsum("eekl->kl", A)
    trP = np.trace(P, axis1=1, axis2=2)
    chi = np.asarray(sid.mdCM.M0, dtype=float).reshape(3) / m
    return {
        "mass": np.float64(m),
        "inertia": np.asarray(sid.J.M0, dtype=float).copy(),
        "centerOfMass": chi,
        "centerOfMassTilde": skew(chi),
        "mPsiTildePsi": np.einsum("dec,edkl->kcl", EPS, A).reshape(3 * n, n),
        "mPsiTildePsiTilde": (np.einsum("cf,kl->kclf", eye, trA)
                              - np.einsum("fckl->kclf", A)).reshape(3 * n, 3 * n),
        "mPhitTPsi": ct0.T.copy(),
        "mPhitTPsiTilde": np.einsum("aef,le->alf", EPS, ct0).reshape(3, 3 * n),
        "mXRefTildePsi": np.einsum("dec,lde->cl", EPS, P),
        "mXRefTildePsiTilde": (np.einsum("cf,l->clf", eye, trP) - P.transpose(1, 0, 2)).reshape(3, 3 * n),
        "massMatrixReduced": np.asarray(sid.Me.M0, dtype=float).copy(),
        "stiffnessMatrixReduced": np.asarray(sid.Ke.M0, dtype=float).copy(),
    }


def body_origin(sid: SID) -> np.ndarray:
    """The body frame origin o (3,) [m] in model coordinates, from the convention ``body_origin``
    (``(x, y, z) m in model coordinates (...)``); zero where the SID does not say (SID_FEM text)."""
    text = sid.conventions.get("body_origin", "")
    found = re.match(r"\s*\(([^)]*)\)", text)
    if not found:
        return np.zeros(3)
    try:
        vals = [float(v) for v in found.group(1).split(",")]
    except ValueError:
        raise InputError(f"cannot be read as (x, y, z): {text[:80]!r}", field="conventions.body_origin") from None
    return np.array((vals + [0.0, 0.0, 0.0])[:3])


def surface_triangles(cells: dict) -> np.ndarray:
    """Boundary triangles (nt, 3) of a mesh's cells (meshio types -> connectivity): faces of 3D cells
    that belong to one cell only, split into triangles; 2D cells are themselves the surface."""
    faces = []
    for ctype, conn in cells.items():
        conn = np.asarray(conn)
        if ctype in CELL_FACES:
            faces.extend(conn[:, list(f)] for f in CELL_FACES[ctype])
        elif ctype in PLANE_CELLS:
            faces.append(conn[:, :PLANE_CELLS[ctype]])
    if not faces:
        return np.zeros((0, 3), dtype=np.int64)
    planar = all(t in PLANE_CELLS for t in cells)
    tris = []
    for f in faces:  # split each face (n, 3 or 4) into triangles
        tris.append(f[:, [0, 1, 2]])
        if f.shape[1] == 4:
            tris.append(f[:, [0, 2, 3]])
    if planar:
        return np.vstack(tris).astype(np.int64)
    # boundary: a face (by its sorted corners) that appears once
    keyed = [(np.sort(f, axis=1), f) for f in faces]
    width = 4
    allkeys = np.vstack([np.pad(k, ((0, 0), (0, width - k.shape[1])), constant_values=-1) for k, _ in keyed])
    _, inv, counts = np.unique(allkeys, axis=0, return_inverse=True, return_counts=True)
    once = counts[inv.ravel()] == 1
    out, start = [], 0
    for _, f in keyed:
        sel = once[start:start + f.shape[0]]
        start += f.shape[0]
        g = f[sel]
        out.append(g[:, [0, 1, 2]])
        if g.shape[1] == 4:
            out.append(g[:, [0, 2, 3]])
    return np.vstack(out).astype(np.int64)


def _nodes(sid: SID) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """(positions (n, 3) [m, body axes], basis (n, 3, nq), mesh node count, triangles): the mesh
    points where the SID has them, then its interface nodes."""
    n = sid.nq
    labels = list(sid.frames)
    ipos = np.array([np.asarray(sid.frames[lb].origin.M0, float).reshape(3) for lb in labels]).reshape(-1, 3)
    iphi = np.array([np.asarray(sid.frames[lb].phi.M0, float) for lb in labels]).reshape(-1, 3, n)
    disp = (sid.fields or {}).get("displacement")
    if sid.mesh is None or disp is None:
        return ipos, iphi, 0, np.zeros((0, 3), dtype=np.int64)
    pts = np.asarray(sid.mesh["points"], dtype=float)
    pts3 = np.zeros((pts.shape[0], 3))
    pts3[:, :pts.shape[1]] = pts
    mpos = pts3 - body_origin(sid)
    mphi = np.asarray(disp, dtype=float).transpose(1, 2, 0)  # (npoints, 3, nq)
    tris = surface_triangles(sid.mesh.get("cells") or {})
    return np.vstack([mpos, ipos]), np.concatenate([mphi, iphi]), pts.shape[0], tris


def body_arrays(sid: SID) -> dict[str, np.ndarray]:
    """Every array of the file that the SID alone gives (see the module docstring)."""
    inv = invariants(sid)
    pos, phi, nmesh, tris = _nodes(sid)
    labels = list(sid.frames)
    n = sid.nq
    width = max([len(s) for s in labels + list(sid.mode_names or sid.refmod.ielastq)] + [1])
    out = {
        "format": np.array(FORMAT), "version": np.array(VERSION),
        "referencePositions": pos.reshape(-1), "modeBasis": phi.reshape(-1, n),
        "dampingMatrixReduced": np.asarray(sid.De.M0, dtype=float).copy(),
        **inv,
        "triangleMesh": tris,
        "mesh_node_count": np.array(nmesh),
        "interface_labels": np.array(labels, dtype=f"<U{width}"),
        "interface_nodes": np.arange(nmesh, nmesh + len(labels), dtype=np.int64),
        "interface_psi": np.array([np.asarray(sid.frames[lb].psi.M0, float) for lb in labels]).reshape(-1, 3, n),
        "frequencies_hz": np.asarray(sid.frequencies_hz if sid.frequencies_hz is not None else np.full(n, np.nan), float),
        "mode_names": np.array(list(sid.mode_names or sid.refmod.ielastq), dtype=f"<U{width}"),
        "frame_type": np.array(sid.frame_type),
        "body_origin": body_origin(sid),
        "note": np.array("written by flexsid from a SID; no geometric stiffening (Exudyn's object has none); "
                         "interface nodes are massless extra nodes"),
    }
    return out


# ------------------------------------------------------------------------------------------
# from a model: the FE matrices on the mesh points and the tie sets
# ------------------------------------------------------------------------------------------

def model_arrays(sid: SID, model) -> dict[str, np.ndarray]:
    """The FE part of the file: M, K on the mesh points' translation DOFs (CSR, node by node), the
    mode basis on them, the tie sets of the interface nodes. The mode basis is rebuilt from the
    model (reducer.basis) so that it is the one the SID was reduced with."""
    import scipy.sparse as sp

    if model.family in ROTATION_FAMILIES:
        raise InputError(f"is a {model.family} model, whose nodes have rotational DOFs: Exudyn's "
                         "ObjectFFRFreducedOrder carries three translations per node, so a beam's node rotations "
                         "and rotary inertia cannot be exported; export a solid or plane-stress model")
    pd = np.asarray(model.point_dofs)
    ncomp = 3 if model.dim == 3 else 2
    if np.any(pd[:, ncomp:] >= 0):
        raise InputError("has mesh points with rotational DOFs: Exudyn's ObjectFFRFreducedOrder carries three "
                         "translations per node")
    dofs = pd[:, :ncomp].reshape(-1)
    if np.any(dofs < 0):
        raise InputError("has mesh points without a DOF in every direction; Exudyn's FEMinterface needs all")
    M = sp.csr_matrix(model.M)[dofs][:, dofs].tocsr()
    K = sp.csr_matrix(model.K)[dofs][:, dofs].tocsr()
    out = {}
    for name, X in (("full_mass", M), ("full_stiffness", K)):
        X.sort_indices()
        out.update({f"{name}_data": X.data.astype(float), f"{name}_indices": X.indices.astype(np.int64),
                    f"{name}_indptr": X.indptr.astype(np.int64), f"{name}_shape": np.array(X.shape, dtype=np.int64)})
    disp = np.asarray(sid.fields["displacement"], dtype=float)  # (nq, npoints, 3), the basis on the points
    out["full_mode_basis"] = disp[:, :, :ncomp].transpose(1, 2, 0).reshape(-1, sid.nq)
    out["full_dofs_per_node"] = np.array(ncomp)
    pts = np.zeros((pd.shape[0], 3))
    pts[:, :ncomp] = np.asarray(model.mesh_points, dtype=float)[:, :ncomp]
    out["full_node_positions"] = pts - body_origin(sid)
    ties = getattr(model.fe, "ties", {}) or {}
    nodes, weights, offsets = [], [], [0]
    for label in sid.frames:
        tie = ties.get(label)
        ids = np.asarray(getattr(tie, "nodes", []), dtype=np.int64)
        w = np.asarray(getattr(tie, "weights", []), dtype=float)
        if ids.size != w.size:
            ids, w = ids[:0], w[:0]
        nodes.append(ids)
        weights.append(w)
        offsets.append(offsets[-1] + ids.size)
    out["tie_nodes"] = np.concatenate(nodes) if nodes else np.zeros(0, dtype=np.int64)
    out["tie_weights"] = np.concatenate(weights) if weights else np.zeros(0)
    out["tie_offsets"] = np.array(offsets, dtype=np.int64)
    rigid = [lb for lb in sid.frames if getattr(ties.get(lb), "kind", "") == "rigid"]
    out["note"] = np.array((
        f"; full_mass / full_stiffness are the mesh's own matrices: the rigid ties of {', '.join(rigid)} "
        "(constraints between mesh points) are not in them" if rigid else
        "; full_mass / full_stiffness are the mesh's own matrices (no tie constrains the mesh)"))
    return out


def _save(arrays: dict, path) -> Path:
    with atomic_open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return Path(path)


def write_exudyn(sid: SID, path) -> Path:
    """Write the body of ``sid`` for Exudyn (module docstring) to ``path`` atomically."""
    return _save(body_arrays(sid), path)


def write_exudyn_model(sid: SID, model, path) -> Path:
    """Write the body with the FE matrices of ``model`` (the model ``sid`` was reduced from)."""
    if sid.fields is None or "displacement" not in sid.fields:
        raise InputError("the SID has no full-field shapes to export with the model")
    fe = model_arrays(sid, model)
    arrays = body_arrays(sid)
    note = str(arrays["note"]) + str(fe["note"])
    arrays.update(fe)
    arrays["note"] = np.array(note)
    return _save(arrays, path)


# ------------------------------------------------------------------------------------------
# reading back (flexsid export --check, flexsid info)
# ------------------------------------------------------------------------------------------

REQUIRED = EXUDYN_KEYS + ("format", "version", "mesh_node_count", "interface_labels", "interface_nodes",
                          "interface_psi")


def load_arrays(path) -> dict[str, np.ndarray]:
    """The arrays of an exudyn body file, checked for keys and shapes; one InputError line otherwise."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"cannot be read as an Exudyn body file (.npz): {exc}", file=str(path)) from None
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise InputError(f"lacks {', '.join(missing)}: not a flexsid Exudyn body file", file=str(path))
    if str(data["format"]) != FORMAT or int(data["version"]) != VERSION:
        raise InputError(f"format is {str(data['format'])!r} version {int(data['version'])}, expected "
                         f"{FORMAT!r} version {VERSION}", file=str(path), field="format")
    B = data["modeBasis"]
    if B.ndim != 2 or B.shape[0] % 3 or data["referencePositions"].shape != (B.shape[0],):
        raise InputError(f"modeBasis {B.shape} and referencePositions {data['referencePositions'].shape} do not "
                         "fit (3 n, nq) and (3 n,)", file=str(path), field="modeBasis")
    n = B.shape[1]
    want = {"massMatrixReduced": (n, n), "stiffnessMatrixReduced": (n, n), "dampingMatrixReduced": (n, n),
            "inertia": (3, 3), "centerOfMass": (3,), "mPsiTildePsi": (3 * n, n), "mPsiTildePsiTilde": (3 * n, 3 * n),
            "mPhitTPsi": (3, n), "mPhitTPsiTilde": (3, 3 * n), "mXRefTildePsi": (3, n),
            "mXRefTildePsiTilde": (3, 3 * n), "interface_psi": (data["interface_labels"].size, 3, n)}
    for key, shape in want.items():
        if data[key].shape != shape or not np.all(np.isfinite(data[key])):
            raise InputError(f"has shape {data[key].shape} or non-finite values, expected {shape}", file=str(path),
                             field=key)
    nodes = data["interface_nodes"]
    if nodes.shape != data["interface_labels"].shape or np.any(nodes < 0) or np.any(nodes >= B.shape[0] // 3):
        raise InputError("must name one node (0 <= i < n) per interface label", file=str(path), field="interface_nodes")
    return data


def sid_from_arrays(data: dict, source: str = "") -> SID:
    """A SID of what the file holds: refmod, J0, mdCM (M0, M1), Ct0, Cr0, Me, Ke, De, Gr, Ge (from the
    mass integrals), Oe0 and the mass part of Oe.M1, the interface nodes (origin, phi, psi) and the
    side group inertia A (from mPsiTildePsiTilde); no geometric stiffening, no stresses."""
    B = data["modeBasis"]
    n = B.shape[1]
    m = float(data["mass"])
    # A_kl = (tr(B_kl) / 2 I - B_kl)^T from B_kl = tr(A_kl) I - A_kl^T
    Bt = data["mPsiTildePsiTilde"].reshape(n, 3, n, 3)  # [k, c, l, f]
    trB = np.einsum("kclc->kl", Bt)
    A = 0.5 * trB[None, None] * np.eye(3)[:, :, None, None] - np.einsum("kclf->fckl", Bt)
    # P_l = tr(X_l) / 2 I - X_l from X_l[c, f] = delta_cf tr P_l - P_l[c, f]
    X = data["mXRefTildePsiTilde"].reshape(3, n, 3).transpose(1, 0, 2)  # [l, c, f]
    P = 0.5 * np.trace(X, axis1=1, axis2=2)[:, None, None] * np.eye(3) - X
    trP = np.trace(P, axis1=1, axis2=2)
    Gr = (-2 * (P - trP[:, None, None] * np.eye(3))).transpose(1, 0, 2).reshape(3, 3 * n)
    J1 = (2 * trP[:, None, None] * np.eye(3) - P - P.transpose(0, 2, 1)).transpose(1, 2, 0)
    Cr1 = np.zeros((n, 3, n))
    for c, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        Cr1[:, c, :] = A[a, b].T - A[a, b]
    Ge = 2 * Cr1.transpose(0, 2, 1).reshape(n, 3 * n)
    from .sid import oe_matrices

    E = list(oe_matrices().values())
    Oe0 = np.stack([np.einsum("ab,kab->k", Ei, P) for Ei in E], axis=1)
    Oe1 = np.stack([np.einsum("ab,abkl->kl", Ei, A) for Ei in E], axis=1)
    ct0 = data["mPhitTPsi"].T
    cr0 = -data["mXRefTildePsi"].T
    pos = data["referencePositions"].reshape(-1, 3)
    frames = {}
    for i, (label, node) in enumerate(zip(data["interface_labels"], data["interface_nodes"])):
        phi0 = B[3 * node:3 * node + 3]
        psi0 = data["interface_psi"][i]
        ap1 = np.stack([skew(psi0[:, k]) for k in range(n)], axis=2) if n else np.zeros((3, 3, 0))
        frames[str(label)] = SIDNode(str(label), "body ref", Taylor.make(pos[node].reshape(3, 1), phi0[:, None, :]),
                                     Taylor.make(phi0, np.zeros((3, n, n))), Taylor.make(psi0, np.zeros((3, n, n))),
                                     Taylor.make(np.eye(3), ap1), Taylor.make(np.zeros((6, 1)), np.zeros((6, 1, n))))
    names = [str(s) for s in data.get("mode_names", [])] or [f"q{k + 1}" for k in range(n)]
    freq = data.get("frequencies_hz")
    return SID(
        refmod=Refmod(mass=m, nelastq=n, ielastq=names),
        frames=frames,
        mdCM=Taylor.make((m * data["centerOfMass"]).reshape(3, 1), ct0.T[:, None, :]),
        J=Taylor.make(data["inertia"], J1, symmetric=True),
        Ct=Taylor.make(ct0, np.zeros((n, 3, n))),
        Cr=Taylor.make(cr0, Cr1),
        Me=Taylor.make(data["massMatrixReduced"], nq=n, symmetric=True),
        Gr=Taylor.make(Gr, nq=n), Ge=Taylor.make(Ge, nq=n),
        Oe=Taylor.make(Oe0, Oe1),
        ksigma=Taylor.make(np.zeros((n, 1)), nq=n),
        Ke=Taylor.make(data["stiffnessMatrixReduced"], nq=n, symmetric=True),
        De=Taylor.make(data["dampingMatrixReduced"], nq=n, symmetric=True),
        frequencies_hz=None if freq is None else np.asarray(freq, float),
        mode_names=names,
        conventions={"frame_type": str(data.get("frame_type", "unknown")), "units": "SI (m, kg, s, N, rad)"},
        provenance={"source": "Exudyn body file (flexsid exudyn .npz)", "file": source,
                    "note": str(data.get("note", ""))},
        groups={GROUP_INERTIA: {"A": A}},
    )


def read_exudyn(path) -> SID:
    """Read an exudyn body file back as a SID (:func:`sid_from_arrays`); one InputError line if it is broken."""
    return sid_from_arrays(load_arrays(path), str(path))


register_format("exudyn", [".npz"], reader=read_exudyn, writer=write_exudyn, model_writer=write_exudyn_model,
                carries=CARRIES, description="Exudyn ObjectFFRFreducedOrder body (.npz: reduced matrices, mode "
                                             "basis at the nodes, every mass integral; with a model also full M, K)")

__all__ = ["CARRIES", "EXUDYN_KEYS", "FORMAT", "INVARIANT_KEYS", "VERSION", "body_arrays", "body_origin",
           "invariants", "load_arrays", "model_arrays", "moment_integrals", "read_exudyn", "sid_from_arrays",
           "surface_triangles", "write_exudyn", "write_exudyn_model"]
