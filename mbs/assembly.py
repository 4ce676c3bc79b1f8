"""The descriptor form of a multibody system: coordinates, mass matrix, forces, constraints.

Details: docs/mbs.md, section "The module `mbs/assembly.py`".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from flexsid.errors import NumericalError

from .body_flexible import BodyData, BodyGroup
from .forces import ForceElement, ForceSet
from .joints import Joint, JointSet
from .markers import Marker, MarkerSet
from .rotations import normalize_quat, quat_from_rotvec, quat_multiply, quat_rate


@dataclass
class BodyInSystem:
    """A body of a system: its objects and its initial state x0 (7 + nq,), u0 (6 + nq,)."""

    data: BodyData
    x0: np.ndarray  # (7 + nq,)
    u0: np.ndarray  # (6 + nq,)


class System:
    """A multibody system in descriptor form (docs/mbs.md, section "The module `mbs/assembly.py`").

    Parameters
    ----------
    name : str
        The system's name (the system file's stem).
    bodies : list of BodyInSystem
        The bodies in coordinate order: each one's coordinates x and velocities v follow the previous.
    markers : list of Marker
        Every marker that a joint, force element or output names.
    joints : list of Joint
        The constraint equations g(x, t) = 0.
    forces : list of ForceElement
        The applied forces and torques.
    gravity : (3,) array
        The gravitational acceleration in the inertial frame [m/s^2].
    node_rotation : str
        A flexible body's node frames A_b(q): "exponential" (the rotation exp(theta~) AP0, theta =
        psi0 q, orthonormal) or "linear" (the SID's Taylor form AP0 + AP1 q; docs/mbs.md, "Node frames").
    """

    def __init__(self, name: str, bodies: list[BodyInSystem], markers: list[Marker], joints: list[Joint],
                 forces: list[ForceElement], gravity=(0.0, 0.0, 0.0), node_rotation: str = "exponential"):
        self.name = name
        self.bodies = bodies
        self.body_names = [b.data.name for b in bodies]
        self.gravity = np.asarray(gravity, dtype=float)
        nxs = [b.data.nx for b in bodies]
        nvs = [b.data.nv for b in bodies]
        ox = np.cumsum([0] + nxs)
        ov = np.cumsum([0] + nvs)
        self.nx, self.nv = int(ox[-1]), int(ov[-1])
        self.ix = [np.arange(ox[k], ox[k + 1]) for k in range(len(bodies))]
        self.iv = [np.arange(ov[k], ov[k + 1]) for k in range(len(bodies))]
        # groups of equal nq
        keys = []
        for b in bodies:
            if b.data.nq not in keys:
                keys.append(b.data.nq)
        self.body_group = np.zeros(len(bodies), dtype=np.int64)
        self.body_slot = np.zeros(len(bodies), dtype=np.int64)
        self.groups: list[BodyGroup] = []
        self.g_ix, self.g_iv, self.g_bodies = [], [], []
        for gi, nq in enumerate(keys):
            members = [k for k, b in enumerate(bodies) if b.data.nq == nq]
            for s, k in enumerate(members):
                self.body_group[k] = gi
                self.body_slot[k] = s
            self.groups.append(BodyGroup([bodies[k].data for k in members]))
            self.g_ix.append(np.array([self.ix[k] for k in members]))
            self.g_iv.append(np.array([self.iv[k] for k in members]))
            self.g_bodies.append(np.array(members))
        self.marker_list = markers
        self.node_rotation = node_rotation
        self.markers = MarkerSet(markers, self.body_group, self.body_slot, self.groups, self.iv, self.nv,
                                 node_rotation)
        self.joint_list = joints
        self.joints = JointSet(joints)
        self.force_list = forces
        self.forces = ForceSet(forces)
        self.m_all = self.joints.m
        self.active = np.ones(self.m_all, dtype=bool)
        self.redundant_rows: list[str] = []
        self._lam_cache = None
        # quaternion and elastic index sets (for normalisation and scales)
        self.quat_idx = np.array([self.ix[k][3:7] for k in range(len(bodies))]).reshape(-1, 4)
        self.n_eval = 0
        # a mbs.kernel_system.CompiledSystem that evaluate_core uses where set (a compiled integrator sets it)
        self.compiled = None

    # ---------------------------------------------------------------------------------------
    @property
    def m(self) -> int:
        return int(self.active.sum())

    def x0(self) -> np.ndarray:
        return np.concatenate([b.x0 for b in self.bodies]) if self.bodies else np.zeros(0)

    def u0(self) -> np.ndarray:
        return np.concatenate([b.u0 for b in self.bodies]) if self.bodies else np.zeros(0)

    def row_labels(self, active_only: bool = True) -> list[str]:
        out = []
        for jt in self.joint_list:
            out += [f"joint {jt.name} {r}" for r in jt.row_names()]
        if active_only:
            out = [s for s, a in zip(out, self.active) if a]
        return out

    def dof_labels(self) -> list[str]:
        out = []
        for b in self.bodies:
            d = b.data
            out += [f"body {d.name} {s}" for s in ("vx", "vy", "vz", "wx", "wy", "wz")]
            out += [f"body {d.name} q{k + 1}" for k in range(d.nq)]
        return out

    # ---------------------------------------------------------------------------------------
    def evaluate(self, t: float, x: np.ndarray, u: np.ndarray, *, jacobian: bool = True, jets: bool = True,
                 lam: np.ndarray | None = None, load_factor: float = 1.0, forces: bool = True,
                 inertia: bool = True) -> dict:
        """Everything of the descriptor form at (t, x, u).

        Parameters
        ----------
        t : float
            Time [s].
        x, u : ndarray (nx,), (nv,)
            Positions and velocities of all bodies.
        jacobian, jets : bool
            Also the constraint Jacobians G, Gf; also gdot and gddot.
        lam : ndarray (m,), optional
            Multipliers, for the force elements that depend on the reactions (friction).
        load_factor : float
            Scales gravity and the applied loads (load stepping).
        forces, inertia : bool
            Include the force elements; include the inertia (velocity) terms of the bodies.

        Returns M (nv, nv), Q (nv,) (bodies and force elements), g (m,), and with ``jacobian``
        G, Gf (m, nv); with ``jets`` gdot (= G u + g_t) and gddot (velocity part; gamma = -gddot);
        ``ms`` the marker state, ``grads`` the joint row gradients. Only active rows.
        """
        self.n_eval += 1
        nv = self.nv
        M = np.zeros((nv, nv))
        Q = np.zeros(nv)
        Xg, Ug, Rg, Mg = [], [], [], []
        for gi, grp in enumerate(self.groups):
            X = x[self.g_ix[gi]]
            U = u[self.g_iv[gi]]
            Mb, Qb, R = grp.evaluate(X, U, self.gravity, load_factor)
            iv = self.g_iv[gi]
            M[iv[:, :, None], iv[:, None, :]] = Mb
            Q[iv] += Qb
            Xg.append(X)
            Ug.append(U)
            Rg.append(R)
            Mg.append(Mb)
        ms = self.markers.evaluate(self.groups, Xg, Ug, Rg, jacobians=jacobian or forces)
        Qbody = Q.copy()
        if forces and self.force_list:
            Q += self.forces.evaluate(ms, nv, lam=self._full_lam(lam), load_factor=load_factor)
        je = self.joints.evaluate(ms, t, nv, jacobian=jacobian, jets_pass=jets)
        a = self.active
        out = {"M": M, "Q": Q, "Qbody": Qbody, "g": je["g"][a], "ms": ms, "Xg": Xg, "Ug": Ug, "Rg": Rg, "Mg": Mg}
        if jacobian:
            out["G"] = je["G"][a]
            out["Gf"] = je["Gf"][a]
            out["grads"] = je["grads"]
        if jets:
            out["gdot"] = je["gdot"][a]
            out["gddot"] = je["gddot"][a]
        return out

    def evaluate_core(self, t: float, x: np.ndarray, u: np.ndarray, **kw) -> dict:
        """The keys M, Q, Qbody, g and, as asked, G, Gf, gdot, gddot of :meth:`evaluate` (same
        parameters), from the compiled kernel where one is attached (``compiled``; equal to round-off),
        else from :meth:`evaluate`. For the callers that need no marker state (projections, samples)."""
        if self.compiled is None:
            return self.evaluate(t, x, u, **kw)
        self.n_eval += 1
        return self.compiled.evaluate(t, x, u, **kw)

    def _full_lam(self, lam):
        if lam is None:
            return None
        full = np.zeros(self.m_all)
        full[self.active] = lam
        return full

    # ---------------------------------------------------------------------------------------
    def xdot(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """H(x) u."""
        xd = np.empty(self.nx)
        for gi in range(len(self.groups)):
            ix, iv = self.g_ix[gi], self.g_iv[gi]
            X, U = x[ix], u[iv]
            Xd = np.empty_like(X)
            Xd[:, :3] = U[:, :3]
            Xd[:, 3:7] = quat_rate(X[:, 3:7], U[:, 3:6])
            Xd[:, 7:] = U[:, 6:]
            xd[ix] = Xd
        return xd

    def retract(self, x: np.ndarray, dxi: np.ndarray) -> np.ndarray:
        """x (+) dxi: r + dr, p (x) quat(dpi) (body-frame rotation increment), q + dq."""
        xn = x.copy()
        for gi in range(len(self.groups)):
            ix, iv = self.g_ix[gi], self.g_iv[gi]
            X, D = x[ix], dxi[iv]
            Xn = X.copy()
            Xn[:, :3] += D[:, :3]
            Xn[:, 3:7] = normalize_quat(quat_multiply(X[:, 3:7], quat_from_rotvec(D[:, 3:6])))
            Xn[:, 7:] += D[:, 6:]
            xn[ix] = Xn
        return xn

    def normalize(self, x: np.ndarray) -> np.ndarray:
        x = x.copy()
        if len(self.quat_idx):
            x[self.quat_idx] = normalize_quat(x[self.quat_idx])
        return x

    # ---------------------------------------------------------------------------------------
    def accelerations(self, t: float, x: np.ndarray, u: np.ndarray, ev: dict | None = None,
                      lam_guess: np.ndarray | None = None):
        """Solve the index-1 system for u_dot and lambda. Returns (u_dot, lambda, ev).

        Parameters
        ----------
        t, x, u : float, ndarray (nx,), ndarray (nv,)
            The time [s] and the state.
        ev : dict, optional
            :meth:`evaluate` at (t, x, u), when the caller has it.
        lam_guess : ndarray (m,), optional
            Multipliers to evaluate the reaction-dependent forces with (default: the last ones).
        """
        if ev is None:
            lam0 = lam_guess if lam_guess is not None else self._lam_cache
            if lam0 is not None and len(lam0) != self.m:
                lam0 = None
            if self.forces.needs_multipliers:
                ev = self.evaluate(t, x, u, lam=lam0)  # the friction iteration below needs the marker state
            else:
                ev = self.evaluate_core(t, x, u, lam=lam0)
        nv, m = self.nv, self.m
        iters = 4 if self.forces.needs_multipliers else 1
        Q = ev["Q"]
        K = np.zeros((nv + m, nv + m))
        K[:nv, :nv] = ev["M"]
        K[:nv, nv:] = ev["Gf"].T
        K[nv:, :nv] = ev["G"]
        try:
            lu = sla.lu_factor(K, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            lu = None
        if lu is None or not np.all(np.isfinite(lu[0])) or np.abs(np.diag(lu[0])).min() == 0.0:
            raise NumericalError(f"system {self.name}: the mass/constraint matrix is singular at t = {t:.6g} "
                                 "(redundant or conflicting joints, or a body without mass)")
        lam = None
        for it in range(iters):
            z = sla.lu_solve(lu, np.concatenate([Q, -ev["gddot"]]), check_finite=False)
            lam_new = z[nv:]
            if it + 1 < iters:
                Q = ev["Qbody"] + self.forces.evaluate(ev["ms"], nv, lam=self._full_lam(lam_new))
                if lam is not None and np.abs(lam_new - lam).max(initial=0.0) <= 1e-10 * (1.0 + np.abs(lam_new).max(initial=0.0)):
                    lam = lam_new
                    break
            lam = lam_new
        self._lam_cache = lam
        ev["lam"] = lam
        return z[:nv], lam, ev

    def ode_rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """y = [x, u] -> [H(x) u, u_dot] (index-1 form)."""
        x, u = y[: self.nx], y[self.nx:]
        ud, lam, ev = self.accelerations(t, x, u)
        return np.concatenate([self.xdot(x, u), ud])

    # ---------------------------------------------------------------------------------------
    def _schur_step(self, M, G, r):
        """-M^-1 G^T (G M^-1 G^T)^+ r : the M-metric minimum-norm correction for G d = -r."""
        try:
            cf = sla.cho_factor(M)
            MiGt = sla.cho_solve(cf, G.T)
        except np.linalg.LinAlgError:
            MiGt = np.linalg.lstsq(M, G.T, rcond=None)[0]
        GMiGt = G @ MiGt
        y = np.linalg.lstsq(GMiGt, r, rcond=None)[0]
        return -MiGt @ y

    def project_positions(self, t: float, x: np.ndarray, tol: float = 1e-12, maxiter: int = 50,
                          what: str = "positions") -> np.ndarray:
        """Move x onto g(x, t) = 0 by M-metric minimum-norm Gauss-Newton steps.

        Parameters
        ----------
        t : float
            Time [s] (drives).
        x : ndarray (nx,)
            The positions to move.
        tol : float
            Largest |g| accepted (m, rad).
        maxiter : int
            Most Gauss-Newton steps.
        what : str
            What is projected, for the message when it does not converge.
        """
        if self.compiled is not None:
            return self.compiled.project_positions(t, x, tol, maxiter, what)
        x = self.normalize(x)
        if self.m == 0:
            return x
        u0 = np.zeros(self.nv)
        for it in range(maxiter):
            ev = self.evaluate_core(t, x, u0, jets=False, forces=False)
            g = ev["g"]
            err = np.abs(g).max(initial=0.0)
            if err <= tol:
                return x
            d = self._schur_step(ev["M"] + 1e-12 * np.eye(self.nv) * max(1.0, np.abs(np.diag(ev["M"])).max()),
                                 ev["G"], g)
            # damp huge steps (assembly from a rough initial guess)
            scale = np.abs(d).max()
            if scale > 0.5:
                d *= 0.5 / scale
            x = self.retract(x, d)
        raise NumericalError(f"system {self.name}: cannot assemble the {what} at t = {t:.6g}: constraint "
                             f"violation {err:.3e} after {maxiter} iterations (largest: "
                             f"{self.row_labels()[int(np.argmax(np.abs(g)))]})")

    def project_velocities(self, t: float, x: np.ndarray, u: np.ndarray, ev: dict | None = None) -> np.ndarray:
        """Move u onto G u + g_t = 0 (M-metric minimum-norm change)."""
        if self.m == 0:
            return u
        if ev is None and self.compiled is not None:
            return self.compiled.project_velocities(t, x, u)
        if ev is None:
            ev = self.evaluate(t, x, u, forces=False)
        return u + self._schur_step(ev["M"], ev["G"], ev["gdot"])

    def detect_redundancy(self, t: float, x: np.ndarray, rtol: float = 1e-9) -> list[str]:
        """Switch off constraint rows that are linearly dependent at x (pivoted QR of G^T)."""
        self.active[:] = True
        if self.m_all == 0:
            return []
        ev = self.evaluate(t, x, np.zeros(self.nv), jets=False, forces=False)
        G = ev["G"]
        # scale rows so that translational and rotational rows compare
        rn = np.linalg.norm(G, axis=1)
        rn[rn == 0] = 1.0
        Qr, Rr, piv = sla.qr((G / rn[:, None]).T, mode="economic", pivoting=True)
        d = np.abs(np.diag(Rr))
        rank = int(np.sum(d > rtol * max(d.max(initial=0.0), 1e-300)))
        keep = np.zeros(self.m_all, dtype=bool)
        keep[piv[:rank]] = True
        labels = self.row_labels(active_only=False)
        self.redundant_rows = [labels[k] for k in range(self.m_all) if not keep[k]]
        self.active = keep
        self._lam_cache = None
        return self.redundant_rows

    # ---------------------------------------------------------------------------------------
    def energy(self, t: float, x: np.ndarray, u: np.ndarray) -> dict:
        """Kinetic, elastic, gravitational and force-element potential energy [J]."""
        ev = self.evaluate(t, x, u, jacobian=False, jets=False, forces=bool(self.force_list))
        out = {"kinetic": 0.0, "elastic": 0.0, "gravity": 0.0, "springs": 0.0}
        for gi, grp in enumerate(self.groups):
            e = grp.energy(ev["Xg"][gi], ev["Ug"][gi], ev["Mg"][gi], self.gravity)
            for k in ("kinetic", "elastic", "gravity"):
                out[k] += float(e[k].sum())
        if self.force_list:
            _, info = self.forces.evaluate(ev["ms"], self.nv, values=True)
            out["springs"] = float(sum(v.get("potential", 0.0) for v in info.values()))
        out["total"] = out["kinetic"] + out["elastic"] + out["gravity"] + out["springs"]
        return out
