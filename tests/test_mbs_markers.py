"""Marker kinematics against finite differences along a motion with constant velocity coordinates.

A flexible node with a spatial linearised rotation (psi0 with x, y and z rows, as a 3D SID has) is
moved with constant u = (v, omega_body, q_dot): r = r0 + v t, R = R0 exp(omega~ t), q = q0 + q_dot t.
Then p_dot, A_dot must be the velocity-level outputs and MJ u, and p_ddot, A_ddot (u_dot = 0) the
velocity-dependent accelerations pdd, Add that the joints' gamma uses; the marker's angular velocity
must be the axial vector of A_dot A^T.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from mbs.body_flexible import NodeData
from mbs.markers import Marker, MarkerSet
from mbs.rotations import matrix_from_rotvec, skew

NQ = 3


def _setup(node_rotation):
    rng = np.random.default_rng(7)
    psi0 = rng.normal(size=(3, NQ)) * 0.3
    phi0 = rng.normal(size=(3, NQ)) * 0.2
    AP0 = matrix_from_rotvec([0.1, -0.2, 0.3])
    AP1 = np.stack([skew(psi0[:, k]) @ AP0 for k in range(NQ)], axis=2)
    nd = NodeData("n", np.array([1.0, 0.2, -0.1]), phi0, phi0, np.zeros((3, NQ, NQ)), psi0,
                  np.zeros((3, NQ, NQ)), AP0, AP1)
    mk = Marker("body.n", 0, nd, matrix_from_rotvec([0.0, 0.0, 0.5]))
    group = SimpleNamespace(nq=NQ, nv=6 + NQ)
    ms = MarkerSet([mk], np.array([0]), np.array([0]), [group], [np.arange(6 + NQ)], 6 + NQ,
                   node_rotation=node_rotation)
    x0 = np.concatenate([[0.3, -0.4, 0.5], [1.0, 0.0, 0.0, 0.0], rng.normal(size=NQ) * 0.4])
    R0 = matrix_from_rotvec([0.4, 0.1, -0.7])
    u = np.concatenate([[0.2, 0.1, -0.3], [0.5, -0.8, 0.3], rng.normal(size=NQ) * 0.9])
    return ms, group, x0, R0, u


def _at(ms, group, x0, R0, u, t, jac=False):
    X = x0.copy()
    X[:3] += u[:3] * t
    X[7:] += u[6:] * t
    R = R0 @ matrix_from_rotvec(u[3:6] * t)
    return ms.evaluate([group], [X[None]], [u[None]], [R[None]], jacobians=jac)


@pytest.mark.parametrize("node_rotation", ["exponential", "linear"])
def test_marker_rates_and_jacobian_match_finite_differences(node_rotation):
    ms, group, x0, R0, u = _setup(node_rotation)
    h = 1e-4
    s0 = _at(ms, group, x0, R0, u, 0.0, jac=True)
    sp, sm = _at(ms, group, x0, R0, u, h), _at(ms, group, x0, R0, u, -h)
    pd = (sp.p - sm.p) / (2 * h)
    Ad = (sp.A - sm.A) / (2 * h)
    pdd = (sp.p - 2 * s0.p + sm.p) / h**2
    Add = (sp.A - 2 * s0.A + sm.A) / h**2
    assert np.abs(s0.pd - pd).max() < 1e-7
    assert np.abs(s0.Ad - Ad).max() < 1e-7
    assert np.abs(s0.pdd - pdd).max() < 1e-5
    assert np.abs(s0.Add - Add).max() < 1e-5
    # the Jacobian of the 12 marker coordinates (p, a0, a1, a2) times u is their rate
    rate = s0.MJ[0] @ u
    assert np.abs(rate[:3] - s0.pd[0]).max() < 1e-12
    assert np.abs(rate[3:].reshape(3, 3) - s0.Ad[0].T).max() < 1e-12
    if node_rotation == "exponential":
        A = s0.A[0]
        assert np.abs(A.T @ A - np.eye(3)).max() < 1e-13  # a rotation
        W = s0.Ad[0] @ A.T
        assert np.abs(np.array([W[2, 1], W[0, 2], W[1, 0]]) - s0.omega[0]).max() < 1e-12


def test_planar_shortcut_equals_the_general_exponential():
    """A node that turns about z only takes the plane-rotation branch; forced through the general exp/J path
    it gives the same marker state to round-off."""
    rng = np.random.default_rng(11)
    psi0 = np.zeros((3, NQ))
    psi0[2] = rng.normal(size=NQ) * 0.4
    phi0 = np.zeros((3, NQ))
    phi0[:2] = rng.normal(size=(2, NQ)) * 0.2
    AP1 = np.stack([skew(psi0[:, k]) for k in range(NQ)], axis=2)
    nd = NodeData("n", np.array([1.0, 0.2, 0.0]), phi0, phi0, np.zeros((3, NQ, NQ)), psi0,
                  np.zeros((3, NQ, NQ)), np.eye(3), AP1)
    mk = Marker("body.n", 0, nd, matrix_from_rotvec([0.0, 0.0, 0.5]))
    group = SimpleNamespace(nq=NQ, nv=6 + NQ)
    x0 = np.concatenate([[0.3, -0.4, 0.0], [1.0, 0.0, 0.0, 0.0], rng.normal(size=NQ) * 0.4])
    u = np.concatenate([[0.2, 0.1, 0.0], [0.0, 0.0, 0.3], rng.normal(size=NQ) * 0.9])
    R0 = matrix_from_rotvec([0.0, 0.0, -0.7])
    states = []
    for planar in (True, False):
        ms = MarkerSet([mk], np.array([0]), np.array([0]), [group], [np.arange(6 + NQ)], 6 + NQ)
        assert ms.per_group[0]["planar"]
        ms.per_group[0]["planar"] = planar
        states.append(_at(ms, group, x0, R0, u, 0.0, jac=True))
    a, b = states
    for name in ("p", "A", "pd", "Ad", "pdd", "Add", "omega", "MJ", "MJf", "W"):
        assert np.abs(getattr(a, name) - getattr(b, name)).max() < 1e-13, name
