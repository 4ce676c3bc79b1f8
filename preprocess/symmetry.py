"""Axial and bending subspaces of straight beams, so that eigen solves can look for one kind only.

A beam symmetric about its axis y = y0 has axial (symmetric: u even, v odd in y - y0) and bending
(antisymmetric: u odd, v even) motions that K and M never couple. For frame elements the
subspaces are the u DOFs and the (v, theta) DOFs. For 2D meshes the mirror image of every node
is found (a node at (x, 2 y0 - y)); the reflection S maps u -> u, v -> -v, theta -> -theta of the
mirror DOF, and P = (I + S)/2 (axial) or (I - S)/2 (bending) projects on a subspace. If a mesh is
not mirror symmetric, there is no split (``reflection`` returns None) and callers fall back to
sorting modes of the full problem by kind.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .fe_model import DOF_THETA, DOF_U, DOF_V, FEModel

SUBSPACES = ("axial", "bending")


def axis_y(model: FEModel) -> float:
    """The beam axis: the mean y of the named nodes (0 for frame elements)."""
    if not model.named_nodes:
        return 0.0
    return float(np.mean([n.position[1] for n in model.named_nodes.values()]))


def reflection(model: FEModel) -> sp.csr_matrix | None:
    """The signed permutation S (ndof x ndof) of the mirror image about the axis, or None."""
    cached = model.meta.get("_reflection", False)
    if cached is not False:
        return cached
    S = _build_reflection(model)
    model.meta["_reflection"] = S
    return S


def _build_reflection(model: FEModel) -> sp.csr_matrix | None:
    # imported here: scipy.spatial (with scipy.special) is 0.3 s of every command's start-up, and a
    # command that refuses its input must answer fast (tests/test_attack_inputs.py times it)
    from scipy.spatial import cKDTree

    y0 = axis_y(model)
    xy = model.dof_xy
    kind = model.dof_kind
    n = model.ndof
    scale = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1e-300)
    tol = 1e-9 * scale
    partner = np.full(n, -1, dtype=np.int64)
    master = np.zeros(n, dtype=bool)
    for nd in model.named_nodes.values():
        if nd.interface != "node":  # 2D reference nodes: extra DOFs sitting on mesh points
            master[nd.dofs] = True
    for k, is_master in ((DOF_U, False), (DOF_V, False), (DOF_THETA, False),
                         (DOF_U, True), (DOF_V, True), (DOF_THETA, True)):
        idx = np.flatnonzero((kind == k) & (master == is_master))
        if idx.size == 0:
            continue
        pts = xy[idx]
        mirrored = np.column_stack([pts[:, 0], 2 * y0 - pts[:, 1]])
        d, j = cKDTree(pts).query(mirrored, distance_upper_bound=tol)
        if np.any(~np.isfinite(d)):
            return None
        partner[idx] = idx[j]
    if np.any(partner < 0):
        return None
    sign = np.where(kind == DOF_U, 1.0, -1.0)
    S = sp.csr_matrix((sign, (np.arange(n), partner)), shape=(n, n))
    # the split is only valid if K and M commute with S (same mesh and properties on both sides)
    for A in (model.K, model.M):
        D = S @ A @ S.T - A
        if abs(D).max() > 1e-9 * abs(A).max():
            return None
    return S


def projector(model: FEModel, subspace: str):
    """A function x -> P x (x of shape (ndof,) or (ndof, k)) onto the axial or bending subspace,
    or None where the model has no such split."""
    if subspace not in SUBSPACES:
        raise ValueError(f"subspace must be one of {SUBSPACES}")
    if model.fe.line_elements and model.constraints is None:
        keep = (model.dof_kind == DOF_U) if subspace == "axial" else (model.dof_kind != DOF_U)
        keep = keep.astype(float)

        def p1(x):
            return x * (keep if x.ndim == 1 else keep[:, None])

        return p1
    S = reflection(model)
    if S is None:
        return None
    s = 1.0 if subspace == "axial" else -1.0

    def p2(x):
        return 0.5 * (x + s * (S @ x))

    return p2
