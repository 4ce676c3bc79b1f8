"""Two tiny forward-mode differentiation types for the constraint functions of the joints.

A joint's constraint rows are written once, as functions of the marker vectors (points p and axes
a_c of its two markers) with the operations below. Evaluated on

- :class:`Dual` (value and derivatives along K directions, K = 24: the 12 marker coordinates of
  each side), they give the rows' gradients with respect to the marker vectors, from which the
  constraint Jacobian G follows with the marker Jacobians (``mbs.markers``);
- :class:`Jet` (value, first and second time derivative along the motion), they give g, g_dot
  and g_ddot; with the marker accelerations set to their velocity-dependent parts, g_ddot is the
  term -gamma of the acceleration-level constraint G u_dot = gamma.

Scalars are arrays (n,) (n joints of one type, vectorised), vectors (n, 3). A Dual holds
``v`` (n[, 3]) and ``d`` (n, K[, 3]); a Jet ``v``, ``v1``, ``v2`` of equal shapes.
"""

from __future__ import annotations

import numpy as np

from .rotations import cross as _cross


class Dual:
    """Value and first derivatives along K directions: v (n[, 3]), d (n, K[, 3])."""

    __slots__ = ("v", "d")

    def __init__(self, v, d):
        self.v = v
        self.d = d

    def __add__(self, o):
        if isinstance(o, Dual):
            return Dual(self.v + o.v, self.d + o.d)
        return Dual(self.v + o, self.d)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, Dual):
            return Dual(self.v - o.v, self.d - o.d)
        return Dual(self.v - o, self.d)

    def __rsub__(self, o):
        return Dual(o - self.v, -self.d)

    def __neg__(self):
        return Dual(-self.v, -self.d)

    def __mul__(self, o):
        """Product of two scalars, or of a scalar with a constant (number or array (n,))."""
        if isinstance(o, Dual):
            return Dual(self.v * o.v, self.d * o.v[:, None] + o.d * self.v[:, None])
        o = np.asarray(o, dtype=float)
        if o.ndim == 0:
            return Dual(self.v * o, self.d * o)
        return Dual(self.v * o, self.d * o[:, None])

    __rmul__ = __mul__


class Jet:
    """Value and first and second time derivatives: v, v1, v2 (n[, 3])."""

    __slots__ = ("v", "v1", "v2")

    def __init__(self, v, v1, v2):
        self.v = v
        self.v1 = v1
        self.v2 = v2

    def __add__(self, o):
        if isinstance(o, Jet):
            return Jet(self.v + o.v, self.v1 + o.v1, self.v2 + o.v2)
        return Jet(self.v + o, self.v1, self.v2)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, Jet):
            return Jet(self.v - o.v, self.v1 - o.v1, self.v2 - o.v2)
        return Jet(self.v - o, self.v1, self.v2)

    def __rsub__(self, o):
        return Jet(o - self.v, -self.v1, -self.v2)

    def __neg__(self):
        return Jet(-self.v, -self.v1, -self.v2)

    def __mul__(self, o):
        if isinstance(o, Jet):
            return Jet(self.v * o.v, self.v1 * o.v + self.v * o.v1,
                       self.v2 * o.v + 2.0 * self.v1 * o.v1 + self.v * o.v2)
        o = np.asarray(o, dtype=float)
        return Jet(self.v * o, self.v1 * o, self.v2 * o)

    __rmul__ = __mul__


def _bdot(a, b):
    return (a * b).sum(axis=-1)


def _dv(d, v):
    """(n, K, 3) . (n, 3) -> (n, K)."""
    return (d @ v[:, :, None])[..., 0]


def dot(a, b):
    """Scalar product of two vectors (both Dual or both Jet; either may be a constant array)."""
    if isinstance(a, Dual) or isinstance(b, Dual):
        if not isinstance(a, Dual):
            return Dual(_bdot(a, b.v), _dv(b.d, a))
        if not isinstance(b, Dual):
            return Dual(_bdot(a.v, b), _dv(a.d, b))
        return Dual(_bdot(a.v, b.v), _dv(a.d, b.v) + _dv(b.d, a.v))
    if not isinstance(a, Jet):
        return Jet(_bdot(a, b.v), _bdot(a, b.v1), _bdot(a, b.v2))
    if not isinstance(b, Jet):
        return Jet(_bdot(a.v, b), _bdot(a.v1, b), _bdot(a.v2, b))
    return Jet(_bdot(a.v, b.v), _bdot(a.v1, b.v) + _bdot(a.v, b.v1),
               _bdot(a.v2, b.v) + 2.0 * _bdot(a.v1, b.v1) + _bdot(a.v, b.v2))


def cross(a, b):
    """Vector product of two vectors."""
    if isinstance(a, Dual):
        return Dual(_cross(a.v, b.v), _cross(a.d, b.v[:, None, :]) + _cross(a.v[:, None, :], b.d))
    return Jet(_cross(a.v, b.v), _cross(a.v1, b.v) + _cross(a.v, b.v1),
               _cross(a.v2, b.v) + 2.0 * _cross(a.v1, b.v1) + _cross(a.v, b.v2))


def component(a, k: int):
    """Component k of a vector, as a scalar."""
    if isinstance(a, Dual):
        return Dual(a.v[:, k], a.d[:, :, k])
    return Jet(a.v[:, k], a.v1[:, k], a.v2[:, k])


def combine(coeffs, frame):
    """The vector sum_c coeffs[:, c] a_c of a frame's axes: coeffs (n, 3) constants, ``frame`` a
    Dual or Jet whose value is (n, 3, 3) with the axes as columns."""
    coeffs = np.asarray(coeffs, dtype=float)
    cc = coeffs[:, :, None]
    if isinstance(frame, Dual):
        return Dual((frame.v @ cc)[..., 0], (frame.d @ coeffs[:, None, :, None])[..., 0])
    return Jet((frame.v @ cc)[..., 0], (frame.v1 @ cc)[..., 0], (frame.v2 @ cc)[..., 0])


def atan2(s, c):
    """atan2 of two scalars, with derivatives."""
    th = np.arctan2(s.v, c.v)
    r2 = s.v * s.v + c.v * c.v
    if isinstance(s, Dual):
        d = (c.v[:, None] * s.d - s.v[:, None] * c.d) / r2[:, None]
        return Dual(th, d)
    num = c.v * s.v1 - s.v * c.v1
    th1 = num / r2
    num1 = c.v * s.v2 - s.v * c.v2
    r21 = 2.0 * (s.v * s.v1 + c.v * c.v1)
    th2 = (num1 * r2 - num * r21) / (r2 * r2)
    return Jet(th, th1, th2)


def shift(a, offset):
    """a + offset with the offset a constant (no derivative): used to wrap angles by 2 pi k."""
    if isinstance(a, Dual):
        return Dual(a.v + offset, a.d)
    return Jet(a.v + offset, a.v1, a.v2)


def value(a):
    return a.v
