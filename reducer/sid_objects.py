"""Every SID object of a body from its FE matrices, rigid fields and mode basis Se (ndof, nq).

Body frame = model axes, origin o; c = position - o. Planar model: z components zero, 3D shapes
kept. Spatial model (``model.dim == 3``): :func:`mass_objects_3d`, :func:`node_objects_3d`, the
same formulas with a, b over x, y, z (docs/sid.md, "Spatial bodies"). The formulas (docs/sid.md#body-objects) in the FE form used here, for modes Phi_k:

- P_k[a, b] = int Phi_k,a c_b dm  (from linear fields, exact for both families)
- second moments S_ab = int c_a c_b dm; J0 = tr(S) I - S; J1_k = 2 tr(P_k) I - P_k - P_k^T
- Ct0 = Se^T M St, Cr0 = Se^T M Sr, mdCM1[:, 0, k] = Ct0[k, :], Me = Se^T M Se, Ke = Se^T K Se
- Gr block k = -2 (P_k - tr(P_k) I); Ge block l = 2 Cr1_l (mass part)
- Cr1[k, z, l] = int (Phi_l x Phi_k)_z dm = (A^T - A)[k, l], A = Se^T Mxy Se
- Oe0[k, i] = sum_ab E_i[a, b] P_k[a, b]; Oe1[k, i, l] = int Phi_k^T E_i Phi_l dm (+ stiffening)
- first-order geometric terms: sign * Se^T K_G(u_load) Se (reducer.frames)

No loop runs over elements or nodes; the loops are over the few stiffening loads and named nodes.
"""

from __future__ import annotations

import numpy as np

from flexsid.sid import SIDNode, Taylor, skew
from preprocess.fe_model import FEModel
from preprocess.strain_energy import stiffness_gram

from .fields import OE_MATRICES, ComponentMasses, component_masses, linear_field, position_field, rigid_fields_3d
from .fields3d import SpatialComponentMasses, moment_loads, spatial_component_masses
from .frames import UnitLoad


def _sym(A: np.ndarray) -> np.ndarray:
    return 0.5 * (A + A.T)


def moment_fields(model: FEModel, origin) -> dict[tuple[int, int], np.ndarray]:
    """F[(a, b)]: the field whose component a equals c_b (planar a, b in {0, 1})."""
    out = {}
    for a in (0, 1):
        for b in (0, 1):
            B = np.zeros((2, 2))
            B[a, b] = 1.0
            out[(a, b)] = linear_field(model, B, origin)
    return out


def mass_objects(model: FEModel, Se: np.ndarray, origin, cm: ComponentMasses | None = None,
                 Ke: np.ndarray | None = None) -> dict:
    """The mass-type SID data: arrays keyed by object name (M0 and mass parts of M1), and ``A``
    (3, 3, nq, nq), A[a, b, k, l] = int Phi_k,a Phi_l,b dm (the side group ``inertia``).

    Planar models below; spatial ones (``model.dim == 3``, origin (3,)) in :func:`mass_objects_3d`.
    ``Ke``: Se^T K Se where the caller has it (:attr:`reducer.basis.Basis.stiffness`); else made
    here (:func:`preprocess.strain_energy.stiffness_gram`)."""
    if model.dim == 3:
        return mass_objects_3d(model, Se, origin, cm, Ke)
    nq = Se.shape[1]
    M = model.M
    cm = cm or component_masses(model)
    St, Sr = rigid_fields_3d(model, origin)
    MSe = M @ Se
    F = moment_fields(model, origin)
    MF = {k: M @ v for k, v in F.items()}

    mass = float(St[:, 0] @ (M @ St[:, 0]))
    cfield = F[(0, 0)] + F[(1, 1)]  # c itself (u = c_x, v = c_y)
    Mc = M @ cfield
    mdcm0 = np.array([St[:, 0] @ Mc, St[:, 1] @ Mc, 0.0]).reshape(3, 1)
    S = np.zeros((3, 3))
    S[0, 0] = F[(0, 0)] @ MF[(0, 0)]
    S[0, 1] = S[1, 0] = F[(0, 0)] @ MF[(0, 1)]
    Jzz = Sr[:, 2] @ (M @ Sr[:, 2])  # includes rotary inertia of rotation DOFs where a model has it
    S[1, 1] = Jzz - S[0, 0]  # int y^2 dm (+ rotary inertia); exactly 0 for a beam on y = 0 but for round-off
    if abs(S[1, 1]) <= 1e-12 * Jzz:
        S[1, 1] = 0.0
    J0 = np.trace(S) * np.eye(3) - S

    P = np.zeros((nq, 3, 3))
    for (a, b), mf in MF.items():
        P[:, a, b] = mf @ Se
    trP = np.trace(P, axis1=1, axis2=2)
    eye = np.eye(3)
    J1 = (2 * trP[:, None, None] * eye - P - P.transpose(0, 2, 1)).transpose(1, 2, 0)  # (3, 3, nq)
    C4 = P - trP[:, None, None] * eye  # int c~ Phi_k~ dm, (nq, 3, 3)
    Gr = (-2 * C4).transpose(1, 0, 2).reshape(3, 3 * nq)  # block k = -2 C4_k

    Ct0 = MSe.T @ St
    Cr0 = MSe.T @ Sr
    Me = _sym(Se.T @ MSe)
    Ke = stiffness_gram(model, Se) if Ke is None else np.asarray(Ke, dtype=float)
    Mxx = _sym(Se.T @ (cm.Mxx @ Se))
    Myy = _sym(Se.T @ (cm.Myy @ Se))
    A = Se.T @ (cm.Mxy @ Se)  # A[k, l] = int Phi_k,x Phi_l,y dm
    Cr1 = np.zeros((nq, 3, nq))
    Cr1[:, 2, :] = A.T - A
    Ge = 2 * Cr1.transpose(0, 2, 1).reshape(nq, 3 * nq)  # block l, column a = 2 Cr1[:, a, l]

    Oe0 = np.zeros((nq, 6))
    Oe1 = np.zeros((nq, 6, nq))
    for i, E in enumerate(OE_MATRICES.values()):
        Oe0[:, i] = np.einsum("ab,kab->k", E, P)
        Oe1[:, i, :] = E[0, 0] * Mxx + E[1, 1] * Myy + E[0, 1] * A + E[1, 0] * A.T
    mdcm1 = Ct0.T[:, None, :]  # (3, 1, nq)
    A2 = np.zeros((3, 3, nq, nq))  # the second-order integrals; z components vanish in the plane
    A2[0, 0], A2[1, 1], A2[0, 1], A2[1, 0] = Mxx, Myy, A, A.T
    return {"mass": mass, "mdCM0": mdcm0, "mdCM1": mdcm1, "J0": J0, "J1": J1, "Ct0": Ct0, "Cr0": Cr0,
            "Cr1": Cr1, "Me": Me, "Ke": Ke, "Gr": Gr, "Ge": Ge, "Oe0": Oe0, "Oe1": Oe1, "A": A2}


def mass_objects_3d(model: FEModel, Se: np.ndarray, origin, cm: SpatialComponentMasses | None = None,
                    Ke: np.ndarray | None = None) -> dict:
    """The mass-type SID data of a spatial body (same keys and shapes as :func:`mass_objects`).

    J0 = Sr^T M Sr (with the section's torsional and rotary inertia where the model has it);
    P_k = Se^T W from the moment loads W (:func:`reducer.fields3d.moment_loads`); the mass part of
    Cr1, Ge and Oe1 from A_ab = Se^T M_ab Se (:func:`reducer.fields3d.spatial_component_masses`):
    Cr1[k, c, l] = eps_cab A_ab[l, k], Oe1[k, i, l] = sum_ab E_i[a, b] A_ab[k, l]. ``cm`` as
    :func:`reducer.fields.component_masses` gives it for a spatial model (built here if None)."""
    nq = Se.shape[1]
    o = np.asarray(origin, dtype=float).reshape(3)
    M = model.M
    cm = cm if isinstance(cm, SpatialComponentMasses) else spatial_component_masses(model)
    St, Sr = rigid_fields_3d(model, o)
    MSe = M @ Se

    mass = float(St[:, 0] @ (M @ St[:, 0]))
    mdcm0 = (St.T @ (M @ position_field(model, o))).reshape(3, 1)
    J0 = _sym(Sr.T @ (M @ Sr))  # exact: the FE interpolation represents rigid fields exactly

    W = moment_loads(model, o)
    P = np.einsum("nk,nab->kab", Se, W)  # P_k[a, b] = int Phi_k,a c_b dm
    trP = np.trace(P, axis1=1, axis2=2)
    eye = np.eye(3)
    J1 = (2 * trP[:, None, None] * eye - P - P.transpose(0, 2, 1)).transpose(1, 2, 0)  # (3, 3, nq)
    C4 = P - trP[:, None, None] * eye
    Gr = (-2 * C4).transpose(1, 0, 2).reshape(3, 3 * nq)

    Ct0 = MSe.T @ St
    Cr0 = MSe.T @ Sr
    Me = _sym(Se.T @ MSe)
    Ke = stiffness_gram(model, Se) if Ke is None else np.asarray(Ke, dtype=float)
    A = {}
    for a in range(3):
        A[(a, a)] = _sym(Se.T @ (cm[(a, a)] @ Se))
        for b in range(a + 1, 3):
            A[(a, b)] = Se.T @ (cm[(a, b)] @ Se)  # A_ab[k, l] = int Phi_k,a Phi_l,b dm
            A[(b, a)] = A[(a, b)].T
    Cr1 = np.zeros((nq, 3, nq))
    for c, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):  # eps_cab = +1
        Cr1[:, c, :] = A[(a, b)].T - A[(a, b)]  # eps_cab (A_ab - A_ba)[l, k]
    Ge = 2 * Cr1.transpose(0, 2, 1).reshape(nq, 3 * nq)

    Oe0 = np.zeros((nq, 6))
    Oe1 = np.zeros((nq, 6, nq))
    for i, E in enumerate(OE_MATRICES.values()):
        Oe0[:, i] = np.einsum("ab,kab->k", E, P)
        Oe1[:, i, :] = sum(E[a, b] * A[(a, b)] for a in range(3) for b in range(3) if E[a, b] != 0.0)
    mdcm1 = Ct0.T[:, None, :]
    A2 = np.array([[A[(a, b)] for b in range(3)] for a in range(3)]).reshape(3, 3, nq, nq)
    return {"mass": mass, "mdCM0": mdcm0, "mdCM1": mdcm1, "J0": J0, "J1": J1, "Ct0": Ct0, "Cr0": Cr0,
            "Cr1": Cr1, "Me": Me, "Ke": Ke, "Gr": Gr, "Ge": Ge, "Oe0": Oe0, "Oe1": Oe1, "A": A2}


def geometric_terms(loads: list[UnitLoad], G: list[np.ndarray], nq: int, labels) -> dict:
    """First-order geometric parts: Ct, Cr, Oe (nq, ncol, nq) and phi/psi per node (3, nq, nq)."""
    out = {"Ct": np.zeros((nq, 3, nq)), "Cr": np.zeros((nq, 3, nq)), "Oe": np.zeros((nq, 6, nq)),
           "phi": {lb: np.zeros((3, nq, nq)) for lb in labels}, "psi": {lb: np.zeros((3, nq, nq)) for lb in labels}}
    for ld, g in zip(loads, G):
        if ld.target in ("phi", "psi"):
            out[ld.target][ld.node][ld.index] += ld.sign * g
        else:
            out[ld.target][:, ld.index, :] += ld.sign * g
    return out


def node_objects(model: FEModel, Se: np.ndarray, origin, geo: dict, sigma: dict[str, np.ndarray]) -> dict[str, SIDNode]:
    """A SIDNode per named node: origin, phi, psi, AP (AP0 = I: node axes = body axes), sigma.

    Spatial models (``model.dim == 3``): :func:`node_objects_3d`."""
    if model.dim == 3:
        return node_objects_3d(model, Se, origin, geo, sigma)
    nq = Se.shape[1]
    out = {}
    for label, nd in model.named_nodes.items():
        u, v, th = nd.dofs
        phi0 = np.zeros((3, nq))
        phi0[0], phi0[1] = Se[u], Se[v]
        psi0 = np.zeros((3, nq))
        psi0[2] = Se[th]
        pos = np.zeros((3, 1))
        pos[:2, 0] = np.asarray(nd.position, dtype=float) - np.asarray(origin, dtype=float)
        out[label] = _sid_node(label, pos, phi0, psi0, geo, sigma[label])
    return out


def _sid_node(label: str, pos: np.ndarray, phi0: np.ndarray, psi0: np.ndarray, geo: dict,
              sigma1: np.ndarray) -> SIDNode:
    """The SIDNode of one named node: origin (pos (3, 1) [m], M1 = phi0), phi, psi (M0 (3, nq), M1 the
    geometric parts in ``geo``), AP (AP0 = I, AP1 = skew(psi0 k)), sigma (M0 = 0, M1 = sigma1 (6, nq))."""
    nq = phi0.shape[1]
    ap1 = np.stack([skew(psi0[:, k]) for k in range(nq)], axis=2) if nq else np.zeros((3, 3, 0))
    return SIDNode(
        label=label, rframe="body ref",
        origin=Taylor.make(pos, phi0[:, None, :]),
        phi=Taylor.make(phi0, geo["phi"][label]),
        psi=Taylor.make(psi0, geo["psi"][label]),
        AP=Taylor.make(np.eye(3), ap1),
        sigma=Taylor.make(np.zeros((6, 1)), np.asarray(sigma1, dtype=float)[:, None, :]),
    )


def node_objects_3d(model: FEModel, Se: np.ndarray, origin, geo: dict,
                    sigma: dict[str, np.ndarray]) -> dict[str, SIDNode]:
    """A SIDNode per named node of a spatial model: phi0 the rows of its ux, uy, uz DOFs, psi0 of
    rx, ry, rz (zero rows where a DOF is -1), origin0 = position - origin (3,), AP0 = I,
    AP1[:, :, k] = skew(psi0[:, k]), sigma (6, nq) from ``sigma``."""
    nq = Se.shape[1]
    o = np.asarray(origin, dtype=float).reshape(3)
    out = {}
    for label, nd in model.named_nodes.items():
        dofs = np.asarray(nd.dofs, dtype=int)
        rows = np.zeros((6, nq))
        on = dofs >= 0
        rows[on] = Se[dofs[on]]
        phi0, psi0 = rows[:3].copy(), rows[3:].copy()
        pos = (np.asarray(nd.position, dtype=float).reshape(3) - o).reshape(3, 1)
        out[label] = _sid_node(label, pos, phi0, psi0, geo, sigma[label])
    return out


def body_objects(mo: dict, geo: dict, De: np.ndarray) -> dict[str, Taylor]:
    """The body Taylor objects from the mass-type data ``mo`` and the geometric parts ``geo``."""
    nq = mo["Me"].shape[0]
    Me, Ke = mo["Me"], mo["Ke"]
    return {
        "mdCM": Taylor.make(mo["mdCM0"], mo["mdCM1"]),
        "J": Taylor.make(mo["J0"], mo["J1"], symmetric=True),
        "Ct": Taylor.make(mo["Ct0"], geo["Ct"]),
        "Cr": Taylor.make(mo["Cr0"], mo["Cr1"] + geo["Cr"]),
        "Me": Taylor.make(Me, nq=nq, symmetric=True),
        "Gr": Taylor.make(mo["Gr"], nq=nq),
        "Ge": Taylor.make(mo["Ge"], nq=nq),
        "Oe": Taylor.make(mo["Oe0"], mo["Oe1"] + geo["Oe"]),
        "ksigma": Taylor.make(np.zeros((nq, 1)), nq=nq),
        "Ke": Taylor.make(Ke, nq=nq, symmetric=True),
        "De": Taylor.make(De, nq=nq, symmetric=True),
    }
