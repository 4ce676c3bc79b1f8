"""The compiled evaluation of a whole system: bodies, markers, force elements and joints in one call.

:class:`CompiledSystem` packs an :class:`mbs.assembly.System` into flat arrays once (the packs of
``mbs.kernel_bodies``, ``mbs.kernel_markers``, ``mbs.kernel_joints``, ``mbs.kernel_forces``) and
evaluates the descriptor form with numba-compiled loops: the same M (nv, nv), Q (nv,), g, G, Gf
(m, nv), gdot and gddot as :meth:`mbs.assembly.System.evaluate` to round-off
(tests/test_kernel_system.py), in the same order of operations (bodies, markers, force elements,
joints). :func:`system_eval` is the compiled entry that the compiled generalized-alpha step
(``mbs.kernel_galpha``) calls inside its Newton loop; the workspace tuple ``ws`` holds every array
it fills, allocated once per system. docs/mbs.md, "The compiled kernel".
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flexsid.errors import NumericalError

from .kernel_bodies import bodies_eval as _bodies_eval
from .kernel_bodies import bodies_stiffness as _bodies_stiffness  # noqa: F401 (for kernel_galpha)
from .kernel_bodies import normalize as _normalize
from .kernel_bodies import retract as _retract
from .kernel_forces import forces_eval as _forces_eval
from .kernel_joints import joints_eval as _joints_eval
from .kernel_joints import joints_g_t as _joints_g_t  # noqa: F401 (for kernel_galpha)
from .kernel_linalg import block_schur_step
from .kernel_markers import markers_eval as _markers_eval

WS_NAMES = ("M", "Q", "Qbody", "R", "p", "A", "pd", "Ad", "pdd", "Add", "om", "Rbody", "MJ", "MJf", "W",
            "cols", "g", "G", "Gf", "gdot", "gddot", "Qf", "lam_full", "K", "D")


@njit(cache=True, error_model="numpy")
def system_eval(bp, mp, jp, fp, ws, gravity, t, x, u, opts):
    """Fill the workspace ``ws`` (names :data:`WS_NAMES`) with the descriptor form at (t, x, u).

    gravity (3,) [m/s^2]; ``opts`` (5,) float: [has_lam, load_factor, jacobian, jets, with_forces]
    (:func:`eval_options`; flags as numbers, not as arguments, so that numba compiles one version
    instead of one per combination of literal flags at the call sites): ws's ``lam_full`` (m_all,)
    holds the multipliers of every row (friction reads them when has_lam); load_factor scales gravity
    and node loads; jacobian: G, Gf and the marker Jacobians; jets: gdot, gddot; with_forces: the force
    elements. All rows (m_all), G and Gf with the dummy column nv (the caller takes the active rows and
    the first nv columns)."""
    has_lam = opts[0] != 0.0
    load_factor = opts[1]
    jacobian = opts[2] != 0.0
    jets = opts[3] != 0.0
    with_forces = opts[4] != 0.0
    (M, Q, Qb, R, p, A, pd, Ad, pdd, Add, om, Rbody, MJ, MJf, W, cols, g, G, Gf, gdot, gddot, Qf, lam_full,
     K, D) = ws
    nv = Q.shape[0]
    M[:] = 0.0
    Q[:] = 0.0
    _bodies_eval(bp, x, u, gravity, load_factor, M, Q, R)
    Qb[:] = Q
    p[:] = 0.0
    A[:] = 0.0
    pd[:] = 0.0
    Ad[:] = 0.0
    pdd[:] = 0.0
    Add[:] = 0.0
    om[:] = 0.0
    Rbody[:] = 0.0
    mj = jacobian or with_forces
    if mj:
        MJ[:] = 0.0
        MJf[:] = 0.0
        W[:] = 0.0
    _markers_eval(mp, x, u, R, mj, p, A, pd, Ad, pdd, Add, om, Rbody, MJ, MJf, W)
    if with_forces:
        Qf[:] = 0.0
        _forces_eval(fp, p, A, pd, om, Rbody, W, cols, lam_full, has_lam, load_factor, Qf)
        for i in range(nv):
            Q[i] += Qf[i]
    g[:] = 0.0
    if jacobian:
        G[:] = 0.0
        Gf[:] = 0.0
    if jets:
        gdot[:] = 0.0
        gddot[:] = 0.0
    _joints_eval(jp, t, p, A, pd, Ad, pdd, Add, MJ, MJf, cols, nv, jacobian, jets, g, G, Gf, gdot, gddot)


@njit(cache=True, error_model="numpy", inline="always")
def project_positions_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, x, tol, maxiter, xout, gout):
    """``System.project_positions`` compiled: x moved onto g(x, t) = 0 into xout by M-metric
    minimum-norm Gauss-Newton steps (the same rule, regularisation and step damping). Returns the
    iterations taken, or -1 when |g| > tol after ``maxiter`` (gout: the active rows of the last g)."""
    M, g, G = ws[0], ws[16], ws[17]
    nv = M.shape[0]
    m = act.shape[0]
    xout[:] = x
    _normalize(bp, xout)
    if m == 0:
        return 0
    u0 = np.zeros(nv)
    d = np.empty(nv)
    xn = np.empty_like(x)
    Mr = np.empty((nv, nv))
    Ga = np.empty((m, nv))
    opts = eval_options(False, 1.0, True, False, False)
    for it in range(maxiter):
        system_eval(bp, mp, jp, fp, ws, gravity, t, xout, u0, opts)
        err = 0.0
        for k in range(m):
            gout[k] = g[act[k]]
            err = max(err, abs(gout[k]))
        if err <= tol:
            return it
        dmax = 1.0
        for i in range(nv):
            dmax = max(dmax, abs(M[i, i]))
        for i in range(nv):
            for j in range(nv):
                Mr[i, j] = M[i, j]
            Mr[i, i] += 1e-12 * dmax
        for k in range(m):
            for j in range(nv):
                Ga[k, j] = G[act[k], j]
        block_schur_step(Mr, Ga, gout, d, b0, bn)
        scale = 0.0
        for i in range(nv):
            scale = max(scale, abs(d[i]))
        if scale > 0.5:
            for i in range(nv):
                d[i] *= 0.5 / scale
        _retract(bp, xout, d, xn)
        xout[:] = xn
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def project_velocities_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, x, u, uout):
    """``System.project_velocities`` compiled: uout = u moved onto G u + g_t = 0 (M-metric)."""
    M, G, gdot = ws[0], ws[17], ws[19]
    nv = M.shape[0]
    m = act.shape[0]
    uout[:] = u
    if m == 0:
        return
    system_eval(bp, mp, jp, fp, ws, gravity, t, x, u, eval_options(False, 1.0, True, True, False))
    Ga = np.empty((m, nv))
    r = np.empty(m)
    for k in range(m):
        r[k] = gdot[act[k]]
        for j in range(nv):
            Ga[k, j] = G[act[k], j]
    d = np.empty(nv)
    block_schur_step(M, Ga, r, d, b0, bn)
    for i in range(nv):
        uout[i] += d[i]


@njit(cache=True, error_model="numpy")
def sample_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, mode, t, x, u, tol, maxiter, xout, uout, info, gout):
    """The one Python entry of the projections (one compiled library, so that the evaluation kernels are
    linked and optimised once more, not once per entry): ``mode`` 1: :func:`project_positions_kernel`
    into xout (info[1] its return value, gout the last g); 2: :func:`project_velocities_kernel` at x
    into uout; 3: a sample, both (x, u unchanged where the positions do not converge), info[0] =
    max |g| at x, info[1] = the evaluations made."""
    m = act.shape[0]
    if mode == 1:
        info[1] = project_positions_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, x, tol, maxiter, xout, gout)
        return
    if mode == 2:
        project_velocities_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, x, u, uout)
        return
    # max |g| at x itself: the first iteration of the projection measures it
    it = project_positions_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, x, tol, 1, xout, gout)
    g0 = 0.0
    for k in range(m):
        g0 = max(g0, abs(gout[k]))
    info[0] = g0
    if it < 0 and maxiter > 1:
        it = project_positions_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, xout, tol, maxiter - 1, xout, gout)
        info[1] = maxiter if it < 0 else it + 2
    else:
        info[1] = 1
    if it < 0:
        xout[:] = x
        _normalize(bp, xout)
        uout[:] = u
        return
    project_velocities_kernel(bp, mp, jp, fp, ws, gravity, act, b0, bn, t, xout, u, uout)
    info[1] += 1


@njit(cache=True, error_model="numpy", inline="always")
def eval_options(has_lam, load_factor, jacobian, jets, with_forces):
    """The ``opts`` array of :func:`system_eval`."""
    o = np.empty(5)
    o[0] = 1.0 if has_lam else 0.0
    o[1] = load_factor
    o[2] = 1.0 if jacobian else 0.0
    o[3] = 1.0 if jets else 0.0
    o[4] = 1.0 if with_forces else 0.0
    return o


class CompiledSystem:
    """An :class:`mbs.assembly.System` packed for the compiled kernel (see the module docstring).

    Parameters
    ----------
    system : mbs.assembly.System
        The assembled system; its active rows are read at each call (``detect_redundancy`` may change
        them).
    """

    def __init__(self, system):
        from .kernel_bodies import pack_bodies
        from .kernel_forces import pack_forces
        from .kernel_joints import pack_joints
        from .kernel_markers import pack_markers

        self.system = system
        self.bp = pack_bodies(system)
        self.mp = pack_markers(system)
        self.jp = pack_joints(system)
        self.fp = pack_forces(system)
        self.gravity = np.ascontiguousarray(system.gravity, dtype=float)
        # the bodies' velocity blocks (first index, size): M is block diagonal in them
        self.b0 = np.array([iv[0] for iv in system.iv], dtype=np.int64).reshape(-1)
        self.bn = np.array([len(iv) for iv in system.iv], dtype=np.int64).reshape(-1)
        nv, nM, m = system.nv, system.markers.nM, system.m_all
        nvmax, nb = system.markers.nvmax, len(system.bodies)
        self.ws = (np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv), np.zeros((nb, 3, 3)), np.zeros((nM, 3)),
                   np.zeros((nM, 3, 3)), np.zeros((nM, 3)), np.zeros((nM, 3, 3)), np.zeros((nM, 3)),
                   np.zeros((nM, 3, 3)), np.zeros((nM, 3)), np.zeros((nM, 3, 3)), np.zeros((nM, 12, nvmax)),
                   np.zeros((nM, 12, nvmax)), np.zeros((nM, 6, nvmax)),
                   np.ascontiguousarray(system.markers.cols, dtype=np.int64).reshape(nM, nvmax),
                   np.zeros(m), np.zeros((m, nv + 1)), np.zeros((m, nv + 1)), np.zeros(m), np.zeros(m),
                   np.zeros(nv + 1), np.zeros(m), np.zeros((nv, nv)), np.zeros((nv, nv)))

    def active_rows(self) -> np.ndarray:
        return np.flatnonzero(self.system.active).astype(np.int64)

    def project_positions(self, t: float, x, tol: float = 1e-12, maxiter: int = 50,
                          what: str = "positions") -> np.ndarray:
        """As :meth:`mbs.assembly.System.project_positions`, compiled (the same NumericalError)."""
        s = self.system
        xout = np.empty(s.nx)
        gout = np.zeros(s.m)
        info = np.zeros(2)
        sample_kernel(self.bp, self.mp, self.jp, self.fp, self.ws, self.gravity, self.active_rows(), self.b0, self.bn,
                      1, float(t), np.ascontiguousarray(x, dtype=float), np.zeros(s.nv), float(tol), int(maxiter), xout,
                      np.empty(s.nv), info, gout)
        it = int(info[1])
        s.n_eval += maxiter if it < 0 else it + 1
        if it < 0:
            err = float(np.abs(gout).max(initial=0.0))
            raise NumericalError(f"system {s.name}: cannot assemble the {what} at t = {t:.6g}: constraint "
                                 f"violation {err:.3e} after {maxiter} iterations (largest: "
                                 f"{s.row_labels()[int(np.argmax(np.abs(gout)))]})")
        return xout

    def sample(self, t: float, x, u, tol: float = 1e-13, maxiter: int = 5):
        """A sample of a run in one call: (x, u) projected onto the constraints (positions to ``tol``,
        then velocities; where the positions do not converge in ``maxiter``, x and u as given, as
        ``mbs.dynamics.simulate`` does) and max |g| at x itself."""
        s = self.system
        xout = np.empty(s.nx)
        uout = np.empty(s.nv)
        info = np.zeros(2)
        sample_kernel(self.bp, self.mp, self.jp, self.fp, self.ws, self.gravity, self.active_rows(), self.b0, self.bn,
                      3, float(t), np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float),
                      float(tol), int(maxiter), xout, uout, info, np.zeros(s.m))
        s.n_eval += int(info[1]) + 1
        return xout, uout, float(info[0])

    def project_velocities(self, t: float, x, u) -> np.ndarray:
        """As :meth:`mbs.assembly.System.project_velocities` without ``ev``, compiled."""
        s = self.system
        uout = np.empty(s.nv)
        sample_kernel(self.bp, self.mp, self.jp, self.fp, self.ws, self.gravity, self.active_rows(), self.b0, self.bn,
                      2, float(t), np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), 0.0, 0,
                      np.empty(s.nx), uout, np.zeros(2), np.zeros(s.m))
        s.n_eval += 1
        return uout

    def evaluate(self, t: float, x, u, *, jacobian: bool = True, jets: bool = True, lam=None,
                 load_factor: float = 1.0, forces: bool = True) -> dict:
        """As :meth:`mbs.assembly.System.evaluate` (keys M, Q, Qbody, g, and G, Gf, gdot, gddot as
        asked; active rows only), from the compiled kernel; copies of the workspace."""
        s = self.system
        lam_full = self.ws[WS_NAMES.index("lam_full")]
        lam_full[:] = 0.0
        if lam is not None:
            lam_full[s.active] = lam
        opts = np.array([float(lam is not None), float(load_factor), float(bool(jacobian)), float(bool(jets)),
                         float(bool(forces and s.force_list))])
        system_eval(self.bp, self.mp, self.jp, self.fp, self.ws, self.gravity, float(t),
                    np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), opts)
        w = dict(zip(WS_NAMES, self.ws))
        a = s.active
        nv = s.nv
        out = {"M": w["M"].copy(), "Q": w["Q"].copy(), "Qbody": w["Qbody"].copy(), "g": w["g"][a].copy()}
        if jacobian:
            out["G"] = w["G"][a, :nv].copy()
            out["Gf"] = w["Gf"][a, :nv].copy()
        if jets:
            out["gdot"] = w["gdot"][a].copy()
            out["gddot"] = w["gddot"][a].copy()
        return out
