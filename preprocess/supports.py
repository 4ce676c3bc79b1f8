"""Supports in the frames of the paper, and the constrained system they leave.

- ``free``: nothing held; 3 planar rigid modes (x, y translation, rotation about z).
- ``cantilever``: clamped (u, v, theta) at the root node (tangent frame).
- ``simply-supported``: pinned (u, v) at the root, laterally held (v) at the tip, axially free
  there (chord frame).
- ``pinned``: a revolute support (u, v) at the root; one rigid mode, the rotation about it.
- ``custom``: any list of (node, DOFs) holds.

Root and tip default to the named nodes at the smallest and largest x. The rigid modes left by
a support are computed, not assumed: the planar rigid fields that satisfy every constraint.

Spatial models (``model.dim == 3``, DOFs ux, uy, uz, rx, ry, rz per named node): ``free`` leaves
6 rigid modes; ``cantilever`` holds the 6 DOFs of the root; ``pinned`` its 3 translations;
``simply-supported`` the root's translations, the tip's two translations normal to the root-tip
axis and the root's rotation about that axis (statically determinate: the spatial chord frame);
``custom`` any DOFs by name. The root is the first named node and the tip the named node farthest
from it, unless given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from flexsid.errors import InputError, NumericalError

from .connectivity import component_labels
from .constraints import Reduction, build_reduction, dof_constraints, stack
from .fe_model import DOF_NAMES, SPATIAL_DOF_NAMES, FEModel
from .linalg import Factorization

SUPPORT_KINDS = ("free", "cantilever", "simply-supported", "pinned", "custom")
RIGID_NAMES = ("translation x", "translation y", "rotation z")
RIGID_NAMES_3D = ("translation x", "translation y", "translation z", "rotation x", "rotation y", "rotation z")


@dataclass
class Support:
    """Which DOFs of which named nodes are held: ``holds`` = [(label, ("u", "v", ...)), ...]."""

    kind: str
    holds: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)
    # spatial holds along a direction: (label, "translation" | "rotation", unit vector (3,)); the
    # component of the node's translation or rotation along the vector is held
    directed: list[tuple[str, str, tuple[float, float, float]]] = field(default_factory=list)

    def describe(self) -> str:
        parts = [f"{n}: {','.join(d)}" for n, d in self.holds]
        parts += [f"{n}: {what} along ({', '.join(f'{c:.4g}' for c in v)})" for n, what, v in self.directed]
        return self.kind + (" (" + "; ".join(parts) + ")" if parts else "")

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "holds": [[n, list(d)] for n, d in self.holds]}
        if self.directed:
            out["directed_holds"] = [[n, what, [float(c) for c in v]] for n, what, v in self.directed]
        return out

    @property
    def labels(self) -> list[str]:
        """The named nodes the support holds, in order, each once."""
        return list(dict.fromkeys([n for n, _ in self.holds] + [n for n, _, _ in self.directed]))


def end_nodes(model: FEModel) -> tuple[str, str]:
    """Labels of the root and tip named nodes: planar, those at the smallest and the largest x;
    spatial, the first named node and the named node farthest from it."""
    labels = list(model.named_nodes)
    if model.dim == 3:
        if not labels:
            raise InputError("has no named nodes: a support needs one (add [nodes] to the model file)",
                             file=model.source, field="nodes")
        p = np.array([model.named_nodes[k].position for k in labels], dtype=float)
        return labels[0], labels[int(np.argmax(np.linalg.norm(p - p[0], axis=1)))]
    xs = np.array([model.named_nodes[k].position[0] for k in labels])
    return labels[int(np.argmin(xs))], labels[int(np.argmax(xs))]


def make_support(model: FEModel, kind: str, root: str | None = None, tip: str | None = None,
                 holds=None) -> Support:
    """The support ``kind`` at ``root``/``tip`` (default: end nodes), or custom ``holds``.

    Parameters
    ----------
    model : FEModel
        The model whose named nodes are held.
    kind : str
        One of ``SUPPORT_KINDS``.
    root, tip : str, optional
        Named nodes of the root and the tip (default: the end nodes along x).
    holds : list, optional
        For "custom": [(label, ("u", "v", "theta"))] the held DOFs per node.
    """
    if kind not in SUPPORT_KINDS:
        raise InputError(f"must be one of {', '.join(SUPPORT_KINDS)}, got {kind!r}", field="support")
    if model.dim == 3:
        return _spatial_support(model, kind, root, tip, holds)
    r0, t0 = end_nodes(model)
    root = str(root) if root is not None else r0
    tip = str(tip) if tip is not None else t0
    if kind == "free":
        return Support("free")
    if kind == "cantilever":
        return Support(kind, [(root, ("u", "v", "theta"))])
    if kind == "simply-supported":
        return Support(kind, [(root, ("u", "v")), (tip, ("v",))])
    if kind == "pinned":
        return Support(kind, [(root, ("u", "v"))])
    out = []
    for label, dofs in holds or []:
        dofs = (dofs,) if isinstance(dofs, str) else tuple(dofs)
        for d in dofs:
            if d not in DOF_NAMES:
                raise InputError(f"must name DOFs among {', '.join(DOF_NAMES)}, got {d!r}", field=f"support.{label}")
        out.append((str(label), dofs))
    return Support("custom", out)


def _spatial_support(model: FEModel, kind: str, root, tip, holds) -> Support:
    """The support ``kind`` of a spatial model (module docstring)."""
    if kind == "free":
        return Support("free")
    if kind == "custom":
        out = []
        for label, dofs in holds or []:
            dofs = (dofs,) if isinstance(dofs, str) else tuple(dofs)
            for d in dofs:
                if d not in SPATIAL_DOF_NAMES:
                    raise InputError(f"must name DOFs among {', '.join(SPATIAL_DOF_NAMES)}, got {d!r}",
                                     field=f"support.{label}")
            out.append((str(label), dofs))
        return Support("custom", out)
    r0, t0 = end_nodes(model)
    root = str(root) if root is not None else r0
    tip = str(tip) if tip is not None else t0
    if kind == "cantilever":
        return Support(kind, [(root, SPATIAL_DOF_NAMES)])
    if kind == "pinned":
        return Support(kind, [(root, SPATIAL_DOF_NAMES[:3])])
    # simply-supported: the root-tip axis e; the tip held normal to e, the root's rotation about e
    pr = np.asarray(model.node(root, field="--root").position, dtype=float)
    pt = np.asarray(model.node(tip, field="--tip").position, dtype=float)
    e = pt - pr
    length = float(np.linalg.norm(e))
    if not length > 0:
        raise InputError(f"root {root!r} and tip {tip!r} sit at one point: a simply-supported body needs "
                         "two distinct nodes", field="--root/--tip")
    e = e / length
    axis = int(np.argmax(np.abs(e)))
    if abs(abs(e[axis]) - 1.0) < 1e-12:  # along a coordinate axis: hold coordinate DOFs
        others = tuple(SPATIAL_DOF_NAMES[a] for a in range(3) if a != axis)
        return Support(kind, [(root, SPATIAL_DOF_NAMES[:3] + (SPATIAL_DOF_NAMES[3 + axis],)), (tip, others)])
    a = np.eye(3)[int(np.argmin(np.abs(e)))]
    n1 = np.cross(e, a)
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(e, n1)
    directed = [(tip, "translation", tuple(float(c) for c in n1)), (tip, "translation", tuple(float(c) for c in n2)),
                (root, "rotation", tuple(float(c) for c in e))]
    return Support(kind, [(root, SPATIAL_DOF_NAMES[:3])], directed)


@dataclass
class ConstrainedSystem:
    """A model under a support: x = T y, reduced K and M, and the rigid modes left free."""

    model: FEModel
    support: Support
    reduction: Reduction
    K: sp.csr_matrix  # T^T K T
    M: sp.csr_matrix  # T^T M T
    rigid: np.ndarray  # (ndof, nr) rigid fields that satisfy every constraint, M-orthonormal
    rigid_names: list[str]

    @property
    def n_rigid(self) -> int:
        return self.rigid.shape[1]

    def factorization(self, sigma: float = 0.0, backend: str = "auto"):
        """The factorisation of K - sigma M, made once per (sigma, backend) and kept: eigen solves
        and static load cases under this support share it."""
        cache = self.__dict__.setdefault("_factorizations", {})
        key = (float(sigma), backend)
        if key not in cache:
            A = self.K if sigma == 0.0 else self.K - sigma * self.M
            cache[key] = Factorization(A, backend=backend, what="stiffness under " + self.support.describe()
                                       + ("" if sigma == 0.0 else f" shifted by sigma = {sigma:g}"))
        return cache[key]

    def rigid_reduced(self) -> np.ndarray:
        return self.reduction.restrict(self.rigid)


def support_constraints(model: FEModel, support: Support) -> sp.csr_matrix:
    """Rows G x = 0 of the support (the held DOFs of named nodes)."""
    names_of = SPATIAL_DOF_NAMES if model.dim == 3 else DOF_NAMES
    dofs = []
    for label, names in support.holds:
        node = model.node(label, field="support")
        dofs.extend(int(node.dofs[names_of.index(d)]) for d in names)
    G = dof_constraints(np.array(dofs, dtype=np.int64), model.ndof)
    if not support.directed:
        return G
    rows, cols, vals = [], [], []
    for i, (label, what, v) in enumerate(support.directed):
        node = model.node(label, field="support")
        d = node.dofs[:3] if what == "translation" else node.dofs[3:6]
        rows += [i] * 3
        cols += [int(c) for c in d]
        vals += [float(c) for c in v]
    D = sp.csr_matrix((vals, (rows, cols)), shape=(len(support.directed), model.ndof))
    return sp.vstack([G, D]).tocsr()


def check_connected(model: FEModel) -> None:
    """Refuse a model that falls apart (disconnected mesh parts, nodes of no element): the rigid
    motions of every part but one would be free and no support of the named nodes could hold them."""
    if model.meta.get("_connected"):
        return
    pairs = []
    if model.point_dofs is not None:  # the DOFs of one mesh point belong together (u and v of a
        pd = model.point_dofs  # straight frame element are uncoupled in K)
        for a, b in zip(range(pd.shape[1] - 1), range(1, pd.shape[1])):
            ok = (pd[:, a] >= 0) & (pd[:, b] >= 0)
            pairs.append((pd[ok, a], pd[ok, b]))
    groups = []
    if model.constraints is not None and model.constraints.shape[0]:
        groups.append(model.constraints)  # a tie joins the DOFs it weighs
    ncomp, labels = component_labels(model.ndof, patterns=[model.K], groups=groups, pairs=pairs)
    if ncomp > 1:
        sizes = np.bincount(labels)
        main = int(np.argmax(sizes))
        parts = []
        for c in [c for c in np.argsort(-sizes) if c != main][:3]:
            xy = model.dof_xy[labels == c].mean(axis=0)
            parts.append(f"{sizes[c]} DOFs around ({', '.join(f'{v:.4g}' for v in xy)}) m")
        more = f" and {ncomp - 4} more" if ncomp > 4 else ""
        motions = ("3 translations and 3 rotations each" if model.dim == 3
                   else "translation x, translation y, rotation z each")
        raise NumericalError(
            f"the stiffness is singular: the model falls apart into {ncomp} parts that no element or tie "
            f"connects; besides the main part: {'; '.join(parts)}{more}. Their rigid-body motions "
            f"({motions}) are free: connect the mesh or remove them",
            file=model.source)
    model.meta["_connected"] = True


def constrain(model: FEModel, support: Support) -> ConstrainedSystem:
    """Apply the interface ties and the support; compute the rigid modes that remain."""
    check_connected(model)
    G = stack(model.constraints, support_constraints(model, support), n=model.ndof)
    red = build_reduction(G, model.ndof)
    Kr = red.reduce_matrix(model.K)
    Mr = red.reduce_matrix(model.M)
    rigid, names = remaining_rigid_fields(model, G)
    return ConstrainedSystem(model, support, red, Kr, Mr, rigid, names)


def remaining_rigid_fields(model: FEModel, G: sp.csr_matrix) -> tuple[np.ndarray, list[str]]:
    """Rigid fields R c with G R c = 0, M-orthonormalised, and a readable name for each."""
    origin = _root_origin(model)
    R = model.rigid_fields(origin)
    nr = R.shape[1]
    if G.shape[0]:
        GR = np.asarray(G @ R)
        _, s, vt = sla.svd(GR, full_matrices=True)
        tol = 1e-9 * max(1.0, np.abs(GR).max())
        rank = int(np.sum(s > tol))
        C = vt[rank:].T if rank else np.eye(nr)  # no constraint touches a rigid motion: keep the named basis
    else:
        C = np.eye(nr)
    if nr == 6:
        C = _clean_spatial_basis(C)
        names = [_name_spatial(c, origin) for c in C.T]
    else:
        names = [_name_combination(c, origin) for c in C.T]
    Rf = R @ C
    if Rf.shape[1]:
        Mm = Rf.T @ (model.M @ Rf)
        L = np.linalg.cholesky(0.5 * (Mm + Mm.T))
        Rf = np.linalg.solve(L, Rf.T).T
        # a family whose K may hold rigid motions itself (assembled matrices with held DOFs already
        # removed) says so; elsewhere the rigid fields are exact (a prestressed K + K_G keeps them)
        keep = _strain_free(model, Rf) if getattr(model.fe, "rigid_by_energy", False) else None
        if keep is not None:
            Rf, names = Rf @ keep, [_name_spatial(c, origin) if nr == 6 else _name_combination(c, origin)
                                    for c in (C @ np.linalg.solve(L.T, keep)).T]
    return Rf, names


def _strain_free(model: FEModel, Rf: np.ndarray):
    """None when every M-orthonormal rigid field of ``Rf`` is free of strain energy (K Rf = 0 to
    round-off); else the orthonormal combinations (k, j) that are. A model of assembled matrices
    from which the FE code removed held DOFs has rigid fields that K resists: their Rayleigh
    quotients are of the order of its elastic ones, far above the round-off floor
    1e-10 x median(K_ii / M_ii) (exact rigid fields: 1e-16 of it)."""
    E = Rf.T @ (model.K @ Rf)
    d_k, d_m = model.K.diagonal(), model.M.diagonal()
    ok = d_m > 0
    if not ok.any():
        return None
    scale = float(np.median(np.abs(d_k[ok]) / d_m[ok]))
    lam, V = np.linalg.eigh(0.5 * (E + E.T))
    free = lam <= 1e-10 * scale
    return None if free.all() else V[:, free]


def _root_origin(model: FEModel):
    if model.dim == 3 and not model.named_nodes:
        return (0.0, 0.0, 0.0)
    root, _ = end_nodes(model)
    return tuple(model.named_nodes[root].position)


def _clean_spatial_basis(C: np.ndarray) -> np.ndarray:
    """The null-space basis C (6, k) of the spatial rigid motions, rotated so that each column is a
    single named motion where the space holds whole coordinate motions (a pinned root: the three
    rotations about it), else left as the SVD gave it."""
    k = C.shape[1]
    if k in (0, 6):
        return np.eye(6)[:, :k] if k == 6 else C
    P = C @ C.T  # projector onto the free rigid motions
    unit = [j for j in range(6) if abs(P[j, j] - 1.0) < 1e-9]
    if len(unit) == k:
        return np.eye(6)[:, unit]
    return C


def _name_spatial(c: np.ndarray, origin) -> str:
    c = np.where(np.abs(c) < 1e-9, 0.0, c)
    nz = np.flatnonzero(c)
    o = ", ".join(f"{v:g}" for v in origin)
    if nz.size == 1:
        k = int(nz[0])
        return RIGID_NAMES_3D[k] + (f" about ({o})" if k >= 3 else "")
    t, r = c[:3], c[3:]
    if np.linalg.norm(r) < 1e-12:
        return "translation along (" + ", ".join(f"{v:.3g}" for v in t / np.linalg.norm(t)) + ")"
    return "rigid motion (translation " + ", ".join(f"{v:.3g}" for v in t) + "; rotation " + ", ".join(
        f"{v:.3g}" for v in r) + f" about ({o}))"


def _name_combination(c: np.ndarray, origin) -> str:
    c = np.where(np.abs(c) < 1e-9, 0.0, c)
    nz = np.flatnonzero(c)
    if nz.size == 1:
        k = int(nz[0])
        return RIGID_NAMES[k] + (f" about ({origin[0]:g}, {origin[1]:g})" if k == 2 else "")
    if abs(c[2]) > 1e-12:
        # rotation about the point where the combined translation vanishes
        px = origin[0] - c[1] / c[2]
        py = origin[1] + c[0] / c[2]
        return f"rotation z about ({px:g}, {py:g})"
    return f"translation along ({c[0]:.3g}, {c[1]:.3g})"
