"""Assembly of a consistent initial state, and static equilibrium by Newton on the descriptor form.

Static equilibrium solves, for x and the multipliers lambda,

    Q(x, u = 0; s) - Gf(x)^T lambda = 0      (nv rows: body equations at rest)
    g(x, t) = 0                              (m rows)

with s the load factor (gravity and node loads scaled by s). Newton's unknowns are the increments
dxi (velocity-space: translations, body-frame rotation vectors, elastic coordinates; applied by
``System.retract``, no parametrisation singularity) and lambda. The Jacobian's force part comes
from finite differences with a distance-2 colouring of the bodies (bodies that neither touch nor
share a neighbour are perturbed together), its constraint part is G and -Gf^T exactly.

Load stepping: the load factor goes 1/n, 2/n, ..., 1; a step that fails to converge is halved
(down to ``min_step``). Each Newton step is damped by backtracking on the scaled residual norm.
When it does not converge, :class:`flexsid.errors.NumericalError` says at which load factor, after
how many iterations, the residual, and which equation is furthest from balance.

Stability of the equilibrium found (:func:`stability`): the eigenvalues of the tangent stiffness on
the constraint manifold, K_T = -Z^T d(Q - Gf^T lambda)/dxi Z at fixed lambda (so the multipliers times
the constraint Hessian are included), Z an orthonormal basis of the null space of G. Coordinates are
scaled so that an elastic coordinate is the displacement of its mode [m]: K_T is in N/m for
translations and mode displacements, N m/rad for rotations. A negative eigenvalue is a direction in
which the potential decreases: the equilibrium is unstable (an inverted pendulum).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import NumericalError

from .integrator_scipy import coordinate_scales

log = logging.getLogger(__name__)

# Central-difference step of the tangent stiffness, in scaled coordinates (m, rad, mode displacement m):
# truncation error h^2 / 6 of the third derivative (1e-11 relative for a geometry of metres) and rounding
# eps |Q| / h (2e-11 relative where the forces are of the order of the stiffness times a metre).
STABILITY_STEP = 1e-5
# An eigenvalue of K_T counts as zero when |lambda_i| <= ZERO_RTOL * max |lambda| (the largest magnitude of
# K_T's eigenvalues or of those of K before the projection, whichever is larger). Relative to the largest
# because the finite-difference error of K_T is a fraction of its entries, and by Weyl's inequality it moves
# every eigenvalue by at most its norm (= the largest |lambda| times that fraction): 1e-9 is some 50 times the
# error estimate above (measured: the eigenvalues of a flexible pendulum at steps 1e-7 ... 1e-4 agree to 1e-15
# of the largest), and 200 times below the ratio 2e-7 of the lowest eigenvalue of the 2 m steel beam inverted on a
# pin (-114, tests/test_statics_stability.py) to its largest (the third axial mode, 6.5e8 N/m).
ZERO_RTOL = 1e-9


def assemble(system, t: float = 0.0, x0=None, u0=None, *, detect_redundant: bool = True):
    """A consistent initial state near (x0, u0): positions on g = 0, redundant rows switched off,
    velocities on G u + g_t = 0. Returns (x, u).

    Parameters
    ----------
    system : System
        The system.
    t : float
        Time [s].
    x0, u0 : ndarray (nx,), (nv,), optional
        The state to start from (default: the system's initial state).
    detect_redundant : bool
        Switch redundant constraint rows off.
    """
    x = system.x0() if x0 is None else np.asarray(x0, dtype=float)
    u = system.u0() if u0 is None else np.asarray(u0, dtype=float)
    x = system.normalize(x)
    if system.m_all:
        system.active[:] = True
        x = system.project_positions(t, x, tol=1e-12, maxiter=100, what="initial configuration")
        if detect_redundant:
            system.detect_redundancy(t, x)
        x = system.project_positions(t, x, tol=1e-13, maxiter=20, what="initial configuration")
        u = system.project_velocities(t, x, u)
    return x, u


def body_colouring(system) -> list[list[int]]:
    """Colour classes of bodies such that no two bodies of a class touch or share a neighbour."""
    nb = len(system.bodies)
    adj = [set() for _ in range(nb)]

    def link(mi, mj):
        bi, bj = system.marker_list[mi].body, system.marker_list[mj].body
        if bi >= 0 and bj >= 0 and bi != bj:
            adj[bi].add(bj)
            adj[bj].add(bi)

    for jt in system.joint_list:
        link(jt.i, jt.j)
    for fe in system.force_list:
        if fe.i >= 0 and fe.j >= 0:
            link(fe.i, fe.j)
    colour = [-1] * nb
    for b in range(nb):
        banned = set()
        for a in adj[b]:
            banned.add(colour[a])
            for a2 in adj[a]:
                banned.add(colour[a2])
        c = 0
        while c in banned:
            c += 1
        colour[b] = c
    classes = {}
    for b, c in enumerate(colour):
        classes.setdefault(c, []).append(b)
    return [classes[c] for c in sorted(classes)], adj


def coloured_fd_columns(system, classes, rows, steps: np.ndarray, residual, r0: np.ndarray, J: np.ndarray) -> None:
    """Fill J[:, v] for every velocity column v by finite differences with a body colouring: one call of
    ``residual(d)`` per colour class and body column, d (nv,) carrying ``steps[v]`` on the columns of the
    class's bodies; of each perturbed body only its ``rows[b]`` are read (they are untouched by the others).

    Parameters
    ----------
    system : System
        The system (bodies and their velocity columns).
    classes : list of list of int
        Body colour classes: bodies of one class do not share residual rows.
    rows : list of ndarray
        Per body the residual rows it touches.
    steps : ndarray (nv,)
        Finite-difference step per velocity column.
    residual : callable
        ``residual(d) -> r`` at the increment d (nv,).
    r0 : ndarray
        The residual at d = 0.
    J : ndarray
        The Jacobian to fill in, column by column.
    """
    nvb = [b.data.nv for b in system.bodies]
    for cls in classes:
        for k in range(max(nvb[b] for b in cls)):
            members = [b for b in cls if nvb[b] > k]
            cols = np.array([system.iv[b][k] for b in members])
            d = np.zeros(system.nv)
            d[cols] = steps[cols]
            dr = residual(d) - r0
            for b, c in zip(members, cols):
                J[rows[b], c] = dr[rows[b]] / d[c]


@dataclass
class Stability:
    """The eigenvalues of the tangent stiffness on the constraint manifold (module docstring)."""

    eigenvalues: np.ndarray  # (n,) ascending, scaled coordinates (N/m, N m/rad)
    tolerance: float  # |lambda| <= tolerance counts as zero
    lowest_unit: str | None  # the unit of eigenvalues[0] (by its eigenvector)
    asymmetry: float = 0.0  # |K_T - K_T^T| / |K_T| (max norms; the symmetric part is used)

    @property
    def negative(self) -> int:
        return int(np.sum(self.eigenvalues < -self.tolerance))

    @property
    def zero(self) -> int:
        return int(np.sum(np.abs(self.eigenvalues) <= self.tolerance))

    @property
    def stable(self) -> bool:
        """No negative eigenvalue (zero ones, e.g. a free rotation, are indifferent and allowed)."""
        return self.negative == 0

    def as_dict(self) -> dict:
        """The result keys: stable, negative_eigenvalues, zero_eigenvalues, lowest_eigenvalue (None without
        a free coordinate), lowest_eigenvalue_unit, tangent_dimension."""
        low = float(self.eigenvalues[0]) if len(self.eigenvalues) else None
        return {"stable": self.stable, "negative_eigenvalues": self.negative, "zero_eigenvalues": self.zero,
                "lowest_eigenvalue": low, "lowest_eigenvalue_unit": self.lowest_unit if low is not None else None,
                "tangent_dimension": len(self.eigenvalues)}


@dataclass
class StaticResult:
    """A static equilibrium: positions x, multipliers lam, Newton iterations, the load steps taken,
    the final residual, the iteration history and the stability of the equilibrium."""

    x: np.ndarray
    lam: np.ndarray
    iterations: int
    load_steps: list = field(default_factory=list)
    residual: float = 0.0
    history: list = field(default_factory=list)
    stability: Stability | None = None


class StaticSolver:
    """Newton on the static descriptor equations (see the module docstring)."""

    def __init__(self, system, t: float = 0.0, *, tol: float = 1e-10, maxiter: int = 40, fd_step: float = 1e-7):
        self.sys = system
        self.t = t
        self.tol = tol
        self.maxiter = maxiter
        self.fd_step = fd_step
        self.classes, self.adj = body_colouring(system)
        self._row_sets()

    def _row_sets(self):
        s = self.sys
        nv = s.nv
        act_index = -np.ones(s.m_all, dtype=np.int64)
        act_index[s.active] = np.arange(s.m)
        self.rows = []
        for b in range(len(s.bodies)):
            rows = set(s.iv[b].tolist())
            for a in self.adj[b]:
                rows |= set(s.iv[a].tolist())
            for k, jt in enumerate(s.joint_list):
                if b in (s.marker_list[jt.i].body, s.marker_list[jt.j].body):
                    r = s.joints.row0[k] + np.arange(jt.nrows)
                    rows |= set((nv + act_index[r][act_index[r] >= 0]).tolist())
            self.rows.append(np.array(sorted(rows), dtype=np.int64))

    def residual(self, x, lam, s_load):
        sysm = self.sys
        ev = sysm.evaluate(self.t, x, np.zeros(sysm.nv), jets=False, load_factor=s_load, lam=lam)
        r = np.concatenate([ev["Q"] - ev["Gf"].T @ lam, ev["g"]])
        return r, ev

    def jacobian(self, x, lam, s_load, r0, ev0):
        """The Jacobian of the static residual at (x, lam) and load factor s_load (r0, ev0: the
        residual and the evaluation there): coloured finite differences, -Gf^T exactly."""
        sysm = self.sys
        nv, m = sysm.nv, sysm.m
        Jm = np.zeros((nv + m, nv + m))
        coloured_fd_columns(sysm, self.classes, self.rows, np.full(nv, self.fd_step),
                            lambda d: self.residual(sysm.retract(x, d), lam, s_load)[0], r0, Jm)
        Jm[:nv, nv:] = -ev0["Gf"].T
        return Jm

    def scales(self, x, s_load):
        """Reference force and length for the convergence test."""
        sysm = self.sys
        ev = sysm.evaluate(self.t, x, np.zeros(sysm.nv), jacobian=False, jets=False, load_factor=max(s_load, 1e-3))
        Fref = max(float(np.abs(ev["Q"]).max(initial=0.0)), 1e-6)
        return Fref, 1.0

    def stability(self, x, lam, s_load: float = 1.0) -> Stability:
        """The tangent stiffness on the constraint manifold at the equilibrium (x, lam) and its eigenvalues."""
        return stability(self.sys, x, lam, t=self.t, load_factor=s_load, solver=self)

    def solve(self, x0, lam0=None, *, load_steps: int = 1, min_step: float = 1.0 / 1024, label: str = "static",
              check_stability: bool = True) -> StaticResult:
        """Newton with load stepping from x0 (lam0) to the equilibrium.

        Parameters
        ----------
        x0 : ndarray (nx,)
            The configuration to start from.
        lam0 : ndarray (m,), optional
            Multipliers to start from.
        load_steps : int
            Steps of the load factor from 0 to 1 (halved on failure down to ``min_step``).
        min_step : float
            Smallest load step.
        label : str
            What is solved, for messages.
        check_stability : bool
            Also the stability of the equilibrium (:func:`stability`).
        """
        sysm = self.sys
        x = sysm.normalize(np.asarray(x0, dtype=float))
        lam = np.zeros(sysm.m) if lam0 is None or len(lam0) != sysm.m else np.asarray(lam0, dtype=float).copy()
        s_done = 0.0
        ds = 1.0 / max(1, int(load_steps))
        steps = []
        total_it = 0
        history = []
        while s_done < 1.0 - 1e-12:
            s_try = min(1.0, s_done + ds)
            try:
                x_new, lam_new, it, res, hist = self._newton(x, lam, s_try)
            except NumericalError as exc:
                ds *= 0.5
                if ds < min_step:
                    raise NumericalError(f"{label}: no equilibrium found: {exc.message}; load stepping stopped at "
                                         f"load factor {s_done:.4g} (increment {2 * ds:.3g} failed)") from None
                continue
            x, lam = x_new, lam_new
            s_done = s_try
            total_it += it
            steps.append({"load_factor": s_try, "iterations": it, "residual": res})
            history += hist
        stab = None
        if check_stability:
            try:
                stab = self.stability(x, lam)
            except (NumericalError, np.linalg.LinAlgError, ValueError) as exc:  # a diagnosis, not the result
                log.warning(f"{label}: the stability of the equilibrium cannot be judged ({exc})")
        return StaticResult(x, lam, total_it, steps, steps[-1]["residual"] if steps else 0.0, history, stab)

    def _newton(self, x, lam, s_load):
        sysm = self.sys
        nv = sysm.nv
        Fref, Lref = self.scales(x, s_load)
        w = np.concatenate([np.full(nv, 1.0 / Fref), np.full(sysm.m, 1.0 / Lref)])
        if sysm.m and not np.any(lam):
            r, ev = self.residual(x, lam, s_load)
            lam = np.linalg.lstsq(ev["Gf"].T, ev["Q"], rcond=None)[0]
        r, ev = self.residual(x, lam, s_load)
        norm = float(np.abs(r * w).max(initial=0.0))
        hist = []
        if norm < 1e-2 * self.tol:  # already balanced (a mechanism at rest in an indifferent equilibrium)
            return x, lam, 0, norm, hist
        for it in range(1, self.maxiter + 1):
            Jm = self.jacobian(x, lam, s_load, r, ev)
            try:
                dz = np.linalg.solve(Jm, -r)
            except np.linalg.LinAlgError:
                raise NumericalError(self._message("the Jacobian is singular (a mechanism without stiffness, "
                                                   "or redundant constraints)", it, norm, r, w, s_load)) from None
            if not np.all(np.isfinite(dz)):
                raise NumericalError(self._message("the Newton step is not finite", it, norm, r, w, s_load))
            alpha = 1.0
            while True:
                xt = sysm.retract(x, alpha * dz[:nv])
                lt = lam + alpha * dz[nv:]
                rt, evt = self.residual(xt, lt, s_load)
                nt = float(np.abs(rt * w).max(initial=0.0))
                if nt < (1.0 - 1e-4 * alpha) * norm or alpha < 1.0 / 64 or norm < self.tol:
                    break
                alpha *= 0.5
            x, lam, r, ev, norm = xt, lt, rt, evt, nt
            step = float(np.abs(dz[:nv]).max(initial=0.0)) * alpha
            hist.append({"load_factor": s_load, "iteration": it, "residual": norm, "step": step, "alpha": alpha})
            if norm < self.tol and step < max(1e-8, 1e3 * self.tol):
                return x, lam, it, norm, hist
            if norm < 1e-2 * self.tol:
                return x, lam, it, norm, hist
        raise NumericalError(self._message(f"Newton did not converge in {self.maxiter} iterations", self.maxiter,
                                           norm, r, w, s_load))

    def _message(self, what, it, norm, r, w, s_load):
        labels = self.sys.dof_labels() + self.sys.row_labels()
        k = int(np.argmax(np.abs(r * w))) if len(r) else 0
        where = labels[k] if labels else "-"
        return (f"{what} (load factor {s_load:.4g}, iteration {it}, scaled residual {norm:.3e}, largest in "
                f"{where}: {r[k]:.4g})")


def static_equilibrium(system, x0, lam0=None, *, t: float = 0.0, load_steps: int = 1, tol: float = 1e-10,
                       maxiter: int = 40, label: str = "static") -> StaticResult:
    """Static equilibrium from the configuration x0 (assembled); see :class:`StaticSolver`.

    Parameters
    ----------
    system : System
        The system.
    x0 : ndarray (nx,)
        The configuration to start from.
    lam0 : ndarray (m,), optional
        Multipliers to start from.
    t : float
        Time [s].
    load_steps : int
        Steps of the load factor from 0 to 1.
    tol, maxiter : float, int
        Newton tolerance on the scaled residual and most iterations per load step.
    label : str
        What is solved, for messages.
    """
    return StaticSolver(system, t, tol=tol, maxiter=maxiter).solve(x0, lam0, load_steps=load_steps, label=label)


def _unit_of(system, w: np.ndarray) -> str:
    """The unit of a tangent-stiffness eigenvalue from its eigenvector w (nv,) in scaled coordinates."""
    rot = np.zeros(system.nv, dtype=bool)
    for iv in system.iv:
        rot[iv[3:6]] = True
    share = float(np.sum(w[rot] ** 2) / max(float(np.sum(w**2)), 1e-300))
    if share > 1.0 - 1e-6:
        return "N m/rad"
    if share < 1e-6:
        return "N/m"
    return "mixed: N m/rad (rotations), N/m (translations, mode displacements)"


def stability(system, x, lam, *, t: float = 0.0, load_factor: float = 1.0, solver: StaticSolver | None = None,
              step: float = STABILITY_STEP) -> Stability:
    """Eigenvalues of the tangent stiffness of the equilibrium (x, lam) on the constraint manifold.

    K_T = -Z^T T dr/dxi T Z with r = Q(x, 0) - Gf^T lambda at fixed lambda (central differences through
    the solver's coloured Jacobian columns), T the scaling that makes an elastic coordinate the displacement
    of its mode [m] (``mbs.integrator_scipy.coordinate_scales``), Z an orthonormal basis of the null space
    of G T. Eigenvalues in N/m (translations, mode displacements) and N m/rad (rotations).

    Parameters
    ----------
    system : System
        The system.
    x, lam : ndarray (nx,), (m,)
        The equilibrium and its multipliers (None: zero).
    t : float
        Time [s].
    load_factor : float
        The load factor of the equilibrium.
    solver : StaticSolver, optional
        The solver whose colouring and residual to use (default: a new one).
    step : float
        The central-difference step.
    """
    sol = solver if solver is not None else StaticSolver(system, t)
    nv, m = system.nv, system.m
    lam = np.zeros(m) if lam is None else np.asarray(lam, dtype=float)
    r0, ev0 = sol.residual(x, lam, load_factor)
    _, su = coordinate_scales(system)  # 1 / (displacement of each mode per unit coordinate)
    steps = step * su
    J = np.zeros((2, nv + m, nv))
    for k, sign in enumerate((1.0, -1.0)):
        coloured_fd_columns(system, sol.classes, sol.rows, sign * steps,
                            lambda d: sol.residual(system.retract(x, d), lam, load_factor)[0], r0, J[k])
    K = -0.5 * (J[0, :nv] + J[1, :nv]) * su[:, None] * su[None, :]  # central differences, scaled
    if m:
        Gs = ev0["G"] * su[None, :]
        _, sv, vt = np.linalg.svd(Gs)
        rank = int(np.sum(sv > 1e-10 * max(float(sv.max(initial=0.0)), 1e-300)))
        Z = vt[rank:].T
    else:
        Z = np.eye(nv)
    Kr = Z.T @ K @ Z
    if not np.all(np.isfinite(Kr)):
        raise NumericalError("the tangent stiffness of the equilibrium is not finite")
    big = float(np.abs(Kr).max(initial=0.0))
    asym = float(np.abs(Kr - Kr.T).max(initial=0.0)) / big if big > 0 else 0.0
    if Kr.shape[0] == 0:
        return Stability(np.zeros(0), 0.0, None, 0.0)
    lam_k, vec = np.linalg.eigh(0.5 * (Kr + Kr.T))
    # the error of K_T is a fraction of K's entries before the projection too (a free rotation: K_T = 0,
    # and only the unprojected K, with the multipliers' part, says what "small" is)
    ref = max(float(np.abs(lam_k).max(initial=0.0)),
              float(np.abs(np.linalg.eigvalsh(0.5 * (K + K.T))).max(initial=0.0)))
    tol = ZERO_RTOL * ref
    return Stability(lam_k, tol, _unit_of(system, Z @ vec[:, 0]), asym)
