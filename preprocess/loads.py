"""Load vectors (full length, N and N m on the model's DOFs) for static load cases.

Node loads act on named nodes (for 2D models on their master DOFs); line loads are consistent
vectors of q(x) [N/m]; inertia loads are d'Alembert forces -M a(c) of an acceleration field of
the model frame, a(c) = a0 + B (c - origin) in the plane (B 2x2), which covers translational
accelerations, gravity (+M g), angular accelerations (B = alpha [[0, -1], [1, 0]]) and
centrifugal loads (B = in-plane block of omega~ omega~). Rotation DOFs take the slope of the
field, B_yx (theta = v' of the frame element).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexsid.errors import InputError

from .fe_model import DOF_U, DOF_V, FEModel

DIRECTIONS = {"x": 0, "y": 1}


def _direction(direction) -> int:
    if isinstance(direction, str):
        if direction not in DIRECTIONS:
            raise InputError(f"must be 'x' or 'y', got {direction!r}", field="direction")
        return DIRECTIONS[direction]
    if direction not in (0, 1):
        raise InputError(f"must be 0 (x) or 1 (y), got {direction!r}", field="direction")
    return int(direction)


def node_force(model: FEModel, label: str, direction, value: float = 1.0) -> np.ndarray:
    """A force ``value`` [N] at named node ``label`` along x or y."""
    f = np.zeros(model.ndof)
    f[model.node(label).dofs[_direction(direction)]] = value
    return f


def node_torque(model: FEModel, label: str, value: float = 1.0) -> np.ndarray:
    """A torque ``value`` [N m] about z at named node ``label``."""
    f = np.zeros(model.ndof)
    f[model.node(label).dofs[2]] = value
    return f


def line_load(model: FEModel, direction, q0: float, q1: float | None = None, x0: float = 0.0,
              x1: float | None = None) -> np.ndarray:
    """A line load along x or y, q(x) linear from q0 at x0 to q1 at x1 [N/m] (uniform if q1 is None),
    zero outside [x0, x1] (default the whole beam).

    Parameters
    ----------
    model : FEModel
        The model (its family's ``line_load``).
    direction : str or int
        "x" / "y" (or 0 / 1).
    q0, q1 : float
        The load per length at x0 and at x1 [N/m].
    x0, x1 : float
        Where the load begins and ends [m] (x1 default: the length).
    """
    L = model.length or float(np.ptp(model.dof_xy[:, 0]))
    x1 = L if x1 is None else x1
    q1 = q0 if q1 is None else q1
    span = max(x1 - x0, 1e-300)

    def q(x):
        inside = (x >= x0 - 1e-12) & (x <= x1 + 1e-12)
        return np.where(inside, q0 + (q1 - q0) * (x - x0) / span, 0.0)

    try:
        return model.line_load(_direction(direction), q)
    except NotImplementedError:
        raise InputError(f"line loads are not available for the {model.family} family", field="load") from None


def field_values(model: FEModel, a0=(0.0, 0.0), B=None, origin=(0.0, 0.0)) -> np.ndarray:
    """DOF values (ndof,) of the planar field a(c) = a0 + B (c - origin)."""
    B = np.zeros((2, 2)) if B is None else np.asarray(B, dtype=float)
    d = model.dof_xy - np.asarray(origin, dtype=float)
    a = np.asarray(a0, dtype=float) + d @ B.T
    k = model.dof_kind
    # rotation DOFs: the slope d a_y / dx = B_yx, which is what the frame element's theta = v'
    # interpolates exactly (for a rigid rotation B_yx = alpha); 2D master DOFs carry no mass
    return np.where(k == DOF_U, a[:, 0], np.where(k == DOF_V, a[:, 1], B[1, 0]))


def acceleration(model: FEModel, a=(1.0, 0.0)) -> np.ndarray:
    """Inertia load -M a of a translational acceleration a [m/s^2] of the model frame."""
    return -(model.M @ field_values(model, a0=a))


def gravity(model: FEModel, g=(0.0, -9.81)) -> np.ndarray:
    """Weight M g for the gravitational acceleration g [m/s^2] in model coordinates."""
    return model.M @ field_values(model, a0=g)


def angular_acceleration(model: FEModel, alpha: float = 1.0, origin=(0.0, 0.0)) -> np.ndarray:
    """Inertia load of an angular acceleration alpha [rad/s^2] about z through ``origin``."""
    B = alpha * np.array([[0.0, -1.0], [1.0, 0.0]])
    return -(model.M @ field_values(model, B=B, origin=origin))


def spin_matrix(omega) -> np.ndarray:
    """In-plane 2x2 block of omega~ omega~ for omega = (wx, wy, wz) [rad/s]."""
    w = np.asarray(omega, dtype=float)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return (W @ W)[:2, :2]


def centrifugal(model: FEModel, omega=(0.0, 0.0, 1.0), origin=(0.0, 0.0)) -> np.ndarray:
    """Centrifugal load -M (omega x (omega x c)) of a spin omega [rad/s] about an axis through ``origin``
    (in-plane components; a spin about y loads a beam along x axially)."""
    return -(model.M @ field_values(model, B=spin_matrix(omega), origin=origin))


@dataclass
class LoadTerm:
    """One term of a load case, as read from a file or built in code."""

    kind: str
    params: dict

    def vector(self, model: FEModel) -> np.ndarray:
        p = self.params
        if self.kind == "node_force":
            return node_force(model, p["node"], p.get("direction", "y"), p.get("value", 1.0))
        if self.kind == "node_torque":
            return node_torque(model, p["node"], p.get("value", 1.0))
        if self.kind == "line_load":
            return line_load(model, p.get("direction", "y"), p["q0"], p.get("q1"), p.get("x0", 0.0), p.get("x1"))
        if self.kind == "acceleration":
            return acceleration(model, p.get("a", (1.0, 0.0)))
        if self.kind == "gravity":
            return gravity(model, p.get("g", (0.0, -9.81)))
        if self.kind == "angular_acceleration":
            return angular_acceleration(model, p.get("alpha", 1.0), p.get("origin", (0.0, 0.0)))
        if self.kind == "centrifugal":
            return centrifugal(model, p.get("omega", (0.0, 0.0, 1.0)), p.get("origin", (0.0, 0.0)))
        raise InputError(f"unknown load kind {self.kind!r}", field="load")


LOAD_KINDS = ("node_force", "node_torque", "line_load", "acceleration", "gravity", "angular_acceleration",
              "centrifugal")


def load_vector(model: FEModel, terms: list[LoadTerm]) -> np.ndarray:
    """Sum of the terms' load vectors (ndof,)."""
    f = np.zeros(model.ndof)
    for t in terms:
        f += t.vector(model)
    return f
