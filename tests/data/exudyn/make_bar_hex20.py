"""The small aluminium bar of the Exudyn export tests as a hexahedron20 solid mesh.

Bar: 1.0 m along x, square section 0.02 m x 0.02 m centred on the x axis (-0.01 <= y, z <= 0.01),
10 bricks along x, one across (128 points). Cells: VTK/meshio hexahedron20 (corners, then the
edge nodes of 0-1, 1-2, 2-3, 3-0, 4-5, 5-6, 6-7, 7-4, 0-4, 1-5, 2-6, 3-7 at the edges' midpoints).
Writes bar_hex20.vtu beside this script (bar_hex20.toml names it).

Usage: python tests/data/exudyn/make_bar_hex20.py
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

HERE = Path(__file__).resolve().parent
LENGTH, SIDE, NX = 1.0, 0.02, 10  # m, m, bricks along x
CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))


def bar_hex20() -> meshio.Mesh:
    """Points (128, 3) [m] and the NX hexahedron20 cells; brick i spans x in [i, i + 1] L / NX."""
    xs, ys = np.linspace(0.0, LENGTH, NX + 1), np.array([-SIDE / 2, SIDE / 2])
    X, Y, Z = np.meshgrid(xs, ys, ys, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    i = np.arange(NX)
    hexes = np.column_stack([((i + a) * 2 + b) * 2 + c for a, b, c in CORNERS])  # x the brick's first axis
    a, b = hexes[:, [e[0] for e in EDGES]], hexes[:, [e[1] for e in EDGES]]
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=-1).reshape(-1, 2)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    n0 = pts.shape[0]
    pts = np.vstack([pts, 0.5 * (pts[uniq[:, 0]] + pts[uniq[:, 1]])])
    cells = np.hstack([hexes, n0 + inv.reshape(a.shape)])
    return meshio.Mesh(pts, [("hexahedron20", cells.astype(np.int64))])


def main():
    mesh = bar_hex20()
    meshio.write(HERE / "bar_hex20.vtu", mesh, binary=False)
    print(f"bar_hex20.vtu: {mesh.points.shape[0]} points, {mesh.cells[0].data.shape[0]} hexahedron20")


if __name__ == "__main__":
    main()
