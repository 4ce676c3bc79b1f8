"""Eigenmode signs in SID comparisons: an eigensolver's sign of each mode is arbitrary, so two SIDs of
the same body are compared after their columns are lined up (the tip's phi and psi M0 tell the sign)."""

from __future__ import annotations

import numpy as np


def mode_signs(a, b, node: str = "tip") -> np.ndarray:
    """+-1 per mode: b's sign relative to a's, from the node's translations and rotations (phi, psi
    M0); asserts the shapes are the same up to the sign."""
    A = np.vstack([a.frames[node].phi.M0, a.frames[node].psi.M0])
    B = np.vstack([b.frames[node].phi.M0, b.frames[node].psi.M0])
    d = np.sum(A * B, axis=0) / np.sum(A * A, axis=0)
    assert np.allclose(np.abs(d), 1.0, atol=1e-8)  # the same shapes up to the sign
    return np.sign(d)


def align(A, s: np.ndarray) -> np.ndarray:
    """A with every axis of length nq multiplied by the signs s (a mode axis)."""
    A = np.asarray(A, dtype=float)
    for ax, n in enumerate(A.shape):
        if n == s.size:
            A = A * s.reshape([-1 if k == ax else 1 for k in range(A.ndim)])
    return A
