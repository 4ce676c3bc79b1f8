"""The one VTU (ParaView) writer: points, cells, point data and field data through meshio, atomically.

Points are model-frame coordinates [m] (planar points get z = 0); cells are meshio cell blocks
{cell type: (ncells, k) point indices}. meshio's VTU writer drops field data (it is passed on
all the same, for a meshio that keeps it).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from .atomic import atomic_path


def write_vtu(path, points, cells: dict, point_data: dict | None = None, field_data: dict | None = None) -> Path:
    """Write a mesh and its point data to ``path`` (.vtu), atomically; returns the path.

    Parameters
    ----------
    path : str or Path
        The VTU file.
    points : (n, 2) or (n, 3) array
        Point coordinates [m] (planar points get z = 0).
    cells : dict
        {meshio cell type: (ncells, k) point indices}.
    point_data : dict, optional
        {name: (n, ...) array}.
    field_data : dict, optional
        Passed on to meshio (whose VTU writer drops it).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 2 and pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(pts.shape[0])])
    blocks = [(k, np.asarray(v)) for k, v in cells.items()]
    mesh = meshio.Mesh(pts, blocks, point_data=point_data or {}, field_data=field_data or {})
    with atomic_path(path, suffix=".vtu") as tmp:
        meshio.write(str(tmp), mesh, file_format="vtu")
    return Path(path)
