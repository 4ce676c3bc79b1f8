"""Index-1 form with coordinate projection, integrated step by step by scipy's solve_ivp methods.

The state y = [x, u]; y_dot = [H(x) u, u_dot(x, u, t)] with u_dot (and lambda) from the index-1
system of ``mbs.assembly``. After every accepted step the state is projected back onto the
position constraints g(x, t) = 0, the Euler parameter norms and the velocity constraints
G u + g_t = 0 (M-metric minimum-norm corrections), so constraint drift stays at the projection
tolerance however long the run. The one-step methods (Radau, DOP853, RK45) take the projected
state as the start of the next step; for BDF the projection correction is added to the current
value in its difference array. LSODA cannot be corrected in place and runs without projection.

Error control is scipy's (rtol, atol per component); atol is scaled per coordinate: metres for
translations, radians for rotations, and for an elastic coordinate q_k the atol divided by the
displacement of mode k (``coordinate_scales``; so that every tolerance is a displacement).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau

METHODS = {"Radau": Radau, "BDF": BDF, "LSODA": LSODA, "DOP853": DOP853, "RK45": RK45}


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


class ScipyIntegrator:
    """One of scipy's OdeSolver classes on the index-1 form, with projection after each step."""

    name = "scipy"

    def __init__(self, system, t0: float, x0: np.ndarray, u0: np.ndarray, t_end: float, *, method: str = "BDF",
                 rtol: float = 1e-6, atol: float = 1e-8, max_step: float = np.inf, first_step: float | None = None,
                 project: bool = True, projection_tol: float | None = None):
        self.system = system
        self.method = method
        self.nx = system.nx
        sx, su = coordinate_scales(system)
        atol_v = np.concatenate([atol * sx, atol * su * 10.0])
        y0 = np.concatenate([x0, u0])
        kw = {"rtol": rtol, "atol": atol_v, "max_step": max_step}
        if first_step is not None:
            kw["first_step"] = first_step
        self.solver = METHODS[method](system.ode_rhs, t0, y0, t_end, **kw)
        self.project = project and method != "LSODA"
        self.projection_tol = projection_tol if projection_tol is not None else 0.1 * atol
        self.velocity_tol = 10.0 * self.projection_tol
        self.n_projections = 0
        self.n_steps = 0

    @property
    def t(self) -> float:
        return float(self.solver.t)

    def state(self):
        y = self.solver.y
        return y[: self.nx].copy(), y[self.nx:].copy()

    def step(self) -> str | None:
        """Advance one step; returns None, or a message when the solver failed."""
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
        if isinstance(s, BDF):
            s.D[0] += delta
            s.y = ynew
        else:
            s.y = ynew
            if projected and hasattr(s, "f"):
                s.f = s.fun(t, ynew)

    def dense(self):
        """The interpolant of the last step: t -> (x, u)."""
        sol = self.solver.dense_output()

        def f(t):
            y = sol(t)
            return y[: self.nx], y[self.nx:]

        return f

    def stats(self) -> dict:
        s = self.solver
        return {"integrator": f"scipy {self.method} (index-1 form, coordinate projection)", "steps": self.n_steps,
                "rhs_evaluations": int(s.nfev), "jacobians": int(getattr(s, "njev", 0)),
                "lu_decompositions": int(getattr(s, "nlu", 0)), "projections": self.n_projections}
