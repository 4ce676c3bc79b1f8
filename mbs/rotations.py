"""Rotations: skew matrices, Euler parameters (unit quaternions) and rotation-vector increments.

Conventions (used everywhere in ``mbs``):

- Euler parameters p = (e0, e1, e2, e3), scalar first, |p| = 1. R(p) maps body coordinates to
  inertial ones: v_I = R(p) v_b.
- The angular velocity of a body is held in *body* coordinates, omega_b. The kinematic equation is
  p_dot = 1/2 L(p)^T omega_b with L(p) = [-e, e0 I - e~] (3 x 4), and omega_b = 2 L(p) p_dot.
  |p| is an invariant of that equation (L p = 0); the integrators renormalise after each step.
- Increments are body-frame rotation vectors: R(p (+) dpi) = R(p) exp(dpi~). No parametrisation
  singularity: statics and Newton iterations work with increments, the state keeps p.

Every function takes stacked inputs with leading axes (``(..., 4)``, ``(..., 3)``) and returns the
same leading axes.
"""

from __future__ import annotations

import numpy as np

from flexsid.sid import skew  # noqa: F401  (re-exported: the one skew of flexsid)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis (broadcasting); faster than np.cross for small stacks."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def quat_to_matrix(p: np.ndarray) -> np.ndarray:
    """R(p) for Euler parameters p (..., 4) (not renormalised) -> (..., 3, 3)."""
    p = np.asarray(p, dtype=float)
    e0, e1, e2, e3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    R = np.empty(p.shape[:-1] + (3, 3))
    R[..., 0, 0] = e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3
    R[..., 1, 1] = e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3
    R[..., 2, 2] = e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3
    R[..., 0, 1] = 2.0 * (e1 * e2 - e0 * e3)
    R[..., 1, 0] = 2.0 * (e1 * e2 + e0 * e3)
    R[..., 0, 2] = 2.0 * (e1 * e3 + e0 * e2)
    R[..., 2, 0] = 2.0 * (e1 * e3 - e0 * e2)
    R[..., 1, 2] = 2.0 * (e2 * e3 - e0 * e1)
    R[..., 2, 1] = 2.0 * (e2 * e3 + e0 * e1)
    return R


def quat_L(p: np.ndarray) -> np.ndarray:
    """L(p) (..., 3, 4) with omega_b = 2 L(p) p_dot."""
    p = np.asarray(p, dtype=float)
    e0, e1, e2, e3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    L = np.empty(p.shape[:-1] + (3, 4))
    L[..., 0, :] = np.stack([-e1, e0, e3, -e2], axis=-1)
    L[..., 1, :] = np.stack([-e2, -e3, e0, e1], axis=-1)
    L[..., 2, :] = np.stack([-e3, e2, -e1, e0], axis=-1)
    return L


def quat_rate(p: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    """p_dot = 1/2 L(p)^T omega_b, (..., 4)."""
    return 0.5 * np.einsum("...ij,...i->...j", quat_L(p), omega_b)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b, scalar first: R(a (x) b) = R(a) R(b)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, av = a[..., :1], a[..., 1:]
    b0, bv = b[..., :1], b[..., 1:]
    s = a0 * b0 - np.sum(av * bv, axis=-1, keepdims=True)
    v = a0 * bv + b0 * av + cross(av, bv)
    return np.concatenate([s, v], axis=-1)


def quat_from_rotvec(theta: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation vector theta (..., 3) (angle |theta| about theta/|theta|)."""
    theta = np.asarray(theta, dtype=float)
    ang = np.linalg.norm(theta, axis=-1, keepdims=True)
    half = 0.5 * ang
    # sin(half)/ang, with its Taylor series for small angles
    small = ang < 1e-6
    k = np.where(small, 0.5 - ang * ang / 48.0, np.sin(half) / np.where(small, 1.0, ang))
    return np.concatenate([np.cos(half), k * theta], axis=-1)


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Euler parameters (e0 >= 0) of a rotation matrix (3, 3) (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    cands = [tr, R[0, 0], R[1, 1], R[2, 2]]
    i = int(np.argmax(cands))
    if i == 0:
        e0 = 0.5 * np.sqrt(1.0 + tr)
        p = [e0, (R[2, 1] - R[1, 2]) / (4 * e0), (R[0, 2] - R[2, 0]) / (4 * e0), (R[1, 0] - R[0, 1]) / (4 * e0)]
    elif i == 1:
        e1 = 0.5 * np.sqrt(1.0 + 2 * R[0, 0] - tr)
        p = [(R[2, 1] - R[1, 2]) / (4 * e1), e1, (R[0, 1] + R[1, 0]) / (4 * e1), (R[0, 2] + R[2, 0]) / (4 * e1)]
    elif i == 2:
        e2 = 0.5 * np.sqrt(1.0 + 2 * R[1, 1] - tr)
        p = [(R[0, 2] - R[2, 0]) / (4 * e2), (R[0, 1] + R[1, 0]) / (4 * e2), e2, (R[1, 2] + R[2, 1]) / (4 * e2)]
    else:
        e3 = 0.5 * np.sqrt(1.0 + 2 * R[2, 2] - tr)
        p = [(R[1, 0] - R[0, 1]) / (4 * e3), (R[0, 2] + R[2, 0]) / (4 * e3), (R[1, 2] + R[2, 1]) / (4 * e3), e3]
    p = np.array(p)
    if p[0] < 0:
        p = -p
    return p / np.linalg.norm(p)


def rotvec_from_matrix(R: np.ndarray) -> np.ndarray:
    """The rotation vector (angle in [0, pi]) of a rotation matrix (3, 3)."""
    p = quat_from_matrix(R)
    s = np.linalg.norm(p[1:])
    if s < 1e-15:
        return np.zeros(3)
    ang = 2.0 * np.arctan2(s, p[0])
    return ang * p[1:] / s


def matrix_from_rotvec(theta) -> np.ndarray:
    """exp(theta~) (3, 3)."""
    return quat_to_matrix(quat_from_rotvec(np.asarray(theta, dtype=float)))


def normalize_quat(p: np.ndarray) -> np.ndarray:
    """p / |p| along the last axis."""
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def planar_angle(A: np.ndarray) -> np.ndarray:
    """Angle about inertial z of a frame whose columns A (..., 3, 3) are its axes: atan2(A10, A00).

    This is the paper's alpha_3 of a node frame for a planar system.
    """
    return np.arctan2(A[..., 1, 0], A[..., 0, 0])


def _exp_coefficients(t: np.ndarray):
    """sin t / t, (1 - cos t)/t^2, (t - sin t)/t^3 and the derivatives of the last two divided by t,
    with their series below t = 1e-3 (no cancellation)."""
    t = np.asarray(t, dtype=float)
    small = t < 1e-3
    ts = np.where(small, 1.0, t)
    t2 = t * t
    s, c = np.sin(ts), np.cos(ts)
    f0 = np.where(small, 1.0 - t2 / 6.0, s / ts)
    a = np.where(small, 0.5 - t2 / 24.0, (1.0 - c) / ts**2)
    b = np.where(small, 1.0 / 6.0 - t2 / 120.0, (ts - s) / ts**3)
    da = np.where(small, -1.0 / 12.0 + t2 / 180.0, (ts * s - 2.0 * (1.0 - c)) / ts**4)  # a'(t) / t
    db = np.where(small, -1.0 / 60.0 + t2 / 1260.0, (3.0 * s - 2.0 * ts - ts * c) / ts**5)  # b'(t) / t
    return f0, a, b, da, db


def exp_map(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp(theta~) and the left Jacobian J(theta) for rotation vectors theta (..., 3).

    J maps rates to angular velocity: d/dt exp(theta~) = (J theta_dot)~ exp(theta~);
    J = I + (1 - cos t)/t^2 theta~ + (t - sin t)/t^3 theta~^2, t = |theta|.
    """
    theta = np.asarray(theta, dtype=float)
    t = np.linalg.norm(theta, axis=-1)
    f0, a, b, _, _ = _exp_coefficients(t)
    K = skew(theta)
    K2 = K @ K
    eye = np.eye(3)
    E = eye + f0[..., None, None] * K + a[..., None, None] * K2
    J = eye + a[..., None, None] * K + b[..., None, None] * K2
    return E, J


def left_jacobian_rate(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(dJ(theta)[v]) v (..., 3): the velocity part of the angular acceleration of exp(theta~) for
    theta_dot = v (zero when theta and v are parallel, e.g. in a plane)."""
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    t = np.linalg.norm(theta, axis=-1)
    _, a, b, da, db = _exp_coefficients(t)
    tv = np.sum(theta * v, axis=-1)
    Kv = cross(theta, v)
    KKv = cross(theta, Kv)
    # d(a K + b K^2)[v] v = a' dt K v + a (v x v) + b' dt K^2 v + b (v x (K v) + K (v x v))
    return ((da * tv)[..., None] * Kv + (db * tv)[..., None] * KKv + b[..., None] * cross(v, Kv))
