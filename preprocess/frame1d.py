"""Planar frame element on scikit-fem: axial (linear P1) + Euler-Bernoulli bending (Hermite cubic).

A straight beam along the model x axis, u (axial), v (lateral) and theta = v' per node, global
DOF index ``3 * node + {0, 1, 2}``. Consistent mass rho A (u^2 + v^2) (optional rotary inertia
rho I v'^2). Geometric stiffness for a normal force N(x): K_G = int N w' dw' dx, the
linearisation of the strain u' - y v'' + v'^2 / 2 of the paper's eq. (6).

Section-force sign convention (the paper's, eqs. 3-7): force and moment acting on the part
x^- of a cut from the part x^+: N = EA u' (tension +), M = EI v'', Q = -EI v''' (so that
dM/dx = -Q is the lateral equilibrium of a beam without distributed load).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementLineHermite, ElementLineP1, LinearForm, MeshLine

from flexsid.errors import InputError

from .fe_model import DOF_THETA, DOF_U, DOF_V, FEModel, NamedNode

INTORDER = 6  # exact for the Hermite mass (degree 6) and every form below on straight elements


@BilinearForm
def _axial_stiffness(u, v, w):
    return w.EA * u.grad[0] * v.grad[0]


@BilinearForm
def _axial_mass(u, v, w):
    return w.rhoA * u * v


@BilinearForm
def _bending_stiffness(u, v, w):
    return w.EI * u.hess[0, 0] * v.hess[0, 0]


@BilinearForm
def _bending_mass(u, v, w):
    return w.rhoA * u * v + w.rhoI * u.grad[0] * v.grad[0]


@BilinearForm
def _geometric(u, v, w):
    return w.N * u.grad[0] * v.grad[0]


@LinearForm
def _line_load(v, w):
    return w.q * v


def axial_grid(length: float, stations: list[float], elements: int) -> np.ndarray:
    """Node coordinates in [0, length] holding every station, ``elements`` elements in all,
    shared over the segments between stations in proportion to their length (at least 1 each)."""
    pts = np.unique(np.concatenate([[0.0, length], np.asarray(stations, float)]))
    pts = pts[(pts >= 0) & (pts <= length)]
    seg = np.diff(pts)
    n_seg = np.maximum(1, np.round(elements * seg / length).astype(int))
    xs = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(pts[:-1], pts[1:], n_seg)]
    return np.concatenate(xs + [[length]])


def build_frame1d(spec) -> FEModel:
    """Assemble the frame model of a ``family = "frame1d"`` model spec."""
    d = spec.discretisation
    elements = d.number("elements", 40, integer=True, positive=True)
    rotary = d.boolean("rotary_inertia", False)
    d.finish()
    L = spec.length
    E, rho = spec.material.youngs_modulus, spec.material.density
    A, I = spec.section.area, spec.section.izz
    for ns in spec.nodes:
        if ns.y not in (0.0, None):
            raise InputError("must be 0 for a frame1d model (the beam axis is y = 0)", file=spec.file, field=f"nodes.{ns.label}.y")
        if ns.set is not None:
            raise InputError("is only for family = 'mesh'", file=spec.file, field=f"nodes.{ns.label}.set")
    x = axial_grid(L, [n.x for n in spec.nodes], elements)
    return assemble_frame1d(
        x, E=E, rho=rho, A=A, I=I, rotary_inertia=rotary,
        named={n.label: n.x for n in spec.nodes}, name=spec.name, source=spec.file,
        material=spec.material, section=spec.section,
    )


def assemble_frame1d(x, *, E, rho, A, I, rotary_inertia=False, named=None, name="beam", source="<memory>",
                     material=None, section=None) -> FEModel:
    """Frame model on the node coordinates ``x`` (m, strictly increasing)."""
    from .fe_model import Material, Section

    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError("a frame1d mesh needs at least 2 nodes", file=source, field="discretisation")
    h = np.diff(x)
    if np.any(h <= 0):
        bad = int(np.flatnonzero(h <= 0)[0])
        raise InputError(
            f"element {bad} has zero or negative length ({h[bad]:.3g} m): nodes must be strictly increasing",
            file=source, field="discretisation",
        )
    mesh = MeshLine(x)
    ab = Basis(mesh, ElementLineP1(), intorder=INTORDER)
    hb = Basis(mesh, ElementLineHermite(), intorder=INTORDER)
    nn = x.size
    Kax = _axial_stiffness.assemble(ab, EA=E * A)
    Max = _axial_mass.assemble(ab, rhoA=rho * A)
    Kb = _bending_stiffness.assemble(hb, EI=E * I)
    Mb = _bending_mass.assemble(hb, rhoA=rho * A, rhoI=rho * I if rotary_inertia else 0.0)

    # node-wise ordering [u, v, theta]: permutation from the stacked (axial, bending) order
    perm = np.column_stack([ab.nodal_dofs[0], ab.N + hb.nodal_dofs[0], ab.N + hb.nodal_dofs[1]]).ravel()
    K = sp.block_diag([Kax, Kb], format="csr")[perm][:, perm].tocsr()
    M = sp.block_diag([Max, Mb], format="csr")[perm][:, perm].tocsr()
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)

    dof_kind = np.tile([DOF_U, DOF_V, DOF_THETA], nn)
    dof_xy = np.column_stack([np.repeat(x, 3), np.zeros(3 * nn)])
    named_nodes = {}
    for label, xn in (named or {}).items():
        j = int(np.argmin(np.abs(x - xn)))
        named_nodes[str(label)] = NamedNode(str(label), np.array([x[j], 0.0]), np.arange(3 * j, 3 * j + 3), "node")

    EA, EI = E * A, E * I

    def split(u):
        """stacked-order axial and bending vectors from node-wise u (ndof,) or (ndof, k)."""
        us = u[perm] if u.ndim == 1 else u[perm, :]
        return us[: ab.N], us[ab.N:]

    def geometric_stiffness(u=None, normal_force=None):
        """K_G (ndof x ndof) for the normal force of the axial field of u, or of normal_force(x) [N]."""
        if normal_force is not None:
            N = np.asarray(normal_force(hb.global_coordinates().value[0]), dtype=float) * np.ones_like(hb.dx)
        else:
            ua, _ = split(np.asarray(u, dtype=float))
            N = EA * ab.interpolate(ua).grad[0]
        Kg_b = _geometric.assemble(hb, N=N)
        Z = sp.csr_matrix((ab.N, ab.N))
        return sp.block_diag([Z, Kg_b], format="csr")[perm][:, perm].tocsr()

    def line_load(direction, q):
        """Consistent load vector of a line load q(x) [N/m] along x (direction 0) or y (1)."""
        out = np.zeros(3 * nn)
        if direction == 0:
            f = _line_load.assemble(ab, q=q(ab.global_coordinates().value[0]) * np.ones_like(ab.dx))
            out[inv[np.arange(ab.N)]] = f
        elif direction == 1:
            f = _line_load.assemble(hb, q=q(hb.global_coordinates().value[0]) * np.ones_like(hb.dx))
            out[inv[ab.N + np.arange(hb.N)]] = f
        else:
            raise ValueError("direction must be 0 (x) or 1 (y)")
        return out

    def fields_at(u, xq):
        """Beam fields at stations xq for u (ndof,) or (ndof, k): dict of u, v, v', u', v'', v''' ."""
        u = np.asarray(u, dtype=float)
        one = u.ndim == 1
        U = u.reshape(3 * nn, -1)
        xq = np.atleast_1d(np.asarray(xq, dtype=float))
        e = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, nn - 2)
        he = h[e][:, None]
        s = ((xq - x[e]) / h[e])[:, None]
        ua, ub = U[3 * e], U[3 * e + 3]
        w1, t1, w2, t2 = U[3 * e + 1], U[3 * e + 2], U[3 * e + 4], U[3 * e + 5]
        out = {
            "u": (1 - s) * ua + s * ub,
            "du": (ub - ua) / he,
            "v": (1 - 3 * s**2 + 2 * s**3) * w1 + he * (s - 2 * s**2 + s**3) * t1
            + (3 * s**2 - 2 * s**3) * w2 + he * (-(s**2) + s**3) * t2,
            "dv": ((-6 * s + 6 * s**2) * w1 + he * (1 - 4 * s + 3 * s**2) * t1
                   + (6 * s - 6 * s**2) * w2 + he * (-2 * s + 3 * s**2) * t2) / he,
            "d2v": ((-6 + 12 * s) * w1 + he * (-4 + 6 * s) * t1 + (6 - 12 * s) * w2 + he * (-2 + 6 * s) * t2) / he**2,
            "d3v": (12 * w1 + 6 * he * t1 - 12 * w2 + 6 * he * t2) / he**3,
        }
        if one:
            out = {k: v[:, 0] for k, v in out.items()}
        return out

    def section_forces(u, xq=None, side="right"):
        """Section forces at stations xq (default: every node) for u (ndof,) or (ndof, k).

        Returns dict x, N [N], Q [N], M [N m] on the x^- part from the x^+ part (linear strain).
        At a node the element on ``side`` ("right", or "left") is used; the last node always
        uses the last element, the first node the first.
        """
        xq = x if xq is None else np.atleast_1d(np.asarray(xq, dtype=float))
        if side == "left":
            xe = np.where(xq > x[0], xq - 1e-12 * (x[-1] - x[0]), xq)
        else:
            xe = xq
        f = fields_at(u, xe)
        return {"x": xq, "N": EA * f["du"], "Q": -EI * f["d3v"], "M": EI * f["d2v"]}

    model = FEModel(
        name=name,
        source=str(source),
        family="frame1d",
        K=K,
        M=M,
        dof_kind=dof_kind,
        dof_xy=dof_xy,
        named_nodes=named_nodes,
        material=material or Material(E, rho),
        section=section or Section(A, I),
        constraints=None,
        length=float(x[-1] - x[0]),
        line_load=line_load,
        geometric_stiffness=geometric_stiffness,
        section_forces=section_forces,
        mesh_points=np.column_stack([x, np.zeros(nn)]),
        mesh_cells={"line": np.column_stack([np.arange(nn - 1), np.arange(1, nn)])},
        point_dofs=np.arange(3 * nn).reshape(nn, 3),
        meta={"elements": nn - 1, "rotary_inertia": bool(rotary_inertia), "x_nodes": x},
    )
    model.meta["fields_at"] = fields_at
    return model
