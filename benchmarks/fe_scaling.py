"""FE scaling: 2D plane-stress cantilever strips of about 1e4, 1e5 and 1e6 DOFs.

Strip L = 2 m, h = 0.05 m, 9-node quads (square elements, nx = 40 ny), E = 7e10 Pa, nu = 0.3,
rho = 8400 kg/m^3, thickness 0.2 m; the face x = 0 is clamped by condensation (the free DOFs
are kept). Per size, in its own process (so that its peak memory is its own):

- assembly of K and M (preprocess.plane2d.assemble_plane_stress; a built-in vectorised quad9
  assembly if that module is missing or fails), condensation;
- the reference: one sparse factorisation of K + 80 single-vector solves (what shift-invert
  Lanczos needs for 30 modes, about 78 solves);
- 6 static load cases with that one factorisation (one block solve);
- optionally scipy eigsh (ARPACK) with that factorisation, for comparison;
- the 30 lowest modes with preprocess.block_eigen.block_shift_invert, including its own fresh
  factorisation, and modes_ratio = modes_s / (factor_s + solves80_s) (target <= 1.5);
- accuracy: largest relative residual ||K x - lam M x|| / ||K x|| and its round-off floor
  eps || |K| |x| || / ||K x||, agreement with eigsh when run;
- peak memory: the child's ru_maxrss (os.wait4) and VmHWM per phase (reset through
  /proc/self/clear_refs where the kernel allows it).

One JSON line (one json.dumps) per size on stdout; progress goes to stderr.

``--model tet10`` (3D): a steel bar L x b x b = 1 x 0.2 x 0.2 m (E = 2.1e11 Pa, nu = 0.3,
rho = 7850 kg/m^3) of 5 n x n x n bricks, each split into 6 tetra10 (Kuhn), assembled with
preprocess.solid3d (K: 4-point rule; M: exact, the 14-point rule), the face x = 0 clamped by
condensation; per size: assembly of K and of M, the same reference (one factorisation + 80
single-vector solves), 6 static load cases (tip forces x, y, z, gravity x, y, z), eigsh up to
3e5 DOFs, the 30 modes with block_shift_invert, and the peak memory of every phase. Default sizes
1e5,3e5,1e6; the JSON line says ``"model": "tet10"``. ``--model hex20`` (or ``--solid hex20``):
the same bar of 5 n x n x n hexahedron20 bricks (K and M at 3 x 3 x 3 Gauss points). Before a
solid size starts, its memory is estimated (the stiffness factor, preprocess.factor_memory, plus
K, M and the eigen basis) and a size that would not fit the memory available (FLEXSID_MAX_MEMORY
where set, else MemAvailable) is refused in one JSON line ``"refused"``.

``--peer exudyn``: per size a second process runs Exudyn's FEMinterface.ComputeEigenmodes (its
sparse path: scipy eigsh, shift-invert about 0 with scipy's default SuperLU options) on the same
condensed K and M; the flexsid line gains ``freqs_hz``, ``exudyn_modes_s``, ``exudyn_peak_rss_mb``,
``exudyn_modes_peak_mb``, the ratios ``exudyn_over_flexsid_time`` (vs ``modes_s``),
``exudyn_over_flexsid_rss``, ``exudyn_over_flexsid_modes_peak`` and ``exudyn_max_rel_freq_diff``.

Usage: python benchmarks/fe_scaling.py [--model strip|tet10|hex20] [--solid tet10|hex20]
       [--peer exudyn] [--sizes 1e4,1e5,1e6] [--k 30] [--eigsh auto|yes|no]
       [--backend auto|superlu|cholmod|pardiso] [--block-size P] [--max-basis M] [--assembly auto|plane2d|builtin]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # before numpy: 2 BLAS threads hurt on these 2-core machines (docs/solvers.md)

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

L, H, E, NU, RHO, T = 2.0, 0.05, 7.0e10, 0.3, 8400.0, 0.2
ASPECT = 40  # nx = ASPECT * ny: square elements on the L/h = 40 strip


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def mesh_for(target: float) -> tuple[int, int, int]:
    """(nx, ny, free DOFs) of the quad9 strip with even ny whose free DOF count is nearest target."""
    best = None
    for ny in range(2, 400, 2):
        nx = ASPECT * ny
        nfree = 2 * (2 * nx) * (2 * ny + 1)  # node columns 1..2nx, 2 ny + 1 nodes each, 2 DOFs
        if best is None or abs(nfree - target) < abs(best[2] - target):
            best = (nx, ny, nfree)
    return best


# -- built-in assembly (fallback): 9-node Lagrange quads, 3 x 3 Gauss, written-out plane stress ---

def strip_quad9(length, height, nx, ny):
    """Nodes (nn, 2) of the (2 nx + 1) x (2 ny + 1) grid (id = i (2 ny + 1) + j) and (nel, 9) cells."""
    nyn = 2 * ny + 1
    X, Y = np.meshgrid(np.linspace(0, length, 2 * nx + 1), np.linspace(-height / 2, height / 2, nyn), indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel()])
    ex, ey = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    a, b = np.repeat(np.arange(3), 3), np.tile(np.arange(3), 3)  # local node (a, b): tensor order
    conn = (2 * ex.ravel()[:, None] + a) * nyn + (2 * ey.ravel()[:, None] + b)
    return nodes, conn.astype(np.int64)


def _quad9_chunk(nodes, conn, lam, mu, rho, t, out):
    g = np.sqrt(0.6)
    p, w = np.array([-g, 0.0, g]), np.array([5, 8, 5]) / 9.0
    v = np.array([0.5 * p * (p - 1), 1 - p * p, 0.5 * p * (p + 1)])  # (node, point)
    d = np.array([p - 0.5, -2 * p, p + 0.5])
    a, b = np.repeat(np.arange(3), 3), np.tile(np.arange(3), 3)
    N, dNx, dNy = v[a][:, a] * v[b][:, b], d[a][:, a] * v[b][:, b], v[a][:, a] * d[b][:, b]  # (9 nodes, 9 pts)
    xe, ye = np.ascontiguousarray(nodes[conn, 0]), np.ascontiguousarray(nodes[conn, 1])
    J00, J01, J10, J11 = xe @ dNx, xe @ dNy, ye @ dNx, ye @ dNy
    det = J00 * J11 - J01 * J10
    gx = dNx.T[None] * (J11 / det)[:, :, None] - dNy.T[None] * (J10 / det)[:, :, None]  # (nel, pt, node)
    gy = -dNx.T[None] * (J01 / det)[:, :, None] + dNy.T[None] * (J00 / det)[:, :, None]
    wd = det * (w[a] * w[b])[None]
    gxw = np.ascontiguousarray((gx * wd[:, :, None]).transpose(0, 2, 1))
    gyw = np.ascontiguousarray((gy * wd[:, :, None]).transpose(0, 2, 1))
    Sxx, Syy, Sxy = gxw @ gx, gyw @ gy, gxw @ gy
    out[..., 0] = t * ((lam + 2 * mu) * Sxx + mu * Syy)
    out[..., 3] = t * ((lam + 2 * mu) * Syy + mu * Sxx)
    out[..., 1] = t * (lam * Sxy + mu * Sxy.transpose(0, 2, 1))
    out[..., 2] = out[..., 1].transpose(0, 2, 1)
    out[..., 4] = (rho * t) * (wd @ (N[:, None, :] * N[None, :, :]).reshape(81, 9).T).reshape(-1, 9, 9)


def assemble_builtin(nodes, conn, E, nu, rho, t):
    """K, M (2 nn x 2 nn CSR, DOF 2 node + c) by one sort of the node-pair keys shared by K and M."""
    lam, mu = E * nu / (1 - nu * nu), E / (2 * (1 + nu))
    nn = nodes.shape[0]
    Ea = np.empty((conn.shape[0], 9, 9, 5))  # per node pair: Kxx, Kxy, Kyx, Kyy, M
    for s in range(0, conn.shape[0], 4096):
        _quad9_chunk(nodes, conn[s:s + 4096], lam, mu, rho, t, Ea[s:s + 4096])
    key = (conn[:, :, None] * nn + conn[:, None, :]).ravel()
    order = np.argsort(key, kind="stable")
    ks = key[order]
    first = np.empty(ks.size, bool)
    first[0] = True
    np.not_equal(ks[1:], ks[:-1], out=first[1:])
    start = np.flatnonzero(first)
    uk = ks[start]
    del key, ks, first
    R = np.add.reduceat(Ea.reshape(-1, 5)[order], start, axis=0)
    del Ea, order
    rows = uk // nn
    cols = uk - rows * nn
    indptr = np.zeros(nn + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=nn), out=indptr[1:])
    K = sp.bsr_matrix((np.ascontiguousarray(R[:, :4]).reshape(-1, 2, 2), cols.astype(np.int32), indptr),
                      shape=(2 * nn, 2 * nn)).tocsr()
    ln = np.repeat(np.diff(indptr), 2)
    mptr = np.zeros(2 * nn + 1, np.int64)
    np.cumsum(ln, out=mptr[1:])
    gather = np.repeat(np.repeat(indptr[:-1], 2) - mptr[:-1], ln) + np.arange(mptr[-1])
    mind = (2 * cols[gather]).astype(np.int32) + np.repeat(np.tile(np.array([0, 1], np.int32), nn), ln)
    M = sp.csr_matrix((R[gather, 4], mind, mptr.astype(np.int32)), shape=(2 * nn, 2 * nn))
    return K, M


def build_matrices(nx, ny, assembly):
    """(K, M, doflocs (2, ndof), which assembly) of the whole strip, and the assembly time."""
    if assembly in ("auto", "plane2d"):
        try:
            from preprocess.plane2d import assemble_plane_stress, beam_mesh

            mesh = beam_mesh(L, H, nx, ny, element="quad9")
            t0 = time.perf_counter()
            K, M, basis = assemble_plane_stress(mesh, "quad9", E, NU, RHO, T)
            return sp.csr_matrix(K), sp.csr_matrix(M), np.asarray(basis.doflocs), "plane2d", time.perf_counter() - t0
        except Exception as exc:  # noqa: BLE001 - fall back, and say so
            if assembly == "plane2d":
                raise
            log(f"preprocess.plane2d unusable ({type(exc).__name__}: {exc}); built-in assembly")
    nodes, conn = strip_quad9(L, H, nx, ny)
    t0 = time.perf_counter()
    K, M = assemble_builtin(nodes, conn, E, NU, RHO, T)
    dt = time.perf_counter() - t0
    doflocs = np.repeat(nodes.T, 2, axis=1)
    return K, M, doflocs, "builtin", dt


# -- 3D: tetra10 bars (--model tet10) ------------------------------------------------------------

L3, B3, E3, NU3, RHO3 = 1.0, 0.2, 2.1e11, 0.3, 7850.0
SOLIDS = {"tet10": "tetra10", "hex20": "hexahedron20"}  # --model -> meshio cell type
# Exudyn's factor (scipy eigsh's default splu: COLAMD, partial pivoting) / flexsid's (MMD on A^T + A):
# measured tet10 2.15 (1e4 DOFs), 1.35 (3e4); hex20 0.82, 0.76
PEER_FILL_RATIO = {"tet10": 1.5, "hex20": 1.0}  # the envelope from 3e4 DOFs up
# the 6 Kuhn tetrahedra of a brick (corner bits i + 2 j + 4 k), each positively oriented, and the
# tetra10 edge nodes in meshio order: (0,1), (1,2), (2,0), (0,3), (1,3), (2,3)
_KUHN = ((0, 1, 3, 7), (0, 3, 2, 7), (0, 2, 6, 7), (0, 6, 4, 7), (0, 4, 5, 7), (0, 5, 1, 7))
_TET_EDGES = ((0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3))


def bar_tet10(n: int, aspect: int = 5):
    """Points (np, 3) of the (2 aspect n + 1, 2n+1, 2n+1) grid and (6 aspect n^3, 10) tetra10 cells:
    the Kuhn tets' edge midpoints are grid points (odd indices), so no edge search is needed."""
    nx, ny = aspect * n, n
    sx, sy = 2 * nx + 1, 2 * ny + 1
    g = [np.linspace(0, L3, sx), np.linspace(0, B3, sy), np.linspace(0, B3, sy)]
    pts = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(ny), indexing="ij"))
    base = 2 * np.stack([i, j, k], axis=1)  # fine-grid index of each brick's corner 0
    bits = np.array([[c & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)]) * 2
    cells = []
    for t in _KUHN:
        cij = base[:, None, :] + bits[list(t)][None]  # (nb, 4, 3) corner fine indices
        mids = [(cij[:, a] + cij[:, b]) // 2 for a, b in _TET_EDGES]
        allij = np.concatenate([cij, np.stack(mids, axis=1)], axis=1)
        cells.append((allij[..., 0] * sy + allij[..., 1]) * sy + allij[..., 2])
    return pts, np.concatenate(cells).astype(np.int64)


# -- 3D: hexahedron20 bars (--model hex20) ------------------------------------------------------

# VTK hexahedron corners (bits i, j, k) and its 12 edges: 8-11 the bottom ring, 12-15 the top ring,
# 16-19 the verticals (docs/solids.md)
_HEX = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))
_HEX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))


def hex20_free_dofs(nx: int, ny: int) -> int:
    """Free DOFs of the nx x ny x ny hexahedron20 bar clamped at x = 0: corner and edge nodes of
    the brick grid off the face x = 0."""
    c = ny + 1
    nodes_x0 = c * c + 2 * ny * c  # corners and the y-, z-edge midpoints of the face x = 0
    nodes = (nx + 1) * c * c + nx * c * c + 2 * (nx + 1) * ny * c
    return 3 * (nodes - nodes_x0)


def solid_mesh_for(model: str, target: float, aspect: int = 5) -> tuple[int, int]:
    """(n, free DOFs) of the (aspect n) x n x n brick bar of ``model`` ("tet10": 6 tetra10 per
    brick; "hex20") whose free DOF count is nearest target."""
    best = None
    for n in range(1, 400):
        nx = aspect * n
        nfree = 3 * (2 * nx) * (2 * n + 1) ** 2 if model == "tet10" else hex20_free_dofs(nx, n)
        if best is None or abs(nfree - target) < abs(best[1] - target):
            best = (n, nfree)
    return best


def bar_hex20(n: int, aspect: int = 5):
    """Points (np, 3) and (aspect n^3, 20) hexahedron20 cells (VTK node order) of the bar
    L3 x B3 x B3 of (aspect n) x n x n bricks; corners and edge midpoints of the brick grid only."""
    nx, ny = aspect * n, n
    sx, sy = 2 * nx + 1, 2 * ny + 1
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(ny), indexing="ij"))
    base = 2 * np.stack([i, j, k], axis=1)
    cij = base[:, None, :] + 2 * np.array(_HEX)[None]  # (nb, 8, 3) fine-grid corner indices
    mids = [(cij[:, a] + cij[:, b]) // 2 for a, b in _HEX_EDGES]
    allij = np.concatenate([cij, np.stack(mids, axis=1)], axis=1)
    fine = (allij[..., 0] * sy + allij[..., 1]) * sy + allij[..., 2]
    used, inv = np.unique(fine, return_inverse=True)  # drop the face and cell centres of the grid
    ii, rest = np.divmod(used, sy * sy)
    jj, kk = np.divmod(rest, sy)
    pts = np.column_stack([ii * (L3 / (sx - 1)), jj * (B3 / (sy - 1)), kk * (B3 / (sy - 1))])
    return pts, inv.reshape(fine.shape).astype(np.int64)


def build_solid(model: str, n: int, aspect: int = 5):
    """(K, M, doflocs (3, ndof), cells, K time, M time) of the ``model`` bar with preprocess.solid3d."""
    from preprocess.solid3d import CELL_TYPES, Block, SolidMesh

    pts, conn = bar_hex20(n, aspect) if model == "hex20" else bar_tet10(n, aspect)
    mesh = SolidMesh(pts, [Block(CELL_TYPES["hexahedron20" if model == "hex20" else "tetra10"], conn)])
    t0 = time.perf_counter()
    K = mesh.stiffness(E3, NU3)
    t1 = time.perf_counter()
    M = mesh.mass(RHO3)
    t2 = time.perf_counter()
    doflocs = np.repeat(pts.T, 3, axis=1)
    return K, M, doflocs, int(conn.shape[0]), t1 - t0, t2 - t1


def load_cases_3d(doflocs, free, M):
    """Six load cases on the free DOFs (n, 6): unit tip forces x, y, z (split over the tip face's
    DOFs) and gravity x, y, z."""
    x = doflocs[0]
    comp = np.arange(x.size) % 3
    tip = np.isclose(x, L3)
    F = np.zeros((x.size, 6))
    for c in range(3):
        on = tip & (comp == c)
        F[on, c] = 1.0 / max(int(on.sum()), 1)
        F[:, 3 + c] = -9.81 * (M @ (comp == c).astype(float))
    return F[free]


# -- memory --------------------------------------------------------------------------------------

def _status_kb(field):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return -1


def reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


class Phase:
    """Wall time and peak RSS [MB] of a block of work (peak since the reset when resettable)."""

    def __init__(self, peaks: dict, name: str):
        self.peaks, self.name = peaks, name

    def __enter__(self):
        self.resettable = reset_peak()
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.dt = time.perf_counter() - self.t0
        self.peaks[self.name] = round(_status_kb("VmHWM") / 1024, 1) if self.resettable else None
        log(f"  {self.name}: {self.dt:.2f} s")
        return False


# -- one size --------------------------------------------------------------------------------------

def load_cases(doflocs, free, M):
    """Six load cases on the free DOFs (n, 6): tip force x, tip force y, tip moment (linear x
    traction over the tip face), gravity x, gravity y, linearly growing lateral body load."""
    x, y = doflocs[0], doflocs[1]
    comp = np.arange(x.size) % 2
    ndof = x.size
    F = np.zeros((ndof, 6))
    tip = np.isclose(x, L)
    F[tip & (comp == 0), 0] = 1.0 / max(np.sum(tip & (comp == 0)), 1)
    F[tip & (comp == 1), 1] = 1.0 / max(np.sum(tip & (comp == 1)), 1)
    F[tip & (comp == 0), 2] = -y[tip & (comp == 0)]
    ex = (comp == 0).astype(float)
    ey = (comp == 1).astype(float)
    Mfull = M
    F[:, 3] = -9.81 * (Mfull @ ex)
    F[:, 4] = -9.81 * (Mfull @ ey)
    F[:, 5] = Mfull @ (ey * x / L)
    return F[free]


def run_size(target, args) -> dict:
    from preprocess.block_eigen import block_shift_invert, default_block_size
    from preprocess.linalg import Factorization

    peaks: dict = {}
    solid = args.model in SOLIDS
    if solid:
        n, _ = solid_mesh_for(args.model, target)
        out = {"model": args.model, "target": target, "n": n, "bricks": [5 * n, n, n], "element": SOLIDS[args.model],
               "k": args.k}
        log(f"size {target:g}: {args.model} bar of 5*{n} x {n} x {n} bricks")
        with Phase(peaks, "assembly") as ph:
            Kf, Mf, doflocs, nel, t_k, t_m = build_solid(args.model, n)
        out.update(assembly="solid3d", cells=nel, assembly_s=round(t_k + t_m, 3), assembly_K_s=round(t_k, 3),
                   assembly_M_s=round(t_m, 3), ndof_total=int(Kf.shape[0]), nnz_K=int(Kf.nnz), nnz_M=int(Mf.nnz))
    else:
        nx, ny, _ = mesh_for(target)
        out = {"target": target, "nx": nx, "ny": ny, "element": "quad9", "k": args.k}
        log(f"size {target:g}: {nx} x {ny} quad9")
        with Phase(peaks, "assembly") as ph:
            Kf, Mf, doflocs, which, t_asm = build_matrices(nx, ny, args.assembly)
        out.update(assembly=which, assembly_s=round(t_asm, 3), ndof_total=int(Kf.shape[0]), nnz_K=int(Kf.nnz),
                   nnz_M=int(Mf.nnz))
    with Phase(peaks, "condense") as ph:
        clamped = np.isclose(doflocs[0], 0.0)
        free = np.flatnonzero(~clamped)
        if free.size and np.array_equal(free, np.arange(free[0], free[0] + free.size)):
            s = slice(int(free[0]), int(free[0]) + free.size)
            K, M = Kf[s, s].tocsr(), Mf[s, s].tocsr()
        else:
            K, M = Kf[free][:, free].tocsr(), Mf[free][:, free].tocsr()
        F = load_cases_3d(doflocs, free, Mf) if solid else load_cases(doflocs, free, Mf)
        del Kf
    out.update(condense_s=round(ph.dt, 3), dofs=int(K.shape[0]))
    n = K.shape[0]
    rng = np.random.default_rng(1)

    # reference: one factorisation + 80 single-vector solves; static cases on the same factor
    with Phase(peaks, "factor") as ph:
        fac = Factorization(K, backend=args.backend, what="stiffness")
    t_factor = ph.dt
    b = rng.standard_normal((n, 80))
    with Phase(peaks, "solves80") as ph:
        for j in range(80):
            fac.solve(b[:, j])
    t_80 = ph.dt
    del b
    with Phase(peaks, "static6") as ph:
        U = fac.solve(np.asfortranarray(F))
    static_res = float(np.max(np.linalg.norm(K @ U - F, axis=0) / np.linalg.norm(F, axis=0)))
    out.update(backend=fac.backend, factor_nnz=fac.nnz, factor_s=round(t_factor, 3), solve1_s=round(t_80 / 80, 4),
               solves80_s=round(t_80, 3), ref_s=round(t_factor + t_80, 3),
               static6_s=round(t_factor + ph.dt, 3), static6_solve_s=round(ph.dt, 3),
               static_rel_residual=static_res,
               tip_deflection_m_per_N=float(np.max(np.abs(U[:, 2 if solid else 1]))))
    del U

    lam_ref = None
    run_eigsh = args.eigsh == "yes" or (args.eigsh == "auto" and n <= 3e5)
    if run_eigsh:
        import scipy.sparse.linalg as spla

        fac.nsolves = 0
        with Phase(peaks, "eigsh") as ph:
            lam_ref = spla.eigsh(K, k=args.k, M=M, sigma=0.0, which="LM", OPinv=fac.operator(), mode="normal",
                                 return_eigenvectors=False)
        lam_ref = np.sort(lam_ref)
        out.update(eigsh_s=round(t_factor + ph.dt, 3), eigsh_solves=int(fac.nsolves),
                   eigsh_ratio=round((t_factor + ph.dt) / (t_factor + t_80), 3))
    del fac

    # the 30 modes: fresh factorisation + block shift-invert
    info: dict = {}
    p = args.block_size or default_block_size(args.k)
    with Phase(peaks, "modes") as ph:
        fac2 = Factorization(K, backend=args.backend, what="shifted stiffness")
        lam, X = block_shift_invert(K, M, args.k, 0.0, factorization=fac2, tol=args.tol, block_size=p,
                                    max_basis=args.max_basis, info=info)
    t_modes = ph.dt
    del fac2
    out.update(modes_s=round(t_modes, 3), modes_ratio=round(t_modes / (t_factor + t_80), 3),
               modes_factor_s=round(t_modes - info["time_s"], 3) if "time_s" in info else None,
               modes_solve_s=round(info.get("solve_s", 0.0), 3), modes_orth_s=round(info.get("orth_s", 0.0), 3),
               modes_solves=info.get("solves"), block_size=info.get("block_size"), basis=info.get("basis"),
               restarts=info.get("restarts"), tol=args.tol)

    KX = np.asarray(K @ X)
    MX = np.asarray(M @ X)
    res = np.linalg.norm(KX - MX * lam, axis=0) / np.linalg.norm(KX, axis=0)
    floor = np.finfo(float).eps * np.linalg.norm(abs(K) @ np.abs(X), axis=0) / np.linalg.norm(KX, axis=0)
    orth = float(np.abs(X.T @ MX - np.eye(args.k)).max())
    out.update(f1_hz=float(np.sqrt(lam[0]) / (2 * np.pi)), f30_hz=float(np.sqrt(lam[-1]) / (2 * np.pi)),
               max_rel_residual=float(res.max()), max_residual_over_floor=float(np.max(res / floor)),
               residual_floor_max=float(floor.max()), m_orthonormality=orth)
    if lam_ref is not None:
        out["max_rel_diff_vs_eigsh"] = float(np.max(np.abs(lam / lam_ref - 1)))
    if args.peer:
        out["freqs_hz"] = [float(f) for f in np.sqrt(lam) / (2 * np.pi)]
    out["phase_peak_mb"] = peaks
    out["vmhwm_mb"] = round(_status_kb("VmHWM") / 1024, 1)
    return out


def condensed_solid(model: str, target: float):
    """(K, M, n, assembly s) of the clamped ``model`` bar: the matrices run_size solves."""
    n, _ = solid_mesh_for(model, target)
    Kf, Mf, doflocs, _, t_k, t_m = build_solid(model, n)
    free = np.flatnonzero(~np.isclose(doflocs[0], 0.0))
    s = slice(int(free[0]), int(free[0]) + free.size)  # the clamped face x = 0 holds the first points
    assert np.array_equal(free, np.arange(s.start, s.stop))
    return Kf[s, s].tocsr(), Mf[s, s].tocsr(), n, t_k + t_m


def run_peer_exudyn(target, args) -> dict:
    """Exudyn's FEMinterface.ComputeEigenmodes (its sparse path: scipy eigsh, shift-invert about 0,
    scipy's default SuperLU) on the same K, M as run_size; time and peak memory of that call."""
    try:
        import exudyn
        from exudyn.FEM import FEMinterface
    except ImportError:
        raise SystemExit("--peer exudyn needs exudyn (pip install exudyn)") from None
    peaks: dict = {}
    out = {"peer": "exudyn", "exudyn_version": exudyn.__version__, "model": args.model, "target": target,
           "k": args.k}
    if args.model in SOLIDS:
        with Phase(peaks, "assembly"):
            K, M, n, t_asm = condensed_solid(args.model, target)
        out["n"] = n
    else:
        nx, ny, _ = mesh_for(target)
        with Phase(peaks, "assembly"):
            Kf, Mf, doflocs, _, t_asm = build_matrices(nx, ny, args.assembly)
            free = np.flatnonzero(~np.isclose(doflocs[0], 0.0))
            K, M = Kf[free][:, free].tocsr(), Mf[free][:, free].tocsr()
        out.update(nx=nx, ny=ny)
    out.update(dofs=int(K.shape[0]), nnz_K=int(K.nnz), assembly_s=round(t_asm, 3))
    fem = FEMinterface()
    fem.stiffnessMatrix, fem.massMatrix = K, M
    with Phase(peaks, "modes") as ph:
        fem.ComputeEigenmodes(args.k, excludeRigidBodyModes=0, useSparseSolver=True)
    lam = np.sort(np.asarray(fem.eigenValues, dtype=float))
    out.update(modes_s=round(ph.dt, 3), freqs_hz=[float(f) for f in np.sqrt(lam) / (2 * np.pi)],
               phase_peak_mb=peaks, vmhwm_mb=round(_status_kb("VmHWM") / 1024, 1))
    return out


def solid_estimate(model: str, target: float, k: int, backend: str = "auto") -> tuple[int, float]:
    """(free DOFs, bytes): the peak memory of a solid size, the stiffness factor by ``backend``
    (preprocess.factor_memory.factor_bytes; "auto": the backend linalg's "auto" takes) plus K and M
    (as CSR, twice: the full and the condensed matrices) and the eigensolver's block Krylov basis."""
    from preprocess.block_eigen import default_block_size, default_max_basis
    from preprocess.factor_memory import factor_bytes

    n, ndof = solid_mesh_for(model, target)
    nnz_row = {"tet10": 85, "hex20": 180}[model]  # K entries per row of a large bar (measured 77-81, 140-150)
    p = default_block_size(k)
    vecs = ndof * (default_max_basis(k, p) + 2 * p + 80) * 8.0
    return ndof, factor_bytes(ndof, SOLIDS[model], (L3, B3, B3), backend) + 2 * 2 * nnz_row * ndof * 12.0 + vecs


def refusal(model: str, target: float, k: int, peer: str | None, backend: str = "auto") -> str | None:
    """One line when the estimate of a solid size exceeds the memory available (FLEXSID_MAX_MEMORY
    if set, else MemAvailable), else None. Exudyn's eigsh factorises with scipy's default
    SuperLU options (COLAMD, partial pivoting): PEER_FILL_RATIO x flexsid's factor."""
    from flexsid.limits import ENV_MEMORY, _human, memory_budget
    from preprocess.factor_memory import available_memory

    from preprocess.factor_memory import estimate_backend

    ndof, est = solid_estimate(model, target, k, backend)
    if peer == "exudyn":  # Exudyn's eigsh factorises with SuperLU (COLAMD), whatever flexsid's backend
        est = max(est, PEER_FILL_RATIO[model] * solid_estimate(model, target, k, "superlu")[1])
    avail = memory_budget() if os.environ.get(ENV_MEMORY) else available_memory()
    if est <= avail:
        return None
    src = ENV_MEMORY if os.environ.get(ENV_MEMORY) else "MemAvailable"
    return (f"{model} bar of {ndof} DOFs refused: would need about {_human(est)} (sparse factor by "
            f"{estimate_backend(backend)}, preprocess.factor_memory.factor_bytes, + K, M and the eigen basis), "
            f"{_human(avail)} available ({src})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="strip", choices=("strip",) + tuple(SOLIDS),
                    help="strip: the 2D quad9 strip; tet10, hex20: the 3D tetra10 / hexahedron20 bar")
    ap.add_argument("--solid", choices=tuple(SOLIDS), default=None, help="the same as --model tet10|hex20")
    ap.add_argument("--peer", choices=("exudyn",), default=None,
                    help="also time Exudyn's FEMinterface.ComputeEigenmodes on the same K, M (its own process)")
    ap.add_argument("--sizes", default=None, help="comma-separated target DOF counts (default: strip "
                    "1e4,1e5,1e6; tet10, hex20 1e5,3e5,1e6)")
    ap.add_argument("--k", type=int, default=30)
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--block-size", type=int, default=None)
    ap.add_argument("--max-basis", type=int, default=None)
    ap.add_argument("--backend", default="auto", choices=("auto", "superlu", "cholmod", "pardiso"))
    ap.add_argument("--eigsh", default="auto", choices=("auto", "yes", "no"),
                    help="run scipy eigsh for comparison (auto: up to 3e5 DOFs)")
    ap.add_argument("--assembly", default="auto", choices=("auto", "plane2d", "builtin"))
    ap.add_argument("--child", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--peer-child", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.solid:
        args.model = args.solid

    if args.child is not None:
        print(json.dumps(run_size(args.child, args)), flush=True)
        return
    if args.peer_child is not None:
        print(json.dumps(run_peer_exudyn(args.peer_child, args)), flush=True)
        return

    if args.sizes is None:
        args.sizes = "1e5,3e5,1e6" if args.model in SOLIDS else "1e4,1e5,1e6"
    passthrough = ["--k", str(args.k), "--tol", repr(args.tol), "--backend", args.backend, "--eigsh", args.eigsh,
                   "--assembly", args.assembly, "--model", args.model]
    if args.peer:
        passthrough += ["--peer", args.peer]
    if args.block_size:
        passthrough += ["--block-size", str(args.block_size)]
    if args.max_basis:
        passthrough += ["--max-basis", str(args.max_basis)]
    status = 0
    for s in args.sizes.split(","):
        target = float(s)
        if args.model in SOLIDS:
            why = refusal(args.model, target, args.k, args.peer, args.backend)
            if why:
                print(json.dumps({"model": args.model, "target": target, "refused": why}), flush=True)
                log(why)
                status = 1
                continue
        row = run_child(["--child", repr(target)] + passthrough)
        if row is None or "error" in row:
            print(json.dumps({"target": target, "error": (row or {}).get("error", "no output")}), flush=True)
            status = 1
            continue
        if args.peer == "exudyn":
            peer = run_child(["--peer-child", repr(target)] + passthrough)
            row.update(peer_summary(row, peer))
        print(json.dumps(row), flush=True)
    sys.exit(status)


def run_child(extra: list[str]) -> dict | None:
    """Run this script with ``extra`` arguments in its own process; its JSON line with its
    ``peak_rss_mb`` (ru_maxrss of os.wait4), or {"error": ...}."""
    proc = subprocess.Popen([sys.executable, __file__] + extra, stdout=subprocess.PIPE, text=True)
    text = proc.stdout.read()
    _, rc, ru = os.wait4(proc.pid, 0)
    code = os.waitstatus_to_exitcode(rc)
    lines = [ln for ln in text.splitlines() if ln.startswith("{")]
    if code != 0 or not lines:
        return {"error": f"child exit {code}"}
    row = json.loads(lines[-1])
    row["peak_rss_mb"] = round(ru.ru_maxrss / 1024, 1)  # Linux: KiB
    return row


def peer_summary(row: dict, peer: dict) -> dict:
    """The peer's keys for the flexsid row: exudyn_modes_s, exudyn_peak_rss_mb, exudyn_modes_peak_mb,
    the time and memory ratios and the largest relative frequency difference."""
    if "error" in peer:
        return {"exudyn_error": peer["error"]}
    out = {"exudyn_version": peer["exudyn_version"], "exudyn_modes_s": peer["modes_s"],
           "exudyn_peak_rss_mb": peer["peak_rss_mb"], "exudyn_modes_peak_mb": peer["phase_peak_mb"].get("modes"),
           "exudyn_over_flexsid_time": round(peer["modes_s"] / row["modes_s"], 3),
           "exudyn_over_flexsid_rss": round(peer["peak_rss_mb"] / row["peak_rss_mb"], 3)}
    mine = row["phase_peak_mb"].get("modes")
    if mine and out["exudyn_modes_peak_mb"]:
        out["exudyn_over_flexsid_modes_peak"] = round(out["exudyn_modes_peak_mb"] / mine, 3)
    if "freqs_hz" in row and peer["dofs"] == row["dofs"]:
        a, b = np.asarray(row["freqs_hz"]), np.asarray(peer["freqs_hz"])
        out["exudyn_max_rel_freq_diff"] = float(np.max(np.abs(b / a - 1)))
    return out


if __name__ == "__main__":
    main()
