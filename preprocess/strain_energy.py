"""Stiffness products U^T K V of a model, through the strains where its family can.

A slender body's bending energy is the small difference of K's large entries: the assembled
product U^T (K U) loses about eps (L / h)^2 (L / h_e)^2 of it (L the length, h the thickness,
h_e the element size; 3e-3 for the 2 m x 3 mm strip at 1e5 DOFs), so its lowest frequency
wanders with the mesh instead of settling. The strains B u lose only eps (L / h) (L / h_e), and
their energy sum loses no more. :func:`stiffness_gram` takes the family's strain route where the
model's K is the one the family assembled, and the assembled product elsewhere (imported
matrices, a K with geometric stiffness added). Units: N m per unit amplitudes.
"""

from __future__ import annotations

import numpy as np

from .fe_model import FEModel


def strain_route(model: FEModel) -> bool:
    """Whether :func:`stiffness_gram` takes the family's strain route for ``model``."""
    fe = model.fe
    return fe is not None and fe.assembled_stiffness is not None and fe.assembled_stiffness is model.K


def stiffness_gram(model: FEModel, U: np.ndarray, V: np.ndarray | None = None, *,
                   diagonal: bool = False) -> np.ndarray:
    """U^T K V (kU, kV), or the diagonal (kU,) of U^T K U with ``diagonal``.

    Parameters
    ----------
    model : FEModel
        The model (its K, and its family's strain route where that K is the family's).
    U : (ndof, kU) array (a vector is one column)
        Fields in the model's DOF order [m, rad per unit amplitude].
    V : (ndof, kV) array, optional
        The second fields (default U: the result is symmetric to round-off and symmetrised).
    diagonal : bool
        Only the strain energies times 2 of U's columns (V must be None).
    """
    U = np.asarray(U, dtype=float).reshape(np.shape(U)[0], -1)
    if V is not None:
        if diagonal:
            raise ValueError("diagonal=True takes no V")
        V = np.asarray(V, dtype=float).reshape(np.shape(V)[0], -1)
    empty = U.shape[1] == 0 or (V is not None and V.shape[1] == 0)
    G = model.fe.strain_energy_gram(U, V, diagonal=diagonal) if strain_route(model) and not empty else None
    if G is None:
        KV = model.K @ (U if V is None else V)
        G = np.einsum("ij,ij->j", U, KV) if diagonal else U.T @ KV
    if V is None and not diagonal:
        G = 0.5 * (G + G.T)
    return G
