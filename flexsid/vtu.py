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
    """Write ``points`` (n, 2) or (n, 3) [m] with ``cells`` and ``point_data`` {name: (n, ...)} to ``path`` (.vtu)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 2 and pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(pts.shape[0])])
    blocks = [(k, np.asarray(v)) for k, v in cells.items()]
    mesh = meshio.Mesh(pts, blocks, point_data=point_data or {}, field_data=field_data or {})
    with atomic_path(path, suffix=".vtu") as tmp:
        meshio.write(str(tmp), mesh, file_format="vtu")
    return Path(path)
