"""Compiled (numba) passes of the plane2d sparse assembly (:class:`preprocess.plane2d.PlaneSpace`).

- :func:`sum_planned`: the CSR values of a scalar pattern from the element entries by the
  assembly plan (each CSR entry the sum of its element entries, left to right): one pass, where
  numpy's gathers made one per duplicate level; the same additions in the same order, so the same
  numbers bit for bit.
- :func:`interleave_blocks`: the (2N, 2N) CSR matrix of 2 x 2 scalar blocks of one pattern
  (A[2 i + a, 2 j + b] = block_ab[i, j]): one pass of copies.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def sum_planned(v, order, start, size, out):
    """out[g] = v[order[start[g]]] + v[order[start[g] + 1]] + ... (size[g] terms, left to right)."""
    for g in range(out.size):
        s = start[g]
        acc = v[order[s]]
        for r in range(1, size[g]):
            acc += v[order[s + r]]
        out[g] = acc


@njit(cache=True)
def interleave_blocks(indptr, indices, data, has, out_ptr, out_ind, out_dat):
    """Fill the CSR arrays of the interleaved matrix: row 2 i + a holds, for each entry (i, j) of
    the scalar pattern in order, the blocks b present in row a (``has[a, b]``) at columns 2 j + b.
    data: the blocks' data arrays (d00, d01, d10, d11), any array where has[a, b] is False;
    out_ptr (2N + 1,)."""
    N = indptr.size - 1
    pos = 0
    out_ptr[0] = 0
    for i in range(N):
        for a in range(2):
            for p in range(indptr[i], indptr[i + 1]):
                j2 = 2 * indices[p]
                for b in range(2):
                    if has[a, b]:
                        out_ind[pos] = j2 + b
                        out_dat[pos] = data[2 * a + b][p]
                        pos += 1
            out_ptr[2 * i + a + 1] = pos
