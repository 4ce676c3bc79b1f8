"""FE representations of the fields that the SID integrals need, and the component mass matrices.

Planar models (x, y in the plane, z out of it; all mass at z = 0). Body frame = model axes with
its origin at ``origin`` [m]; every position c below is measured from it.

- :func:`rigid_fields_3d`: St (ndof, 3) translations, Sr (ndof, 3) rotations e_a x c; the
  out-of-plane columns (St z, Sr x, Sr y) are zero: a planar model has no DOF for them.
- :func:`linear_field`: the DOF values of a field a(c) = a0 + B c. Rotation DOFs take
  d a_y / d x = B[1, 0], the slope that the Hermite DOFs of frame elements carry (for a rigid
  field it is the rotation). 2D reference nodes carry no mass, so their value never matters.
- :func:`component_masses`: Mxx, Myy, Mxy with a^T Mab b = int a_a b_b dm for FE fields a, b
  (the planar shape integrals int N_a^T N_b dm, docs/sid.md#fe-notation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from flexsid.sid import oe_matrices
from preprocess.fe_model import DOF_THETA, DOF_U, DOF_V, FEModel


def rigid_fields_3d(model: FEModel, origin) -> tuple[np.ndarray, np.ndarray]:
    """(St, Sr): (ndof, 3) each; St[:, a] = unit translation e_a, Sr[:, a] = rotation e_a x c."""
    R = model.rigid_fields(tuple(origin))
    St = np.zeros((model.ndof, 3))
    Sr = np.zeros((model.ndof, 3))
    St[:, :2] = R[:, :2]
    Sr[:, 2] = R[:, 2]
    return St, Sr


def linear_field(model: FEModel, B, origin, a0=(0.0, 0.0)) -> np.ndarray:
    """DOF values (ndof,) of the planar field a(c) = a0 + B c, B (2, 2), c measured from origin."""
    B = np.asarray(B, dtype=float)
    d = model.dof_xy - np.asarray(origin, dtype=float)
    a = np.asarray(a0, dtype=float) + d @ B.T
    k = model.dof_kind
    return np.where(k == DOF_U, a[:, 0], np.where(k == DOF_V, a[:, 1], B[1, 0]))


@dataclass
class ComponentMasses:
    """a^T Mxx b = int a_x b_x dm, a^T Myy b = int a_y b_y dm, a^T Mxy b = int a_x b_y dm (sparse)."""

    Mxx: sp.csr_matrix
    Myy: sp.csr_matrix
    Mxy: sp.csr_matrix


def component_masses(model: FEModel) -> ComponentMasses:
    """Split the mass into its x and y parts and build the cross-component matrix Mxy.

    Mxx and Myy are the blocks of M on the u DOFs and on the other DOFs (M has no coupling
    between them in either family). Mxy depends on the interpolation: the model's hook
    ``meta["mass_cross"]`` when it has one, frame elements (P1 axial x Hermite lateral) in
    closed form, and Lagrange families (same scalar space for u and v) from M itself.
    """
    M = sp.csr_matrix(model.M)
    is_u = (model.dof_kind == DOF_U).astype(float)
    Pu = sp.diags(is_u)
    Pn = sp.diags(1.0 - is_u)
    Mxx = (Pu @ M @ Pu).tocsr()
    Myy = (Pn @ M @ Pn).tocsr()
    hook = model.meta.get("mass_cross")
    if callable(hook):
        Mxy = sp.csr_matrix(hook())
    elif model.family == "frame1d":
        Mxy = _frame_cross_mass(model)
    else:
        Mxy = _lagrange_cross_mass(model, Mxx)
    return ComponentMasses(Mxx, Myy, Mxy)


def _frame_cross_mass(model: FEModel) -> sp.csr_matrix:
    """int rho A N_axial^T N_lateral dx of the frame element: P1 (u) rows x Hermite (v, theta) columns.

    Per element, with s = (x - x1)/h: int (1-s) H and int s H over the Hermite functions
    H = [1-3s^2+2s^3, h(s-2s^2+s^3), 3s^2-2s^3, h(s^3-s^2)], times rho A h.
    """
    x = np.asarray(model.meta["x_nodes"], dtype=float)
    h = np.diff(x)
    rhoA = model.material.density * model.section.area
    c = rhoA * h
    one = np.ones_like(h)
    # rows: local u1 (dof 0), u2 (dof 3); columns: v1 (1), t1 (2), v2 (4), t2 (5)
    blocks = {
        (0, 1): 7 / 20 * one, (0, 2): h / 20, (0, 4): 3 / 20 * one, (0, 5): -h / 30,
        (3, 1): 3 / 20 * one, (3, 2): h / 30, (3, 4): 7 / 20 * one, (3, 5): -h / 20,
    }
    base = 3 * np.arange(h.size)
    rows = np.concatenate([base + i for (i, _) in blocks])
    cols = np.concatenate([base + j for (_, j) in blocks])
    vals = np.concatenate([c * v for v in blocks.values()])
    n = model.ndof
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def _lagrange_cross_mass(model: FEModel, Mxx: sp.csr_matrix) -> sp.csr_matrix:
    """Mxy = Mxx P with (P b)[u_p] = b[v_p]: u and v share one scalar interpolation per point."""
    pd = model.point_dofs
    if pd is None:
        raise ValueError(f"the {model.family} model has no point_dofs: cannot pair its u and v DOFs")
    ok = (pd[:, 0] >= 0) & (pd[:, 1] >= 0)
    n = model.ndof
    P = sp.csr_matrix((np.ones(int(ok.sum())), (pd[ok, 0], pd[ok, 1])), shape=(n, n))
    Myy = sp.csr_matrix(model.M)[pd[ok, 1]][:, pd[ok, 1]]
    Mu = Mxx[pd[ok, 0]][:, pd[ok, 0]]
    diff = abs(Mu - Myy).max() if Mu.nnz else 0.0
    if diff > 1e-10 * max(abs(Mu).max(), 1e-300):
        raise ValueError(f"the {model.family} model's u and v DOFs do not share one interpolation; "
                         "it needs a mass_cross hook")
    return (Mxx @ P).tocsr()


def theta_dofs(model: FEModel) -> np.ndarray:
    return np.flatnonzero(model.dof_kind == DOF_THETA)


# Ẽ_i of the Oe columns (docs/sid.md#oe): omega~ omega~ = sum_i Omega_i E_i with
# Omega = (w1^2, w2^2, w3^2, w1 w2, w2 w3, w1 w3) and e_a~ e_b~ = e_b e_a^T - (e_a . e_b) I.
OE_MATRICES = oe_matrices()
