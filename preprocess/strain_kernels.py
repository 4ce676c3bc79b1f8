"""Compiled (numba) strains of plane-stress fields at the quadrature points, for
:meth:`preprocess.plane2d.PlaneSpace.energy_gram`.

One pass over the cells writes the strains (exx, eyy, gxy) [1 per unit amplitude] of k fields
and, weighted by t dA and the plane-stress moduli, their stresses, as (3, cells x nq, k) blocks:
the energy Gram U^T K U is then one matrix product of the two blocks.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def plane_strains(U, ed, Gx, Gy, c0, c1, out):
    """Strains of the mesh displacements U (>= 2N, k) in cells c0 .. c1 - 1 into out (3, (c1 - c0) nq, k).

    ed (nb, nel): the cells' scalar DOFs (mesh DOF 2 s + c); Gx, Gy (nel, nb, nq) [1/m]: the shape
    functions' gradients at the quadrature points."""
    nb = ed.shape[0]
    nq = Gx.shape[2]
    k = U.shape[1]
    out[:] = 0.0
    for e in range(c0, c1):
        for q in range(nq):
            p = (e - c0) * nq + q
            for j in range(nb):
                gx = Gx[e, j, q]
                gy = Gy[e, j, q]
                r = 2 * ed[j, e]
                for c in range(k):
                    ux = U[r, c]
                    uy = U[r + 1, c]
                    out[0, p, c] += gx * ux
                    out[1, p, c] += gy * uy
                    out[2, p, c] += gy * ux + gx * uy


@njit(cache=True)
def plane_stresses(E, w, lam, mu, out):
    """out (3, P, k) = w (P,) times the plane-stress stresses (sxx, syy, sxy) of the strains E (3, P, k)
    [Pa per unit amplitude, times m^3 of w = t dA]."""
    P = E.shape[1]
    k = E.shape[2]
    a = lam + 2.0 * mu
    for p in range(P):
        wp = w[p]
        for c in range(k):
            exx = E[0, p, c]
            eyy = E[1, p, c]
            out[0, p, c] = wp * (a * exx + lam * eyy)
            out[1, p, c] = wp * (lam * exx + a * eyy)
            out[2, p, c] = wp * (mu * E[2, p, c])


def strain_buffers(rows: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Two (3, rows, k) buffers for :func:`plane_strains` and :func:`plane_stresses`."""
    return np.empty((3, rows, k)), np.empty((3, rows, k))
