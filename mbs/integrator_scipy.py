"""scipy's solve_ivp methods (BDF, Radau, LSODA, DOP853, RK45) on the index-1 form, with coordinate projection.

The state y = [x, u], y_dot = [H(x) u, u_dot] (``System.ode_rhs``); after every accepted step the state
is projected back onto the constraints, and the projected state is put into the solver's history
(:func:`put_state`, the one place that touches scipy's internals). Tolerances are scaled per
coordinate (:func:`coordinate_scales`). docs/mbs.md ("The integrator: index-1 form ...") has the method.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau

from .integrator_base import Integrator, Option, boolean, positive

log = logging.getLogger(__name__)


def coordinate_scales(system) -> tuple[np.ndarray, np.ndarray]:
    """Per-coordinate scale of x and u: 1 for r, p, v, omega; 1/d_k for q_k, d_k the displacement of mode k:
    the larger of its largest SID node displacement and its mass-weighted RMS displacement sqrt(Me_kk / m)
    (a mode that hardly moves the SID nodes, e.g. an axial mode with nodes at the SID nodes, still gets
    the size of its motion)."""
    sx = np.ones(system.nx)
    su = np.ones(system.nv)
    for k, b in enumerate(system.bodies):
        d = b.data
        if d.nq:
            mx = np.sqrt(np.maximum(np.diag(np.asarray(d.Me, float)), 0.0) / max(float(d.mass), 1e-300))
            for nd in d.nodes.values():
                mx = np.maximum(mx, np.abs(nd.phi0).max(axis=0))
            mx[mx == 0] = 1.0
            sx[system.ix[k][7:]] = 1.0 / mx
            su[system.iv[k][6:]] = 1.0 / mx
    return sx, su


# -- scipy's internals: the one place that edits them ------------------------------------------------
def missing_internals(solver) -> str | None:
    """What :func:`put_state` needs of ``solver`` and does not find (None when all is there): BDF's
    difference array ``D`` ((order + 3, n), ``D[0]`` the current state), the one-step methods' derivative
    ``f`` (n,) at the current state. Checked with scipy 1.17.1; tests/test_integrators.py fails when a
    scipy release drops them."""
    n = solver.n
    if isinstance(solver, BDF):
        D = getattr(solver, "D", None)
        if not (isinstance(D, np.ndarray) and D.ndim == 2 and D.shape[1] == n and np.array_equal(D[0], solver.y)):
            return "BDF.D, the difference array with D[0] the current state"
    elif not isinstance(solver, LSODA):
        f = getattr(solver, "f", None)
        if not (isinstance(f, np.ndarray) and f.shape == (n,)):
            return f"{type(solver).__name__}.f, the derivative at the current state"
    return None


def put_state(solver, t: float, y_new: np.ndarray, delta: np.ndarray, refresh: bool, history: bool) -> None:
    """Replace the solver's current state by the projected ``y_new`` (= y + ``delta``), so that the next
    step starts from it.

    scipy has no public way to do this. ``solver.y`` is the documented current state; the next step
    starts from internals: BDF predicts from its difference array ``D`` (``D[0]`` is y), so ``delta`` is
    added to ``D[0]``; Radau, DOP853 and RK45 reuse the derivative ``f`` at y (first stage, Jacobian),
    recomputed at y_new when ``refresh`` (a real projection, not only the renormalised Euler
    parameters). Without ``history`` (:func:`missing_internals` found them missing) only ``y`` is set:
    the reported state is projected, the next step starts from the unprojected one.
    """
    if history and isinstance(solver, BDF):
        solver.D[0] += delta
        solver.y = y_new
    else:
        solver.y = y_new
        if history and refresh:
            solver.f = solver.fun(t, y_new)


_warned: set[str] = set()


class ScipyIntegrator(Integrator):
    """One of scipy's OdeSolver classes (``solver``) on the index-1 form, projected after each step.

    Parameters
    ----------
    system, t0, x0, u0, t_end
        As :class:`mbs.integrator_base.Integrator`.
    **options
        rtol, atol (scaled per coordinate by :func:`coordinate_scales`; velocities get 10 atol),
        max_step, first_step [s], project (after each step; not for LSODA, which cannot be edited),
        projection_tol (|g| above which positions are projected; 0.1 atol by default, velocities at 10x).
    """

    solver_class: type = BDF
    can_project = True  # whether the solver's state can be replaced after a step
    OPTIONS = {
        "rtol": Option(1e-6, positive, "relative tolerance"),
        "atol": Option(1e-8, positive, "absolute tolerance [m, rad]"),
        "max_step": Option(np.inf, positive, "largest step [s]"),
        "first_step": Option(None, positive, "first step [s]"),
        "project": Option(True, boolean, "coordinate projection after each step"),
        "projection_tol": Option(None, positive, "constraint violation that triggers a projection [m, rad]"),
    }

    def __init__(self, system, t0: float, x0: np.ndarray, u0: np.ndarray, t_end: float, **options):
        super().__init__(system, t0, x0, u0, t_end, **options)
        o = self.options
        rtol, atol = o["rtol"], o["atol"]
        self.nx = system.nx
        sx, su = coordinate_scales(system)
        atol_v = np.concatenate([atol * sx, atol * su * 10.0])
        y0 = np.concatenate([x0, u0])
        kw = {"rtol": rtol, "atol": atol_v, "max_step": o["max_step"]}
        if o["first_step"] is not None:
            kw["first_step"] = o["first_step"]
        self.solver = self.solver_class(system.ode_rhs, t0, y0, t_end, **kw)
        self.project = o["project"] and self.can_project
        self.projection_tol = o["projection_tol"] if o["projection_tol"] is not None else 0.1 * atol
        self.velocity_tol = 10.0 * self.projection_tol
        self.n_projections = 0
        self.n_steps = 0
        missing = missing_internals(self.solver) if self.project else None
        self.history = missing is None
        if missing and self.name not in _warned:
            _warned.add(self.name)
            log.warning(f"scipy {self.name}: this scipy has no {missing}; the projection after each step "
                        "corrects the reported state only, the solver goes on from its own (drift grows)")

    @property
    def t(self) -> float:
        return float(self.solver.t)

    def state(self):
        y = self.solver.y
        return y[: self.nx].copy(), y[self.nx:].copy()

    def _step_impl(self) -> str | None:
        s = self.solver
        msg = s.step()
        if s.status == "failed":
            return msg or "step failed"
        self.n_steps += 1
        if self.project:
            self._project()
        return None

    def _project(self):
        s = self.solver
        sysm = self.system
        if not sysm.m:
            return
        t = float(s.t)
        x, u = s.y[: self.nx], s.y[self.nx:]
        xn = sysm.normalize(x)
        ev = sysm.evaluate(t, xn, u, jacobian=False, jets=True, forces=False)
        gerr = np.abs(ev["g"]).max(initial=0.0)
        verr = np.abs(ev["gdot"]).max(initial=0.0)
        if gerr > self.projection_tol:
            xn = sysm.project_positions(t, xn, tol=self.projection_tol * 1e-3, maxiter=10)
            un = sysm.project_velocities(t, xn, u)
        elif verr > self.velocity_tol:
            un = sysm.project_velocities(t, xn, u)
        else:
            un = u
        ynew = np.concatenate([xn, un])
        delta = ynew - s.y
        if not np.any(delta):
            return
        projected = gerr > self.projection_tol or verr > self.velocity_tol
        self.n_projections += int(projected)
        put_state(s, t, ynew, delta, projected, self.history)

    def dense_output(self):
        """The solver's interpolant of the last step: t -> (x, u)."""
        sol = self.solver.dense_output()

        def f(t):
            y = sol(t)
            return y[: self.nx], y[self.nx:]

        return f

    def _stats(self) -> dict:
        s = self.solver
        return {"integrator": f"scipy {self.name} (index-1 form, coordinate projection)", "steps": self.n_steps,
                "rhs_evaluations": int(s.nfev), "jacobians": int(getattr(s, "njev", 0)),
                "lu_decompositions": int(getattr(s, "nlu", 0)), "projections": self.n_projections,
                "step_size": None if s.step_size is None else float(s.step_size)}


class BDFIntegrator(ScipyIntegrator):
    """scipy's BDF (orders 1 to 5, implicit; the default method)."""

    name, solver_class = "BDF", BDF


class RadauIntegrator(ScipyIntegrator):
    """scipy's Radau IIA (order 5, implicit, L-stable)."""

    name, solver_class = "Radau", Radau


class LSODAIntegrator(ScipyIntegrator):
    """scipy's LSODA (Adams / BDF switching); its state cannot be replaced: no projection after a step."""

    name, solver_class, can_project = "LSODA", LSODA, False


class DOP853Integrator(ScipyIntegrator):
    """scipy's DOP853 (explicit Runge-Kutta of order 8; rigid systems)."""

    name, solver_class = "DOP853", DOP853


class RK45Integrator(ScipyIntegrator):
    """scipy's RK45 (explicit Runge-Kutta of order 5(4))."""

    name, solver_class = "RK45", RK45
