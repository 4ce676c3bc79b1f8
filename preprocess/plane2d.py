"""The 2D plane-stress family on scikit-fem: strip meshes, fast assembly on affine meshes, section cuts.

Frame: the model (body) frame, x along the beam axis, y lateral (in plane), z out of plane; the
strip is [0, L] x [-h/2, h/2] of thickness t. Units SI. Elements quad9, quad8, tri6 (and quad4,
tri3 for imported meshes); mesh DOF 2 s + c, then (u, v, theta) per named node, tied to its
section by :mod:`preprocess.interface`. docs/plane2d.md states the elements, the quadrature, the
assembly and the two section cuts ("stress", "nodal") with their sign convention.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import (Basis, BilinearForm, ElementQuad1, ElementQuad2, ElementQuadS2, ElementTriP1, ElementTriP2,
                   ElementVector, MeshQuad, MeshTri)
from skfem.assembly import Dofs
from skfem.mapping import MappingAffine, MappingIsoparametric
from skfem.quadrature import get_quadrature

from flexsid.errors import InputError

from .assembly_kernels import interleave_blocks, sum_planned
from .constraints import stack
from .cut_kernels import cut_sums
from .family import ElementFamily, register_family
from .fe_model import DOF_THETA, DOF_U, DOF_V, FEModel, Material, NamedNode, Section
from .frame1d import axial_grid
from .model_file import assembly_check
from .interface import INTERFACES, Tie, check_tie, dofs_at_x, section_nodes, tie_rows

# name -> (cell shape, scikit-fem element class, meshio cell type)
ELEMENTS = {
    "quad9": ("quad", ElementQuad2, "quad9"),
    "quad8": ("quad", ElementQuadS2, "quad8"),
    "tri6": ("tri", ElementTriP2, "triangle6"),
    "quad4": ("quad", ElementQuad1, "quad"),
    "tri3": ("tri", ElementTriP1, "triangle"),
}
PLANE2D_ELEMENTS = ("quad9", "quad8", "tri6")
# local point order flipping a clockwise cell to counterclockwise (meshio / VTK order)
_FLIP = {"quad": [0, 3, 2, 1, 7, 6, 5, 4, 8], "tri": [0, 2, 1, 5, 4, 3]}
AFFINE_INTORDER = 4
CHUNK_ENTRIES = 1e5  # strain entries per chunk of energy_gram (buffers of 0.8 MB: cache-sized)
CUT_CHUNK_CELLS = 2048  # cells whose element forces one chunk of nodal cuts holds at once


def plane_stress_moduli(E: float, nu: float) -> tuple[float, float]:
    """The plane-stress Lame constants (lambda*, mu) = (E nu / (1 - nu^2), E / (2 (1 + nu))) [Pa]."""
    return E * nu / (1.0 - nu**2), E / (2.0 * (1.0 + nu))


def plane_stress(exx, eyy, gxy, lam: float, mu: float):
    """The plane-stress law: sxx = (lam + 2 mu) exx + lam eyy, syy = (lam + 2 mu) eyy + lam exx,
    sxy = mu gxy.

    Parameters
    ----------
    exx, eyy : array
        Normal strains [1].
    gxy : array
        Engineering shear strain du_x/dy + du_y/dx [1].
    lam, mu : float
        The plane-stress Lame constants [Pa] (:func:`plane_stress_moduli`).

    Returns (sxx, syy, sxy) [Pa].
    """
    return (lam + 2 * mu) * exx + lam * eyy, (lam + 2 * mu) * eyy + lam * exx, mu * gxy


def element_name(elem) -> str:
    """The flexsid name ("quad9", ...) of a scikit-fem element instance or a name."""
    if isinstance(elem, str):
        if elem not in ELEMENTS:
            raise ValueError(f"element must be one of {', '.join(ELEMENTS)}, got {elem!r}")
        return elem
    for name, (_, cls, _) in ELEMENTS.items():
        if type(elem) is cls:
            return name
    raise ValueError(f"unsupported element {type(elem).__name__}; supported: {', '.join(ELEMENTS)}")


def beam_mesh(length: float, height: float, nx: int, ny: int, element: str = "quad9", stations=None):
    """Vertex mesh (MeshQuad1 or MeshTri1) of the strip [0, length] x [-height/2, height/2] [m].

    Parameters
    ----------
    length, height : float
        The strip's extent in x and y [m].
    nx : int
        Elements along x, spread over the segments between ``stations`` so that a node column lies
        at each station (:func:`preprocess.frame1d.axial_grid`).
    ny : int
        Elements across (even: a node row on y = 0).
    element : str
        A name of ``ELEMENTS``; ``tri6`` splits every rectangle into two triangles.
    stations : list of float, optional
        x [m] where a node column must lie.
    """
    if element_name(element) not in PLANE2D_ELEMENTS + ("quad4", "tri3"):
        raise ValueError(f"element must be one of {', '.join(PLANE2D_ELEMENTS)}")
    if nx < 1 or ny < 2 or ny % 2:
        raise ValueError(f"need nx >= 1 and an even ny >= 2, got nx={nx}, ny={ny}")
    xs = axial_grid(length, list(stations or []), nx)
    ys = np.linspace(-height / 2, height / 2, ny + 1)
    ys[ny // 2] = 0.0
    if ELEMENTS[element][0] == "tri":
        return MeshTri.init_tensor(xs, ys)
    return MeshQuad.init_tensor(xs, ys)


def is_affine(mesh, rtol: float = 1e-10) -> bool:
    """True for triangles and for quads that are all parallelograms (constant Jacobian)."""
    if mesh.t.shape[0] == 3:
        return True
    p = mesh.p[:, mesh.t]  # (2, 4, nel)
    d = p[:, 0] + p[:, 2] - p[:, 1] - p[:, 3]
    size = np.abs(p[:, 0] - p[:, 2]).max()
    return bool(np.all(np.abs(d) <= rtol * max(size, 1e-300)))


class PlaneSpace:
    """A scalar Lagrange space on a 2D vertex mesh with the data every plane-stress form needs.

    The vector field has DOFs 2 s + c (c = 0: x, 1: y) for scalar DOF s; ``doflocs`` (2, N) [m].
    Quadrature data (``basis``: scalar scikit-fem Basis) is built on first use.
    """

    def __init__(self, mesh, elem, intorder: int | None = None):
        self.mesh = mesh
        self.elem = elem
        self.name = element_name(elem)
        self.shape = ELEMENTS[self.name][0]
        self.affine = is_affine(mesh)
        self.intorder = intorder if intorder is not None else (AFFINE_INTORDER if self.affine else 2 * elem.maxdeg)
        self.mapping = MappingAffine(mesh) if self.shape == "tri" else MappingIsoparametric(mesh, ElementQuad1())
        self.dofs = Dofs(mesh, elem)
        self.element_dofs = self.dofs.element_dofs  # (nb, nel) scalar
        self.N = int(self.dofs.N)
        loc = self.mapping.F(np.ascontiguousarray(elem.doflocs.T))  # (2, nel, nb)
        self.doflocs = np.zeros((2, self.N))
        self.doflocs[:, self.element_dofs.T] = loc
        self._basis = None
        self._grads = None
        self._pattern = None
        self._plan = None
        self._ix = None

    # -- quadrature data ----------------------------------------------------------------------
    @property
    def basis(self) -> Basis:
        """Scalar Basis (same quadrature as K and M)."""
        if self._basis is None:
            self._basis = Basis(self.mesh, self.elem, mapping=self.mapping, intorder=self.intorder)
        return self._basis

    def vector_basis(self) -> Basis:
        """Vector Basis (ElementVector) with the same quadrature; DOF 2 s + c as this space."""
        vb = Basis(self.mesh, ElementVector(self.elem), mapping=self.mapping, intorder=self.intorder)
        if not np.array_equal(vb.element_dofs[0::2], 2 * self.element_dofs):
            raise RuntimeError("scikit-fem numbers the vector DOFs differently than this space assumes")
        return vb

    def grads(self) -> tuple[np.ndarray, np.ndarray]:
        """(Gx, Gy): shape-function gradients at the quadrature points, (nel, nb, nq) [1/m]."""
        if self._grads is None:
            G = np.array([f[0].grad for f in self.basis.basis])  # (nb, 2, nel, nq)
            self._grads = (np.ascontiguousarray(G[:, 0].transpose(1, 0, 2)),
                           np.ascontiguousarray(G[:, 1].transpose(1, 0, 2)))
        return self._grads

    def quad_x(self) -> np.ndarray:
        """Global coordinates of the quadrature points, (2, nel, nq) [m]."""
        return self.basis.global_coordinates().value

    # -- element matrices ---------------------------------------------------------------------
    def element_integrals(self) -> dict[str, np.ndarray]:
        """Scalar element integrals (nel, nb, nb): xx = int phi_i,x phi_j,x dA, xy, yy, and the
        mass m = int phi_i phi_j dA [m^2]."""
        if self.affine:
            X, W = get_quadrature(self.elem.refdom, self.intorder)
            nb = self.element_dofs.shape[0]
            ph = np.array([self.elem.lbasis(X, j)[0] for j in range(nb)])  # (nb, nq)
            dph = np.array([self.elem.lbasis(X, j)[1] for j in range(nb)])  # (nb, 2, nq)
            R = np.einsum("iaq,jbq,q->abij", dph, dph, W).reshape(4, nb * nb)
            Rm = np.einsum("iq,jq,q->ij", ph, ph, W).ravel()
            Xc = np.full((2, 1), 1.0 / 3.0 if self.shape == "tri" else 0.5)
            Ji = self.mapping.invDF(Xc)[:, :, :, 0]  # (2, 2, nel): dxi_a / dx_c
            det = np.abs(self.mapping.detDF(Xc)[:, 0])  # (nel,)

            def comb(c, d):
                # C[e, a, b] = |det J_e| dxi_a/dx_c dxi_b/dx_d, R[(a, b), (i, j)] reference integrals
                C = det[:, None, None] * Ji[:, c].T[:, :, None] * Ji[:, d].T[:, None, :]
                return (C.reshape(-1, 4) @ R).reshape(-1, nb, nb)

            return {"xx": comb(0, 0), "xy": comb(0, 1), "yy": comb(1, 1),
                    "m": (det[:, None] * Rm[None, :]).reshape(-1, nb, nb)}
        b = self.basis
        Gx, Gy = self.grads()
        V = np.ascontiguousarray(np.array([f[0].value for f in b.basis]).transpose(1, 0, 2))
        dx = b.dx[:, None, :]
        GxT, GyT = Gx.transpose(0, 2, 1), Gy.transpose(0, 2, 1)
        return {"xx": (Gx * dx) @ GxT, "xy": (Gx * dx) @ GyT, "yy": (Gy * dx) @ GyT,
                "m": (V * dx) @ V.transpose(0, 2, 1)}

    # -- sparse assembly -----------------------------------------------------------------------
    def _scatter(self):
        """The assembly plan of the scalar pattern, made once: (order, start, size, indptr, indices)
        such that CSR entry g is the sum of the element entries ``order[start[g]:start[g] + size[g]]``
        (flattened (nel, nb, nb)) in that sequence. The sequence is the one scipy's COO to CSR
        conversion adds the duplicates in (entries bucketed by row in input order, then its sort of
        each row's columns, then summed left to right), found by converting the entries' numbers."""
        if self._plan is None:
            ed = self.element_dofs
            nel, nb = ed.shape[1], ed.shape[0]
            rows = np.broadcast_to(ed.T[:, :, None], (nel, nb, nb)).ravel()
            cols = np.broadcast_to(ed.T[:, None, :], (nel, nb, nb)).ravel()
            bucket = np.argsort(rows, kind="stable")
            counts = np.bincount(rows, minlength=self.N)
            indptr = np.concatenate([[0], np.cumsum(counts)])
            A = sp.csr_matrix((bucket.astype(float), cols[bucket], indptr), shape=(self.N, self.N))
            A.has_sorted_indices = False
            A.sort_indices()  # the sort the conversion makes before it sums duplicates
            order = A.data.astype(np.int64)
            c, r = A.indices, np.repeat(np.arange(self.N), counts)
            first = np.ones(order.size, dtype=bool)
            first[1:] = (c[1:] != c[:-1]) | (r[1:] != r[:-1])
            start = np.flatnonzero(first)
            size = np.diff(np.append(start, order.size))
            out_ptr = np.concatenate([[0], np.cumsum(np.bincount(r[start], minlength=self.N))])
            idx = c[start]
            self._plan = (order, start, size, out_ptr.astype(idx.dtype), idx)
        return self._plan

    def scalar_csr(self, local: np.ndarray) -> sp.csr_matrix:
        """Sum element matrices (nel, nb, nb) into an (N, N) CSR matrix of the scalar pattern
        (:meth:`_scatter`: the numbers scipy's COO conversion gives, bit for bit, without its sort)."""
        order, start, size, indptr, indices = self._scatter()
        v = np.ascontiguousarray(local, dtype=float).ravel()
        data = np.empty(start.size)
        sum_planned(v, order, start, size, data)  # duplicates summed left to right
        A = sp.csr_matrix((data, indices.copy(), indptr.copy()), shape=(self.N, self.N))
        A.has_sorted_indices = True
        A.has_canonical_format = True
        if self._pattern is None:
            self._pattern = (A.indptr, A.indices)
        return A

    def interleave(self, uu, uv, vu, vv) -> sp.csr_matrix:
        """The (2N, 2N) CSR matrix with blocks A[2i + a, 2j + b] = block_ab[i, j]; the blocks are
        scalar CSR matrices from :meth:`scalar_csr` (same pattern) or None for zero blocks."""
        indptr, indices = self._pattern
        N = self.N
        blocks = [[uu, uv], [vu, vv]]
        has = np.array([[b is not None for b in row] for row in blocks])
        total = int(has.sum()) * indices.size
        idx = np.int32 if max(2 * N, total) < 2**31 else np.int64
        out_ptr = np.empty(2 * N + 1, dtype=idx)
        out_ind = np.empty(total, dtype=idx)
        out_dat = np.empty(total)
        none = np.empty(0)
        d = [[none if b is None else b.data for b in row] for row in blocks]
        interleave_blocks(indptr, indices, (d[0][0], d[0][1], d[1][0], d[1][1]), has, out_ptr, out_ind, out_dat)
        return sp.csr_matrix((out_dat, out_ind, out_ptr), shape=(2 * N, 2 * N))

    # -- physics -------------------------------------------------------------------------------
    def plane_stress_matrices(self, E: float, nu: float, rho: float, thickness: float):
        """Stiffness and consistent mass (2N, 2N) [N/m, kg] of a plane-stress layer of thickness t."""
        lam, mu = plane_stress_moduli(E, nu)
        A = self.element_integrals()
        t = thickness
        kuv = t * (lam * A["xy"] + mu * A["xy"].transpose(0, 2, 1))
        Kuu = self.scalar_csr(t * ((lam + 2 * mu) * A["xx"] + mu * A["yy"]))
        Kvv = self.scalar_csr(t * ((lam + 2 * mu) * A["yy"] + mu * A["xx"]))
        Kuv = self.scalar_csr(kuv)
        Kvu = self.scalar_csr(kuv.transpose(0, 2, 1))
        del A["xx"], A["xy"], A["yy"], kuv
        Ms = self.scalar_csr(rho * t * A["m"])
        K = self.interleave(Kuu, Kuv, Kvu, Kvv)
        del Kuu, Kuv, Kvu, Kvv
        M = self.interleave(Ms, None, None, Ms)
        return K, M

    def displacement_gradients(self, u: np.ndarray) -> np.ndarray:
        """(2, 2, nel, nq) du_c/dx_d at the quadrature points for the mesh part of u (>= 2N,)."""
        Gx, Gy = self.grads()
        ed = self.element_dofs
        out = np.empty((2, 2) + Gx.shape[::2])
        for c in (0, 1):
            ue = u[2 * ed + c].T  # (nel, nb)
            out[c, 0] = np.einsum("ej,ejq->eq", ue, Gx)
            out[c, 1] = np.einsum("ej,ejq->eq", ue, Gy)
        return out

    def energy_gram(self, U: np.ndarray, V: np.ndarray | None, lam: float, mu: float, thickness: float,
                    diagonal: bool = False) -> np.ndarray:
        """U^T K V (kU, kV) [N m] of the plane-stress layer from the strains at the quadrature points
        (K of :meth:`plane_stress_matrices`: sigma : eps summed with the weights t dA), or the (kU,)
        diagonal of U^T K U. Compiled strains (:mod:`preprocess.strain_kernels`), in chunks of cells
        of CHUNK_ENTRIES strain entries (cache-sized)."""
        from .strain_kernels import plane_strains, plane_stresses

        Gx, Gy = self.grads()
        ed = np.ascontiguousarray(self.element_dofs)
        w_all = thickness * self.basis.dx  # (nel, nq)
        nel, nq = w_all.shape
        U = np.ascontiguousarray(U, dtype=float)
        V = None if V is None else np.ascontiguousarray(V, dtype=float)
        kU = U.shape[1]
        kV = kU if V is None else V.shape[1]
        out = np.zeros(kU) if diagonal else np.zeros((kU, kV))
        step = max(1, int(CHUNK_ENTRIES // (3 * nq * max(kU, kV))))
        EU = np.empty((3, min(step, nel) * nq, kU))
        SV = np.empty((3, min(step, nel) * nq, kV))
        EV = EU if V is None else np.empty_like(SV)
        for c0 in range(0, nel, step):
            c1 = min(nel, c0 + step)
            rows = (c1 - c0) * nq
            eu, sv, ev = EU[:, :rows], SV[:, :rows], EV[:, :rows]
            plane_strains(U, ed, Gx, Gy, c0, c1, eu)
            if V is not None:
                plane_strains(V, ed, Gx, Gy, c0, c1, ev)
            plane_stresses(ev, np.ascontiguousarray(w_all[c0:c1]).ravel(), lam, mu, sv)
            if diagonal:
                out += np.einsum("spk,spk->k", eu, sv)
            else:
                out += eu.reshape(3 * rows, kU).T @ sv.reshape(3 * rows, kV)
        return out

    def element_forces(self, U: np.ndarray, elements: np.ndarray, lam: float, mu: float,
                       thickness: float) -> tuple[np.ndarray, np.ndarray]:
        """Local internal forces (K_e u_e) of ``elements``: fx, fy (nb, ne, k) [N] at their nodes
        (scalar DOFs ``element_dofs[:, elements]``).

        Parameters
        ----------
        U : (2N, k) array
            Mesh displacements [m].
        elements : (ne,) int array
            The elements.
        lam, mu : float
            The plane-stress Lame constants [Pa] (:func:`plane_stress_moduli`).
        thickness : float
            Out-of-plane thickness t [m].
        """
        Gx, Gy = self.grads()
        Gx, Gy = Gx[elements], Gy[elements]  # (ne, nb, nq)
        ed = self.element_dofs[:, elements].T  # (ne, nb)
        ux, uy = U[2 * ed], U[2 * ed + 1]  # (ne, nb, k)
        GxT, GyT = Gx.transpose(0, 2, 1), Gy.transpose(0, 2, 1)  # (ne, nq, nb)
        # batched matrix products per cell (BLAS), each cell's numbers independent of the batch
        exx = GxT @ ux
        eyy = GyT @ uy
        gxy = GyT @ ux + GxT @ uy
        w = thickness * self.basis.dx[elements][:, :, None]  # (ne, nq, 1)
        s_xx, s_yy, _ = plane_stress(exx, eyy, gxy, lam, mu)
        sxx, syy, sxy = w * s_xx, w * s_yy, w * mu * gxy
        fx = Gx @ sxx + Gy @ sxy  # (ne, nb, k)
        fy = Gx @ sxy + Gy @ syy
        return fx.transpose(1, 0, 2), fy.transpose(1, 0, 2)

    def geometric_scalar(self, sxx, sxy, syy, thickness: float) -> sp.csr_matrix:
        """The scalar block S (N, N) = t int sigma0_ij dphi/dx_i dphi/dx_j dA of K_G for the initial
        stress at the quadrature points (each (nel, nq) [Pa] or scalar)."""
        b = self.basis
        Gx, Gy = self.grads()
        shp = b.dx.shape
        w = thickness * b.dx
        sxx, sxy, syy = (np.broadcast_to(np.asarray(s, dtype=float), shp) for s in (sxx, sxy, syy))
        GxT, GyT = Gx.transpose(0, 2, 1), Gy.transpose(0, 2, 1)
        S = (Gx * (w * sxx)[:, None, :]) @ GxT + (Gy * (w * syy)[:, None, :]) @ GyT
        Sxy = (Gx * (w * sxy)[:, None, :]) @ GyT
        S += Sxy + Sxy.transpose(0, 2, 1)
        return self.scalar_csr(S)

    def geometric_matrix(self, sxx, sxy, syy, thickness: float) -> sp.csr_matrix:
        """K_G = t int sigma0_ij du_k/dx_i dv_k/dx_j dA (2N, 2N) for the initial stress at the
        quadrature points (each (nel, nq) [Pa] or scalar): :meth:`geometric_scalar` in the uu and
        vv blocks."""
        Ss = self.geometric_scalar(sxx, sxy, syy, thickness)
        return self.interleave(Ss, None, None, Ss)

    def body_load(self, direction: int, f) -> np.ndarray:
        """Consistent load vector (2N,) of a body force per area f (nel, nq) [N/m^2] (times the
        thickness already) along x (0) or y (1)."""
        b = self.basis
        V = np.array([fj[0].value for fj in b.basis])  # (nb, nel, nq)
        fe = np.einsum("jeq,eq->je", V, f * b.dx)
        out = np.zeros(2 * self.N)
        out[direction::2] = np.bincount(self.element_dofs.ravel(), weights=fe.ravel(), minlength=self.N)
        return out

    # -- section cuts ----------------------------------------------------------------------------
    def _xindex(self) -> dict:
        """Sorted x of DOFs, cell x-ranges and vertical facets, for O(log n) station look-ups."""
        if self._ix is None:
            p, t, f = self.mesh.p, self.mesh.t, self.mesh.facets
            cx = p[0, t]
            xmin, xmax = cx.min(axis=0), cx.max(axis=0)
            scale = float(np.ptp(p[0]) + np.ptp(p[1]))
            tol = 1e-8 * scale
            fx = p[0, f]
            fv = np.flatnonzero(np.abs(fx[0] - fx[1]) <= tol)
            o = np.argsort(self.doflocs[0], kind="stable")
            omin, omax = np.argsort(xmin, kind="stable"), np.argsort(xmax, kind="stable")
            ofv = fv[np.argsort(fx[0, fv])]
            self._ix = {
                "tol": tol, "scale": scale, "dof": o, "dof_x": self.doflocs[0, o],
                "xmin": xmin, "xmax": xmax, "omin": omin, "xmin_s": xmin[omin], "omax": omax, "xmax_s": xmax[omax],
                "wmax": float((xmax - xmin).max()), "vfacets": ofv, "vfacets_x": fx[0, ofv],
            }
        return self._ix

    @staticmethod
    def _between(sorted_vals, order, lo, hi):
        a, b = np.searchsorted(sorted_vals, lo, "left"), np.searchsorted(sorted_vals, hi, "right")
        return order[a:b]

    def dofs_near_x(self, x0: float) -> np.ndarray:
        """Scalar DOFs on the line x = x0 (within the mesh tolerance)."""
        ix = self._xindex()
        return self._between(ix["dof_x"], ix["dof"], x0 - ix["tol"], x0 + ix["tol"])

    def is_cut_line(self, xs) -> np.ndarray:
        """For each station: a line of mesh nodes that no cell straddles (an element boundary)."""
        ix = self._xindex()
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        tol = ix["tol"]
        nodes = (np.searchsorted(ix["dof_x"], xs + tol, "right") - np.searchsorted(ix["dof_x"], xs - tol, "left")) > 0
        # cells with xmin < x - tol minus those with xmax <= x + tol: the cells straddling x
        straddle = np.searchsorted(ix["xmin_s"], xs - tol, "left") - np.searchsorted(ix["xmax_s"], xs + tol, "right")
        return nodes & (straddle <= 0)

    def cells_touching(self, x0: float) -> tuple[np.ndarray, np.ndarray]:
        """(right, left): cells that start at x0 (lie on x >= x0) and cells that end there."""
        ix = self._xindex()
        tol = ix["tol"]
        return (self._between(ix["xmin_s"], ix["omin"], x0 - tol, x0 + tol),
                self._between(ix["xmax_s"], ix["omax"], x0 - tol, x0 + tol))

    def cells_crossed(self, x: float) -> np.ndarray:
        """Cells with xmin < x < xmax."""
        ix = self._xindex()
        cand = self._between(ix["xmin_s"], ix["omin"], x - ix["wmax"], x)
        return np.sort(cand[(ix["xmin"][cand] < x) & (ix["xmax"][cand] > x)])

    def cut_centroid_y(self, x0: float) -> float:
        """y [m] of the centroid of the straight cut x = x0 (from the mesh facets on it)."""
        ix = self._xindex()
        f = self.mesh.facets[:, self._between(ix["vfacets_x"], ix["vfacets"], x0 - ix["tol"], x0 + ix["tol"])]
        if f.shape[1] == 0:
            return float(self.doflocs[1, self.dofs_near_x(x0)].mean())
        y = self.mesh.p[1, f]
        ell = np.abs(y[1] - y[0])
        return float(ell @ (0.5 * (y[0] + y[1])) / ell.sum())

    def cut_centroid_ys(self, xs: np.ndarray) -> np.ndarray:
        """:meth:`cut_centroid_y` of every station xs (ns,) [m]: the facet look-ups at once, the
        same arithmetic per station."""
        ix = self._xindex()
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        a = np.searchsorted(ix["vfacets_x"], xs - ix["tol"], "left")
        b = np.searchsorted(ix["vfacets_x"], xs + ix["tol"], "right")
        out = np.empty(xs.size)
        py, facets, vf = self.mesh.p[1], self.mesh.facets, ix["vfacets"]
        for i in range(xs.size):  # stations (a dot product of a few facets each)
            if a[i] == b[i]:
                out[i] = self.cut_centroid_y(xs[i])
                continue
            y = py[facets[:, vf[a[i]:b[i]]]]
            ell = np.abs(y[1] - y[0])
            out[i] = float(ell @ (0.5 * (y[0] + y[1])) / ell.sum())
        return out

    def cut_cells(self, xs: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cells whose internal forces make the nodal cut at each station xs (ns,) [m]:
        (cells (ns, ne) padded with 0, count (ns,), sign (ns,)): the cells that start at x
        ("right", sign -1) or end there ("left", sign +1), the other side where there are none
        (the mesh ends), in the order of :meth:`cells_touching`."""
        ix = self._xindex()
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        lo, hi = xs - ix["tol"], xs + ix["tol"]
        ra, rb = np.searchsorted(ix["xmin_s"], lo, "left"), np.searchsorted(ix["xmin_s"], hi, "right")
        la, lb = np.searchsorted(ix["xmax_s"], lo, "left"), np.searchsorted(ix["xmax_s"], hi, "right")
        nr, nl = rb - ra, lb - la
        right = nr > 0 if side == "right" else nl == 0
        start, cnt = np.where(right, ra, la), np.where(right, nr, nl)
        ne = int(cnt.max(initial=0))
        pos = np.minimum(start[:, None] + np.arange(ne)[None, :], ix["omin"].size - 1)
        cells = np.where(right[:, None], ix["omin"][pos], ix["omax"][pos])
        cells = np.where(np.arange(ne)[None, :] < cnt[:, None], cells, 0)
        return cells, cnt, np.where(right, -1.0, 1.0)

    def cut_points(self, xs: np.ndarray, side: str = "right", ngauss: int = 4):
        """Gauss points on the cuts x = xs[k] through the mesh.

        Each cell crossed by the line x = xs[k] + delta (delta > 0 for side "right", < 0 for
        "left"; the other side where the line leaves the mesh) contributes its intersection with
        x = xs[k] as a segment with ``ngauss`` Gauss-Legendre points. Returns (station (n,),
        points (2, n), cells (n,), weights (n,) [m]).
        """
        ix = self._xindex()
        corners = self.mesh.p[:, self.mesh.t]  # (2, nc, nel)
        nc = corners.shape[1]
        delta, tol = 1e-9 * ix["scale"], 1e-12 * ix["scale"]
        g, gw = np.polynomial.legendre.leggauss(ngauss)
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        st, py, pc, pw = [], [], [], []
        sgn = 1.0 if side == "right" else -1.0
        for k, x0 in enumerate(xs):  # stations
            cells = self.cells_crossed(x0 + sgn * delta)
            if cells.size == 0:
                cells = self.cells_crossed(x0 - sgn * delta)
            if cells.size == 0:
                p = self.mesh.p
                raise InputError(f"section cut at x = {x0:g} m does not cross the mesh "
                                 f"(x from {p[0].min():g} to {p[0].max():g})", field="section_forces.x")
            a = corners[:, :, cells]
            b = corners[:, np.roll(np.arange(nc), -1)][:, :, cells]
            xa, ya, xb, yb = a[0], a[1], b[0], b[1]
            lo, hi = np.minimum(xa, xb), np.maximum(xa, xb)
            cross = (lo <= x0 + tol) & (x0 - tol <= hi) & (hi - lo > tol)
            yc = np.where(cross, ya + (x0 - xa) * (yb - ya) / np.where(cross, xb - xa, 1.0), np.nan)
            vert = (np.abs(xa - x0) <= tol) & (np.abs(xb - x0) <= tol)
            ycat = np.concatenate([yc, np.where(vert, ya, np.nan), np.where(vert, yb, np.nan)])
            ylo, yhi = np.nanmin(ycat, axis=0), np.nanmax(ycat, axis=0)
            half = 0.5 * (yhi - ylo)
            py.append(((ylo + yhi) / 2)[:, None] + half[:, None] * g[None, :])
            pw.append(half[:, None] * gw[None, :])
            pc.append(np.repeat(cells[:, None], ngauss, axis=1))
            st.append(np.full(cells.size * ngauss, k))
        y = np.concatenate([a.ravel() for a in py])
        station = np.concatenate(st)
        cells = np.concatenate([a.ravel() for a in pc])
        return station, np.vstack([xs[station], y]), cells, np.concatenate([a.ravel() for a in pw])

    def reference_coordinates(self, points: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Reference coordinates (2, n, 1) of ``points`` (2, n) [m] in ``cells`` (n,).

        Affine cells: X = DF^-1 (x - F(0)), exact. Other quads: scikit-fem's Newton iteration
        with its tolerance on X scaled to the round-off of x / (cell size) (the default 1e-12
        cannot be met by small cells far from the origin).
        """
        x = points[:, :, None]
        X0 = np.zeros((2, 1))
        Xc = np.full((2, 1), 1.0 / 3.0 if self.shape == "tri" else 0.5)
        origin = self.mapping.F(X0, tind=cells)  # (2, n, 1)
        inv = self.mapping.invDF(Xc, tind=cells)  # (2, 2, n, 1)
        X = np.einsum("ijkl,jkl->ikl", inv, x - origin)
        if self.affine:
            return X
        size = np.abs(np.linalg.det(np.moveaxis(inv[:, :, :, 0], -1, 0))) ** -0.5
        tol = max(1e-12, 100 * np.finfo(float).eps * float(np.abs(points).max() / size.min()))
        return self.mapping.invF(x, tind=cells, newton_tol=tol)

    def grad_probes(self, points: np.ndarray, cells: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Sparse (n, N) matrices giving d/dx and d/dy of a scalar field at ``points`` (2, n) [m]
        inside ``cells`` (n,): the exact FE gradient, no projection."""
        X = self.reference_coordinates(points, cells)
        nb = self.element_dofs.shape[0]
        n = points.shape[1]
        gx = np.empty((n, nb))
        gy = np.empty((n, nb))
        for j in range(nb):  # local shape functions
            gr = self.elem.gbasis(self.mapping, X, j, tind=cells)[0].grad
            gx[:, j], gy[:, j] = gr[0, :, 0], gr[1, :, 0]
        rows = np.repeat(np.arange(n), nb)
        cols = self.element_dofs[:, cells].T.ravel()
        shape = (n, self.N)
        return (sp.csr_matrix((gx.ravel(), (rows, cols)), shape=shape),
                sp.csr_matrix((gy.ravel(), (rows, cols)), shape=shape))

    # -- meshio view ---------------------------------------------------------------------------
    def meshio_cells(self) -> dict[str, np.ndarray]:
        """{meshio cell type: (nel, nb) point indices}, counterclockwise, points = scalar DOFs."""
        conn = self.element_dofs.T.copy()
        c = self.doflocs[:, conn[:, :3]]  # first three corners
        a, b = c[:, :, 1] - c[:, :, 0], c[:, :, 2] - c[:, :, 0]
        area2 = a[0] * b[1] - a[1] * b[0]
        flip = _FLIP[self.shape][: conn.shape[1]]
        conn[area2 < 0] = conn[area2 < 0][:, flip]
        return {ELEMENTS[self.name][2]: conn}


def assemble_plane_stress(mesh, elem, E: float, nu: float, rho: float, thickness: float, intorder: int | None = None):
    """Plane-stress stiffness K [N/m] and consistent mass M [kg] (2N x 2N CSR) of a layer, and the
    vector Basis (ElementVector, DOF 2 s + c, intorder 4 on affine meshes: exact) that matches
    their numbering.

    Same matrices as scikit-fem's BilinearForm with the plane-stress form written out on
    u.grad (checked in tests/test_plane2d.py), assembled without per-pair form calls.

    Parameters
    ----------
    mesh : MeshQuad1 or MeshTri1
        The vertex mesh [m].
    elem : skfem Element or str
        The scalar field element (instance or a name of ``ELEMENTS``).
    E, nu, rho : float
        Young's modulus [Pa], Poisson's ratio [-], density [kg/m^3].
    thickness : float
        Out-of-plane thickness t [m].
    intorder : int, optional
        Quadrature order (default: 4 on affine meshes, else twice the element degree).
    """
    if isinstance(elem, str):
        elem = ELEMENTS[element_name(elem)][1]()
    space = PlaneSpace(mesh, elem, intorder)
    K, M = space.plane_stress_matrices(E, nu, rho, thickness)
    return K, M, space.vector_basis()


def plane_stress_form(E: float, nu: float, thickness: float) -> BilinearForm:
    """The plane-stress bilinear form written out on u.grad components (reference for tests)."""
    lam, mu = plane_stress_moduli(E, nu)

    @BilinearForm
    def form(u, v, w):
        ux, uy, vx, vy = u.grad[0, 0], u.grad[0, 1], u.grad[1, 0], u.grad[1, 1]
        px, py, qx, qy = v.grad[0, 0], v.grad[0, 1], v.grad[1, 0], v.grad[1, 1]
        return thickness * (lam * (ux + vy) * (px + qy) + mu * (2 * ux * px + 2 * vy * qy + (uy + vx) * (py + qx)))

    return form


def _pad(A: sp.csr_matrix, n: int) -> sp.csr_matrix:
    """A with n zero rows and columns appended (CSR, no copy of the entries' order)."""
    A = sp.csr_matrix(A)
    indptr = np.concatenate([A.indptr, np.full(n, A.indptr[-1], dtype=A.indptr.dtype)])
    return sp.csr_matrix((A.data, A.indices, indptr), shape=(A.shape[0] + n, A.shape[1] + n))


def plane_model(space: PlaneSpace, *, material: Material, thickness: float, ties: list[Tie], name: str,
                source: str, section: Section, length: float, height: float, family_cls=None,
                meta: dict | None = None) -> FEModel:
    """Assemble the FE model of a plane-stress layer on ``space`` with named nodes tied by ``ties``.

    Parameters
    ----------
    space : PlaneSpace
        The scalar field space on the mesh.
    material : Material
        E [Pa], nu [-], rho [kg/m^3].
    thickness : float
        Out-of-plane thickness t [m].
    ties : list of Tie
        The named nodes and the mesh sections they are tied to.
    name, source : str
        The model's name and the file it came from.
    section : Section
        The section recorded on the model.
    length : float
        Extent along x [m].
    height : float
        The section height [m] used to spread line loads and normal forces over the section
        (uniform: q / (t h) per volume, sigma_xx = N / (t h)).
    family_cls : type, optional
        The family class of the model (default :class:`PlaneFamily`; imported meshes their own).
    meta : dict, optional
        Descriptive entries added to the model's ``meta``.
    """
    E, nu, rho = material.youngs_modulus, material.poisson_ratio, material.density
    t = float(thickness)
    K0, M0 = space.plane_stress_matrices(E, nu, rho, t)
    N = space.N
    nm = 3 * len(ties)
    ndof = 2 * N + nm
    K, M = _pad(K0, nm), _pad(M0, nm)
    del K0, M0

    dof_kind = np.concatenate([np.tile([DOF_U, DOF_V], N), np.tile([DOF_U, DOF_V, DOF_THETA], len(ties))]).astype(int)
    dof_xy = np.zeros((ndof, 2))
    dof_xy[: 2 * N] = np.repeat(space.doflocs.T, 2, axis=0)
    named: dict[str, NamedNode] = {}
    rows = []
    for k, tie in enumerate(ties):
        master = np.arange(2 * N + 3 * k, 2 * N + 3 * k + 3)
        dof_xy[master] = tie.position
        named[tie.label] = NamedNode(tie.label, np.asarray(tie.position, float), master, tie.kind)
        rows.append(tie_rows(tie, master, ndof))
    G = stack(*rows, n=ndof)
    fe = (family_cls or PlaneFamily)(space, E=E, nu=nu, thickness=t, height=float(height), ties=ties)
    fe.assembled_stiffness = K
    points, cells, point_dofs = fe.geometry()
    return FEModel(
        name=name, source=str(source), family=fe.name, K=K, M=M, dof_kind=dof_kind, dof_xy=dof_xy,
        named_nodes=named, material=material, section=section, constraints=G, length=float(length),
        mesh_points=points, mesh_cells=cells, point_dofs=point_dofs,
        meta={"element": space.name, "elements": int(space.mesh.t.shape[1]), "intorder": space.intorder,
              "affine": space.affine, "thickness": t, "height": float(height), **(meta or {})},
        fe=fe,
    )


@register_family
class PlaneFamily(ElementFamily):
    """Plane-stress layer of thickness t [m] on a PlaneSpace, with 2D reference nodes tied to
    mesh sections: mesh DOFs 2 s + c, then (u, v, theta) per tie (module docstring).

    Parameters
    ----------
    space : PlaneSpace
        The scalar field space on the mesh.
    E, nu : float
        Young's modulus [Pa] and Poisson's ratio [-].
    thickness : float
        Out-of-plane thickness t [m].
    height : float
        The section height h [m] over which line loads and normal forces are spread.
    ties : list of Tie
        The named nodes' ties, in the order of their master DOFs.
    """

    name = "plane2d"
    layer_section = True
    curve_recovery = "auto"

    def __init__(self, space: PlaneSpace, *, E: float, nu: float, thickness: float, height: float, ties: list[Tie]):
        self.space = space
        self.N = space.N
        self.nm = 3 * len(ties)
        self.t = thickness
        self.height = height
        self.area = thickness * height
        self.lam, self.mu = plane_stress_moduli(E, nu)
        self._ties = {tie.label: tie for tie in ties}
        self._node_x = np.array([np.asarray(tie.position, float)[0] for tie in ties])

    @classmethod
    def build(cls, spec) -> FEModel:
        return build_plane2d(spec)

    @property
    def ties(self) -> dict:
        return self._ties

    # -- geometry ----------------------------------------------------------------------------
    def geometry(self):
        space, N = self.space, self.N
        point_dofs = np.column_stack([2 * np.arange(N), 2 * np.arange(N) + 1, -np.ones(N, dtype=int)])
        return space.doflocs.T.copy(), space.meshio_cells(), point_dofs

    def stations(self) -> np.ndarray:
        """The vertex columns x [m] of the mesh."""
        pts = self.space.mesh.p[0]
        scale = max(float(np.ptp(pts)), 1e-300)
        return np.unique(np.round(pts / scale, 12)) * scale

    def force_stations(self, n: int) -> np.ndarray:
        """Mesh node columns (about n of them, ends included), where the nodal section cuts are exact."""
        xs = np.unique(np.round(self.space.doflocs[0], 12))
        if xs.size > n:  # at most about n mesh columns, ends included
            xs = xs[np.unique(np.round(np.linspace(0, xs.size - 1, n)).astype(int))]
        return xs

    # -- fields --------------------------------------------------------------------------------
    def strain_energy_gram(self, U, V=None, diagonal=False):
        return self.space.energy_gram(U, V, self.lam, self.mu, self.t, diagonal=diagonal)

    def _stress(self, u):
        """(sxx, sxy, syy) [Pa] at the quadrature points of the displacement u (ndof,)."""
        gu = self.space.displacement_gradients(np.asarray(u, dtype=float)[: 2 * self.N])
        exx, eyy, gxy = gu[0, 0], gu[1, 1], gu[0, 1] + gu[1, 0]
        sxx, syy, sxy = plane_stress(exx, eyy, gxy, self.lam, self.mu)
        return sxx, sxy, syy

    def _cut_stress(self, U, xq, side):
        space, t = self.space, self.t
        st, pts, cells, w = space.cut_points(xq, side=side)
        Px, Py = space.grad_probes(pts, cells)
        ux, uy = U[0::2], U[1::2]
        exx, eyy, gxy = Px @ ux, Py @ uy, Py @ ux + Px @ uy
        sxx, _, sxy = plane_stress(exx, eyy, gxy, self.lam, self.mu)
        S = sp.csr_matrix((w, (st, np.arange(st.size))), shape=(xq.size, st.size))
        y_axis = (S @ pts[1]) / (S @ np.ones(st.size))
        Sy = sp.csr_matrix((w * (pts[1] - y_axis[st]), (st, np.arange(st.size))), shape=S.shape)
        return t * (S @ sxx), t * (S @ sxy), -t * (Sy @ sxx)

    def _cut_nodal(self, U, xq, side):
        """(N, Q, M) (stations, k) of the free-body cuts at ``xq`` (element boundaries) on ``side``
        (:meth:`_cut_nodal_sides`)."""
        return self._cut_nodal_sides(U, xq, (side,))[side]

    def _cut_nodal_sides(self, U, xq, sides) -> dict:
        """{side: (N, Q, M) (stations, k)} of the free-body cuts at ``xq`` (element boundaries) for
        each of ``sides``, vectorised over the stations: the internal forces of the cells on the
        cut's side (the other one at the mesh ends) at their nodes on the cut, summed in the order
        of a cell-by-cell loop (local node, then cell), so that the numbers equal those of one
        station at a time bit for bit. The element forces of a chunk of stations are made once for
        all sides."""
        space = self.space
        k = U.shape[1]
        xq = np.asarray(xq, dtype=float)
        out = {side: np.zeros((3, xq.size, k)) for side in sides}
        ok = space.is_cut_line(xq)
        if not ok.all():
            x0 = xq[np.flatnonzero(~ok)[0]]
            raise InputError(f"x = {x0:g} m is not an element boundary (a line of mesh nodes that no "
                             "element straddles), which method 'nodal' needs", field="section_forces.x")
        if xq.size == 0:
            return {side: tuple(v) for side, v in out.items()}
        plans = {side: space.cut_cells(xq, side) for side in sides}  # cells (ns, ne), count, sign
        cy = space.cut_centroid_ys(xq)
        tol = space._xindex()["tol"]
        ed_all, xd, yd = space.element_dofs, space.doflocs[0], space.doflocs[1]
        width = sum(p[0].shape[1] for p in plans.values())
        per = max(1, CUT_CHUNK_CELLS // max(width, 1))
        for s0 in range(0, xq.size, per):  # chunks of stations: the element forces of their cells at once
            sl = slice(s0, min(s0 + per, xq.size))
            valid = {side: np.arange(E.shape[1])[None, :] < cnt[sl][:, None] for side, (E, cnt, _) in plans.items()}
            cells = np.unique(np.concatenate([plans[side][0][sl][valid[side]] for side in sides]))
            fx, fy = space.element_forces(U, cells, self.lam, self.mu, self.t)  # (nb, ncells, k)
            x0 = np.ascontiguousarray(xq[sl])
            lo, hi = x0 - tol, x0 + tol
            for side in sides:
                E, _, sign = plans[side]
                Ec, vc = np.ascontiguousarray(E[sl]), np.ascontiguousarray(valid[side])
                where = np.minimum(np.searchsorted(cells, Ec), cells.size - 1)
                # local node, then cell: the order of the loop's sum over (nb, ne), compiled
                cut_sums(fx, fy, where, Ec, vc, ed_all, xd, yd, x0, lo, hi, np.ascontiguousarray(cy[sl]),
                         np.ascontiguousarray(sign[sl], dtype=float), out[side], s0)
        return {side: tuple(v) for side, v in out.items()}

    def section_forces_sides(self, u, xq) -> dict:
        """{"left": ..., "right": ...}: :meth:`section_forces` (recovery "auto") on both sides of
        the stations xq [m] at once, the nodal cuts sharing their element forces."""
        xq = np.atleast_1d(np.asarray(xq, dtype=float))
        U = np.asarray(u, dtype=float)
        U = U.reshape(U.shape[0], -1)[: 2 * self.N]
        on_line = self.space.is_cut_line(xq)
        res = {side: np.zeros((3, xq.size, U.shape[1])) for side in ("left", "right")}
        if on_line.any():
            cuts = self._cut_nodal_sides(U, xq[on_line], ("left", "right"))
            for side in res:
                res[side][:, on_line] = cuts[side]
        if (~on_line).any():
            for side in res:
                res[side][:, ~on_line] = self._cut_stress(U, xq[~on_line], side)
        return {side: {"x": xq, "N": r[0], "Q": r[1], "M": r[2]} for side, r in res.items()}

    def section_forces(self, u, xq=None, side="right", recovery=None):
        """Section forces at stations xq [m] (default: the named nodes' x) for u (ndof,) or
        (ndof, k): dict x, N [N], Q [N], M [N m] on the x^- part from the x^+ part (tension +,
        M = EI v'', dM/dx = -Q), moments about the cut's centroid.

        recovery "stress": cut of the FE stress field, N = t int sigma_xx dy, Q = t int sigma_xy dy,
        M = -t int (y - y_axis) sigma_xx dy with the exact FE gradient at 4 Gauss points per cell
        crossed; at an element boundary the cells on ``side`` ("right" or "left"; the other one
        at the mesh ends). Displacement-based stresses on element edges carry the quadratic
        element's parasitic shear and end-zone errors (docs/plane2d.md: Q of the thin paper strip
        is 3.2x too large on its element edges).
        recovery "nodal": free-body cut at an element boundary (a line x = const of mesh nodes that
        no element straddles): the resultant of the internal forces that the elements on the x^+
        side exert on the cut nodes ("right": the cut nodes and their loads belong to x^-; "left":
        to x^+). In equilibrium with the applied loads to round-off.
        recovery "auto" (the default, None): "nodal" at element boundaries (every named node of a
        plane2d strip), "stress" elsewhere.
        """
        recovery = "auto" if recovery is None else recovery
        if side not in ("right", "left"):
            raise ValueError("side must be 'right' or 'left'")
        if recovery not in ("auto", "stress", "nodal"):
            raise ValueError("recovery must be 'auto', 'stress' or 'nodal'")
        if xq is None:
            xq = self._node_x
        xq = np.atleast_1d(np.asarray(xq, dtype=float))
        U = np.asarray(u, dtype=float)
        one = U.ndim == 1
        U = U.reshape(U.shape[0], -1)[: 2 * self.N]
        if recovery == "auto":
            on_line = self.space.is_cut_line(xq)
        else:
            on_line = np.full(xq.size, recovery == "nodal")
        res = np.zeros((3, xq.size, U.shape[1]))
        if on_line.any():
            res[:, on_line] = self._cut_nodal(U, xq[on_line], side)
        if (~on_line).any():
            res[:, ~on_line] = self._cut_stress(U, xq[~on_line], side)
        out = {"x": xq, "N": res[0], "Q": res[1], "M": res[2]}
        if one:
            out = {k: (v[:, 0] if k != "x" else v) for k, v in out.items()}
        return out

    def point_stress(self, u, points=None):
        """(k, npoints, 3) plane stress (sxx, syy, sxy) [Pa] at the mesh points for u (ndof, k),
        averaged over the cells that share a point (exact FE gradients at each cell's own nodes);
        ``points``: at those point indices only."""
        if points is not None:
            return self.point_stress(u)[:, np.asarray(points, dtype=np.int64)]
        space = self.space
        ed = space.element_dofs  # (nb, nel) scalar DOFs = mesh points
        nb, nel = ed.shape
        pts_idx = ed.T.ravel()
        cells = np.repeat(np.arange(nel), nb)
        Px, Py = space.grad_probes(space.doflocs[:, pts_idx], cells)
        N = space.N
        U = u[: 2 * N]
        ux, uy = U[0::2], U[1::2]
        exx, eyy, gxy = Px @ ux, Py @ uy, Py @ ux + Px @ uy
        comp = np.stack(plane_stress(exx, eyy, gxy, self.lam, self.mu), axis=0)
        count = np.bincount(pts_idx, minlength=N).astype(float)
        avg = sp.csr_matrix((1.0 / count[pts_idx], (pts_idx, np.arange(pts_idx.size))), shape=(N, pts_idx.size))
        return np.stack([avg @ comp[c] for c in range(3)], axis=2).transpose(1, 0, 2)  # (k, N, 3)

    def mass_cross(self, model: FEModel, Mxx: sp.csr_matrix) -> sp.csr_matrix:
        """Mxy = Mxx P with (P b)[u_p] = b[v_p]: u and v share one scalar interpolation per point."""
        pd = model.point_dofs
        ok = (pd[:, 0] >= 0) & (pd[:, 1] >= 0)
        n = model.ndof
        P = sp.csr_matrix((np.ones(int(ok.sum())), (pd[ok, 0], pd[ok, 1])), shape=(n, n))
        Myy = sp.csr_matrix(model.M)[pd[ok, 1]][:, pd[ok, 1]]
        Mu = Mxx[pd[ok, 0]][:, pd[ok, 0]]
        diff = abs(Mu - Myy).max() if Mu.nnz else 0.0
        if diff > 1e-10 * max(abs(Mu).max(), 1e-300):
            raise ValueError(f"the {model.family} model's u and v DOFs do not share one interpolation; "
                             "its family needs its own mass_cross")
        return (Mxx @ P).tocsr()

    # -- loads and stiffening ------------------------------------------------------------------
    def geometric_stiffness(self, u=None, normal_force=None):
        """K_G (ndof x ndof) = t int sigma0_ij du_k/dx_i dv_k/dx_j dA for the plane-stress
        stress of displacement u (ndof,), or sigma0_xx = normal_force(x) / (t h) [N -> Pa]."""
        if normal_force is not None:
            xq = self.space.quad_x()[0]
            sxx = np.asarray(normal_force(xq), dtype=float) * np.ones_like(xq) / self.area
            sxy = syy = 0.0
        elif u is not None:
            sxx, sxy, syy = self._stress(u)
        else:
            raise ValueError("give u or normal_force")
        return _pad(self.space.geometric_matrix(sxx, sxy, syy, self.t), self.nm)

    def geometric_projections(self, U, Se) -> list:
        """[Se^T K_G(u_j) Se (nq, nq)] for the columns u_j of U (ndof, m), without assembling the
        padded (ndof, ndof) K_G: its uu and vv blocks are the one scalar matrix S (N, N), so
        K_G Se = (S Se_x, S Se_y, 0 at the master DOFs). A compiled pass over the cells per load
        (:func:`preprocess.strain_kernels.geometric_apply`: the stress at the quadrature points,
        the cell's S_e and its product with Se's mesh rows in pairs), then one matrix product;
        equal to the projection of :meth:`geometric_stiffness` to round-off."""
        from .strain_kernels import geometric_apply

        Se = np.asarray(Se, dtype=float)
        N, nq = self.N, Se.shape[1]
        space = self.space
        Gx, Gy = space.grads()
        ed = np.ascontiguousarray(space.element_dofs)
        w = np.ascontiguousarray(self.t * space.basis.dx)
        pairs = np.ascontiguousarray(Se[: 2 * N]).reshape(N, 2 * nq)  # row s: (Se[2 s], Se[2 s + 1])
        Y = np.empty((N, 2 * nq))
        out = []
        for j in range(U.shape[1]):  # loads
            u = np.ascontiguousarray(U[: 2 * N, j], dtype=float)
            geometric_apply(u, ed, Gx, Gy, w, self.lam, self.mu, pairs, Y)  # (S Se_x, S Se_y) per point
            out.append(pairs.reshape(2 * N, nq).T @ Y.reshape(2 * N, nq))  # = Se^T K_G Se (masters: no K_G)
        return out

    def line_load(self, direction, q):
        """Consistent load vector (ndof,) of a line load q(x) [N/m] along x (0) or y (1), spread
        over the section as the body force q(x) / (t h) per volume."""
        if direction not in (0, 1):
            raise ValueError("direction must be 0 (x) or 1 (y)")
        xq = self.space.quad_x()[0]
        f = np.asarray(q(xq), dtype=float) * np.ones_like(xq) / self.height
        return np.concatenate([self.space.body_load(direction, f), np.zeros(self.nm)])


def build_plane2d(spec) -> FEModel:
    """Assemble the plane-stress strip of a ``family = "plane2d"`` model spec."""
    d = spec.discretisation
    nx = d.number("elements_x", 100, integer=True, positive=True)
    ny = d.number("elements_y", 2, integer=True, positive=True)
    element = d.string("element", "quad9", choices=PLANE2D_ELEMENTS)
    d.finish()
    if ny % 2:
        raise d.error("elements_y", f"must be even so that a node row lies on the beam axis y = 0, got {ny}")
    nx_all = nx + len(spec.nodes) + 1  # axial_grid: at least one element per segment between stations
    per = {"quad9": 18, "quad8": 16, "tri6": 12}[element]
    nodes = (2 * nx_all + 1) * (2 * ny + 1)
    assembly_check(nx_all * ny * (2 if element == "tri6" else 1), 2 * nodes, per, file=spec.file,
                   field="discretisation.elements_x", asked=nx * ny)
    L = spec.length
    sec = spec.section
    h, t = sec.height, sec.thickness
    for what, want, got in (("area", t * h, sec.area), ("izz", t * h**3 / 12.0, sec.izz)):
        if abs(got - want) > 1e-6 * want:
            raise InputError(
                f"is {got:g} but the plane2d strip of height {h:g} m and thickness {t:g} m has {want:.6g}; "
                "give consistent section values", file=spec.file, field=f"section.{what}",
            )
    for ns in spec.nodes:
        if ns.set is not None:
            raise InputError("is only for family = 'mesh'", file=spec.file, field=f"nodes.{ns.label}.set")
    cls = ELEMENTS[element][1]
    mesh = beam_mesh(L, h, nx, ny, element, stations=[n.x for n in spec.nodes])
    space = PlaneSpace(mesh, cls())
    tol = 1e-8 * max(L, h)
    ties = []
    for ns in spec.nodes:
        kind = ns.interface or ("rigid" if (abs(ns.x) < tol or abs(ns.x - L) < tol) else "averaging")
        sel = dofs_at_x(space.doflocs, ns.x, tol)
        fld = f"nodes.{ns.label}"
        if sel.size == 0:
            raise InputError(f"x = {ns.x:g} m has no section line of the mesh", file=spec.file, field=fld + ".x")
        tie = Tie(str(ns.label), np.array([ns.x, ns.y]), kind,
                  section_nodes(mesh, space.elem, space.dofs, space.doflocs, sel))
        check_tie(tie, file=spec.file, field=fld)
        ties.append(tie)
    section = Section(area=t * h, izz=t * h**3 / 12.0, height=h, thickness=t)
    return plane_model(space, material=spec.material, thickness=t, ties=ties, name=spec.name, source=spec.file,
                       section=section, length=L, height=h,
                       meta={"elements_x": int(mesh.t.shape[1] // (ny * (2 if element == "tri6" else 1))),
                             "elements_y": ny})


__all__ = ["ELEMENTS", "PLANE2D_ELEMENTS", "INTERFACES", "PlaneFamily", "PlaneSpace", "assemble_plane_stress",
           "beam_mesh", "build_plane2d", "is_affine", "plane_model", "plane_stress", "plane_stress_form",
           "plane_stress_moduli"]
