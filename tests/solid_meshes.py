"""Structured box-bar meshes of 3D cells in meshio's node order, for tests and CalculiX decks.

``box_bar(cell, length, width, height, nx, ny, nz)`` meshes the bar 0 <= x <= length,
0 <= y <= width, 0 <= z <= height (x along the bar) with hexahedron, hexahedron20, hexahedron27,
tetra, tetra10 or wedge cells and returns a ``meshio.Mesh``. Node order of every cell is meshio's
(VTK's; Gmsh's for the linear cells), with a positive Jacobian:

- hexahedron: corners (-1,-1,-1), (1,-1,-1), (1,1,-1), (-1,1,-1), then the same at +1.
- hexahedron20: corners 0-7, then edge midpoints 8:(0,1) 9:(1,2) 10:(2,3) 11:(3,0) 12:(4,5)
  13:(5,6) 14:(6,7) 15:(7,4) 16:(0,4) 17:(1,5) 18:(2,6) 19:(3,7).
- hexahedron27: hexahedron20, then face centres 20:x-min (0,3,7,4) 21:x-max (1,2,6,5)
  22:y-min (0,1,5,4) 23:y-max (3,2,6,7) 24:z-min (0,1,2,3) 25:z-max (4,5,6,7), 26: centre.
- tetra: (x1-x0) x (x2-x0) . (x3-x0) > 0. tetra10: edge midpoints 4:(0,1) 5:(1,2) 6:(2,0)
  7:(0,3) 8:(1,3) 9:(2,3).
- wedge: triangle 0,1,2 counterclockwise seen from the triangle 3,4,5 (the Gmsh order; meshio
  reads Gmsh wedges unchanged).

Tetrahedra: each hexahedron split into six along its main diagonal (Kuhn, conforming); wedges:
each hexahedron split into two prisms along its diagonal in the xy plane, extruded along z.

Named point sets (``sets=True``): "root" (the face x = 0) and "tip" (x = length).
``jitter`` moves the interior grid corners randomly by up to jitter x the cell size (seeded),
which makes hexahedra non-affine (trilinear; mid-nodes stay at the edge/face/cell means, so
quadratic cells stay straight-edged) and tetrahedra irregular.
"""

from __future__ import annotations

import meshio
import numpy as np

CELLS = ("hexahedron", "hexahedron20", "hexahedron27", "tetra", "tetra10", "wedge")

# corner (i, j, k) offsets of the VTK hexahedron
_HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
_HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
_HEX_FACES = [(0, 3, 7, 4), (1, 2, 6, 5), (0, 1, 5, 4), (3, 2, 6, 7), (0, 1, 2, 3), (4, 5, 6, 7)]
# Kuhn: six tetrahedra around the diagonal 0-6 of the hexahedron (local corner numbers), each
# with a positive orientation
_KUHN = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
_TET_EDGES = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
# two wedges per hexahedron: triangles (0,1,2) and (0,2,3) of the bottom quad, extruded along z
_WEDGES = [(0, 1, 2, 4, 5, 6), (0, 2, 3, 4, 6, 7)]


def _grid(length, width, height, nx, ny, nz, jitter, seed):
    """Points of the (2nx+1, 2ny+1, 2nz+1) grid: corners (even indices), optionally jittered,
    and the mid-edge, mid-face and centre points as means of their corners (odd indices)."""
    xs, ys, zs = (np.linspace(0.0, d, n + 1) for d, n in ((length, nx), (width, ny), (height, nz)))
    c = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1)  # (nx+1, ny+1, nz+1, 3)
    if jitter:
        rng = np.random.default_rng(seed)
        h = np.array([length / nx, width / ny, height / nz])
        d = rng.uniform(-jitter, jitter, c.shape) * h
        d[0, :, :] = d[-1, :, :] = 0.0  # end faces stay planar (ties, loads)
        d[:, 0, :] = d[:, -1, :] = 0.0
        d[:, :, 0] = d[:, :, -1] = 0.0
        c = c + d
    f = np.zeros((2 * nx + 1, 2 * ny + 1, 2 * nz + 1, 3))
    f[::2, ::2, ::2] = c
    f[1::2] = 0.0
    # fill odd indices by averaging neighbours, one axis after the other (trilinear means)
    f[1::2, ::2, ::2] = 0.5 * (f[0:-1:2, ::2, ::2] + f[2::2, ::2, ::2])
    f[:, 1::2, ::2] = 0.5 * (f[:, 0:-1:2, ::2] + f[:, 2::2, ::2])
    f[:, :, 1::2] = 0.5 * (f[:, :, 0:-1:2] + f[:, :, 2::2])
    return f


def _fine_index(shape, i, j, k):
    return (i * shape[1] + j) * shape[2] + k


def box_bar(cell: str, length: float = 1.0, width: float = 0.1, height: float = 0.1, nx: int = 10,
            ny: int = 1, nz: int = 1, sets: bool = True, jitter: float = 0.0, seed: int = 0) -> meshio.Mesh:
    """A box bar of ``cell`` cells (see the module doc); unused grid points are dropped."""
    if cell not in CELLS:
        raise ValueError(f"cell must be one of {CELLS}, not {cell!r}")
    f = _grid(length, width, height, nx, ny, nz, jitter, seed)
    shape = f.shape[:3]
    pts = f.reshape(-1, 3)
    ii, jj, kk = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    base = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1) * 2  # (nhex, 3) fine-grid origin
    corner_ijk = base[:, None, :] + 2 * _HEX[None]  # (nhex, 8, 3)

    def fine(ijk):
        return _fine_index(shape, ijk[..., 0], ijk[..., 1], ijk[..., 2])

    hex8 = fine(corner_ijk)
    if cell in ("hexahedron", "hexahedron20", "hexahedron27"):
        cols = [corner_ijk[:, a] for a in range(8)]
        if cell != "hexahedron":
            cols += [(corner_ijk[:, a] + corner_ijk[:, b]) // 2 for a, b in _HEX_EDGES]
        if cell == "hexahedron27":
            cols += [(corner_ijk[:, q[0]] + corner_ijk[:, q[2]]) // 2 for q in _HEX_FACES]
            cols.append((corner_ijk[:, 0] + corner_ijk[:, 6]) // 2)
        conn = fine(np.stack(cols, axis=1))
    elif cell in ("tetra", "tetra10"):
        tets = hex8[:, _KUHN].reshape(-1, 4)
        if cell == "tetra10":
            t_ijk = corner_ijk[:, _KUHN].reshape(-1, 4, 3)
            mids = []
            if jitter:  # midpoints of the straight edges (the grid means differ on diagonals)
                edges = np.sort(np.stack([tets[:, [a, b]] for a, b in _TET_EDGES], axis=1), axis=2)
                uniq, inv = np.unique(edges.reshape(-1, 2), axis=0, return_inverse=True)
                new = 0.5 * (pts[uniq[:, 0]] + pts[uniq[:, 1]])
                mid = len(pts) + inv.reshape(-1, 6)
                pts = np.vstack([pts, new])
                conn = np.column_stack([tets, mid])
            else:
                for a, b in _TET_EDGES:
                    mids.append(fine((t_ijk[:, a] + t_ijk[:, b]) // 2))
                conn = np.column_stack([tets] + mids)
        else:
            conn = tets
    else:  # wedge
        conn = hex8[:, _WEDGES].reshape(-1, 6)
    used, inv = np.unique(conn, return_inverse=True)
    conn = inv.reshape(conn.shape).astype(np.int64)
    pts = pts[used]
    point_sets = {}
    if sets:
        tol = 1e-9 * length
        point_sets = {"root": np.flatnonzero(np.abs(pts[:, 0]) < tol),
                      "tip": np.flatnonzero(np.abs(pts[:, 0] - length) < tol)}
    return meshio.Mesh(pts, [(cell, conn)], point_sets=point_sets)


def cell_volumes_positive(mesh: meshio.Mesh) -> bool:
    """True if every cell's corner tetrahedra (first four corners of tets; corner 0 with its three
    neighbours of hexes) have positive volume: a quick orientation check of the generator."""
    (blk,) = mesh.cells
    p, c = mesh.points, blk.data
    if blk.type.startswith("tetra"):
        a, b, d, e = (p[c[:, i]] for i in range(4))
    elif blk.type.startswith("hexahedron"):
        a, b, d, e = p[c[:, 0]], p[c[:, 1]], p[c[:, 3]], p[c[:, 4]]
    else:
        a, b, d, e = p[c[:, 0]], p[c[:, 1]], p[c[:, 2]], p[c[:, 3]]
    return bool((np.einsum("ij,ij->i", np.cross(b - a, d - a), e - a) > 0).all())


def clamped_bar_stiffness(cell: str, nx: int, n: int, E: float = 2.1e11, nu: float = 0.3):
    """K (free DOFs) of the 1 x 0.2 x 0.2 m bar of nx x n x n bricks of ``cell`` with the face
    x = 0 clamped: the matrix whose factor the memory estimate is calibrated on."""
    from preprocess.solid3d import CELL_TYPES, Block, SolidMesh

    m = box_bar(cell, 1.0, 0.2, 0.2, nx, n, n, sets=False)
    mesh = SolidMesh(np.asarray(m.points), [Block(CELL_TYPES[cell], m.cells[0].data.astype(np.int64))])
    K = mesh.stiffness(E, nu)
    free = np.flatnonzero(~np.isclose(np.repeat(m.points[:, 0], 3), 0.0))
    return K[free][:, free]
