"""Generalized-alpha on the descriptor form (index 3), on the Lie group of the body frames.

The scheme of Chung & Hulbert (1993) for constrained systems as analysed by Arnold & Brüls (2007),
with the body rotations updated on SO(3) (Brüls & Cardona 2010): per step the unknowns are the
accelerations a_{n+1} (nv) and the multipliers lambda_{n+1} (m), and

    abar_{n+1} = (alpha_f a_n - alpha_m abar_n + (1 - alpha_f) a_{n+1}) / (1 - alpha_m)
    dxi        = h u_n + h^2 ((1/2 - beta) abar_n + beta abar_{n+1})     (translations, body-frame
    x_{n+1}    = x_n (+) dxi                                              rotation vectors, q)
    u_{n+1}    = u_n + h ((1 - gamma) abar_n + gamma abar_{n+1})

    M(x) a_{n+1} + Gf(x)^T lambda - Q(x, u, lambda) = 0,   g(x, t_{n+1}) / (beta h^2) = 0

with alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1), gamma = 1/2 + alpha_f - alpha_m,
beta = (gamma + 1/2)^2 / 4: second order, unconditionally stable, and damping the modes above 1/h
with the spectral radius rho (``spectral_radius``, 0.8 by default; 1 is the undamped trapezoidal
limit). This is the method of Exudyn's, Chrono's and Adams' FFRF solvers (their HHT/generalized-alpha
index-3 integrators); it lets the step follow the motion of interest instead of the highest elastic
mode, which an error-controlled BDF/Radau run has to resolve.

Newton: modified Newton with the iteration matrix from finite differences of the residual with the
distance-2 colouring of the bodies of ``mbs.statics`` (one evaluation per colour and body column,
not per state), kept over steps while it converges (rate < 0.5) and recomputed when it does not or
when the step has changed by a factor of 2 since it was formed. Convergence: the position correction below ``newton_tol`` x atol (scaled
coordinates, ``mbs.integrator_scipy.coordinate_scales``; 1 by default: corrections below atol).

Step control (``step`` not given): the local error of the positions is estimated as
h^2 |beta - 1/6| |a_{n+1} - a_n| (Zienkiewicz & Xie 1991) in the weighted norm of rtol, atol; a step
with an error above 1 is rejected; the step grows or shrinks by 0.9 err^(-1/3) within [0.3, 2]
(changes under 25 % are not made, so that the iteration matrix is kept). With ``step`` = h the step
is fixed (as in Exudyn's runs) and only shortened where Newton fails.

After each step the velocities are projected onto G u + g_t = 0 where they violate it by more than
atol (``project``; M-metric minimum-norm change, with M and G of the last Newton evaluation, no extra
evaluation); the positions satisfy g = 0 to the Newton tolerance by construction. So the
velocity-level drift of the index-3 form does not accumulate.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from flexsid.errors import NumericalError

from .integrator_scipy import coordinate_scales
from .statics import StaticSolver, coloured_fd_columns


class GeneralizedAlpha:
    """One integrator object per run: ``step()`` advances one accepted step (see the module docstring)."""

    name = "generalized-alpha"

    def __init__(self, system, t0: float, x0: np.ndarray, u0: np.ndarray, t_end: float, *, rtol: float = 1e-6,
                 atol: float = 1e-8, max_step: float = np.inf, step: float | None = None,
                 spectral_radius: float = 0.8, project: bool = True, first_step: float | None = None,
                 newton_tol: float = 1.0, maxiter: int = 8, min_step: float = 1e-12):
        if not 0.0 <= spectral_radius <= 1.0:
            raise ValueError(f"spectral_radius must lie in [0, 1], got {spectral_radius}")
        self.system = system
        self.t_end = float(t_end)
        self.rtol, self.atol = float(rtol), float(atol)
        self.max_step = float(max_step)
        self.fixed = step is not None
        rho = float(spectral_radius)
        self.rho = rho
        self.am = (2.0 * rho - 1.0) / (rho + 1.0)
        self.af = rho / (rho + 1.0)
        self.gamma = 0.5 + self.af - self.am
        self.beta = 0.25 * (self.gamma + 0.5) ** 2
        self.c = (1.0 - self.af) / (1.0 - self.am)
        self.project = project
        self.newton_tol = newton_tol
        self.maxiter = maxiter
        self.min_step = min_step
        # per-coordinate scales in the velocity layout (translations, rotations 1, q_k 1/d_k): what the
        # Newton test, the finite-difference steps and the error norm measure positions with
        _, self.sx_v = coordinate_scales(system)
        # the position coordinates behind each velocity coordinate (translations, q); -1 for rotations
        pos = -np.ones(system.nv, dtype=np.int64)
        for ix, iv in zip(system.ix, system.iv):
            pos[iv[:3]], pos[iv[6:]] = ix[:3], ix[7:]
        self._pos_of_v = pos
        colour = StaticSolver(system, t0)
        self.classes, self.rows = colour.classes, colour.rows
        self.t = float(t0)
        self.x = system.normalize(np.asarray(x0, dtype=float))
        self.u = np.asarray(u0, dtype=float).copy()
        a0, lam0, _ = system.accelerations(self.t, self.x, self.u)
        self.a, self.abar, self.lam = a0, a0.copy(), lam0.copy()
        self.h_fixed = float(step) if self.fixed else None
        if self.fixed:
            self.h = float(step)
        elif first_step is not None:
            self.h = float(first_step)
        else:
            self.h = self._initial_step()
        self.h = min(self.h, self.max_step)
        self.lu = None
        self.lu_h = None
        self.prev = None  # (t, x, u, dxi) of the last step, for dense output
        self.n_eval0 = system.n_eval
        self.stats_ = {"steps": 0, "rejected": 0, "newton_iterations": 0, "jacobians": 0, "newton_failures": 0,
                       "projections": 0}

    # ------------------------------------------------------------------------------------------
    def _initial_step(self) -> float:
        """A first step from the accelerations: h with h^2 |a| / 2 about rtol-sized, within [1e-6, 1e-2] s."""
        an = np.abs(self.a * self.sx_v).max(initial=0.0)
        h = np.sqrt(2.0 * max(self.rtol, 1e-12) / max(an, 1e-12)) * 0.1
        return float(np.clip(h, 1e-6, 1e-2))

    def _state(self, a_new: np.ndarray, h: float):
        abar = (self.af * self.a - self.am * self.abar + (1.0 - self.af) * a_new) / (1.0 - self.am)
        dxi = h * self.u + h * h * ((0.5 - self.beta) * self.abar + self.beta * abar)
        x = self.system.retract(self.x, dxi)
        u = self.u + h * ((1.0 - self.gamma) * self.abar + self.gamma * abar)
        return x, u, abar, dxi

    def _residual(self, t: float, a_new: np.ndarray, lam: np.ndarray, h: float):
        x, u, _, _ = self._state(a_new, h)
        ev = self.system.evaluate(t, x, u, jets=False, lam=lam)  # gdot = G u + g_t needs no jets
        r1 = ev["M"] @ a_new - ev["Q"]
        if len(lam):
            r1 = r1 + ev["Gf"].T @ lam
        return np.concatenate([r1, ev["g"] / (self.beta * h * h)]), ev

    def _jacobian(self, t: float, a: np.ndarray, lam: np.ndarray, h: float, r0: np.ndarray, ev0: dict):
        s = self.system
        nv, m = s.nv, s.m
        J = np.zeros((nv + m, nv + m))
        kx = h * h * self.beta * self.c  # d(position)/d(a)
        steps = 1e-7 / (kx * self.sx_v)  # a position perturbation of 1e-7 (scaled)
        coloured_fd_columns(s, self.classes, self.rows, steps, lambda d: self._residual(t, a + d, lam, h)[0], r0, J)
        if m:
            J[:nv, nv:] = ev0["Gf"].T
        try:
            self.lu = sla.lu_factor(J, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            self.lu = None
            raise NumericalError("the iteration matrix of the generalized-alpha step is singular") from None
        if not np.all(np.isfinite(self.lu[0])) or np.abs(np.diag(self.lu[0])).min() == 0.0:
            self.lu = None
            raise NumericalError("the iteration matrix of the generalized-alpha step is singular")
        self.lu_h = h
        self.stats_["jacobians"] += 1

    def _newton(self, t_new: float, h: float):
        """Solve one step; returns (x, u, a, abar, lam, dxi, ev) or None when Newton fails; ev is the
        evaluation of the last iterate (its M and G serve the velocity projection)."""
        nv = self.system.nv
        a = self.a.copy()
        lam = self.lam.copy()
        kx = h * h * self.beta * self.c
        tol = self.newton_tol * self.atol
        fresh = False
        for attempt in range(2):
            if self.lu is None or not 0.5 < h / self.lu_h < 2.0 or attempt == 1:
                if attempt == 1:
                    a, lam = self.a.copy(), self.lam.copy()
                r, ev = self._residual(t_new, a, lam, h)
                self._jacobian(t_new, a, lam, h, r, ev)
                fresh = True
            else:
                r, ev = self._residual(t_new, a, lam, h)
            prev = None
            for it in range(self.maxiter):
                self.stats_["newton_iterations"] += 1
                dz = sla.lu_solve(self.lu, -r, check_finite=False)
                if not np.all(np.isfinite(dz)):
                    break
                a = a + dz[:nv]
                lam = lam + dz[nv:]
                err = float(np.abs(kx * dz[:nv] * self.sx_v).max(initial=0.0))
                if err <= tol:
                    x, u, abar, dxi = self._state(a, h)
                    return x, u, a, abar, lam, dxi, ev
                if prev is not None and err > 0.5 * prev and not fresh:
                    break  # slow: a new iteration matrix
                if prev is not None and err > 2.0 * prev:
                    break  # diverging
                prev = err
                r, ev = self._residual(t_new, a, lam, h)
            if fresh and attempt == 1:
                break
        self.stats_["newton_failures"] += 1
        return None

    def _error(self, a_new: np.ndarray, h: float, x_new: np.ndarray) -> float:
        e = h * h * abs(self.beta - 1.0 / 6.0) * (a_new - self.a)
        pos = self._pos_of_v
        # reference sizes in scaled units: |r|, |q| d_k; 1 for rotations
        ref = np.where(pos >= 0, np.abs(x_new[np.maximum(pos, 0)]) * self.sx_v, 1.0)
        w = self.atol + self.rtol * ref
        return float(np.sqrt(np.mean((e * self.sx_v / w) ** 2)))

    # ------------------------------------------------------------------------------------------
    def step(self) -> str | None:
        """Advance one accepted step; returns None, or a message when the step size falls below min_step."""
        s = self.system
        while True:
            h = min(self.h, self.max_step, self.t_end - self.t)
            last = h < self.h * (1.0 - 1e-12)  # the step shortened to end at t_end
            if h < self.min_step:
                if self.t_end - self.t < self.min_step:
                    h = self.t_end - self.t
                else:
                    return f"step size {h:.3g} s below the minimum {self.min_step:.3g} s"
            t_new = self.t + h
            try:
                sol = self._newton(t_new, h)
            except NumericalError as exc:
                sol = None
                if self.h < 1e3 * self.min_step:
                    return exc.message
            if sol is None:
                self.stats_["rejected"] += 1
                self.h = h * 0.25
                self.lu = None
                continue
            x, u, a, abar, lam, dxi, ev = sol
            if not self.fixed:
                err = self._error(a, h, x)
                if err > 1.0:
                    self.stats_["rejected"] += 1
                    self.h = h * max(0.3, 0.9 * err ** (-1.0 / 3.0))
                    continue
                fac = min(2.0, 0.9 * max(err, 1e-10) ** (-1.0 / 3.0))
                if not last and (fac > 1.25 or fac < 0.8):
                    self.h = min(h * fac, self.max_step)
            elif not last:
                # fixed step: come back to it after a Newton failure shortened it
                self.h = min(self.h * 2.0, self.h_fixed)
            if self.project and s.m:
                # G u + g_t at the new state, G of the last iterate's evaluation (the position moved
                # by less than the Newton tolerance since)
                gdot = ev["G"] @ u + s.joints.g_t(t_new)[s.active]
                if np.abs(gdot).max(initial=0.0) > self.atol:
                    u = u + s._schur_step(ev["M"], ev["G"], gdot)
                    self.stats_["projections"] += 1
            self.prev = (self.t, self.x, self.u, dxi, h)
            self.t, self.x, self.u, self.a, self.abar, self.lam = t_new, s.normalize(x), u, a, abar, lam
            self.stats_["steps"] += 1
            return None

    def state(self):
        return self.x.copy(), self.u.copy()

    def dense(self):
        """Cubic Hermite interpolation of the last step in the increment space: t -> (x, u)."""
        t0, x0, u0, dxi, h = self.prev
        u1 = self.u

        def f(t):
            th = (t - t0) / h
            h10, h01, h11 = th**3 - 2 * th**2 + th, -2 * th**3 + 3 * th**2, th**3 - th**2
            d10, d01, d11 = 3 * th**2 - 4 * th + 1, -6 * th**2 + 6 * th, 3 * th**2 - 2 * th
            d = h10 * h * u0 + h01 * dxi + h11 * h * u1
            v = d10 * u0 + d01 * dxi / h + d11 * u1
            return self.system.retract(x0, d), v

        return f

    def stats(self) -> dict:
        st = dict(self.stats_)
        st["integrator"] = (f"generalized-alpha (index 3, Lie group, rho_inf {self.rho:g}, "
                            + (f"fixed step {self.h_fixed:g} s" if self.fixed else "step control") + ")")
        st["rhs_evaluations"] = int(self.system.n_eval - self.n_eval0)
        st["lu_decompositions"] = st["jacobians"]
        st["step_size"] = self.h
        return st
