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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import NumericalError


def assemble(system, t: float = 0.0, x0=None, u0=None, *, detect_redundant: bool = True):
    """A consistent initial state near (x0, u0): positions on g = 0, redundant rows switched off,
    velocities on G u + g_t = 0. Returns (x, u)."""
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
    class's bodies; of each perturbed body only its ``rows[b]`` are read (they are untouched by the others)."""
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
class StaticResult:
    x: np.ndarray
    lam: np.ndarray
    iterations: int
    load_steps: list = field(default_factory=list)
    residual: float = 0.0
    history: list = field(default_factory=list)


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

    def solve(self, x0, lam0=None, *, load_steps: int = 1, min_step: float = 1.0 / 1024, label: str = "static") -> StaticResult:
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
        return StaticResult(x, lam, total_it, steps, steps[-1]["residual"] if steps else 0.0, history)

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
    """Static equilibrium from the configuration x0 (assembled); see :class:`StaticSolver`."""
    return StaticSolver(system, t, tol=tol, maxiter=maxiter).solve(x0, lam0, load_steps=load_steps, label=label)
