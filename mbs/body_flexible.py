"""Bodies of the floating frame of reference formulation, evaluated from their SID objects.

A body has the positions x = [r (3), p (4, Euler parameters), q (nq)] and the velocities
u = [v (3, inertial), omega (3, body axes), q_dot (nq)]; a rigid body is the case nq = 0
(``mbs.bodies_rigid``). :class:`BodyGroup` evaluates the mass matrix M(q) and the right-hand side
Q(x, u) of the SID's equations of motion (docs/sid.md#equations-of-motion, the translational row
multiplied by R; docs/mbs.md, "Coordinates and equations") with every object at the current q,
M0 + M1 q, for all bodies of equal nq at once (einsum, no Python loop over bodies or nodes).
``BodyData.without_stiffening`` removes the geometric first-order parts (Ct.M1, phi.M1, psi.M1,
ksigma.M1 and the geometric parts of Oe.M1 and Cr.M1) to show what they do.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import InputError
from flexsid.sid import OE_PAIRS, omega_products

from .rotations import cross, quat_to_matrix, skew


@dataclass
class NodeData:
    """One SID node frame: origin(q) = origin0 + origin1 q, phi(q), psi(q), AP(q), sigma(q).

    Shapes: origin0 (3,), origin1 (3, nq), phi0/psi0 (3, nq), phi1/psi1 (3, nq, nq), AP0 (3, 3),
    AP1 (3, 3, nq), sigma0 (6,), sigma1 (6, nq) (None where the SID has no sigma).
    """

    label: str
    origin0: np.ndarray
    origin1: np.ndarray
    phi0: np.ndarray
    phi1: np.ndarray
    psi0: np.ndarray
    psi1: np.ndarray
    AP0: np.ndarray
    AP1: np.ndarray
    sigma0: np.ndarray | None = None
    sigma1: np.ndarray | None = None

    @classmethod
    def rigid(cls, label: str, position, nq: int = 0) -> "NodeData":
        z3 = np.zeros((3, nq))
        return cls(label, np.asarray(position, dtype=float), z3, z3.copy(), np.zeros((3, nq, nq)), z3.copy(),
                   np.zeros((3, nq, nq)), np.eye(3), np.zeros((3, 3, nq)))


@dataclass
class BodyData:
    """The objects of one body as plain arrays (the SID's Taylor objects split into M0 and M1).

    mass; mdCM0 (3,), mdCM1 (3, nq): mdCM; J0 (3, 3), J1 (3, 3, nq); Ct0, Cr0 (nq, 3); Ct1, Cr1
    (nq, 3, nq); Me, Ke, De (nq, nq); Gr0 (3, nq, 3) = Gr.M0 as [a, k, c] (block k, column c);
    Gr1 (3, nq, 3, nq) or None; Ge0 (nq, nq, 3) = Ge.M0 as [j, l, c]; Ge1 or None;
    Oe0 (nq, 6), Oe1 (nq, 6, nq); ksigma0 (nq,), ksigma1 (nq, nq): ksigma. ``geometric`` holds the
    geometric (stiffening) parts of Cr.M1 and Oe.M1 where the SID states them. The SID's side
    groups, as ``mbs.sid_adapter`` read them (None where the SID has none): ``section_forces``
    (dataset -> array: stations x [m], N/Q/M_left/right per unit q (station, mode) [N, N m], EA [N]),
    the FE mesh (``mesh_points`` (n, 3) [m] in model coordinates, ``mesh_cells`` {meshio cell type:
    connectivity}), ``mode_fields`` (the SID's fields: full-field shapes on the mesh points per unit
    q, mode index first, e.g. "displacement" (nq, n, 3) [m], "rotation" (nq, n) [rad]) and
    ``mesh_origin`` (3,): the body frame origin in mesh coordinates [m].
    """

    name: str
    kind: str
    nq: int
    mass: float
    mdCM0: np.ndarray
    mdCM1: np.ndarray
    J0: np.ndarray
    J1: np.ndarray
    Ct0: np.ndarray
    Ct1: np.ndarray
    Cr0: np.ndarray
    Cr1: np.ndarray
    Me: np.ndarray
    Gr0: np.ndarray
    Gr1: np.ndarray | None
    Ge0: np.ndarray
    Ge1: np.ndarray | None
    Oe0: np.ndarray
    Oe1: np.ndarray
    ksigma0: np.ndarray
    ksigma1: np.ndarray
    Ke: np.ndarray
    De: np.ndarray
    nodes: dict[str, NodeData] = field(default_factory=dict)
    geometric: dict[str, np.ndarray] = field(default_factory=dict)
    # the SID says its model had no geometric stiffness (assembled matrices): no first-order terms
    no_geometric_stiffness: bool = False
    stiffening: bool = True
    source: str | None = None
    frequencies_hz: np.ndarray | None = None
    mode_names: list[str] | None = None
    section_forces: dict[str, np.ndarray] | None = None
    mesh_points: np.ndarray | None = None
    mesh_cells: dict[str, np.ndarray] | None = None
    mode_fields: dict[str, np.ndarray] | None = None
    mesh_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sigma_rows: tuple[str, ...] | None = None  # names of the 6 node sigma rows (the SID's sigma_convention)
    stress_points: dict[str, np.ndarray] | None = None  # side group stress_points: labels, xyz, sigma (np, 6, nq)
    # side group inertia: A[a, b, k, l] = int Phi_k,a Phi_l,b dm (3, 3, nq, nq), None where the SID has none;
    # ``second_order_inertia``: whether the equations use it (:meth:`with_second_order_inertia`)
    inertia2: np.ndarray | None = None
    second_order_inertia: bool = False

    @property
    def nx(self) -> int:
        return 7 + self.nq

    @property
    def nv(self) -> int:
        return 6 + self.nq

    def with_second_order_inertia(self, on: bool = True) -> "BodyData":
        """A copy whose equations use the second-order inertia of the side group ``inertia``
        (:func:`second_order_terms`); a body without the group is returned unchanged."""
        out = copy.copy(self)
        out.second_order_inertia = bool(on) and self.inertia2 is not None and self.nq > 0
        return out

    def without_stiffening(self) -> "BodyData":
        """A copy with the first-order geometric stiffening terms removed."""
        if not self.stiffening or self.nq == 0:
            out = copy.copy(self)
            out.stiffening = False
            return out
        out = copy.copy(self)
        out.stiffening = False
        n = self.nq
        out.Ct1 = np.zeros_like(self.Ct1)
        out.ksigma1 = np.zeros_like(self.ksigma1)
        for name in ("Oe", "Cr"):
            total = getattr(self, name + "1")
            geo = self.geometric.get(name)
            if geo is None:
                if name == "Cr" and not np.any(total + total.transpose(2, 1, 0)):
                    continue  # an antisymmetric Cr.M1 is all mass part
                raise InputError(f"has no geometric part of {name}.M1 (group 'stiffening'), so the "
                                 "stiffening terms cannot be switched off", file=self.source)
            setattr(out, name + "1", total - np.asarray(geo, dtype=float).reshape(total.shape))
        nodes = {}
        for label, nd in self.nodes.items():
            nd2 = copy.copy(nd)
            nd2.phi1 = np.zeros((3, n, n))
            nd2.psi1 = np.zeros((3, n, n))
            nodes[label] = nd2
        out.nodes = nodes
        return out


def second_order_terms(A: np.ndarray, oe_geometric: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(J2, Gr2): the second-order parts of J(q) and Gr(q) that make the equations conservative.

    From the second-order mass integrals A[a, b, k, l] = int Phi_k,a Phi_l,b dm (the side group
    ``inertia``), exactly: J(q) gains sum_kl J2[:, :, k, l] q_k q_l = int (Phi q)~^T (Phi q)~ dm,
    J2[a, b, k, l] = delta_ab tr A_kl - A[b, a, k, l], and Gr(q) gains Gr2 q, the rotational
    equation's 2 int (Phi q) x (omega x Phi q_dot) dm: Gr2[a, k, c, l] = 2 (delta_ac tr A_kl -
    A[a, c, k, l]). The modal equations' centrifugal term (the mass part of Oe.M1) is
    d/dq of 1/2 omega^T J2 omega; without J2 it has no counterpart in the rotational equation and
    the equations are not conservative.

    ``oe_geometric`` (nq, 6, nq), the geometric part of Oe.M1 (spin stiffening), adds its own
    counterpart the same way: the J2 whose 1/2 omega^T J2(q) omega = -1/2 sum_i Omega_i q^T Oe_i q
    (the inward shift of mass that stiffening stands for), and Gr2 += d/dt of it. Shapes: J2
    (3, 3, nq, nq), Gr2 (3, nq, 3, nq) as Gr1 of :class:`BodyData`."""
    A = np.asarray(A, dtype=float)
    tr = np.einsum("cckl->kl", A)
    eye = np.eye(3)
    J2 = eye[:, :, None, None] * tr[None, None] - A.transpose(1, 0, 2, 3)
    Gr2 = 2.0 * (eye[:, None, :, None] * tr[None, :, None, :] - A.transpose(0, 2, 1, 3))
    if oe_geometric is not None and np.any(oe_geometric):
        S = 0.5 * (oe_geometric + oe_geometric.transpose(2, 1, 0))  # (k, i, l), symmetric in k, l
        W = np.zeros((len(OE_PAIRS), 3, 3))  # omega^T W_i omega = Omega_i
        for i, (a, b) in enumerate(OE_PAIRS):
            W[i, a, b] += 0.5
            W[i, b, a] += 0.5
        Jg = -np.einsum("iab,kil->abkl", W, S)  # symmetric in (a, b) and in (k, l)
        J2 = J2 + Jg
        Gr2 = Gr2 + 2.0 * Jg.transpose(0, 2, 1, 3)  # d/dt (q^T Jg q) omega = 2 Jg[a, c, k, l] q_l qdot_k omega_c
    return J2, Gr2


def _stack(datas: list[BodyData], name: str) -> np.ndarray:
    return np.stack([np.asarray(getattr(d, name), dtype=float) for d in datas])


class BodyGroup:
    """Bodies of equal nq, stacked: arrays with a leading body axis (nb, ...)."""

    def __init__(self, datas: list[BodyData]):
        self.datas = datas
        self.nb = len(datas)
        self.nq = datas[0].nq
        if any(d.nq != self.nq for d in datas):
            raise ValueError("bodies of one group must have the same number of elastic coordinates")
        nq = self.nq
        self.nx = 7 + nq
        self.nv = 6 + nq
        self.m = np.array([d.mass for d in datas])
        for name in ("mdCM0", "mdCM1", "J0", "J1", "Ct0", "Ct1", "Cr0", "Cr1", "Me", "Gr0", "Ge0", "Oe0", "Oe1",
                     "ksigma0", "ksigma1", "Ke", "De"):
            setattr(self, name, _stack(datas, name))
        self.Gr1 = None
        if any(d.Gr1 is not None and np.any(d.Gr1) for d in datas):
            self.Gr1 = np.stack([d.Gr1 if d.Gr1 is not None else np.zeros((3, nq, 3, nq)) for d in datas])
        self.J2 = None
        if any(d.second_order_inertia for d in datas):
            terms = [second_order_terms(d.inertia2, d.geometric.get("Oe") if d.stiffening else None)
                     if d.second_order_inertia else
                     (np.zeros((3, 3, nq, nq)), np.zeros((3, nq, 3, nq))) for d in datas]
            self.J2 = np.stack([t[0] for t in terms])
            gr2 = np.stack([t[1] for t in terms])
            self.Gr1 = gr2 if self.Gr1 is None else self.Gr1 + gr2
        self.Ge1 = None
        if any(d.Ge1 is not None and np.any(d.Ge1) for d in datas):
            self.Ge1 = np.stack([d.Ge1 if d.Ge1 is not None else np.zeros((nq, nq, 3, nq)) for d in datas])
        self.has_elastic = nq > 0
        self.has_ct1 = bool(np.any(self.Ct1))
        self.has_oe1 = bool(np.any(self.Oe1))

    # ------------------------------------------------------------------------------------
    def objects(self, q: np.ndarray) -> dict:
        """The objects at q (nb, nq): mdCM, J, Ct, Cr, Oe, ksigma."""
        mdCM = self.mdCM0 + np.einsum("bak,bk->ba", self.mdCM1, q)
        J = self.J0 + np.einsum("bcak,bk->bca", self.J1, q)
        if self.J2 is not None:
            J = J + np.einsum("bcakl,bk,bl->bca", self.J2, q, q)
        Ct = self.Ct0 + np.einsum("bjak,bk->bja", self.Ct1, q) if self.has_ct1 else self.Ct0
        Cr = self.Cr0 + np.einsum("bjak,bk->bja", self.Cr1, q)
        Oe = self.Oe0 + np.einsum("bjik,bk->bji", self.Oe1, q) if self.has_oe1 else self.Oe0
        ksigma = self.ksigma0 + np.einsum("bjk,bk->bj", self.ksigma1, q)
        return {"mdCM": mdCM, "J": J, "Ct": Ct, "Cr": Cr, "Oe": Oe, "ksigma": ksigma}

    def evaluate(self, X: np.ndarray, U: np.ndarray, gravity: np.ndarray, load_factor: float = 1.0):
        """Mass matrices M (nb, nv, nv), right-hand sides Q (nb, nv), rotations R (nb, 3, 3).

        X (nb, nx), U (nb, nv), gravity (3,) inertial [m/s^2]; ``load_factor`` scales gravity.
        """
        nq = self.nq
        p = X[:, 3:7]
        w = U[:, 3:6]
        R = quat_to_matrix(p)
        nb, nv = self.nb, self.nv
        if nq:
            q, qd = X[:, 7:], U[:, 6:]
            ob = self.objects(q)
            mdCM, J, Ct, Cr, Oe = ob["mdCM"], ob["J"], ob["Ct"], ob["Cr"], ob["Oe"]
        else:
            mdCM, J = self.mdCM0, self.J0
        M = np.zeros((nb, nv, nv))
        m = self.m
        M[:, 0, 0] = m
        M[:, 1, 1] = m
        M[:, 2, 2] = m
        R_mdCM = _mv(R, mdCM)  # mdCM in inertial coordinates
        mst = -(skew(R_mdCM) @ R)  # R mdCM~^T = -(R mdCM)~ R
        M[:, :3, 3:6] = mst
        M[:, 3:6, :3] = mst.transpose(0, 2, 1)
        M[:, 3:6, 3:6] = J
        g = np.asarray(gravity, dtype=float) * load_factor
        gb = g @ R  # R^T g, (nb, 3)
        Q = np.empty((nb, nv))
        w_mdCM = cross(w, mdCM)
        ht_b = cross(w, w_mdCM)
        Jw = _mv(J, w)
        Q[:, :3] = m[:, None] * g[None, :]
        Q[:, 3:6] = cross(mdCM, gb) - cross(w, Jw)
        if nq:
            RCt = R @ Ct.transpose(0, 2, 1)  # R Ct^T (nb, 3, nq)
            M[:, :3, 6:] = RCt
            M[:, 6:, :3] = RCt.transpose(0, 2, 1)
            M[:, 3:6, 6:] = Cr.transpose(0, 2, 1)
            M[:, 6:, 3:6] = Cr
            M[:, 6:, 6:] = self.Me
            ctq = (qd[:, None, :] @ Ct)[:, 0, :]
            ht_b = ht_b + 2.0 * cross(w, ctq)
            Gr = self.Gr0 if self.Gr1 is None else self.Gr0 + np.einsum("bakcl,bl->bakc", self.Gr1, q)
            Q[:, 3:6] -= np.einsum("bakc,bk,bc->ba", Gr, qd, w)
            Ge = self.Ge0 if self.Ge1 is None else self.Ge0 + np.einsum("bjlcm,bm->bjlc", self.Ge1, q)
            Om = omega_products(w)
            Q[:, 6:] = (_mv(Ct, gb) - np.einsum("bjlc,bl,bc->bj", Ge, qd, w) - _mv(Oe, Om) - ob["ksigma"]
                        - _mv(self.Ke, q) - _mv(self.De, qd))
        Q[:, :3] -= _mv(R, ht_b)
        return M, Q, R

    def energy(self, X: np.ndarray, U: np.ndarray, M: np.ndarray, gravity: np.ndarray) -> dict:
        """Kinetic, elastic and gravitational energy per body (nb,) [J].

        Gravity: -g . (m r + R mdCM(q)) - 1/2 g_b . (Ct.M1 q) q (the second-order part that the
        self-weight stiffening term stands for).
        """
        q = X[:, 7:]
        R = quat_to_matrix(X[:, 3:7])
        kin = 0.5 * np.einsum("bi,bij,bj->b", U, M, U)
        ela = 0.5 * np.einsum("bj,bjk,bk->b", q, self.Ke, q)
        mdCM = self.mdCM0 + np.einsum("bak,bk->ba", self.mdCM1, q)
        g = np.asarray(gravity, dtype=float)
        gb = np.einsum("bji,j->bi", R, g)
        pot = -(self.m * (X[:, :3] @ g) + np.einsum("ba,ba->b", mdCM, gb))
        if self.has_ct1:
            pot = pot - 0.5 * np.einsum("bjak,bj,bk,ba->b", self.Ct1, q, q, gb)
        return {"kinetic": kin, "elastic": ela, "gravity": pot}


def _mv(A, v):
    return (A @ v[..., None])[..., 0]

