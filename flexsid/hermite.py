"""The cubic Hermite functions on [0, 1]: the frame element's bending interpolation and the curve
through the nodes of a flexible body drawn without a mesh (both use this one definition)."""

from __future__ import annotations


def hermite_cubic(s, derivative: int = 0) -> list:
    """The cubic Hermite functions [H1, H2, H3, H4] of s = (x - x1) / h in [0, 1], or their
    ``derivative`` (0 to 3) with respect to s: v(x) = H1 v1 + h H2 theta1 + H3 v2 + h H4 theta2."""
    if derivative == 0:
        return [1 - 3 * s**2 + 2 * s**3, s - 2 * s**2 + s**3, 3 * s**2 - 2 * s**3, -(s**2) + s**3]
    if derivative == 1:
        return [-6 * s + 6 * s**2, 1 - 4 * s + 3 * s**2, 6 * s - 6 * s**2, -2 * s + 3 * s**2]
    if derivative == 2:
        return [-6 + 12 * s, -4 + 6 * s, 6 - 12 * s, -2 + 6 * s]
    if derivative == 3:
        return [12, 6, -12, 6]
    raise ValueError("derivative must be 0, 1, 2 or 3")
