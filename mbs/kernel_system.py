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

WS_NAMES = ("M", "Q", "Qbody", "R", "p", "A", "pd", "Ad", "pdd", "Add", "om", "Rbody", "MJ", "MJf", "W",
            "cols", "g", "G", "Gf", "gdot", "gddot", "Qf", "lam_full", "K", "D")


def _kernels():
    from .kernel_bodies import bodies_eval, bodies_stiffness, normalize, retract, xdot
    from .kernel_forces import forces_eval
    from .kernel_joints import joints_eval, joints_g_t
    from .kernel_markers import markers_eval
    return bodies_eval, bodies_stiffness, normalize, retract, xdot, forces_eval, joints_eval, joints_g_t, markers_eval


(_bodies_eval, _bodies_stiffness, _normalize, _retract, _xdot, _forces_eval, _joints_eval, _joints_g_t,
 _markers_eval) = _kernels()


@njit(cache=True)
def system_eval(bp, mp, jp, fp, ws, gravity, t, x, u, has_lam, load_factor, jacobian, jets, with_forces):
    """Fill the workspace ``ws`` (names :data:`WS_NAMES`) with the descriptor form at (t, x, u).

    gravity (3,) [m/s^2]; ws's ``lam_full`` (m_all,) holds the multipliers of every row (friction reads
    them when ``has_lam``); ``load_factor`` scales gravity and node loads; ``jacobian``: G, Gf and the
    marker Jacobians; ``jets``: gdot, gddot; ``with_forces``: the force elements. All rows (m_all), G
    and Gf with the dummy column nv (the caller takes the active rows and the first nv columns)."""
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

    def evaluate(self, t: float, x, u, *, jacobian: bool = True, jets: bool = True, lam=None,
                 load_factor: float = 1.0, forces: bool = True) -> dict:
        """As :meth:`mbs.assembly.System.evaluate` (keys M, Q, Qbody, g, and G, Gf, gdot, gddot as
        asked; active rows only), from the compiled kernel; copies of the workspace."""
        s = self.system
        lam_full = self.ws[WS_NAMES.index("lam_full")]
        lam_full[:] = 0.0
        if lam is not None:
            lam_full[s.active] = lam
        system_eval(self.bp, self.mp, self.jp, self.fp, self.ws, self.gravity, float(t),
                    np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float),
                    lam is not None, float(load_factor), bool(jacobian), bool(jets),
                    bool(forces and s.force_list))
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
