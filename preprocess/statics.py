"""Static load cases under a support: one factorisation for every right-hand side.

K x = f on the admissible space x = T y. Where the support leaves rigid modes (free: 3, pinned:
1), the load is balanced by the rigid-body inertia it would cause (inertia relief,
f - M R R^T f with R M-orthonormal), solved under an auxiliary statically determinate set of
held DOFs (picked by a pivoted QR of R, so it causes no reactions), and the result is made
M-orthogonal to R (the Buckens / mean-axis condition). A custom support that leaves rigid
modes is refused with their names (missing supports), since its loads have no equilibrium.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from flexsid.errors import NumericalError

from .fe_model import FEModel
from .linalg import Factorization
from .supports import ConstrainedSystem, Support, constrain, make_support


class StaticSolver:
    """Factorise once; ``solve(F)`` for F of shape (ndof,) or (ndof, k) full-length loads [N, N m].

    Parameters
    ----------
    model : FEModel
        The model.
    support : Support or str
        The support (or a support kind at the end nodes).
    backend : str
        The sparse factorisation backend (:mod:`preprocess.linalg`).
    system : ConstrainedSystem, optional
        The constrained system of ``support``, if made already.
    inertia_relief : bool, optional
        Balance the loads by rigid-body inertia (default: for free and pinned supports).
    """

    def __init__(self, model: FEModel, support: Support | str, backend: str = "auto",
                 system: ConstrainedSystem | None = None, inertia_relief: bool | None = None):
        if isinstance(support, str):
            support = make_support(model, support)
        self.model = model
        self.support = support
        self.system = sys = system or constrain(model, support)
        nr = sys.n_rigid
        if inertia_relief is None:
            inertia_relief = support.kind in ("free", "pinned")
        if nr and not inertia_relief:
            raise NumericalError(
                "the stiffness is singular under support " + support.describe()
                + ": free rigid-body motions: " + "; ".join(sys.rigid_names) + ". Hold more DOFs."
            )
        self.inertia_relief = bool(nr)
        K = sys.K
        self._aux = None
        self._Kk = None
        if nr:
            Rr = sys.rigid_reduced()
            _, _, piv = sla.qr(Rr.T, mode="economic", pivoting=True)
            aux = np.sort(piv[:nr])
            keep = np.setdiff1d(np.arange(K.shape[0]), aux)
            self._aux, self._keep, self._Rr = aux, keep, Rr
            K = K[keep][:, keep]
        if nr:
            self.factorization = Factorization(K, backend=backend, what="stiffness under " + support.describe())
        else:
            self.factorization = sys.factorization(0.0, backend)  # shared with eigen solves at sigma = 0

    def _refined(self, K, f):
        """Solve with one step of iterative refinement (relative error near machine precision)."""
        y = self.factorization.solve(f)
        return y + self.factorization.solve(f - K @ y)

    @property
    def rigid(self) -> np.ndarray:
        return self.system.rigid

    def balance(self, F: np.ndarray) -> np.ndarray:
        """The self-equilibrated part of F: F - M R R^T F (inertia relief); F itself without rigid modes."""
        if not self.inertia_relief:
            return F
        R = self.system.rigid
        return F - self.model.M @ (R @ (R.T @ F))

    def solve(self, F: np.ndarray) -> np.ndarray:
        """Displacements (ndof,) or (ndof, k) [m, rad] for the loads F."""
        F = np.asarray(F, dtype=float)
        one = F.ndim == 1
        F2 = F.reshape(F.shape[0], -1)
        red = self.system.reduction
        Fb = self.balance(F2)
        fr = red.reduce_vector(Fb)
        if self._aux is None:
            y = self._refined(self.system.K, fr)
        else:
            y = np.zeros_like(fr)
            Kk = self.system.K[self._keep][:, self._keep] if self._Kk is None else self._Kk
            self._Kk = Kk
            y[self._keep] = self._refined(Kk, fr[self._keep])
            Mr = self.system.M
            y = y - self._Rr @ (self._Rr.T @ (Mr @ y))
        y = y.reshape(fr.shape)
        U = red.expand(y)
        U = np.asarray(U).reshape(F2.shape)
        if not np.all(np.isfinite(U)):
            raise NumericalError("the static solve produced non-finite displacements")
        return U[:, 0] if one else U

    def reactions(self, U: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Support and interface reactions K U - F (full length); zero away from held DOFs."""
        return self.model.K @ U - (self.balance(F) if self.inertia_relief else F)
