"""Body reference frames: the support that fixes each frame, its origin, and the stiffening statics.

A frame is fixed by the supports its shape functions satisfy (docs/reducer.md):
tangent = cantilever (clamped at the root), chord = simply supported (pinned at the root, held
laterally at the tip), Buckens = free (mean axes; loads balanced by inertia relief).

Geometric stiffening (docs/sid.md#geometric-stiffening-first-order-terms): every load the solver can apply for a unit
kinematic quantity (node force or torque, translational or angular acceleration, spin product)
causes a stress state in the body *as the frame holds it*; its geometric stiffness projected on
the basis is the M1 term. A load at a support point causes no stress: the support takes it.

Spatial models (``model.dim == 3``): the same frames with the spatial supports of
:mod:`preprocess.supports` (tangent: the root's 6 DOFs clamped; chord: the root's translations,
the tip's two translations normal to the root-tip axis and the root's twist about it; Buckens:
free, 6 rigid modes balanced by inertia relief), and every unit load of the first-order terms in
3D (:func:`stiffening_loads`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexsid.errors import InputError
from preprocess.fe_model import TRANSLATION_KINDS, FEModel
from preprocess.loads import node_force, node_torque
from preprocess.statics import StaticSolver
from preprocess.supports import Support, constrain, end_nodes, make_support, support_constraints

from .fields import OE_MATRICES, linear_field, rigid_fields_3d

FRAME_SUPPORT = {"tangent": "cantilever", "chord": "simply-supported", "buckens": "free"}
# Oe columns whose in-plane load is nonzero for a planar model (yz, zx move points along z only)
PLANAR_OE = ("xx", "yy", "zz", "xy")


class SolverCache:
    """One StaticSolver (one factorisation) per distinct support of a model."""

    def __init__(self, model: FEModel):
        self.model = model
        self._solvers: dict[str, StaticSolver] = {}
        self._systems: dict = {}

    def system(self, support: Support):
        key = support.describe()
        if key not in self._systems:
            self._systems[key] = constrain(self.model, support)
        return self._systems[key]

    def solver(self, support: Support) -> StaticSolver:
        key = support.describe()
        if key not in self._solvers:
            self._solvers[key] = StaticSolver(self.model, support, system=self.system(support))
        return self._solvers[key]


def frame_support(model: FEModel, frame: str, root: str | None = None, tip: str | None = None) -> Support:
    """The support that fixes ``frame`` (tangent | chord | buckens)."""
    return make_support(model, FRAME_SUPPORT[frame], root=root, tip=tip)


def frame_origin(model: FEModel, spec, root: str | None = None, file: str | None = None) -> np.ndarray:
    """Body frame origin [m, model coordinates] (``model.dim`` components): "root" (the root node),
    "cm" (the centre of mass), a node label, or [x, y] (planar) / [x, y, z] (spatial)."""
    if isinstance(spec, (list, tuple, np.ndarray)):
        o = np.asarray(spec, dtype=float)
        if o.shape != (model.dim,):
            raise InputError(f"has {o.size} coordinates; this model's origin is "
                             + ("[x, y, z]" if model.dim == 3 else "[x, y]") + " [m]", file=file, field="origin")
        return o
    if spec == "root":
        label = root if root is not None else end_nodes(model)[0]
        return np.asarray(model.node(label, file=file, field="root").position, dtype=float)
    if spec == "cm" and model.dim == 3:
        return _centre_of_mass_3d(model)
    if spec == "cm":
        St, _ = rigid_fields_3d(model, (0.0, 0.0))
        c = linear_field(model, np.eye(2), (0.0, 0.0))
        return (St[:, :2].T @ (model.M @ c)) / model.mass
    return np.asarray(model.node(spec, file=file, field="origin").position, dtype=float)


def _rigid_3d(model: FEModel, origin) -> tuple[np.ndarray, np.ndarray]:
    """(St, Sr) (ndof, 3) each of a spatial model: unit translations e_a and rotations e_a x c
    about ``origin`` (the columns of ``model.rigid_fields``, as :func:`reducer.fields.rigid_fields_3d`)."""
    R = model.rigid_fields(tuple(np.asarray(origin, dtype=float)))
    return R[:, :3], R[:, 3:]


def _centre_of_mass_3d(model: FEModel) -> np.ndarray:
    """(3,) [m]: int c dm / m, from the translation fields (c = St^T M (position field) / m)."""
    from . import fields

    fn = getattr(fields, "centre_of_mass", None)
    if fn is not None:
        return np.asarray(fn(model), dtype=float)
    St, _ = _rigid_3d(model, np.zeros(3))
    pos = np.where(model.dof_kind[:, None] == np.array(TRANSLATION_KINDS)[None, :], model.dof_xyz, 0.0).sum(axis=1)
    return (St.T @ (model.M @ pos)) / model.mass


def check_frame_conditions(model: FEModel, support: Support, X: np.ndarray, names: list[str], frame: str,
                           file: str | None = None, rtol: float = 1e-8) -> None:
    """Every shape must satisfy the geometric conditions of the frame (the support's holds).

    Parameters
    ----------
    model : FEModel
        The model.
    support : Support
        The frame's support.
    X : (ndof, n) array
        The shapes.
    names : list of str
        The shapes' names (for messages).
    frame : str
        The frame's name (for messages).
    file : str, optional
        The mode-set file (for messages).
    rtol : float
        Held DOFs may move by this share of the shape's largest value.
    """
    G = support_constraints(model, support)
    if G.shape[0] == 0:
        return
    R = np.abs(G @ X)
    scale = np.abs(X).max(axis=0)
    bad = np.flatnonzero(R.max(axis=0) > rtol * np.maximum(scale, 1e-300))
    if bad.size:
        j = int(bad[0])
        raise InputError(
            f"shape {names[j]!r} does not meet the {frame} frame conditions ({support.describe()}): "
            f"a held DOF moves by {R[:, j].max():.3g} (shape max {scale[j]:.3g}); use shapes of the frame's "
            "support or a transform", file=file, field="frame")


@dataclass
class UnitLoad:
    """The FE load (ndof,) of a unit kinematic quantity, and where its stiffening goes.

    target: phi | psi (node terms, on the right of the modal equation: M1 = -K_G), Ct | Cr | Oe
    (body terms, on the left: M1 = +K_G); index: the row (phi, psi) or column (Ct, Cr, Oe).
    """

    target: str
    index: int
    node: str | None
    name: str
    vector: np.ndarray

    @property
    def sign(self) -> float:
        return -1.0 if self.target in ("phi", "psi") else 1.0


def stiffening_loads(model: FEModel, origin) -> list[UnitLoad]:
    """Unit loads for every first-order term: node forces x, y and torques z at each named node,
    translational accelerations x, y (inertia -M a), angular acceleration z (-M (e_z x c)), and
    the in-plane spin products (centrifugal -M E_i c). Out-of-plane quantities load a planar
    model nowhere and are left out (their M1 columns stay zero). Spatial models:
    :func:`stiffening_loads_3d`."""
    if model.dim == 3:
        return stiffening_loads_3d(model, origin)
    out = []
    for label in model.named_nodes:
        out.append(UnitLoad("phi", 0, label, f"node force x at {label}", node_force(model, label, 0)))
        out.append(UnitLoad("phi", 1, label, f"node force y at {label}", node_force(model, label, 1)))
        out.append(UnitLoad("psi", 2, label, f"node torque z at {label}", node_torque(model, label)))
    St, Sr = rigid_fields_3d(model, origin)
    MSt, MSr = model.M @ St, model.M @ Sr
    out.append(UnitLoad("Ct", 0, None, "acceleration x", -MSt[:, 0]))
    out.append(UnitLoad("Ct", 1, None, "acceleration y", -MSt[:, 1]))
    out.append(UnitLoad("Cr", 2, None, "angular acceleration z", -MSr[:, 2]))
    cols = list(OE_MATRICES)
    for key in PLANAR_OE:
        field = linear_field(model, OE_MATRICES[key][:2, :2], origin)
        out.append(UnitLoad("Oe", cols.index(key), None, f"spin product {key}", -(model.M @ field)))
    return out


def stiffening_loads_3d(model: FEModel, origin) -> list[UnitLoad]:
    """The unit loads of a spatial model (origin (3,) [m]): node forces x, y, z (phi rows 0..2) and
    torques about x, y, z (psi rows 0..2) at every named node; translational accelerations x, y, z
    (Ct columns 0..2, inertia -M St[:, a]); angular accelerations about x, y, z (Cr columns 0..2,
    -M Sr[:, a], Sr[:, a] = e_a x c); the six spin products xx, yy, zz, xy, yz, zx (Oe columns
    0..5): the centrifugal load -int N^T rho E_i c dV of the field E_i c (the family's
    ``body_load``, exact for the section's rotary and polar inertia where the mass has them)."""
    out = []
    for label in model.named_nodes:
        for a, ax in enumerate("xyz"):
            out.append(UnitLoad("phi", a, label, f"node force {ax} at {label}", node_force(model, label, ax)))
        for a, ax in enumerate("xyz"):
            out.append(UnitLoad("psi", a, label, f"node torque {ax} at {label}", node_torque(model, label, 1.0, ax)))
    o = np.asarray(origin, dtype=float)
    St, Sr = _rigid_3d(model, o)
    MSt, MSr = model.M @ St, model.M @ Sr
    for a, ax in enumerate("xyz"):
        out.append(UnitLoad("Ct", a, None, f"acceleration {ax}", -MSt[:, a]))
    for a, ax in enumerate("xyz"):
        out.append(UnitLoad("Cr", a, None, f"angular acceleration {ax}", -MSr[:, a]))
    for i, (key, E) in enumerate(OE_MATRICES.items()):
        f = model.fe.body_load(model, np.zeros(3), np.asarray(E, dtype=float), o)
        out.append(UnitLoad("Oe", i, None, f"spin product {key}", -np.asarray(f, dtype=float)))
    return out


def stiffening_projections(model: FEModel, solver: StaticSolver, Se: np.ndarray,
                           loads: list[UnitLoad]) -> tuple[list[np.ndarray], np.ndarray]:
    """(G_s, U): G_s = Se^T K_G(u_s) Se (nq, nq) for each load's static solution u_s under the
    frame's support (inertia relief for a free frame), one factorisation for all."""
    F = np.column_stack([ld.vector for ld in loads])
    if model.meta.get("geometric_stiffness", True) is False:  # assembled matrices: no K_G, no first-order terms
        nq = Se.shape[1]
        return [np.zeros((nq, nq)) for _ in loads], np.zeros_like(F)
    U = solver.solve(F)
    nq = Se.shape[1]
    live = [j for j in range(U.shape[1]) if np.any(U[:, j])]
    fast = getattr(model.fe, "geometric_projections", None) if model.fe is not None else None
    if fast is not None:  # the family projects K_G without assembling it (plane2d)
        Gs = dict(zip(live, fast(U if len(live) == U.shape[1] else U[:, live], Se)))
    else:
        Gs = {j: Se.T @ (model.geometric_stiffness(u=U[:, j]) @ Se) for j in live}
    out = [0.5 * (Gs[j] + Gs[j].T) if j in Gs else np.zeros((nq, nq)) for j in range(U.shape[1])]
    return out, U
