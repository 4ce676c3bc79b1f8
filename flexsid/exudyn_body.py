"""Load a flexsid Exudyn body file (.npz, :mod:`flexsid.sid_exudyn`) into an Exudyn MainSystem.

``add_exudyn_body(mbs, "body.npz", position=..., rotation=..., gravity=...)`` builds, through
Exudyn's item interface, the rigid-body node of the floating frame (Euler parameters), the modal
node (NodeGenericODE2, one coordinate per column q in kg^1/2 m), the ObjectFFRFreducedOrder with
the file's reduced matrices, mode basis and mass integrals (computeFFRFterms = True, no user
functions: Exudyn's C++ terms), a MarkerSuperElementPosition at every interface node (the file's
extra massless nodes: the marker moves as the SID's node origin, origin0 + phi0 q) and, with
``gravity``, a LoadMassProportional on a MarkerBodyMass. The SID's De goes in as the object's
damping matrix (any matrix, not only Rayleigh).

Exudyn is imported here only (optional dependency: ``pip install exudyn``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .sid_exudyn import load_arrays


def _exudyn():
    try:
        import exudyn
        import exudyn.itemInterface as eii
    except ImportError:
        raise InputError("needs Exudyn, which is not installed: pip install exudyn", field="exudyn") from None
    return exudyn, eii


@dataclass
class ExudynBody:
    """The Exudyn indices of a loaded body: the rigid-body node (floating frame), the modal node, the
    ObjectFFRFreducedOrder, one MarkerSuperElementPosition per interface label, the gravity load (or None)
    and the file's arrays."""

    node_rigid: int
    node_modal: int
    body: int
    markers: dict[str, int] = field(default_factory=dict)
    gravity_load: int | None = None
    data: dict = field(default_factory=dict, repr=False)

    def node_of(self, label: str) -> int:
        """The body node index (row block of modeBasis) of the interface node ``label``."""
        labels = [str(s) for s in self.data["interface_labels"]]
        if label not in labels:
            raise InputError(f"names no interface node; known: {', '.join(labels)}", field=str(label))
        return int(self.data["interface_nodes"][labels.index(label)])


def _matrix(exu, A: np.ndarray):
    mc = exu.MatrixContainer()
    mc.SetWithDenseMatrix(np.asarray(A, dtype=float), useDenseMatrix=True)
    return mc


def add_exudyn_body(mbs, path, position=(0.0, 0.0, 0.0), rotation=None, velocity=(0.0, 0.0, 0.0),
                    angular_velocity=(0.0, 0.0, 0.0), gravity=None, q=None, qdot=None, name: str = "",
                    damping: bool = True, color=(0.1, 0.6, 0.9, 1.0)) -> ExudynBody:
    """Add the body of ``path`` to the Exudyn MainSystem ``mbs``.

    position (3,) [m]: the body frame origin in world axes; rotation (3, 3): body axes in world
    axes (columns), default I; velocity [m/s], angular_velocity [rad/s]: initial, world axes;
    gravity (3,) [m/s^2] or None; q, qdot (nq,): initial modal coordinates [kg^1/2 m] and rates;
    damping: pass the file's De (else none). Returns an :class:`ExudynBody`.
    """
    exu, eii = _exudyn()
    from exudyn.rigidBodyUtilities import GetRigidBodyNode

    d = load_arrays(path)
    nq = d["modeBasis"].shape[1]
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    node = GetRigidBodyNode(exu.NodeType.RotationEulerParameters, position=list(map(float, position)),
                            velocity=list(map(float, velocity)), rotationMatrix=R,
                            angularVelocity=list(map(float, angular_velocity)))
    node.name = f"NodeRigidBody:{name}" if name else ""
    n_rigid = mbs.AddNode(node)
    q0 = np.zeros(nq) if q is None else np.asarray(q, dtype=float)
    qd0 = np.zeros(nq) if qdot is None else np.asarray(qdot, dtype=float)
    n_modal = mbs.AddNode(eii.NodeGenericODE2(numberOfODE2Coordinates=nq, referenceCoordinates=[0.0] * nq,
                                              initialCoordinates=list(q0), initialCoordinates_t=list(qd0),
                                              name=f"NodeModal:{name}" if name else ""))
    De = d["dampingMatrixReduced"]
    body = mbs.AddObject(eii.ObjectFFRFreducedOrder(
        name=name, nodeNumbers=[n_rigid, n_modal],
        massMatrixReduced=_matrix(exu, d["massMatrixReduced"]),
        stiffnessMatrixReduced=_matrix(exu, d["stiffnessMatrixReduced"]),
        dampingMatrixReduced=_matrix(exu, De) if damping and np.any(De) else [],
        modeBasis=d["modeBasis"], referencePositions=d["referencePositions"],
        mass=float(d["mass"]), inertia=d["inertia"], centerOfMass=list(d["centerOfMass"]),
        mPsiTildePsi=d["mPsiTildePsi"], mPsiTildePsiTilde=d["mPsiTildePsiTilde"], mPhitTPsi=d["mPhitTPsi"],
        mPhitTPsiTilde=d["mPhitTPsiTilde"], mXRefTildePsi=d["mXRefTildePsi"],
        mXRefTildePsiTilde=d["mXRefTildePsiTilde"], computeFFRFterms=True,
        visualization=eii.VObjectFFRFreducedOrder(triangleMesh=d["triangleMesh"].tolist(), color=list(color))))
    markers = {str(lb): mbs.AddMarker(eii.MarkerSuperElementPosition(bodyNumber=body, meshNodeNumbers=[int(i)],
                                                                     weightingFactors=[1.0]))
               for lb, i in zip(d["interface_labels"], d["interface_nodes"])}
    load = None
    if gravity is not None and np.any(gravity):
        m_body = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        load = mbs.AddLoad(eii.LoadMassProportional(markerNumber=m_body, loadVector=list(map(float, gravity))))
    return ExudynBody(n_rigid, n_modal, body, markers, load, d)


__all__ = ["ExudynBody", "add_exudyn_body"]
