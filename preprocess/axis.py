"""Sampling a model along its beam axis: the points and DOFs where u(x), v(x) are read for plots.

frame1d: every node. plane2d and imported meshes: the mesh points on the axis line through the
named nodes (y = their mean), sorted by x; if no point lies on it, the row of points nearest to it.
"""

from __future__ import annotations

import numpy as np

from .fe_model import FEModel


def axis_samples(model: FEModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x [m], u_dofs, v_dofs): stations along the axis and the DOF indices of u and v there."""
    if model.point_dofs is None or model.mesh_points is None:
        raise ValueError("the model has no mesh points to sample")
    pts = model.mesh_points
    pd = model.point_dofs
    y_axis = float(np.mean([n.position[1] for n in model.named_nodes.values()])) if model.named_nodes else 0.0
    dy = np.abs(pts[:, 1] - y_axis)
    tol = 1e-9 * max(1.0, float(np.ptp(pts[:, 0])))
    on = dy <= dy.min() + tol
    on &= (pd[:, 0] >= 0) & (pd[:, 1] >= 0)
    idx = np.flatnonzero(on)
    idx = idx[np.argsort(pts[idx, 0], kind="stable")]
    return pts[idx, 0], pd[idx, 0], pd[idx, 1]
