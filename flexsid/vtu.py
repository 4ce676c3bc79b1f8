"""The one VTU (ParaView) writer: points, cells, point data and field data through meshio, atomically.

Points are model-frame coordinates [m] (planar points get z = 0); cells are meshio cell blocks
{cell type: (ncells, k) point indices}. meshio's VTU writer drops field data (it is passed on
all the same, for a meshio that keeps it). :func:`write_sid_vtu` writes a SID's mesh and mode
shapes with it: point data per mode j (1-based) ``mode_j`` the displacement (u, v, 0) [m per
unit q], ``mode_j_theta`` the rotation [rad] where the model has rotation DOFs (frame elements),
``mode_j_stress`` (sxx, syy, sxy) [Pa] for 2D models.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import meshio
import numpy as np

from .atomic import atomic_path
from .errors import InputError

if TYPE_CHECKING:  # annotations only: flexsid.sid loads the format modules that call this one
    from .sid import SID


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


def sid_point_data(sid: SID) -> dict[str, np.ndarray]:
    """{name: array (npoints, ...)} of every mode's full-field shapes (names in the module docstring)."""
    f = sid.fields or {}
    out = {}
    for j in range(sid.nq):
        out[f"mode_{j + 1}"] = np.asarray(f["displacement"][j])
        if "rotation" in f:
            out[f"mode_{j + 1}_theta"] = np.asarray(f["rotation"][j])
        if "stress" in f:
            out[f"mode_{j + 1}_stress"] = np.asarray(f["stress"][j])
    return out


def write_sid_vtu(sid: SID, path, source: str | None = None) -> Path:
    """Write the SID's mesh with one point field per mode to ``path`` (.vtu); a SID without mesh
    and fields is an InputError naming ``source``."""
    if sid.mesh is None or not sid.fields or "displacement" not in sid.fields:
        raise InputError("holds no mesh and full-field shapes (reduce with fields, or from an FE model)",
                         file=source, field="mesh")
    return write_vtu(path, sid.mesh["points"], sid.mesh["cells"], sid_point_data(sid))
