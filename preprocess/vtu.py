"""Mode shapes and static fields to VTU (ParaView): every field a point vector (u, v, 0) on the mesh,
rotations of 1D models as point scalars. Written atomically."""

from __future__ import annotations

import numpy as np

from flexsid.atomic import atomic_path

from .fe_model import FEModel


def point_fields(model: FEModel, shapes: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    """Point data {name: (npoints, 3)} of the displacement of each column of ``shapes`` (ndof, n)."""
    pd = model.point_dofs
    out = {}
    for j, name in enumerate(names):
        vec = np.zeros((pd.shape[0], 3))
        for c in range(2):
            ok = pd[:, c] >= 0
            vec[ok, c] = shapes[pd[ok, c], j]
        out[name] = vec
        if model.family == "frame1d":
            ok = pd[:, 2] >= 0
            th = np.zeros(pd.shape[0])
            th[ok] = shapes[pd[ok, 2], j]
            out[name + "_theta"] = th
    return out


def write_fields_vtu(model: FEModel, shapes: np.ndarray, names: list[str], path, field_data: dict | None = None):
    """Write the mesh with one point field per shape to ``path`` (.vtu)."""
    import meshio

    pts = np.column_stack([model.mesh_points, np.zeros(model.mesh_points.shape[0])])
    cells = [(k, np.asarray(v)) for k, v in model.mesh_cells.items()]
    mesh = meshio.Mesh(pts, cells, point_data=point_fields(model, shapes, names), field_data=field_data or {})
    with atomic_path(path, suffix=".vtu") as tmp:
        meshio.write(str(tmp), mesh, file_format="vtu")
