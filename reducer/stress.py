"""Modal stresses: section forces per mode at the named nodes and along the body, stress fields in 2D.

Sign convention (the paper's, as the family's ``section_forces``): force and moment on the
part x^- of a cut from the part x^+; N tension positive, M = EI v'' for a beam, Q with
dM/dx = -Q. Per unit q_j [N, N m]. Node sigma rows (Fx, Fy, Fz, Mx, My, Mz) = (N, Q, 0, 0, 0, M),
taken from the element to the right of the node (to the left at the last node).
"""

from __future__ import annotations

import numpy as np

from preprocess.fe_model import FEModel


def node_sigma(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    """{label: (6, nq)} modal section forces at every named node."""
    labels = list(model.named_nodes)
    xq = np.array([model.named_nodes[k].position[0] for k in labels])
    sf = model.section_forces(Se, xq=xq, side="right")
    out = {}
    for i, label in enumerate(labels):
        s = np.zeros((6, Se.shape[1]))
        s[0], s[1], s[5] = sf["N"][i], sf["Q"][i], sf["M"][i]
        out[label] = s
    return out


def stations(model: FEModel) -> np.ndarray:
    """x of the element ends along the body [m]: frame nodes, or the vertex columns of a 2D mesh."""
    return model.fe.stations()


def element_end_forces(model: FEModel, Se: np.ndarray) -> dict[str, np.ndarray]:
    """Section forces (stations, nq) on both sides of every element end: x, N/Q/M_left/right, and
    the section stiffnesses EA, EI (stations,) where the model has a section."""
    x = stations(model)
    out = {"x": x}
    if model.section is not None:  # section stiffnesses per station [N, N m^2], for F_n = EA (w1' + w2'^2/2)
        out["EA"] = np.full(x.size, model.material.youngs_modulus * model.section.area)
        out["EI"] = np.full(x.size, model.material.youngs_modulus * model.section.izz)
    for side in ("left", "right"):
        sf = model.section_forces(Se, xq=x, side=side)
        for k in ("N", "Q", "M"):
            out[f"{k}_{side}"] = np.asarray(sf[k]).reshape(x.size, -1)
    return out


def point_stresses(model: FEModel, Se: np.ndarray) -> np.ndarray | None:
    """(nq, npoints, 3) plane-stress components (sxx, syy, sxy) [Pa per unit q] at the mesh points,
    averaged over the cells that share a point; None for models without a stress field (the
    family's ``point_stress``: plane2d from the exact FE gradients at each cell's own nodes).
    """
    return model.fe.point_stress(Se)
