"""Modal stresses: section forces per mode at the named nodes and along the body, stress fields.

Planar bodies (frame1d, plane2d), the paper's sign convention (the family's ``section_forces``):
force and moment on the part x^- of a cut from the part x^+; N tension positive, M = EI v'' for a
beam, Q with dM/dx = -Q. Per unit q_j [N, N m]. Node sigma rows (Fx, Fy, Fz, Mx, My, Mz) =
(N, Q, 0, 0, 0, M), taken from the element to the right of the node (to the left at the last node).

Space frames (frame3d): rows (N, Qy, Qz, T, My, Mz) [N, N m per unit q] in the member's local axes,
the force and moment on the part of the member before the cut (towards its ``from`` node) from
the part after it (docs/frame3d.md: N = EA u', T = GJ rx', Mz = EI_z v'', My = -EI_y w''); at a
named node from the element after it in the first member that starts there, else from the last
element of the first member that ends there.

Solids (solid3d): Voigt stresses (xx, yy, zz, yz, xz, xy) [Pa per unit q] in model axes: at a
named node the mean over the points it is tied to (the tie's area weights) of the nodal
stresses; at a named stress point evaluated inside the cell that contains it. docs/sid.md.
"""

from __future__ import annotations

import numpy as np

from preprocess.fe_model import FEModel

SIGMA_CONVENTION = ("node sigma rows (Fx, Fy, Fz, Mx, My, Mz) = (N, Q, 0, 0, 0, M) per unit q: section force "
                    "and moment on the part x- of a cut from the part x+ (tension +, M = EI v''), from the "
                    "element right of the node (left at the last node); M0 = 0 (no pre-stress)")
SIGMA_CONVENTION_FRAME3D = (
    "node sigma rows (N, Qy, Qz, T, My, Mz) per unit q [N, N m], member local axes: force and moment on the "
    "part of the member before the cut (towards its from node) from the part after it (tension +, "
    "Mz = EI_z v'', My = -EI_y w''), from the first element starting at the node (else the last one ending "
    "there); M0 = 0 (no pre-stress)")
SIGMA_CONVENTION_SOLID = (
    "node sigma rows (xx, yy, zz, yz, xz, xy) per unit q [Pa], model axes: Cauchy stress (Voigt), the "
    "area-weighted mean of the nodal stresses over the mesh points tied to the node; M0 = 0 (no pre-stress)")
FRAME3D_FORCES = ("N", "Qy", "Qz", "T", "My", "Mz")
VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")


def sigma_convention(model: FEModel) -> str:
    """The text of the node sigma rows of ``model``'s family (the SID convention ``sigma_convention``)."""
    if model.family == "frame3d":
        return SIGMA_CONVENTION_FRAME3D
    if model.family == "solid3d":
        return SIGMA_CONVENTION_SOLID
    if model.family == "matrices":
        return "node sigma zero: assembled matrices carry no element data to recover stresses from"
    return SIGMA_CONVENTION


def node_sigma(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    """{label: (6, nq)} modal section forces (beams) or stresses (solids) at every named node."""
    Se = np.asarray(Se, dtype=float).reshape(model.ndof, -1)
    if model.family == "frame3d":
        return _frame3d_node_sigma(model, Se)
    if model.family == "solid3d":
        return _solid_node_sigma(model, Se)
    if model.family == "matrices":  # no elements: no stress recovery (sigma_convention says so)
        return {label: np.zeros((6, Se.shape[1])) for label in model.named_nodes}
    labels = list(model.named_nodes)
    xq = np.array([model.named_nodes[k].position[0] for k in labels])
    sf = model.section_forces(Se, xq=xq, side="right")
    out = {}
    for i, label in enumerate(labels):
        s = np.zeros((6, Se.shape[1]))
        s[0], s[1], s[5] = sf["N"][i], sf["Q"][i], sf["M"][i]
        out[label] = s
    return out


def node_elements(model: FEModel) -> dict[str, tuple[int, str]]:
    """frame3d: {label: (element, end)} of the element whose section forces a named node takes:
    ``end`` "first" (the element starts at the node: the first member starting there) or "last"
    (the last element of the first member ending there); nodes on no member are left out."""
    fe = model.fe
    start = {int(m[0]): k for k, m in reversed(list(enumerate(fe.member_nodes)))}
    stop = {int(m[-1]): k for k, m in reversed(list(enumerate(fe.member_nodes)))}
    out = {}
    for i, label in enumerate(model.named_nodes):  # named nodes are mesh nodes 0 .. n-1 in file order
        if i in start:
            out[label] = (int(fe.first_element[start[i]]), "first")
        elif i in stop:
            out[label] = (int(fe.first_element[stop[i] + 1]) - 1, "last")
    return out


def _frame3d_node_sigma(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    fe = model.fe
    where = node_elements(model)
    labels = list(where)
    e = np.array([where[k][0] for k in labels], dtype=int)
    t = np.array([0.0 if where[k][1] == "first" else fe.L[where[k][0]] for k in labels])
    F = fe.element_end_forces(Se).reshape(fe.nel, 12, -1)
    S = fe.stations_forces(F, e, t, None) if labels else np.zeros((0, 6, Se.shape[1]))  # (n, 6, nq)
    out = {label: S[i].copy() for i, label in enumerate(labels)}
    for label in model.named_nodes:  # a node on no member carries no section force
        out.setdefault(label, np.zeros((6, Se.shape[1])))
    return {label: out[label] for label in model.named_nodes}


def _solid_node_sigma(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    ties = model.fe.ties
    if not ties:
        return {label: np.zeros((6, Se.shape[1])) for label in model.named_nodes}
    tied = [ties[label] for label in model.named_nodes if label in ties]
    at = np.unique(np.concatenate([np.asarray(t.nodes, dtype=np.int64) for t in tied])) if tied else np.zeros(0, int)
    P = model.fe.point_stress(Se, points=at)  # (nq, points of the ties, 6): the cells there only
    row = {int(p): i for i, p in enumerate(at)}
    out = {}
    for label in model.named_nodes:
        tie = ties.get(label)
        out[label] = (np.zeros((6, Se.shape[1])) if tie is None
                      else np.einsum("p,qpc->cq", np.asarray(tie.weights, float),
                                     P[:, [row[int(p)] for p in tie.nodes], :]))
    return out


def stations(model: FEModel) -> np.ndarray:
    """x of the element ends along the body [m]: frame nodes, or the vertex columns of a 2D mesh."""
    return model.fe.stations()


def element_end_forces(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    """Section forces (stations, nq) on both sides of every element end: x, N/Q/M_left/right, and
    the section stiffnesses EA, EI (stations,) where the model has a section (planar models)."""
    x = stations(model)
    out = {"x": x}
    if model.section is not None:  # section stiffnesses per station [N, N m^2], for F_n = EA (w1' + w2'^2/2)
        out["EA"] = np.full(x.size, model.material.youngs_modulus * model.section.area)
        out["EI"] = np.full(x.size, model.material.youngs_modulus * model.section.izz)
    both = getattr(model.fe, "section_forces_sides", None)  # both sides at once (plane2d: shared element forces)
    sides = both(Se, x) if both is not None else {s: model.section_forces(Se, xq=x, side=s) for s in ("left", "right")}
    for side in ("left", "right"):
        sf = sides[side]
        for k in ("N", "Q", "M"):
            out[f"{k}_{side}"] = np.asarray(sf[k]).reshape(x.size, -1)
    return out


def frame3d_end_forces(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    """frame3d: the section forces (ns, nq) on both sides of every mesh node of every member (a
    node shared by members once per member): member (ns,) int, s (ns,) [m] from the member's
    ``from`` node, xyz (ns, 3) [m, model axes], and N, Qy, Qz, T, My, Mz ``_left`` (the element
    before the station; at a member's first node the element after it) and ``_right`` (the
    element after; at its last node the one before) [N, N m per unit q], member local axes."""
    Se = np.asarray(Se, dtype=float).reshape(model.ndof, -1)
    fe = model.fe
    right, left = fe.section_forces(Se, side="right"), fe.section_forces(Se, side="left")
    out = {"member": np.asarray(right["member"], dtype=np.int64), "s": np.asarray(right["s"], dtype=float),
           "xyz": np.asarray(right["xyz"], dtype=float)}
    for k in FRAME3D_FORCES:
        out[f"{k}_left"] = np.asarray(left[k]).reshape(out["s"].size, -1)
        out[f"{k}_right"] = np.asarray(right[k]).reshape(out["s"].size, -1)
    return out


def section_force_group(model: FEModel, Se: np.ndarray) -> dict | None:
    """The SID side group ``section_forces`` (datasets and its text entries), None for models
    without section forces (solids). Planar: :func:`element_end_forces`; frame3d:
    :func:`frame3d_end_forces`."""
    if model.family == "frame3d":
        return {**frame3d_end_forces(model, Se), "index_order": "station, mode",
                "description": "section forces N, Qy, Qz [N], T, My, Mz [N m] per unit q at every element end of "
                               "every member (member, s along it, xyz), on each side; "
                               + SIGMA_CONVENTION_FRAME3D.split(" per unit q [N, N m], ", 1)[1]}
    if model.family in ("solid3d", "matrices"):
        return None
    return {**element_end_forces(model, Se), "index_order": "station, mode",
            "description": "section forces N, Q [N], M [N m] per unit q at the element ends, "
                           "on each side; " + SIGMA_CONVENTION.split(": ", 1)[1]}


def stress_point_group(model: FEModel, Se: np.ndarray) -> dict | None:
    """The SID side group ``stress_points``: labels (np,) str, xyz (np, 3) [m, model axes] and
    sigma (np, 6, nq) [Pa per unit q], Voigt (xx, yy, zz, yz, xz, xy), evaluated from the
    displacement gradient inside the cell that contains each point (``meta["stress_points"]``
    of a solid model, :func:`preprocess.mesh3d.read_stress_points`); None without stress points."""
    sp = (model.meta or {}).get("stress_points")
    if model.family != "solid3d" or not sp:
        return None
    sigma = cell_point_stress(model, Se, sp["block"], sp["cell"], sp["xi"])  # (nq, np, 6)
    return {"labels": list(sp["labels"]), "xyz": np.asarray(sp["xyz"], dtype=float),
            "sigma": np.ascontiguousarray(sigma.transpose(1, 2, 0)), "index_order": "point, component, mode",
            "description": "Cauchy stress (Voigt xx, yy, zz, yz, xz, xy) [Pa] per unit q at the named points, model "
                           "axes, from the displacement gradient inside the cell that contains each point"}


def cell_point_stress(model: FEModel, Se: np.ndarray, block, cell, xi) -> np.ndarray:
    """Stress (nq, np, 6) [Pa] (Voigt) of the fields Se (ndof, nq) at reference coordinates xi
    (np, 3) of cells ``cell`` (np,) of blocks ``block`` (np,) of a solid model: sigma = C eps(grad u)
    with grad u = sum_n u_n (dN_n/dxi J^-1) at each point (vectorised over the points of a block)."""
    from preprocess.solid3d import SolidMesh, _to_voigt, lame

    fe = model.fe
    mesh = fe.mesh
    Se = np.asarray(Se, dtype=float).reshape(model.ndof, -1)
    U = Se[: mesh.ndof].reshape(mesh.npoints, 3, -1)  # (npoints, 3, nq)
    block, cell, xi = np.asarray(block), np.asarray(cell), np.atleast_2d(np.asarray(xi, dtype=float))
    lam, mu = lame(fe.E, fe.nu)
    out = np.zeros((U.shape[2], block.size, 6))
    for ib in np.unique(block):
        b = mesh.blocks[int(ib)]
        k = np.flatnonzero(block == ib)
        conn = b.conn[cell[k]]  # (m, n)
        dN = b.cell.poly.grads(xi[k])  # (m, n, 3) dN/dxi
        J = np.einsum("mnj,mnk->mjk", mesh.points[conn], dN)  # dx_j / dxi_k
        G = np.einsum("mnk,mkj->mnj", dN, np.linalg.inv(J))  # dN/dx
        H = np.einsum("mnaq,mnb->qmab", U[conn], G)  # du_a/dx_b (nq, m, 3, 3)
        out[:, k, :] = _to_voigt(SolidMesh._stress_of(H, lam, mu))
    return out


def point_stresses(model: FEModel, Se: np.ndarray) -> np.ndarray | None:
    """Stresses at the mesh points [Pa per unit q], averaged over the cells that share a point:
    (nq, npoints, 3) plane-stress (sxx, syy, sxy) for plane2d, (nq, npoints, 6) Voigt (xx, yy, zz,
    yz, xz, xy) for solids; None for models without a stress field (the family's ``point_stress``)."""
    return model.fe.point_stress(Se)
