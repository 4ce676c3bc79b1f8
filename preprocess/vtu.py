"""Mode shapes and static fields of an FE model to VTU (ParaView): every field a point vector (u, v, 0)
[m] on the mesh, rotations [rad] where the model has rotation DOFs (1D frames) as point scalars
``NAME_theta``. Written by the one VTU writer, :func:`flexsid.vtu.write_vtu`."""

from __future__ import annotations

import numpy as np

from flexsid.vtu import write_vtu

from .fe_model import FEModel


def point_fields(model: FEModel, shapes: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    """Point data {name: (npoints, 3)} of the displacement of each column of ``shapes`` (ndof, n)."""
    pd = model.point_dofs
    rotations = bool(np.any(pd[:, 2] >= 0))
    out = {}
    for j, name in enumerate(names):
        vec = np.zeros((pd.shape[0], 3))
        for c in range(2):
            ok = pd[:, c] >= 0
            vec[ok, c] = shapes[pd[ok, c], j]
        out[name] = vec
        if rotations:
            ok = pd[:, 2] >= 0
            th = np.zeros(pd.shape[0])
            th[ok] = shapes[pd[ok, 2], j]
            out[name + "_theta"] = th
    return out


def write_fields_vtu(model: FEModel, shapes: np.ndarray, names: list[str], path, field_data: dict | None = None):
    """Write the mesh with one point field per shape to ``path`` (.vtu).

    Parameters
    ----------
    model : FEModel
        The model (its mesh and DOF map).
    shapes : (ndof, n) array
        The fields [m, rad].
    names : list of str
        The point-data name of each column.
    path : str or Path
        The VTU file.
    field_data : dict, optional
        Passed on to meshio (whose VTU writer drops it).
    """
    return write_vtu(path, model.mesh_points, model.mesh_cells, point_fields(model, shapes, names), field_data)
