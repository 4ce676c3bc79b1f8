"""Rigid bodies: mass, centre of mass and inertia as the nq = 0 case of ``mbs.body_flexible``.

A rigid body's objects are mdCM = m c and J = J_c + m (c.c I - c c^T) (inertia about the body
frame origin from the one about the centre of mass, parallel-axis theorem); it has no elastic
coordinates, so the same stacked evaluation serves rigid and flexible bodies.
"""

from __future__ import annotations

import numpy as np

from .body_flexible import BodyData, NodeData


def inertia_about_origin(mass: float, com, inertia_com) -> np.ndarray:
    """J about the frame origin from J_c about the centre of mass (3, 3)."""
    c = np.asarray(com, dtype=float)
    return np.asarray(inertia_com, dtype=float) + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


def rigid_body_data(name: str, mass: float, com, inertia, about: str = "com",
                    nodes: dict[str, np.ndarray] | None = None) -> BodyData:
    """A rigid body: ``mass`` [kg], ``com`` (3,) [m] in the body frame, ``inertia`` (3, 3) [kg m^2]
    about the centre of mass (``about="com"``) or about the body frame origin (``about="origin"``).

    Parameters
    ----------
    name : str
        The body's name.
    mass : float
        m [kg], positive.
    com : array (3,)
        The centre of mass in the body frame [m].
    inertia : array (3, 3)
        The inertia tensor [kg m^2] about ``about``.
    about : str
        "com" (the centre of mass) or "origin" (the body frame origin).
    nodes : dict, optional
        Label -> position (3,) in the body frame [m] (points where markers may sit).
    """
    if not mass > 0:
        raise ValueError(f"mass must be > 0, got {mass}")
    c = np.asarray(com, dtype=float).reshape(3)
    I = np.asarray(inertia, dtype=float).reshape(3, 3)
    J0 = inertia_about_origin(mass, c, I) if about == "com" else I.copy()
    z = np.zeros
    nd = {"origin": NodeData.rigid("origin", np.zeros(3))}
    for label, pos in (nodes or {}).items():
        nd[label] = NodeData.rigid(label, np.asarray(pos, dtype=float).reshape(3))
    return BodyData(
        name=name, kind="rigid", nq=0, mass=float(mass), mdCM0=mass * c, mdCM1=z((3, 0)), J0=J0, J1=z((3, 3, 0)),
        Ct0=z((0, 3)), Ct1=z((0, 3, 0)), Cr0=z((0, 3)), Cr1=z((0, 3, 0)), Me=z((0, 0)), Gr0=z((3, 0, 3)), Gr1=None,
        Ge0=z((0, 0, 3)), Ge1=None, Oe0=z((0, 6)), Oe1=z((0, 6, 0)), ksigma0=z(0), ksigma1=z((0, 0)), Ke=z((0, 0)),
        De=z((0, 0)), nodes=nd,
    )


def inertia_matrix(values) -> np.ndarray:
    """An inertia tensor from 3 principal values, 6 values (xx, yy, zz, xy, yz, zx) or a 3x3 list."""
    a = np.asarray(values, dtype=float)
    if a.shape == (3,):
        return np.diag(a)
    if a.shape == (6,):
        xx, yy, zz, xy, yz, zx = a
        return np.array([[xx, xy, zx], [xy, yy, yz], [zx, yz, zz]])
    if a.shape == (3, 3):
        return a
    raise ValueError(f"inertia must have 3, 6 or 3x3 entries, got shape {a.shape}")
