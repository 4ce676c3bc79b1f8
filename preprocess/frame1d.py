"""Planar frame element family on scikit-fem: axial (linear P1) + Euler-Bernoulli bending (Hermite cubic).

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
from skfem import Basis, ElementLineHermite, ElementLineP1, LinearForm, MeshLine

from flexsid.errors import InputError
from flexsid.hermite import hermite_cubic

from .family import ElementFamily, register_family
from .fe_model import DOF_THETA, DOF_U, DOF_V, FEModel, Material, NamedNode, Section
from .model_file import assembly_check

INTORDER = 6  # exact for the Hermite mass (degree 6) and the line loads below on straight elements
GAUSS_POINTS = 4  # per element for K_G of a normal force N(x) and the element loads (exact for linear N, q)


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
    n = elements + len(spec.nodes) + 1  # axial_grid gives every segment between stations >= 1 element
    assembly_check(n, 3 * (n + 1), 6, file=spec.file, field="discretisation.elements", asked=elements)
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
    """Frame model on the node coordinates ``x`` (m, strictly increasing).

    Parameters
    ----------
    x : (nn,) array
        Node coordinates along the beam axis [m], strictly increasing.
    E, rho : float
        Young's modulus [Pa] and density [kg/m^3].
    A, I : float
        Section area [m^2] and second moment of area Izz [m^4].
    rotary_inertia : bool
        Add the rotary inertia rho I v'^2 to the mass.
    named : dict, optional
        label -> x [m] of the named nodes (each at the nearest mesh node).
    name, source : str
        The model's name and the file it came from (for messages).
    material, section : Material, Section, optional
        Recorded on the model (default: from E, rho, A, I).
    """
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
    fe = FrameFamily(x, E * A, E * I, source=source)
    nn = x.size
    # K and M from the closed-form element matrices: scikit-fem's Hermite element is an
    # ElementGlobal (a per-element inversion) whose round-off costs two digits on thin beams;
    # the closed form keeps tip loads exact to ~1e-12. tests/test_frame1d.py checks both agree.
    K = _assemble(_frame_stiffness(fe.h, E * A, E * I), nn)
    M = _assemble(_frame_mass(fe.h, rho * A, rho * I if rotary_inertia else 0.0), nn)
    dof_kind = np.tile([DOF_U, DOF_V, DOF_THETA], nn)
    dof_xy = np.column_stack([np.repeat(x, 3), np.zeros(3 * nn)])
    named_nodes = {}
    for label, xn in (named or {}).items():
        j = int(np.argmin(np.abs(x - xn)))
        named_nodes[str(label)] = NamedNode(str(label), np.array([x[j], 0.0]), np.arange(3 * j, 3 * j + 3), "node")
    points, cells, point_dofs = fe.geometry()
    return FEModel(
        name=name, source=str(source), family=fe.name, K=K, M=M, dof_kind=dof_kind, dof_xy=dof_xy,
        named_nodes=named_nodes, material=material or Material(E, rho), section=section or Section(A, I),
        constraints=None, length=float(x[-1] - x[0]), mesh_points=points, mesh_cells=cells,
        point_dofs=point_dofs, meta={"elements": nn - 1, "rotary_inertia": bool(rotary_inertia)}, fe=fe,
    )


@register_family
class FrameFamily(ElementFamily):
    """The planar frame element on the node coordinates ``x`` [m] with axial stiffness EA [N] and
    bending stiffness EI [N m^2]; DOFs [u, v, theta] per node (module docstring)."""

    name = "frame1d"
    line_elements = True
    curve_recovery = "smoothed"

    def __init__(self, x: np.ndarray, EA: float, EI: float, source: str = "<memory>"):
        self.x = x
        self.EA, self.EI = EA, EI
        self.h = _uniform_runs(x, np.diff(x))
        self.nn = x.size
        self.xm = 0.5 * (x[1:] + x[:-1])
        mesh = MeshLine(x)
        self.axial_basis = Basis(mesh, ElementLineP1(), intorder=INTORDER)
        try:
            self.bending_basis = Basis(mesh, ElementLineHermite(), intorder=INTORDER)
        except np.linalg.LinAlgError:
            # scikit-fem inverts a Hermite Vandermonde matrix per element: singular for elements of a tiny length
            raise InputError(f"elements too short for the Hermite bending basis (shortest {float(np.min(self.h)):.3g} m "
                             f"of a {float(x[-1] - x[0]):.3g} m beam): use fewer elements", file=source,
                             field="discretisation.elements") from None
        ab, hb = self.axial_basis, self.bending_basis
        # stacked (axial P1, bending Hermite) order of the scikit-fem bases -> node-wise [u, v, theta]
        perm = np.column_stack([ab.nodal_dofs[0], ab.N + hb.nodal_dofs[0], ab.N + hb.nodal_dofs[1]]).ravel()
        self._inv = np.empty_like(perm)
        self._inv[perm] = np.arange(perm.size)

    @classmethod
    def build(cls, spec) -> FEModel:
        return build_frame1d(spec)

    # -- geometry ----------------------------------------------------------------------------
    def geometry(self):
        nn = self.nn
        return (np.column_stack([self.x, np.zeros(nn)]),
                {"line": np.column_stack([np.arange(nn - 1), np.arange(1, nn)])},
                np.arange(3 * nn).reshape(nn, 3))

    def stations(self) -> np.ndarray:
        """The node coordinates x [m]."""
        return np.asarray(self.x, dtype=float)

    def force_stations(self, n: int) -> np.ndarray:
        """n uniform stations over the length and every node [m]."""
        L = float(self.x[-1] - self.x[0])
        xs = np.linspace(0.0, L, n)
        return np.unique(np.concatenate([xs, self.x]))

    # -- fields --------------------------------------------------------------------------------
    def fields_at(self, u, xq):
        """Beam fields at stations xq for u (ndof,) or (ndof, k): dict of u, v, v', u', v'', v''' ."""
        x, h, nn = self.x, self.h, self.nn
        u = np.asarray(u, dtype=float)
        one = u.ndim == 1
        U = u.reshape(3 * nn, -1)
        xq = np.atleast_1d(np.asarray(xq, dtype=float))
        e = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, nn - 2)
        he = h[e][:, None]
        s = ((xq - x[e]) / h[e])[:, None]
        ua, ub = U[3 * e], U[3 * e + 3]
        w1, t1, w2, t2 = U[3 * e + 1], U[3 * e + 2], U[3 * e + 4], U[3 * e + 5]
        H0, H1, H2, H3 = (hermite_cubic(s, k) for k in range(4))
        out = {
            "u": (1 - s) * ua + s * ub,
            "du": (ub - ua) / he,
            "v": H0[0] * w1 + he * H0[1] * t1 + H0[2] * w2 + he * H0[3] * t2,
            "dv": (H1[0] * w1 + he * H1[1] * t1 + H1[2] * w2 + he * H1[3] * t2) / he,
            "d2v": (H2[0] * w1 + he * H2[1] * t1 + H2[2] * w2 + he * H2[3] * t2) / he**2,
            "d3v": (H3[0] * w1 + H3[1] * he * t1 + H3[2] * w2 + H3[3] * he * t2) / he**3,
        }
        if one:
            out = {k: v[:, 0] for k, v in out.items()}
        return out

    def _smoothed(self, values, xq):
        """Element-constant values (nel, k) read at their superconvergent midpoints and interpolated
        linearly, extrapolated linearly beyond the first and last midpoints."""
        xm, nn = self.xm, self.nn
        if nn == 2:
            return np.repeat(values[:1], xq.size, axis=0)
        i = np.clip(np.searchsorted(xm, xq) - 1, 0, nn - 3)
        t = ((xq - xm[i]) / (xm[i + 1] - xm[i]))[:, None]
        return (1 - t) * values[i] + t * values[i + 1]

    def section_forces(self, u, xq=None, side="right", recovery=None):
        """Section forces at stations xq (default: every node) for u (ndof,) or (ndof, k).

        Returns dict x, N [N], Q [N], M [N m] on the x^- part from the x^+ part (linear strain).
        ``recovery`` "element" (the default, None) takes each element's own fields (N and Q constant
        per element; at a node the element on ``side``, "right" or "left"; the last node always
        uses the last element, the first node the first); "smoothed" reads N and Q at the element
        midpoints, where they are superconvergent, and interpolates them linearly (exact at the
        nodes for a linear N, e.g. F_n(l) -> 0 for a fixed-free axial eigenmode as h -> 0 at O(h^2)).
        """
        x, EA, EI, nn = self.x, self.EA, self.EI, self.nn
        recovery = "element" if recovery is None else recovery
        xq = x if xq is None else np.atleast_1d(np.asarray(xq, dtype=float))
        if side == "left":
            xe = np.where(xq > x[0], xq - 1e-12 * (x[-1] - x[0]), xq)
        else:
            xe = xq
        f = self.fields_at(u, xe)
        out = {"x": xq, "N": EA * f["du"], "Q": -EI * f["d3v"], "M": EI * f["d2v"]}
        if recovery == "smoothed":
            fm = self.fields_at(u, self.xm)
            one = np.ndim(u) == 1
            Nm = (EA * fm["du"]).reshape(nn - 1, -1)
            Qm = (-EI * fm["d3v"]).reshape(nn - 1, -1)
            N, Q = self._smoothed(Nm, xq), self._smoothed(Qm, xq)
            out["N"], out["Q"] = (N[:, 0], Q[:, 0]) if one else (N, Q)
        elif recovery != "element":
            raise ValueError("recovery must be 'element' or 'smoothed'")
        return out

    def _gauss(self):
        """Gauss points (nel, 4) [m], their s in [0, 1] (1, 4) and weights times h (nel, 4) [m]."""
        gs, gw = np.polynomial.legendre.leggauss(GAUSS_POINTS)
        gs = 0.5 * (gs + 1.0)
        gw = 0.5 * gw
        h = self.h
        return self.x[:-1, None] + h[:, None] * gs[None, :], gs[None, :], h[:, None] * gw[None, :]

    def _geometric_elements(self, normal_force) -> np.ndarray:
        """K_G,e (nel, 4, 4) on the bending DOFs [v1 t1 v2 t2] of a normal force N(x) [N]:
        int N H' H'^T dx by 4-point Gauss quadrature (exact for linear N)."""
        xg, s_, wg = self._gauss()
        Ng = np.asarray(normal_force(xg), dtype=float) * np.ones_like(xg)
        he = self.h[:, None]
        d = hermite_cubic(s_, 1)  # Hermite slopes N' at the Gauss points, times N, integrated
        dN = np.stack([d[0] / he, d[1] * np.ones_like(he), d[2] / he, d[3] * np.ones_like(he)], axis=2)
        return np.einsum("eg,egi,egj->eij", Ng * wg, dN, dN)

    def element_end_forces(self, u, qx=None, qy=None, normal_force=None):
        """End forces of every element, (nel, 6) in [u1 v1 t1 u2 v2 t2] order [N, N m]:
        F_e = (K_e + K_G,e) u_e - f_e, the loads the end nodes exert on the element, with f_e the
        element's consistent load of the line loads qx(x), qy(x) [N/m] and K_G,e of the normal
        force N(x) [N] (4-point Gauss, exact for linear q and N). In equilibrium with the applied
        node loads to round-off, so the section forces at element ends are exact:
        at a left end N = -F[0], Q = -F[1], M = -F[2]; at a right end N = F[3], Q = F[4], M = F[5]."""
        nn, h = self.nn, self.h
        u = np.asarray(u, dtype=float)
        ue = np.stack([u[3 * np.arange(nn - 1) + k] for k in range(3)]
                      + [u[3 * np.arange(1, nn) + k] for k in range(3)], axis=1)
        ke = _frame_stiffness(h, self.EA, self.EI)
        xg, s_, wg = self._gauss()
        if normal_force is not None:
            idx = np.array([1, 2, 4, 5])
            ke[:, idx[:, None], idx[None, :]] += self._geometric_elements(normal_force)
        F = np.einsum("eij,ej->ei", ke, ue)
        if qx is not None:
            q = np.asarray(qx(xg), dtype=float) * np.ones_like(xg)
            F[:, 0] -= np.sum(wg * q * (1 - s_), axis=1)
            F[:, 3] -= np.sum(wg * q * s_, axis=1)
        if qy is not None:
            q = np.asarray(qy(xg), dtype=float) * np.ones_like(xg)
            he = h[:, None]
            H = hermite_cubic(s_, 0)
            Hm = [H[0], he * H[1], H[2], he * H[3]]
            for k, col in enumerate((1, 2, 4, 5)):
                F[:, col] -= np.sum(wg * q * Hm[k], axis=1)
        return F

    def normal_force_of(self, u):
        """N(x) [N] of the axial field of u (ndof,): EA u', constant per element (a prestress)."""
        x = self.x
        Ne = self.EA * np.diff(u[0::3]) / np.diff(x)
        return lambda xg: Ne[np.clip(np.searchsorted(x, xg[:, :1], side="right") - 1, 0, Ne.size - 1)] * np.ones_like(xg)

    def exact_end_forces(self, u, qx=None, qy=None, normal_force=None, prestress=None):
        """Section forces at every node from :meth:`element_end_forces`: at the first node from the
        left end of the first element, at every other node from the right end of the element before
        it (parameters as :meth:`preprocess.family.ElementFamily.exact_end_forces`; ``prestress``: its
        normal force is EA u', constant per element).
        """
        if prestress is not None:
            normal_force = self.normal_force_of(prestress)
        F = self.element_end_forces(u, qx=qx, qy=qy, normal_force=normal_force)
        return {"x": self.x, "N": np.concatenate([[-F[0, 0]], F[:, 3]]), "Q": np.concatenate([[-F[0, 1]], F[:, 4]]),
                "M": np.concatenate([[-F[0, 2]], F[:, 5]])}

    def mass_cross(self, model: FEModel, Mxx=None) -> sp.csr_matrix:
        """int rho A N_axial^T N_lateral dx of the frame element: P1 (u) rows x Hermite (v, theta) columns.

        Per element, with s = (x - x1)/h: int (1-s) H and int s H over the Hermite functions
        H = [1-3s^2+2s^3, h(s-2s^2+s^3), 3s^2-2s^3, h(s^3-s^2)], times rho A h.
        """
        h = np.diff(np.asarray(self.x, dtype=float))
        rhoA = model.material.density * model.section.area
        c = rhoA * h
        one = np.ones_like(h)
        # rows: local u1 (dof 0), u2 (dof 3); columns: v1 (1), t1 (2), v2 (4), t2 (5)
        blocks = {
            (0, 1): 7 / 20 * one, (0, 2): h / 20, (0, 4): 3 / 20 * one, (0, 5): -h / 30,
            (3, 1): 3 / 20 * one, (3, 2): h / 30, (3, 4): 7 / 20 * one, (3, 5): -h / 20,
        }
        base = 3 * np.arange(h.size)
        rows = np.concatenate([base + i for (i, _) in blocks])
        cols = np.concatenate([base + j for (_, j) in blocks])
        vals = np.concatenate([c * v for v in blocks.values()])
        n = model.ndof
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))

    # -- loads and stiffening ------------------------------------------------------------------
    def line_load(self, direction, q):
        """Consistent load vector of a line load q(x) [N/m] along x (direction 0) or y (1)."""
        ab, hb = self.axial_basis, self.bending_basis
        out = np.zeros(3 * self.nn)
        if direction == 0:
            f = _line_load.assemble(ab, q=q(ab.global_coordinates().value[0]) * np.ones_like(ab.dx))
            out[self._inv[np.arange(ab.N)]] = f
        elif direction == 1:
            f = _line_load.assemble(hb, q=q(hb.global_coordinates().value[0]) * np.ones_like(hb.dx))
            out[self._inv[ab.N + np.arange(hb.N)]] = f
        else:
            raise ValueError("direction must be 0 (x) or 1 (y)")
        return out

    def geometric_stiffness(self, u=None, normal_force=None):
        """K_G (ndof x ndof) for the normal force of the axial field of u (closed form, constant per
        element), or of normal_force(x) [N] (4-point Gauss, as :meth:`element_end_forces`)."""
        nn = self.nn
        if normal_force is None:
            u = np.asarray(u, dtype=float)
            Ne = self.EA * (u[3 * np.arange(1, nn)] - u[3 * np.arange(nn - 1)]) / self.h  # constant per P1 element
            return _assemble(_frame_geometric(self.h, Ne), nn)
        kg = np.zeros((nn - 1, 6, 6))
        idx = np.array([1, 2, 4, 5])
        kg[:, idx[:, None], idx[None, :]] = self._geometric_elements(normal_force)
        return _assemble(kg, nn)


def _assemble(ke: np.ndarray, nn: int) -> sp.csr_matrix:
    """Global (3 nn)^2 matrix from element matrices ke (nel, 6, 6) in [u1 v1 t1 u2 v2 t2] order."""
    nel = ke.shape[0]
    dofs = 3 * np.arange(nel)[:, None] + np.arange(6)[None, :]
    rows = np.broadcast_to(dofs[:, :, None], ke.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], ke.shape).ravel()
    return sp.csr_matrix((ke.ravel(), (rows, cols)), shape=(3 * nn, 3 * nn))


def _frame_stiffness(h: np.ndarray, EA: float, EI: float) -> np.ndarray:
    """Element stiffness (nel, 6, 6): axial EA/h and Euler-Bernoulli bending EI/h^3."""
    ke = np.zeros((h.size, 6, 6))
    a = EA / h
    ke[:, 0, 0] = ke[:, 3, 3] = a
    ke[:, 0, 3] = ke[:, 3, 0] = -a
    b = EI / h**3
    B = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], dtype=float)
    _put_bending(ke, b, B, h, powers=np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]]))
    return ke


def _frame_mass(h: np.ndarray, rhoA: float, rhoI: float) -> np.ndarray:
    """Consistent element mass (nel, 6, 6): rho A (u^2 + v^2), optional rotary inertia rho I v'^2."""
    me = np.zeros((h.size, 6, 6))
    a = rhoA * h / 6.0
    me[:, 0, 0] = me[:, 3, 3] = 2 * a
    me[:, 0, 3] = me[:, 3, 0] = a
    P = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    Mb = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22], [-13, -3, -22, 4]], dtype=float)
    _put_bending(me, rhoA * h / 420.0, Mb, h, powers=P)
    if rhoI:
        _put_bending(me, rhoI / (30.0 * h), _G30, h, powers=P)
    return me


_G30 = np.array([[36, 3, -36, 3], [3, 4, -3, -1], [-36, -3, 36, -3], [3, -1, -3, 4]], dtype=float)


def _frame_geometric(h: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Element geometric stiffness (nel, 6, 6) for a constant normal force N per element [N]."""
    kg = np.zeros((h.size, 6, 6))
    P = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    _put_bending(kg, N / (30.0 * h), _G30, h, powers=P)
    return kg


def _put_bending(ke, scale, C, h, powers):
    """Add scale * C_ij * h^p_ij to the bending block (local DOFs 1, 2, 4, 5)."""
    idx = np.array([1, 2, 4, 5])
    blk = scale[:, None, None] * C[None] * h[:, None, None] ** powers[None] if np.ndim(scale) else \
        scale * C[None] * h[:, None, None] ** powers[None]
    ke[:, idx[:, None], idx[None, :]] += blk


def _uniform_runs(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Element lengths with every run of equal elements given one bit-identical length.

    np.diff of a linspace differs in the last bits from element to element; identical element
    matrices keep the round-off consistent (equivalent to a slightly different EI), which
    keeps tip deflections of a 40-element cantilever exact to ~2e-11 instead of ~1e-10.
    """
    # a run ends where the length jumps by more than 1e-9 relative (vectorised over elements)
    starts = np.concatenate([[0], np.flatnonzero(np.abs(np.diff(h)) > 1e-9 * h[1:]) + 1])
    ends = np.concatenate([starts[1:], [h.size]])
    return np.repeat((x[ends] - x[starts]) / (ends - starts), ends - starts)
