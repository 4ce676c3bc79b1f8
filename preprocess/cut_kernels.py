"""Compiled (numba) sum of the plane2d nodal section cuts (:meth:`PlaneFamily._cut_nodal_sides`).

The numbers of the station-by-station loop it replaces, bit for bit: for each station, the terms
of its cut cells are added local node first, then cell, each term the node's force masked by
whether it lies on the cut, the moment term (dx fy - dy fx) masked the same way, and the sum
times the side's sign at the end.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cut_sums(fx, fy, where, cells, valid, ed, xd, yd, x0, lo, hi, cy, sign, out, s0):
    """out[:, s0 + s] = sign[s] * (N, Q, M) of station s of the chunk: fx, fy (nb, ncells, k) [N]
    the element forces of the chunk's cells, ``where`` (ns, ne) the row of each cut cell in them,
    ``cells`` (ns, ne) the cut cells, ``valid`` (ns, ne) which of them count, ed (nb, nel) the cells'
    scalar DOFs at (xd, yd) [m], x0, lo, hi (ns,) the station and its tolerance band [m], cy (ns,)
    the cut's centroid y [m]; out (3, nstations, k)."""
    nb = fx.shape[0]
    k = fx.shape[2]
    ns, ne = cells.shape
    acc = np.empty((3, k))
    for s in range(ns):
        first = True
        for j in range(nb):
            for i in range(ne):
                d = ed[j, cells[s, i]]
                on = 1.0 if (xd[d] >= lo[s]) and (xd[d] <= hi[s]) and valid[s, i] else 0.0
                dx = xd[d] - x0[s]
                dy = yd[d] - cy[s]
                w = where[s, i]
                for c in range(k):
                    fxv = fx[j, w, c]
                    fyv = fy[j, w, c]
                    t0 = on * fxv
                    t1 = on * fyv
                    t2 = on * (dx * fyv - dy * fxv)
                    if first:
                        acc[0, c] = t0
                        acc[1, c] = t1
                        acc[2, c] = t2
                    else:
                        acc[0, c] += t0
                        acc[1, c] += t1
                        acc[2, c] += t2
                first = False
        if first:  # no cell: nothing cut
            acc[:] = 0.0
        for c in range(k):
            out[0, s0 + s, c] = sign[s] * acc[0, c]
            out[1, s0 + s, c] = sign[s] * acc[1, c]
            out[2, s0 + s, c] = sign[s] * acc[2, c]
