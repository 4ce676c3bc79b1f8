"""Compiled (numba) plane-stress kernels over the cells of a :class:`preprocess.plane2d.PlaneSpace`.

- :func:`plane_strains`, :func:`plane_stresses`: the strains (exx, eyy, gxy) [1 per unit
  amplitude] of k fields at the quadrature points and, weighted by t dA and the plane-stress
  moduli, their stresses, as (3, cells x nq, k) blocks: the energy Gram U^T K U is one matrix
  product of the two (:meth:`PlaneSpace.energy_gram`).
- :func:`geometric_apply`: S P for the scalar block S of K_G of one displacement's plane stress
  and a block P of scalar fields, without assembling S (:meth:`PlaneFamily.geometric_projections`).
- :func:`solid_geometric_apply`: the same for a block of 3D solid cells and the stress of linear
  elasticity (:meth:`preprocess.solid3d.SolidFamily.geometric_projections`).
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


@njit(cache=True)
def geometric_apply(u, ed, Gx, Gy, w, lam, mu, P, Y):
    """Y = S P: S (N, N) = sum over cells of t int sigma_ab dphi_i/dx_a dphi_j/dx_b dA, the scalar
    block of K_G for the plane stress of the mesh displacement u (>= 2N,) [m]; P, Y (N, m).

    ed (nb, nel) the cells' scalar DOFs, Gx, Gy (nel, nb, nq) [1/m] the shape gradients, w (nel, nq)
    = t dA [m^3] the quadrature weights, lam, mu [Pa] the plane-stress Lame constants."""
    nb = ed.shape[0]
    nel = ed.shape[1]
    nq = Gx.shape[2]
    m = P.shape[1]
    a = lam + 2.0 * mu
    Y[:] = 0.0
    Se = np.empty((nb, nb))
    sxx = np.empty(nq)
    syy = np.empty(nq)
    sxy = np.empty(nq)
    for e in range(nel):
        for q in range(nq):
            exx = 0.0
            eyy = 0.0
            gxy = 0.0
            for j in range(nb):
                r = 2 * ed[j, e]
                gx = Gx[e, j, q]
                gy = Gy[e, j, q]
                exx += gx * u[r]
                eyy += gy * u[r + 1]
                gxy += gy * u[r] + gx * u[r + 1]
            wq = w[e, q]
            sxx[q] = wq * (a * exx + lam * eyy)
            syy[q] = wq * (lam * exx + a * eyy)
            sxy[q] = wq * (mu * gxy)
        for i in range(nb):
            for j in range(i, nb):
                v = 0.0
                for q in range(nq):
                    gxi = Gx[e, i, q]
                    gyi = Gy[e, i, q]
                    gxj = Gx[e, j, q]
                    gyj = Gy[e, j, q]
                    v += sxx[q] * gxi * gxj + syy[q] * gyi * gyj + sxy[q] * (gxi * gyj + gyi * gxj)
                Se[i, j] = v
                Se[j, i] = v
        for i in range(nb):
            ri = ed[i, e]
            for j in range(nb):
                v = Se[i, j]
                rj = ed[j, e]
                for c in range(m):
                    Y[ri, c] += v * P[rj, c]


@njit(cache=True)
def solid_geometric_apply(u, conn, G, dV, lam, mu, P, Y):
    """Y += S P for the cells ``conn`` (e, n) of one block: S = sum over them of int sigma_cd
    dN_i/dx_c dN_j/dx_d dV, the scalar block of K_G (K_G = S x I3) of the stress of linear
    elasticity of the point displacements u (npoints, 3) [m]; P, Y (npoints, m).

    G (e, q, n, 3) [1/m] the shape gradients and dV (e, q) [m^3] the weights of the stiffness rule,
    lam, mu [Pa] the Lame constants."""
    ne = conn.shape[0]
    n = conn.shape[1]
    nq = G.shape[1]
    m = P.shape[1]
    Se = np.empty((n, n))
    t = np.empty((n, 3))
    sig = np.empty((3, 3))
    for e in range(ne):
        Se[:] = 0.0
        for q in range(nq):
            h00 = 0.0
            h01 = 0.0
            h02 = 0.0
            h10 = 0.0
            h11 = 0.0
            h12 = 0.0
            h20 = 0.0
            h21 = 0.0
            h22 = 0.0
            for i in range(n):
                r = conn[e, i]
                g0 = G[e, q, i, 0]
                g1 = G[e, q, i, 1]
                g2 = G[e, q, i, 2]
                u0 = u[r, 0]
                u1 = u[r, 1]
                u2 = u[r, 2]
                h00 += u0 * g0
                h01 += u0 * g1
                h02 += u0 * g2
                h10 += u1 * g0
                h11 += u1 * g1
                h12 += u1 * g2
                h20 += u2 * g0
                h21 += u2 * g1
                h22 += u2 * g2
            w = dV[e, q]
            tr = lam * (h00 + h11 + h22)
            sig[0, 0] = w * (tr + 2.0 * mu * h00)
            sig[1, 1] = w * (tr + 2.0 * mu * h11)
            sig[2, 2] = w * (tr + 2.0 * mu * h22)
            sig[0, 1] = sig[1, 0] = w * mu * (h01 + h10)
            sig[0, 2] = sig[2, 0] = w * mu * (h02 + h20)
            sig[1, 2] = sig[2, 1] = w * mu * (h12 + h21)
            for i in range(n):
                for d in range(3):
                    t[i, d] = G[e, q, i, 0] * sig[0, d] + G[e, q, i, 1] * sig[1, d] + G[e, q, i, 2] * sig[2, d]
            for i in range(n):
                for j in range(i, n):
                    Se[i, j] += t[i, 0] * G[e, q, j, 0] + t[i, 1] * G[e, q, j, 1] + t[i, 2] * G[e, q, j, 2]
        for i in range(n):
            ri = conn[e, i]
            for j in range(n):
                v = Se[i, j] if j >= i else Se[j, i]
                rj = conn[e, j]
                for c in range(m):
                    Y[ri, c] += v * P[rj, c]
