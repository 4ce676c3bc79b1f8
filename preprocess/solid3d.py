"""3D solid elements (tetra, tetra10, hexahedron, hexahedron20, hexahedron27, wedge) and the solid family.

Isotropic linear elasticity on isoparametric cells in meshio's node order: stiffness, consistent
mass, geometric stiffness of a stress state, stresses at Gauss points and nodes, boundary faces
with area weights and pressure / traction loads, body loads of an acceleration field. Vectorised
over (elements, Gauss points) with numpy; no loop over elements. Frame: the model frame; SI
units; stress in Voigt order xx, yy, zz, yz, xz, xy [Pa]. docs/solids.md states the node orders,
the Gauss rules, the sign conventions and what is tested.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from skfem.quadrature import get_quadrature_tet, get_quadrature_tri

from .family import ElementFamily

VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")
_VOIGT_IJ = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
CHUNK = 20000  # elements per assembly chunk (bounds the (chunk, 3n, 3n) element-matrix buffer)


# -- polynomial reference elements ------------------------------------------------------------------
def _monomials(max_deg: int, dim: int, keep) -> np.ndarray:
    e = np.stack(np.meshgrid(*[np.arange(max_deg + 1)] * dim, indexing="ij"), -1).reshape(-1, dim)
    e = e[[keep(x) for x in e]]
    return e[np.lexsort(e.T[::-1])]


class _Poly:
    """Shape functions N_i(xi) = sum_m C[m, i] xi^e_m interpolating at the reference nodes
    (Vandermonde inverse): one code path for every cell, derivatives exact."""

    def __init__(self, nodes: np.ndarray, exps: np.ndarray):
        self.nodes = np.asarray(nodes, dtype=float)
        self.exps = np.asarray(exps)
        if self.exps.shape[0] != self.nodes.shape[0]:
            raise ValueError("one monomial per reference node")
        self.C = np.linalg.inv(self._pow(self.nodes))

    def _pow(self, x):
        return np.prod(x[:, None, :] ** self.exps[None], axis=2)  # (q, m)

    def values(self, x) -> np.ndarray:
        """N (q, n) at reference points x (q, dim)."""
        return self._pow(np.atleast_2d(x)) @ self.C

    def grads(self, x) -> np.ndarray:
        """dN/dxi (q, n, dim) at reference points x (q, dim)."""
        x = np.atleast_2d(x)
        q, dim = x.shape
        out = np.empty((q, self.C.shape[1], dim))
        for k in range(dim):
            e = self.exps.copy()
            c = e[:, k].astype(float)
            e[:, k] = np.maximum(e[:, k] - 1, 0)
            P = np.prod(x[:, None, :] ** e[None], axis=2) * c[None]
            out[:, :, k] = P @ self.C
        return out


def _gauss(n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _tensor_rule(n: int, dim: int):
    x, w = _gauss(n)
    X = np.stack(np.meshgrid(*[x] * dim, indexing="ij"), -1).reshape(-1, dim)
    W = np.prod(np.stack(np.meshgrid(*[w] * dim, indexing="ij"), -1).reshape(-1, dim), axis=1)
    return X, W


def _tet_rule(degree: int):
    X, W = get_quadrature_tet(degree)  # Keast rules on the unit tetrahedron (volume 1/6)
    return X.T.copy(), W.copy()


def _tri_rule(degree: int):
    X, W = get_quadrature_tri(degree)  # Strang-Fix / Dunavant rules on the unit triangle (area 1/2)
    return X.T.copy(), W.copy()


def _wedge_rule(tri_degree: int, n: int):
    X2, W2 = _tri_rule(tri_degree)
    x, w = _gauss(n)
    X = np.column_stack([np.repeat(X2, len(x), axis=0), np.tile(x, len(X2))])
    return X, np.repeat(W2, len(x)) * np.tile(w, len(W2))


_HEX8 = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
_HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
_HEX_FACE_CENTRES = [(0, 3, 7, 4), (1, 2, 6, 5), (0, 1, 5, 4), (3, 2, 6, 7), (0, 1, 2, 3), (4, 5, 6, 7)]
_TET4 = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
_TET_EDGES = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
_WEDGE6 = np.array([[0, 0, -1], [1, 0, -1], [0, 1, -1], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float)


def _mid(nodes, pairs):
    return np.array([(nodes[a] + nodes[b]) / 2 for a, b in pairs])


_HEX20 = np.vstack([_HEX8, _mid(_HEX8, _HEX_EDGES)])
_HEX27 = np.vstack([_HEX20, [_HEX8[list(f)].mean(axis=0) for f in _HEX_FACE_CENTRES], [[0, 0, 0]]])
_TET10 = np.vstack([_TET4, _mid(_TET4, _TET_EDGES)])

# boundary faces of each cell: (face type, local nodes), corners counterclockwise seen from outside
# (outward normal (x1 - x0) x (x_last_corner - x0)), then the face's mid-edge nodes (and centre)
_TET_FACES = [(0, 2, 1, 6, 5, 4), (0, 1, 3, 4, 8, 7), (0, 3, 2, 7, 9, 6), (1, 2, 3, 5, 9, 8)]
_HEX_FACES = [(0, 3, 2, 1, 11, 10, 9, 8, 24), (4, 5, 6, 7, 12, 13, 14, 15, 25), (0, 1, 5, 4, 8, 17, 12, 16, 22),
              (3, 7, 6, 2, 19, 14, 18, 10, 23), (0, 4, 7, 3, 16, 15, 19, 11, 20), (1, 2, 6, 5, 9, 18, 13, 17, 21)]
_WEDGE_FACES = [("triangle", (0, 2, 1)), ("triangle", (3, 4, 5)), ("quad", (0, 1, 4, 3)), ("quad", (1, 2, 5, 4)),
                ("quad", (2, 0, 3, 5))]


@dataclass(frozen=True)
class FaceType:
    """A reference face: meshio type, corner count, shape functions, integration rule."""

    name: str
    corners: int
    poly: _Poly
    rule: tuple


@dataclass(frozen=True)
class CellType:
    """A reference cell in meshio's node order: shape functions, Gauss rules, faces.

    ``stiffness_rule`` integrates K and the stresses, ``mass_rule`` the mass and body loads
    (exact for affine cells), ``ccx_mass_rule`` CalculiX's where it differs: C3D10 integrates its
    mass at its 4 stiffness points (e_c3d.f, gauss3d5), degree 2 for the degree-4 N_i N_j, and so
    does a ``reduced`` hexahedron20 (C3D20R: 2^3 points for stiffness and mass); the other cells'
    CalculiX rules equal ``mass_rule`` here (C3D8 2^3, C3D20 3^3 points).
    """

    name: str
    corners: int
    poly: _Poly
    stiffness_rule: tuple
    mass_rule: tuple
    faces: tuple  # ((face type name, local node ids), ...)
    reduced: bool = False  # stiffness by a reduced rule (preprocess.mesh3d.cell_type)

    @property
    def nodes(self) -> int:
        return self.poly.nodes.shape[0]

    @property
    def ccx_mass_rule(self) -> tuple:
        return self.stiffness_rule if self.name == "tetra10" or self.reduced else self.mass_rule

    @property
    def quadratic(self) -> bool:
        return self.nodes > self.corners


def _face_types() -> dict[str, FaceType]:
    t3 = np.array([[0, 0], [1, 0], [0, 1]], float)
    t6 = np.vstack([t3, _mid(t3, [(0, 1), (1, 2), (2, 0)])])
    q4 = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    q8 = np.vstack([q4, _mid(q4, [(0, 1), (1, 2), (2, 3), (3, 0)])])
    q9 = np.vstack([q8, [[0, 0]]])
    lin3 = _monomials(1, 2, lambda e: e.sum() <= 1)
    quad6 = _monomials(2, 2, lambda e: e.sum() <= 2)
    bil = _monomials(1, 2, lambda e: True)
    ser8 = _monomials(3, 2, lambda e: e.max() <= 2 and (e.sum() <= 2 or (e.sum() == 3 and e.min() == 1)))
    biq = _monomials(2, 2, lambda e: True)
    return {"triangle": FaceType("triangle", 3, _Poly(t3, lin3), _tri_rule(2)),
            "triangle6": FaceType("triangle6", 3, _Poly(t6, quad6), _tri_rule(4)),
            "quad": FaceType("quad", 4, _Poly(q4, bil), _tensor_rule(2, 2)),
            "quad8": FaceType("quad8", 4, _Poly(q8, ser8), _tensor_rule(3, 2)),
            "quad9": FaceType("quad9", 4, _Poly(q9, biq), _tensor_rule(3, 2))}


def _cell_types() -> dict[str, CellType]:
    lin = _monomials(1, 3, lambda e: e.sum() <= 1)
    quad = _monomials(2, 3, lambda e: e.sum() <= 2)
    tril = _monomials(1, 3, lambda e: True)
    # serendipity: the complete quadratic plus x^2 y, ..., xyz, x^2 yz, x y^2 z, x y z^2 (20 terms)
    ser = _monomials(2, 3, lambda e: (e.sum() <= 2) or (e.sum() == 3 and (e == 2).sum() <= 1)
                     or (e.sum() == 4 and (e == 2).sum() == 1 and (e == 1).sum() == 2))
    triq = _monomials(2, 3, lambda e: True)
    wed = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]])
    tet_f = [("triangle", f[:3]) for f in _TET_FACES]
    tet10_f = [("triangle6", f) for f in _TET_FACES]
    hex_f = [("quad", f[:4]) for f in _HEX_FACES]
    hex20_f = [("quad8", f[:8]) for f in _HEX_FACES]
    hex27_f = [("quad9", f) for f in _HEX_FACES]
    return {
        # tet4: K constant (1 point); mass degree 2 (4 points)
        "tetra": CellType("tetra", 4, _Poly(_TET4, lin), _tet_rule(1), _tet_rule(2), tuple(tet_f)),
        # tet10: K degree 2 (4 points, CalculiX's C3D10 rule); mass degree 4 (14-point degree-5 rule, positive weights)
        "tetra10": CellType("tetra10", 4, _Poly(_TET10, quad), _tet_rule(2), _tet_rule(5), tuple(tet10_f)),
        # hexes: tensor Gauss, 2^3 for the trilinear, 3^3 for the quadratic cells (K and mass exact when affine)
        "hexahedron": CellType("hexahedron", 8, _Poly(_HEX8, tril), _tensor_rule(2, 3), _tensor_rule(2, 3), tuple(hex_f)),
        "hexahedron20": CellType("hexahedron20", 8, _Poly(_HEX20, ser), _tensor_rule(3, 3), _tensor_rule(3, 3),
                                 tuple(hex20_f)),
        "hexahedron27": CellType("hexahedron27", 8, _Poly(_HEX27, triq), _tensor_rule(3, 3), _tensor_rule(3, 3),
                                 tuple(hex27_f)),
        # wedge: triangle degree 2 (3 points) x 2 Gauss points
        "wedge": CellType("wedge", 6, _Poly(_WEDGE6, wed), _wedge_rule(2, 2), _wedge_rule(2, 2), tuple(_WEDGE_FACES)),
    }


FACE_TYPES = _face_types()
CELL_TYPES = _cell_types()
SUPPORTED_CELLS_3D = tuple(CELL_TYPES)


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame constants (lambda, mu) [Pa] of E [Pa], nu [-]."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def von_mises(s: np.ndarray) -> np.ndarray:
    """von Mises stress [Pa] of Voigt stresses s (..., 6) (xx, yy, zz, yz, xz, xy)."""
    s = np.asarray(s, dtype=float)
    xx, yy, zz, yz, xz, xy = np.moveaxis(s, -1, 0)
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (yz**2 + xz**2 + xy**2))


def _to_voigt(T: np.ndarray) -> np.ndarray:
    return np.stack([T[..., i, j] for i, j in _VOIGT_IJ], axis=-1)


def _from_voigt(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=float)
    T = np.empty(s.shape[:-1] + (3, 3))
    for k, (i, j) in enumerate(_VOIGT_IJ):
        T[..., i, j] = T[..., j, i] = s[..., k]
    return T


# -- geometry at integration points ------------------------------------------------------------------
@dataclass
class Block:
    """The cells of one type: ``conn`` (nel, n) point ids in meshio order."""

    cell: CellType
    conn: np.ndarray


def _jacobian(X: np.ndarray, dN: np.ndarray):
    """J (e, q, 3, 3) = dx/dxi, det J (e, q) and J^-1 of cell nodes X (e, n, 3), dN/dxi (q, n, 3)."""
    J = np.einsum("enj,qnk->eqjk", X, dN)
    det = np.linalg.det(J)
    return J, det


def _affine(cell: CellType, X: np.ndarray, rtol: float = 1e-10) -> bool:
    """True if every cell maps affinely from its reference (tets with straight edges and midpoint
    mid-nodes): its nodes are the affine image of the corners' map."""
    if not cell.name.startswith("tetra"):
        return False
    c = X[:, :4]
    A = c[:, 1:] - c[:, :1]  # (e, 3, 3) rows: x1-x0, x2-x0, x3-x0
    pred = c[:, :1] + np.einsum("nk,ekj->enj", cell.poly.nodes, A)
    scale = np.abs(A).max()
    return bool(np.abs(pred - X).max() <= rtol * scale)


def cell_geometry(cell: CellType, X: np.ndarray, rule: tuple):
    """(N (q, n), grads dN/dx (e, q, n, 3), dV = w det J (e, q)) of cells X (e, n, 3).

    Affine cells (straight-sided tets) take J from the corners, once per cell (the fast path);
    others per integration point.
    """
    xq, wq = rule
    N = cell.poly.values(xq)
    dN = cell.poly.grads(xq)
    if _affine(cell, X):
        c = X[:, :4]
        J = np.transpose(c[:, 1:] - c[:, :1], (0, 2, 1))  # (e, 3, 3): dx_j/dxi_k
        det = np.linalg.det(J)
        inv = np.linalg.inv(J)
        G = np.einsum("qnk,ekj->eqnj", dN, inv)
        return N, G, det[:, None] * wq[None]
    J, det = _jacobian(X, dN)
    inv = np.linalg.inv(J)
    G = np.einsum("qnk,eqkj->eqnj", dN, inv)
    return N, G, det * wq[None]


def min_jacobian(cell: CellType, X: np.ndarray) -> np.ndarray:
    """The smallest det J (e,) of each cell at its stiffness and mass integration points [m^3 per
    unit reference volume]: <= 0 where a cell is inverted or degenerate."""
    xq = np.vstack([cell.stiffness_rule[0], cell.mass_rule[0]])
    _, det = _jacobian(X, cell.poly.grads(xq))
    return det.min(axis=1)


# -- the solid mesh and its matrices ------------------------------------------------------------------
class SolidMesh:
    """Points (npoints, 3) [m] and cell blocks; DOF 3 p + a is displacement a (x, y, z) of point p."""

    def __init__(self, points: np.ndarray, blocks: list[Block]):
        self.points = np.asarray(points, dtype=float)
        self.blocks = blocks

    @property
    def npoints(self) -> int:
        return self.points.shape[0]

    @property
    def ndof(self) -> int:
        return 3 * self.npoints

    @property
    def nel(self) -> int:
        return sum(len(b.conn) for b in self.blocks)

    def _chunks(self):
        for b in self.blocks:
            for s in range(0, len(b.conn), CHUNK):
                yield b, b.conn[s:s + CHUNK]

    def _scalar(self, blocks_local) -> sp.csr_matrix:
        rows, cols, vals = [], [], []
        for conn, Ae in blocks_local:
            n = conn.shape[1]
            rows.append(np.repeat(conn, n, axis=1).ravel())
            cols.append(np.tile(conn, (1, n)).ravel())
            vals.append(Ae.ravel())
        A = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.npoints, self.npoints)).tocsr()
        A.sum_duplicates()
        return A

    @staticmethod
    def _expand(A: sp.csr_matrix) -> sp.csr_matrix:
        """kron(A, I3): a scalar point matrix on the 3 displacement DOFs of every point."""
        return sp.kron(A, sp.identity(3, format="csr"), format="csr")

    def stiffness(self, E: float, nu: float) -> sp.csr_matrix:
        """K (3 npoints, 3 npoints) [N/m] of isotropic linear elasticity:
        K_ia,jb = int lambda N_i,a N_j,b + mu N_i,b N_j,a + mu delta_ab N_i,c N_j,c dV."""
        lam, mu = lame(E, nu)
        rows, cols, vals = [], [], []
        idx = np.int32 if self.ndof < 2**31 - 1 else np.int64
        for b, conn in self._chunks():
            _, G, dV = cell_geometry(b.cell, self.points[conn], b.cell.stiffness_rule)
            e, q, n, _ = G.shape
            Gw = (G * dV[..., None, None]).reshape(e, q, 3 * n)
            A = np.matmul(np.transpose(Gw, (0, 2, 1)), G.reshape(e, q, 3 * n)).reshape(e, n, 3, n, 3)
            S = mu * np.einsum("eiaja->eij", A)
            Ke = np.multiply(A, lam)
            for a in range(3):
                Ke[:, :, a, :, :] += mu * np.swapaxes(A[:, :, :, :, a], 2, 3)
                Ke[:, :, a, :, a] += S
            dofs = (3 * conn[:, :, None] + np.arange(3, dtype=conn.dtype)).reshape(e, 3 * n).astype(idx)
            rows.append(np.repeat(dofs, 3 * n, axis=1).ravel())
            cols.append(np.tile(dofs, (1, 3 * n)).ravel())
            vals.append(Ke.reshape(e, -1))
            del A, Ke, Gw
        K = sp.coo_matrix((np.concatenate([v.ravel() for v in vals]), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.ndof, self.ndof)).tocsr()
        K.sum_duplicates()
        return K

    def scalar_mass(self, rho: float, rule: str = "exact") -> sp.csr_matrix:
        """int rho N_i N_j dV (npoints, npoints) [kg]; ``rule`` "exact" (the cell's mass rule) or
        "ccx" (CalculiX's: tetra10 at its 4 stiffness points)."""
        parts = []
        for b, conn in self._chunks():
            r = b.cell.mass_rule if rule == "exact" else b.cell.ccx_mass_rule
            N, _, dV = cell_geometry(b.cell, self.points[conn], r)
            parts.append((conn, rho * np.einsum("eq,qi,qj->eij", dV, N, N)))
        return self._scalar(parts)

    def mass(self, rho: float, rule: str = "exact") -> sp.csr_matrix:
        """Consistent mass (3 npoints, 3 npoints) [kg]."""
        return self._expand(self.scalar_mass(rho, rule))

    def volume(self) -> float:
        return float(sum(cell_geometry(b.cell, self.points[c], b.cell.mass_rule)[2].sum() for b, c in self._chunks()))

    def gauss_points(self):
        """Per block: x (nel, q, 3) [m] of the stiffness (stress) points."""
        out = []
        for b in self.blocks:
            N = b.cell.poly.values(b.cell.stiffness_rule[0])
            out.append(np.einsum("qn,enj->eqj", N, self.points[b.conn]))
        return out

    def _grad_u(self, b: Block, conn, G, U):
        """du_a/dx_b (k, e, q, 3, 3) of U (npoints, 3, k)."""
        ue = U[conn]  # (e, n, 3, k)
        return np.einsum("enak,eqnb->keqab", ue, G)

    def energy_gram(self, U: np.ndarray, V: np.ndarray | None, E: float, nu: float,
                    diagonal: bool = False) -> np.ndarray:
        """U^T K V (kU, kV) [N m] of U, V (3 npoints, k) from the strains at the stiffness points
        (K of :meth:`stiffness`: sigma : eps = lambda tr(eps_U) tr(eps_V) + 2 mu eps_U : eps_V), or
        the (kU,) diagonal of U^T K U; chunks of cells bound the strain buffers."""
        lam, mu = lame(E, nu)
        kU = U.shape[1]
        kV = kU if V is None else V.shape[1]
        out = np.zeros(kU) if diagonal else np.zeros((kU, kV))
        Us = U.reshape(self.npoints, 3 * kU)
        Vs = None if V is None else V.reshape(self.npoints, 3 * kV)

        def strains(W, conn, G, k):  # (e, q, 3, 3, k): du_a/dx_b
            e, q, n, _ = G.shape
            H = np.transpose(G, (0, 1, 3, 2)).reshape(e, 3 * q, n) @ W[conn]  # (e, 3q [q, b], 3k [a, k])
            return H.reshape(e, q, 3, 3, k).transpose(0, 1, 3, 2, 4)

        for b in self.blocks:
            q = len(b.cell.stiffness_rule[1])
            step = max(1, int(4e6 // (q * 9 * max(kU, kV))))
            for s0 in range(0, len(b.conn), step):
                conn = b.conn[s0:s0 + step]
                _, G, dV = cell_geometry(b.cell, self.points[conn], b.cell.stiffness_rule)
                HU = strains(Us, conn, G, kU)
                HV = HU if Vs is None else strains(Vs, conn, G, kV)
                w = dV.reshape(-1, 1)
                trU = np.einsum("eqaak->eqk", HU).reshape(-1, kU)
                trV = trU if Vs is None else np.einsum("eqaak->eqk", HV).reshape(-1, kV)
                if diagonal:
                    out += lam * np.einsum("pk,pk->k", trU, w * trV)
                else:
                    out += lam * (trU.T @ (w * trV))
                for a in range(3):
                    for c in range(a, 3):
                        eU = (0.5 * (HU[:, :, a, c] + HU[:, :, c, a])).reshape(-1, kU)
                        eV = eU if Vs is None else (0.5 * (HV[:, :, a, c] + HV[:, :, c, a])).reshape(-1, kV)
                        f = 2 * mu * (1.0 if a == c else 2.0)
                        if diagonal:
                            out += f * np.einsum("pk,pk->k", eU, w * eV)
                        else:
                            out += f * (eU.T @ (w * eV))
        return out

    @staticmethod
    def _stress_of(H, lam, mu):
        eps = 0.5 * (H + np.swapaxes(H, -1, -2))
        tr = np.trace(eps, axis1=-2, axis2=-1)
        return lam * tr[..., None, None] * np.eye(3) + 2 * mu * eps

    def gauss_stress(self, u: np.ndarray, E: float, nu: float) -> list[np.ndarray]:
        """Per block: stress (k, nel, q, 6) [Pa] (Voigt xx, yy, zz, yz, xz, xy) at the stiffness
        points of u (3 npoints,) or (3 npoints, k)."""
        lam, mu = lame(E, nu)
        U = np.asarray(u, dtype=float).reshape(self.npoints, 3, -1)
        out = []
        for b in self.blocks:
            _, G, _ = cell_geometry(b.cell, self.points[b.conn], b.cell.stiffness_rule)
            out.append(_to_voigt(self._stress_of(self._grad_u(b, b.conn, G, U), lam, mu)))
        return out

    def nodal_stress(self, u: np.ndarray, E: float, nu: float, points: np.ndarray | None = None) -> np.ndarray:
        """Stress (k, npoints, 6) [Pa] at the points: in each cell evaluated at its nodes (the
        displacement gradient there), then the mean over the cells that share the point.

        ``points`` (m,) point indices: the stress (k, m, 6) at those only, from the cells that
        hold them (the same numbers as the full field's rows; the interface ties of a reduction
        need a few hundred points of 1e5)."""
        lam, mu = lame(E, nu)
        U = np.asarray(u, dtype=float).reshape(self.npoints, 3, -1)
        k = U.shape[2]
        want = None
        if points is not None:
            want = np.zeros(self.npoints, dtype=bool)
            want[np.asarray(points, dtype=np.int64)] = True
        acc = np.zeros((k, self.npoints, 6))
        cnt = np.zeros(self.npoints)
        for b, conn in self._chunks():
            if want is not None:
                conn = conn[want[conn].any(axis=1)]  # the cells at a wanted point
                if conn.shape[0] == 0:
                    continue
            rule = (b.cell.poly.nodes, np.ones(b.cell.nodes))
            _, G, _ = cell_geometry(b.cell, self.points[conn], rule)
            s = _to_voigt(self._stress_of(self._grad_u(b, conn, G, U), lam, mu))  # (k, e, n, 6)
            for kk in range(k):
                for c in range(6):
                    acc[kk, :, c] += np.bincount(conn.ravel(), s[kk, :, :, c].ravel(), minlength=self.npoints)
            cnt += np.bincount(conn.ravel(), minlength=self.npoints)
        out = acc / np.maximum(cnt, 1)[None, :, None]
        return out if points is None else out[:, np.asarray(points, dtype=np.int64)]

    def geometric_stiffness(self, stress: list[np.ndarray]) -> sp.csr_matrix:
        """K_G (3 npoints, 3 npoints) [N/m] = int G^T S G dV of the Cauchy stress given per block at
        the stiffness points, (nel, q, 6) Voigt [Pa]: K_G,ia,jb = delta_ab int N_i,c s_cd N_j,d dV."""
        parts = []
        for b, s in zip(self.blocks, stress):
            _, G, dV = cell_geometry(b.cell, self.points[b.conn], b.cell.stiffness_rule)
            T = _from_voigt(s) * dV[..., None, None]
            parts.append((b.conn, np.einsum("eqic,eqcd,eqjd->eij", G, T, G)))
        return self._expand(self._scalar(parts))

    def body_load(self, rho: float, a0, B, origin) -> np.ndarray:
        """int N_i rho a(c) dV (3 npoints,) [N] of a(c) = a0 + B (c - origin) [m/s^2]."""
        a0, B, o = np.asarray(a0, float), np.asarray(B, float), np.asarray(origin, float)
        f = np.zeros((self.npoints, 3))
        for b, conn in self._chunks():
            N, _, dV = cell_geometry(b.cell, self.points[conn], b.cell.mass_rule)
            xq = np.einsum("qn,enj->eqj", N, self.points[conn])
            a = a0 + (xq - o) @ B.T  # (e, q, 3)
            fe = rho * np.einsum("eq,qn,eqa->ena", dV, N, a)
            for c in range(3):
                f[:, c] += np.bincount(conn.ravel(), fe[..., c].ravel(), minlength=self.npoints)
        return f.ravel()

    # -- boundary faces ------------------------------------------------------------------------------
    @cached_property
    def boundary_faces(self) -> dict[str, np.ndarray]:
        """Face type -> (nf, k) point ids of the faces that belong to one cell only, oriented with
        the outward normal (corners counterclockwise seen from outside)."""
        keys, faces = [], []
        for b in self.blocks:
            for ftype, loc in b.cell.faces:
                f = b.conn[:, list(loc)]
                nc = FACE_TYPES[ftype].corners
                key = np.full((len(f), 4), -1, dtype=np.int64)
                key[:, 4 - nc:] = np.sort(f[:, :nc], axis=1)
                keys.append(key)
                faces.append((ftype, f))
        if not keys:
            return {}
        allk = np.vstack(keys)
        _, inv, cnt = np.unique(allk, axis=0, return_inverse=True, return_counts=True)
        once = cnt[inv.ravel()] == 1
        out: dict[str, list] = {}
        s = 0
        for ftype, f in faces:
            sel = once[s:s + len(f)]
            s += len(f)
            if sel.any():
                out.setdefault(ftype, []).append(f[sel])
        return {k: np.vstack(v) for k, v in out.items()}

    @cached_property
    def boundary_nodes(self) -> np.ndarray:
        """Point ids on the boundary surface (sorted)."""
        f = self.boundary_faces
        return np.unique(np.concatenate([v.ravel() for v in f.values()])) if f else np.zeros(0, np.int64)

    def faces_within(self, nodes) -> dict[str, np.ndarray]:
        """The boundary faces whose every node is in ``nodes`` (point ids)."""
        inset = np.zeros(self.npoints, bool)
        inset[np.asarray(nodes, dtype=np.int64)] = True
        out = {}
        for ft, f in self.boundary_faces.items():
            sel = inset[f].all(axis=1)
            if sel.any():
                out[ft] = f[sel]
        return out

    def _face_geometry(self, ftype: str, f: np.ndarray):
        """N (q, k), area-scaled outward normals n dA (nf, q, 3) and points x (nf, q, 3)."""
        F = FACE_TYPES[ftype]
        xq, wq = F.rule
        N, dN = F.poly.values(xq), F.poly.grads(xq)
        X = self.points[f]
        t1 = np.einsum("fkj,qk->fqj", X, dN[:, :, 0])
        t2 = np.einsum("fkj,qk->fqj", X, dN[:, :, 1])
        return N, np.cross(t1, t2) * wq[None, :, None], np.einsum("qk,fkj->fqj", N, X)

    def face_integrals(self, faces: dict[str, np.ndarray] | None = None, lumped: bool = False) -> np.ndarray:
        """int N_i dA (npoints,) [m^2] over ``faces`` (default: the whole boundary); ``lumped``:
        each face's area shared in proportion to int N_i^2 dA (HRZ; positive on quadratic faces,
        where int N_i dA is 0 at tri6 corners and negative at quad8 corners)."""
        w = np.zeros(self.npoints)
        for ft, f in (self.boundary_faces if faces is None else faces).items():
            N, nA, _ = self._face_geometry(ft, f)
            dA = np.linalg.norm(nA, axis=2)  # (nf, q)
            if lumped:
                d = np.einsum("fq,qk->fk", dA, N**2)
                share = d / d.sum(axis=1, keepdims=True) * dA.sum(axis=1, keepdims=True)
            else:
                share = np.einsum("fq,qk->fk", dA, N)
            w += np.bincount(f.ravel(), share.ravel(), minlength=self.npoints)
        return w

    def face_load(self, faces: dict[str, np.ndarray], pressure: float = 0.0, traction=None) -> np.ndarray:
        """Consistent load (3 npoints,) [N] of a pressure p [Pa] (positive pushing into the body,
        along -n) and a traction t (3,) [Pa, model frame] on ``faces``: f_i = int N_i (t - p n) dA."""
        t = np.zeros(3) if traction is None else np.asarray(traction, float)
        f = np.zeros((self.npoints, 3))
        for ft, fc in faces.items():
            N, nA, _ = self._face_geometry(ft, fc)
            dA = np.linalg.norm(nA, axis=2)
            q = t[None, None, :] * dA[..., None] - pressure * nA  # (nf, q, 3)
            fe = np.einsum("qk,fqa->fka", N, q)
            for c in range(3):
                f[:, c] += np.bincount(fc.ravel(), fe[..., c].ravel(), minlength=self.npoints)
        return f.ravel()

    def surface_corners(self) -> np.ndarray:
        """(nf, 3|4) corner point ids of the boundary faces, quads padded with -1 where mixed."""
        parts = [f[:, : FACE_TYPES[ft].corners] for ft, f in self.boundary_faces.items()]
        if not parts:
            return np.zeros((0, 3), np.int64)
        w = max(p.shape[1] for p in parts)
        return np.vstack([np.pad(p, ((0, 0), (0, w - p.shape[1])), constant_values=-1) for p in parts])


# -- the family --------------------------------------------------------------------------------------
def _pad(A: sp.csr_matrix, n: int) -> sp.csr_matrix:
    A = sp.csr_matrix(A)
    return sp.csr_matrix((A.data, A.indices, np.concatenate([A.indptr, np.full(n - A.shape[0], A.indptr[-1])])),
                         shape=(n, n))


class SolidFamily(ElementFamily):
    """The 3D solid family of a meshed body (``family = "mesh"`` model files with 3D cells,
    :func:`preprocess.mesh3d.build_solid_model`): DOFs 0 .. 3 npoints - 1 are the points'
    displacements (3 p + a), then 6 DOFs (ux, uy, uz, rx, ry, rz) of every named node."""

    name = "solid3d"
    file_family = "mesh"
    needs_section = False
    needs_geometry = False
    needs_mesh = True
    nodes_by_set = True
    nodes_optional = True
    dim = 3

    def __init__(self, mesh: SolidMesh, *, E: float, nu: float, rho: float, ndof: int, ties: dict | None = None,
                 mass_rule: str = "exact"):
        self.mesh = mesh
        self.E, self.nu, self.rho = float(E), float(nu), float(rho)
        self.ndof = int(ndof)
        self._ties = dict(ties or {})
        self.mass_rule = mass_rule

    @classmethod
    def build(cls, spec):
        from .mesh3d import build_solid_model  # the mesh family reads the file and calls it

        from .mesh_import import mesh_path, read_mesh

        path = mesh_path(spec)
        return build_solid_model(spec, read_mesh(path), path)

    @property
    def ties(self) -> dict:
        return self._ties

    def _solid(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        return u[: self.mesh.ndof]

    # -- geometry
    def geometry(self):
        """(points (npoints, 3) [m], {meshio type: conn}, point_dofs (npoints, 6): ux, uy, uz DOFs,
        -1 for the rotations)."""
        n = self.mesh.npoints
        pd = -np.ones((n, 6), dtype=np.int64)
        pd[:, :3] = 3 * np.arange(n)[:, None] + np.arange(3)
        cells: dict[str, list] = {}
        for b in self.mesh.blocks:
            cells.setdefault(b.cell.name, []).append(b.conn)
        return self.mesh.points, {k: np.vstack(v) for k, v in cells.items()}, pd

    def surface(self):
        return self.mesh.surface_corners()

    def stations(self):
        raise NotImplementedError("a solid has no stations along a beam axis (solid3d: no section forces; "
                                  "stresses from point_stress)")

    def force_stations(self, n):
        raise NotImplementedError("a solid has no section-force stations (solid3d: stresses from point_stress)")

    def section_forces(self, u, xq=None, side="right", recovery=None):
        raise NotImplementedError("solids have no section forces (solid3d): read point_stress / gauss_stress; "
                                  "resultants over a cut are not available yet")

    def mass_cross(self, model, Mxx):
        raise NotImplementedError("mass_cross is a planar SID term; spatial SIDs are not available yet")

    def energy_kinds(self, u):
        return None

    def strain_energy_gram(self, U, V=None, diagonal=False):
        n = self.mesh.ndof
        return self.mesh.energy_gram(U[:n], None if V is None else V[:n], self.E, self.nu, diagonal=diagonal)

    # -- fields
    def point_stress(self, u, points: np.ndarray | None = None) -> np.ndarray:
        """(k, npoints, 6) stress [Pa] (Voigt xx, yy, zz, yz, xz, xy) at the points for u (ndof,) or
        (ndof, k); at the point indices ``points`` (m,) only: (k, m, 6)."""
        return self.mesh.nodal_stress(self._solid(u), self.E, self.nu, points)

    def gauss_stress(self, u) -> list[np.ndarray]:
        """Per cell block: (k, nel, q, 6) stress [Pa] at the Gauss (stiffness) points; their
        positions: ``mesh.gauss_points()``."""
        return self.mesh.gauss_stress(self._solid(u), self.E, self.nu)

    def von_mises(self, u, at: str = "points"):
        """von Mises stress [Pa]: (k, npoints) at the points, or per block (k, nel, q) at Gauss points."""
        if at == "points":
            return von_mises(self.point_stress(u))
        return [von_mises(s) for s in self.gauss_stress(u)]

    # -- loads and stiffening
    def geometric_stiffness(self, u=None, normal_force=None, stress=None):
        """K_G (ndof, ndof) [N/m] of the stress of displacement u (ndof,), or of ``stress`` given per
        block at the Gauss points ((nel, q, 6) Voigt, Pa). ``normal_force`` is a beam concept: refused."""
        if normal_force is not None:
            raise NotImplementedError("solid3d: a geometric stiffness comes from a displacement u or a stress state, "
                                      "not a beam normal force N(x)")
        if stress is None:
            if u is None:
                raise ValueError("geometric_stiffness needs u or stress")
            stress = [s[0] for s in self.gauss_stress(np.asarray(u, float).reshape(-1)[:, None])]
        return _pad(self.mesh.geometric_stiffness(stress), self.ndof)

    def geometric_projections(self, U, Se) -> list:
        """[Se^T K_G(u_j) Se (nq, nq)] for the columns u_j of U (ndof, m), without assembling K_G:
        K_G = S x I3 on the point DOFs, so K_G Se's point rows are S P with P the (npoints, 3 nq)
        view of Se's point rows; a compiled pass over the cells per load
        (:func:`preprocess.strain_kernels.solid_geometric_apply`), the cells' geometry made once
        for all loads. Equal to the projection of :meth:`geometric_stiffness` to round-off."""
        from .strain_kernels import solid_geometric_apply

        mesh = self.mesh
        lam, mu = lame(self.E, self.nu)
        Se = np.asarray(Se, dtype=float)
        npts, nq = mesh.npoints, Se.shape[1]
        P = np.ascontiguousarray(Se[: mesh.ndof]).reshape(npts, 3 * nq)
        geo = []
        for b, conn in mesh._chunks():
            _, G, dV = cell_geometry(b.cell, mesh.points[conn], b.cell.stiffness_rule)
            geo.append((np.ascontiguousarray(conn), np.ascontiguousarray(G), np.ascontiguousarray(dV)))
        Y = np.empty((npts, 3 * nq))
        out = []
        for j in range(U.shape[1]):
            u = np.ascontiguousarray(np.asarray(U[: mesh.ndof, j], dtype=float).reshape(npts, 3))
            Y[:] = 0.0
            for conn, G, dV in geo:
                solid_geometric_apply(u, conn, G, dV, lam, mu, P, Y)
            out.append(P.reshape(3 * npts, nq).T @ Y.reshape(3 * npts, nq))
        return out

    def body_load(self, model, a0, B, origin) -> np.ndarray:
        f = np.zeros(self.ndof)
        f[: self.mesh.ndof] = self.mesh.body_load(self.rho, a0, B, origin)
        return f

    def face_load(self, nodes, pressure: float = 0.0, traction=None, file: str | None = None,
                  field: str = "faces") -> np.ndarray:
        """Consistent load (ndof,) [N] of pressure p [Pa] (into the body) and traction t (3,) [Pa] on
        the boundary faces whose nodes all lie in ``nodes`` (point ids)."""
        from flexsid.errors import InputError

        faces = self.mesh.faces_within(nodes)
        if not faces:
            raise InputError("covers no boundary face (a pressure or traction needs a face set)", file=file,
                             field=field)
        f = np.zeros(self.ndof)
        f[: self.mesh.ndof] = self.mesh.face_load(faces, pressure, traction)
        return f
