"""Write data/meshes/l_bracket_quad.msh: a plane-stress L-bracket of first-order quads (Gmsh MSH 4.1).

Geometry [m], model frame (x, y in the plane): a horizontal leg [0, 0.3] x [0, 0.05] and a
vertical leg [0.25, 0.3] x [0.05, 0.2] on top of its right end (outer sides 0.3 m and 0.2 m,
width 0.05 m). A structured grid of square cells of side 0.05 / 8 = 6.25 mm: 576 quads, 657
points. Two named interfaces as Gmsh physical groups of line cells (and node sets):

- ``root``: the end face x = 0 of the horizontal leg (9 points);
- ``tip``: the end face y = 0.2 of the vertical leg (9 points).

Run from the repository root: ``python tests/data/make_l_bracket.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

WIDTH = 0.05  # m, both legs
LEG_X = 0.3  # m, outer length of the horizontal leg
LEG_Y = 0.2  # m, outer height of the vertical leg
CELLS_ACROSS = 8  # cells across a leg's width


def l_bracket_mesh(cells_across: int = CELLS_ACROSS):
    """meshio Mesh of the L-bracket (quad cells counterclockwise) with the line groups root and tip."""
    import meshio

    h = WIDTH / cells_across
    nx, ny = round(LEG_X / h), round(LEG_Y / h)
    i0 = round((LEG_X - WIDTH) / h)  # first grid column of the vertical leg
    j0 = cells_across  # first grid row above the horizontal leg

    def inside(i, j):  # cell (i, j) = [i h, (i+1) h] x [j h, (j+1) h]
        return j < j0 or i >= i0

    index = -np.ones((nx + 1, ny + 1), dtype=np.int64)
    quads = []
    for j in range(ny):
        for i in range(nx):
            if inside(i, j):
                quads.append([(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)])
    used = sorted({c for q in quads for c in q}, key=lambda c: (c[1], c[0]))
    for k, (i, j) in enumerate(used):
        index[i, j] = k
    pts = np.array([[i * h, j * h, 0.0] for i, j in used])
    conn = np.array([[index[c] for c in q] for q in quads], dtype=np.int64)
    root = np.array([[index[0, j], index[0, j + 1]] for j in range(j0)], dtype=np.int64)
    tip = np.array([[index[i + 1, ny], index[i, ny]] for i in range(i0, nx)], dtype=np.int64)

    cells = [("quad", conn), ("line", root), ("line", tip)]
    dim_tags = np.tile([2, 1], (len(pts), 1))
    dim_tags[np.unique(root)] = [1, 1]
    dim_tags[np.unique(tip)] = [1, 2]
    phys = [np.full(len(conn), 1), np.full(len(root), 2), np.full(len(tip), 3)]
    geo = [np.full(len(conn), 1), np.full(len(root), 1), np.full(len(tip), 2)]
    field_data = {"bracket": np.array([1, 2]), "root": np.array([2, 1]), "tip": np.array([3, 1])}
    empty = np.zeros(0, dtype=np.int64)
    cell_sets = {"bracket": [np.arange(len(conn)), empty, empty],
                 "root": [empty, np.arange(len(root)), empty],
                 "tip": [empty, empty, np.arange(len(tip))]}
    return meshio.Mesh(pts, cells, point_data={"gmsh:dim_tags": dim_tags},
                       cell_data={"gmsh:physical": phys, "gmsh:geometrical": geo},
                       field_data=field_data, cell_sets=cell_sets)


def main(out: str | Path | None = None) -> Path:
    import meshio

    out = Path(out) if out else Path(__file__).resolve().parents[2] / "data" / "meshes" / "l_bracket_quad.msh"
    meshio.write(str(out), l_bracket_mesh(), file_format="gmsh", binary=False)
    return out


if __name__ == "__main__":
    print(main())
