"""Generalized-alpha on the descriptor form (index 3), on the Lie group of the body frames.

Chung & Hulbert (1993) for constrained systems as analysed by Arnold & Brüls (2007), the rotations
updated on SO(3) (Brüls & Cardona 2010): per step Newton for the accelerations and multipliers, the
iteration matrix by coloured finite differences, step control or a fixed ``step``, numerical damping
``spectral_radius``. docs/mbs.md ("The integrator for flexible systems: generalized-alpha") has the
scheme, the Newton and step-control rules and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from flexsid.errors import InputError, NumericalError

from .integrator_base import Integrator, Option, boolean, one_of, positive, positive_integer, within
from .integrator_scipy import coordinate_scales
from .statics import StaticSolver, coloured_fd_columns


NEWTON_SHARE = 10.0  # the Newton error of a run as a share of its truncation error (see _newton_tol)
NEWTON_FLOOR = 1e-11  # an acceleration correction below this share of the largest (scaled) acceleration is round-off
# "compiled": the whole step in numba (mbs.kernel_galpha); "reference": this module's numpy steps;
# "auto": compiled where numba imports and the system packs, else reference
KERNELS = ("auto", "compiled", "reference")


class GeneralizedAlpha(Integrator):
    """One integrator object per run: ``step()`` advances one accepted step (docs/mbs.md).

    Parameters
    ----------
    system, t0, x0, u0, t_end
        As :class:`mbs.integrator_base.Integrator`.
    **options
        rtol, atol (step control and the Newton test, scaled per coordinate), max_step [s], step (fixed
        step [s]; None: step control), spectral_radius (rho_inf in [0, 1]), project (velocities onto
        G u + g_t = 0 after each step), first_step [s], newton_tol (x atol), maxiter (Newton iterations
        per try), min_step [s] (below it the run fails).
    """

    name = "generalized-alpha"
    OPTIONS = {
        "rtol": Option(1e-6, positive, "relative tolerance"),
        "atol": Option(1e-8, positive, "absolute tolerance [m, rad]"),
        "max_step": Option(np.inf, positive, "largest step [s]"),
        "step": Option(None, positive, "fixed step [s]"),
        "spectral_radius": Option(0.8, within(0.0, 1.0), "spectral radius in [0, 1]"),
        "project": Option(True, boolean, "velocity projection after each step"),
        "first_step": Option(None, positive, "first step [s]"),
        "newton_tol": Option(1.0, positive, "Newton tolerance, times atol"),
        "maxiter": Option(8, positive_integer, "Newton iterations per try"),
        "min_step": Option(1e-12, positive, "smallest step [s]"),
        "kernel": Option("auto", one_of(KERNELS), "evaluation: compiled (numba), reference (numpy) or auto"),
    }

    def __init__(self, system, t0: float, x0: np.ndarray, u0: np.ndarray, t_end: float, **options):
        super().__init__(system, t0, x0, u0, t_end, **options)
        o = self.options
        rtol, atol, max_step, step = o["rtol"], o["atol"], o["max_step"], o["step"]
        spectral_radius, project, first_step = o["spectral_radius"], o["project"], o["first_step"]
        newton_tol, maxiter, min_step = o["newton_tol"], o["maxiter"], o["min_step"]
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
        self.classes = self.rows = None  # the colouring of the reference iteration matrix, made at its first use
        self.t = float(t0)
        self.t0_run = float(t0)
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
        self.kernel = "reference"
        self._compiled = None
        system.compiled = None
        if o["kernel"] != "reference":
            self._compiled = self._compile(o["kernel"] == "compiled")
            if self._compiled is not None:
                self.kernel = "compiled"
                system.compiled = self._compiled["cs"]  # the samples' projections use it too

    # -- the compiled kernel ------------------------------------------------------------------------
    def _compile(self, required: bool):
        """The compiled step's data (mbs.kernel_galpha), or None (reference steps) where numba is
        missing or the system has something the kernel does not cover; with ``required`` that is an
        InputError instead."""
        try:
            from . import kernel_galpha as kg
            from .kernel_system import CompiledSystem
            cs = CompiledSystem(self.system)
        except (ImportError, NotImplementedError) as exc:
            if required:
                raise InputError(f"cannot be compiled here ({exc}); use kernel = \"reference\"",
                                 field="kernel") from None
            return None
        s = self.system
        fs = np.zeros(kg.N_FS)
        fs[kg.F_T], fs[kg.F_H], fs[kg.F_LU_H], fs[kg.F_TB] = self.t, self.h, 1.0, self.t_bound
        fs[kg.F_MAXSTEP], fs[kg.F_MINSTEP], fs[kg.F_RTOL], fs[kg.F_ATOL] = self.max_step, self.min_step, self.rtol, self.atol
        fs[kg.F_NTOL], fs[kg.F_AM], fs[kg.F_AF], fs[kg.F_GAMMA] = self.newton_tol, self.am, self.af, self.gamma
        fs[kg.F_BETA], fs[kg.F_C], fs[kg.F_T0] = self.beta, self.c, self.t0_run
        fs[kg.F_HFIX] = self.h_fixed if self.fixed else 0.0
        fs[kg.F_SHARE], fs[kg.F_FLOOR] = NEWTON_SHARE, NEWTON_FLOOR
        ist = np.zeros(kg.N_IS, dtype=np.int64)
        ist[kg.I_FIXED], ist[kg.I_PROJECT], ist[kg.I_MAXITER] = int(self.fixed), int(bool(self.project)), self.maxiter
        n = s.nv + s.m
        K = (cs.bp, cs.mp, cs.jp, cs.fp, cs.ws, cs.gravity, cs.active_rows())
        BF = (cs.b0, cs.bn, np.zeros((s.nv, s.m)), np.zeros((s.m, s.m)), np.zeros(s.m, dtype=np.int64))
        return {"kg": kg, "cs": cs, "K": K, "fs": fs, "ist": ist, "st": np.zeros(kg.N_ST, dtype=np.int64),
                "J": np.zeros((n, n)), "piv": np.zeros(n, dtype=np.int64), "BF": BF,
                "sx_v": np.ascontiguousarray(self.sx_v, dtype=float), "pos": np.ascontiguousarray(self._pos_of_v),
                "px": np.zeros(s.nx), "pu": np.zeros(s.nv), "pd": np.zeros(s.nv)}

    def _advance_impl(self, t_target: float) -> str | None:
        """Accepted steps until one reaches t_target: the compiled kernel's (one call per output time),
        or one reference step."""
        c = self._compiled
        if c is None:
            return self._step_impl()
        kg = c["kg"]
        while True:
            code = kg.advance(c["K"], float(t_target), c["fs"], c["ist"], c["st"], c["sx_v"], c["pos"], self.x,
                              self.u, self.a, self.abar, self.lam, c["J"], c["piv"], c["BF"], c["px"], c["pu"], c["pd"],
                              10000)
            fs = c["fs"]
            self.t, self.h = float(fs[kg.F_T]), float(fs[kg.F_H])
            if c["st"][kg.S_STEPS]:
                self.prev = (float(fs[kg.F_PT]), c["px"].copy(), c["pu"].copy(), c["pd"].copy(), float(fs[kg.F_PH]))
            if code == kg.MORE:
                continue
            if code == kg.OK:
                return None
            if code == kg.FAIL_MIN_STEP:
                return f"step size {fs[kg.F_PH]:.3g} s below the minimum {self.min_step:.3g} s"
            if code == kg.FAIL_SINGULAR:
                return "the iteration matrix of the generalized-alpha step is singular"
            return "the state is no longer finite"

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
        if self.classes is None:
            colour = StaticSolver(s, self.t0_run)
            self.classes, self.rows = colour.classes, colour.rows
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
        e_fac = h * h * abs(self.beta - 1.0 / 6.0)  # the local error estimate per unit acceleration change
        fresh = False
        best = None  # the last iterate that met the base test (``tol``), taken if the tighter one stalls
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
                if err <= tol and not self.fixed:
                    x, u, abar, dxi = self._state(a, h)  # step control: its error test bounds the step
                    return x, u, a, abar, lam, dxi, ev
                if err <= tol:
                    if err <= self._newton_tol(tol, h, kx, e_fac, a):
                        x, u, abar, dxi = self._state(a, h)
                        return x, u, a, abar, lam, dxi, ev
                    best = (a.copy(), lam.copy(), ev)
                if prev is not None and err > 0.5 * prev and not fresh:
                    if best is not None:
                        break  # the tighter test stalls: the base test's iterate below
                    break  # slow: a new iteration matrix
                if prev is not None and err > 2.0 * prev:
                    break  # diverging
                prev = err
                r, ev = self._residual(t_new, a, lam, h)
            if best is not None:
                a, lam, ev = best
                x, u, abar, dxi = self._state(a, h)
                return x, u, a, abar, lam, dxi, ev
            if fresh and attempt == 1:
                break
        self.stats_["newton_failures"] += 1
        return None

    def _newton_tol(self, tol: float, h: float, kx: float, e_fac: float, a: np.ndarray) -> float:
        """The Newton test of a fixed step [scaled position units]: ``tol`` (newton_tol x atol),
        tightened so that the Newton error stays below the step's truncation error as the step
        shrinks (with step control the error test chooses h and ``tol`` alone is used; an iterate that
        meets ``tol`` but stalls before the tighter test is taken, so the tightening never fails a step).

        An acceleration error da left by Newton moves the velocity by about h da at each step and the
        position by T^2 da / 2 over the run (T the time to integrate); the truncation error of the run
        is about T e_loc / h with e_loc = h^2 |beta - 1/6| |a_new - a| the local error estimate. Asking
        T^2 da / 2 <= NEWTON_SHARE T e_loc / h, i.e. kx da <= 2 NEWTON_SHARE kx e_loc / (T h), makes the
        Newton error shrink with the step like the truncation error (second order) instead of
        growing like 1 / h^2 at a fixed position tolerance; a floor at the round-off of the
        accelerations (NEWTON_FLOOR of the largest) keeps Newton able to converge. NEWTON_SHARE = 10:
        the T^2 da / 2 bound is pessimistic (measured on the 8-mode pendulum: at h = 1 ms the test
        costs 0.25 Newton iterations per step more than the fixed one, and the tip moves 2e-9 m)."""
        span = max(self.t_bound - self.t0_run, h)
        e_loc = e_fac * float(np.abs((a - self.a) * self.sx_v).max(initial=0.0))
        floor = kx * NEWTON_FLOOR * max(1.0, float(np.abs(a * self.sx_v).max(initial=0.0)))
        return min(tol, max(2.0 * NEWTON_SHARE * kx * e_loc / (span * h), floor))

    def _error(self, a_new: np.ndarray, h: float, x_new: np.ndarray) -> float:
        e = h * h * abs(self.beta - 1.0 / 6.0) * (a_new - self.a)
        pos = self._pos_of_v
        # reference sizes in scaled units: |r|, |q| d_k; 1 for rotations
        ref = np.where(pos >= 0, np.abs(x_new[np.maximum(pos, 0)]) * self.sx_v, 1.0)
        w = self.atol + self.rtol * ref
        return float(np.sqrt(np.mean((e * self.sx_v / w) ** 2)))

    # ------------------------------------------------------------------------------------------
    def _step_impl(self) -> str | None:
        """One accepted step; None, or a message when the step size falls below min_step."""
        if self._compiled is not None:
            return self._advance_impl(self.t)
        s = self.system
        while True:
            h = min(self.h, self.max_step, self.t_bound - self.t)
            last = h < self.h * (1.0 - 1e-12)  # the step shortened to end at t_end
            if h < self.min_step:
                if self.t_bound - self.t < self.min_step:
                    h = self.t_bound - self.t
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
                    u = s.project_velocities(t_new, x, u, ev={"M": ev["M"], "G": ev["G"], "gdot": gdot})
                    self.stats_["projections"] += 1
            self.prev = (self.t, self.x, self.u, dxi, h)
            self.t, self.x, self.u, self.a, self.abar, self.lam = t_new, s.normalize(x), u, a, abar, lam
            self.stats_["steps"] += 1
            return None

    def state(self):
        return self.x.copy(), self.u.copy()

    def dense_output(self):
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

    def _stats(self) -> dict:
        st = dict(self.stats_)
        c = self._compiled
        if c is not None:
            kg, cs = c["kg"], c["st"]
            for key, i in (("steps", kg.S_STEPS), ("rejected", kg.S_REJECTED), ("newton_iterations", kg.S_NEWTON),
                           ("jacobians", kg.S_JACOBIANS), ("newton_failures", kg.S_FAILURES),
                           ("projections", kg.S_PROJECTIONS)):
                st[key] = int(cs[i])
            fd = int(cs[kg.S_FD])
            matrix = "analytic iteration matrix" + (f", {fd} by finite differences" if fd else "")
        st["integrator"] = (f"generalized-alpha (index 3, Lie group, rho_inf {self.rho:g}, "
                            + (f"fixed step {self.h_fixed:g} s" if self.fixed else "step control")
                            + (f", compiled, {matrix})" if c is not None else ")"))
        st["rhs_evaluations"] = int(self.system.n_eval - self.n_eval0) + (int(c["st"][c["kg"].S_EVALS]) if c else 0)
        st["lu_decompositions"] = st["jacobians"]
        st["kernel"] = self.kernel
        st["step_size"] = self.h
        return st
