"""Dynamics from an initial state: :func:`simulate` steps one integration method to t_end and samples it.

It starts from a consistent state (``mbs.statics.assemble`` makes one), steps the method of
``mbs.integrators.METHODS`` through the contract of ``mbs.integrator_base.Integrator``, and samples
the state at the output times from the method's interpolant, each sample projected onto the
constraints (for reporting only) with its multipliers from the index-1 system, so reactions are time
series too. docs/mbs.md compares the methods (measured) and says why BDF is the default.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from flexsid.console import progress as console_progress
from flexsid.console import progress_enabled
from flexsid.errors import InputError, NumericalError
from flexsid.limits import check_count

from .integrators import make_integrator


class IntegrationFailed(NumericalError):
    """A dynamic run that stopped (step-size floor, non-finite state); ``partial`` holds what was computed."""

    def __init__(self, message: str, partial: DynamicResult):
        super().__init__(message)
        self.partial = partial


def _largest_state(system, x, u, n: int = 3) -> str:
    """The largest entries of the state, named, for an error message."""
    try:
        labels = list(system.dof_labels())
    except Exception:  # labels are a courtesy of the message
        labels = []
    vals = np.concatenate([np.asarray(u, dtype=float)])
    if len(labels) != vals.size:
        labels = [f"v[{i}]" for i in range(vals.size)]
    mag = np.where(np.isfinite(vals), np.abs(vals), np.inf)
    idx = np.argsort(-mag)[:n]
    xs = np.asarray(x, dtype=float)
    bad = "" if np.all(np.isfinite(xs)) else f", {int(np.sum(~np.isfinite(xs)))} coordinates not finite"
    return "largest velocities " + ", ".join(f"{labels[i]} = {vals[i]:.3g}" for i in idx) + bad


@dataclass
class DynamicResult:
    t: np.ndarray  # (nt,)
    x: np.ndarray  # (nt, nx)
    u: np.ndarray  # (nt, nv)
    lam: np.ndarray  # (nt, m)
    stats: dict = field(default_factory=dict)
    wall_s: float = 0.0
    constraint_violation: np.ndarray | None = None  # (nt,) max |g| of the raw integrator state


@dataclass(frozen=True)
class Sampling:
    """Where :func:`simulate` samples the run and what it does at each sample.

    Parameters
    ----------
    step : float, optional
        Output step [s]; None: (t_end - t0) / 200. The samples are t0, t0 + step, ... and t_end.
    times : array_like, optional
        The output times [s] instead (ascending, within [t0, t_end]).
    multipliers : bool
        Recompute the multipliers (reactions) at each sample from the index-1 system.
    stop : callable, optional
        ``stop(t, x, u) -> bool``, called at each sample; True ends the run there (e.g. at rest).
    progress : bool, optional
        A bar of simulated time (``flexsid.console.progress``): None = on a terminal and not with
        ``-q``, False = off, True = on.
    """

    step: float | None = None
    times: np.ndarray | None = None
    multipliers: bool = True
    stop: Callable[[float, np.ndarray, np.ndarray], bool] | None = None
    progress: bool | None = None


def simulate(system, t_end: float, *, t0: float = 0.0, x0=None, u0=None, method: str = "BDF",
             options: Mapping | None = None, sampling: Sampling | None = None) -> DynamicResult:
    """Integrate from (t0, x0, u0) to t_end with ``method`` and sample the run.

    Parameters
    ----------
    system : mbs.assembly.System
        The assembled system.
    t_end : float
        End time [s].
    t0 : float
        Start time [s].
    x0, u0 : ndarray, optional
        Consistent initial positions and velocities; None: the system's ``x0()``, ``u0()``.
    method : str
        A key of ``mbs.integrators.METHODS`` (BDF, Radau, LSODA, DOP853, RK45, generalized-alpha, or a
        registered one).
    options : mapping, optional
        The method's options (its ``OPTIONS``, e.g. rtol, atol, max_step, step, spectral_radius),
        checked by the method: an unknown or bad one is an InputError naming it. ``project`` (default
        True) also projects the samples.
    sampling : Sampling, optional
        Output times, multipliers, stop condition, progress bar (:class:`Sampling`).

    A failed step raises :class:`IntegrationFailed`; a Ctrl-C (KeyboardInterrupt, also SIGTERM as raised
    by the command line) propagates with ``exc.partial``: the samples up to there, as for
    :class:`IntegrationFailed`. The sample count is checked against ``flexsid.limits``.
    """
    sampling = sampling or Sampling()
    options = dict(options or {})
    output_step, output_times, multipliers = sampling.step, sampling.times, sampling.multipliers
    stop, progress = sampling.stop, sampling.progress
    project = options.get("project", True)
    project = True if project is None else project
    x0 = system.x0() if x0 is None else np.asarray(x0, dtype=float)
    u0 = system.u0() if u0 is None else np.asarray(u0, dtype=float)
    if output_times is None:
        dt_out = output_step if output_step else (t_end - t0) / 200.0
        if not dt_out > 0:
            raise InputError(f"t_end = {t_end!r} s is below the time resolution at t0 = {t0!r} s", field="t_end")
        check_count((t_end - t0) / dt_out + 2, "output_samples", field="output_step")
        n = int(np.floor((t_end - t0) / dt_out + 1e-9))
        output_times = t0 + dt_out * np.arange(n + 1)
        if output_times[-1] < t_end - 1e-12 * max(1.0, abs(t_end)):
            output_times = np.append(output_times, t_end)
    ts_out = np.asarray(output_times, dtype=float)
    integ = make_integrator(system, method, t0, x0, u0, t_end, options)
    bar = None
    if progress_enabled() if progress is None else bool(progress):  # None: on a terminal, not with -q
        bar = console_progress(total=float(t_end - t0), unit="s(sim)", desc=f"{system.name}", enabled=True,
                               bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
    T, X, U, L, V = [], [], [], [], []
    wall0 = time.perf_counter()

    fast = getattr(system, "compiled", None) if project and system.m else None

    def sample(t, x, u, raw_violation):
        """Append the sample at t (projected); returns the raw violation recorded with it (None given:
        |g| at x itself, which the compiled projection measures in its first iteration)."""
        x = system.normalize(x)
        xs, us = x, u
        if fast is not None:
            xs, us, g0 = fast.sample(t, x, u, tol=1e-13, maxiter=5)
            if raw_violation is None:
                raw_violation = g0
        elif project and system.m:
            try:
                xs = system.project_positions(t, x, tol=1e-13, maxiter=5)
                us = system.project_velocities(t, xs, u)
            except NumericalError:
                xs, us = x, u
        lam = np.zeros(system.m)
        if multipliers and system.m:
            _, lam, _ = system.accelerations(t, xs, us)
        T.append(t)
        X.append(xs)
        U.append(us)
        L.append(lam)
        V.append(raw_violation)
        return raw_violation

    def violation(t, x):
        if not system.m:
            return 0.0
        return float(np.abs(system.evaluate_core(t, system.normalize(x), np.zeros(system.nv), jacobian=False,
                                            jets=False, forces=False)["g"]).max(initial=0.0))

    def partial():
        n = min(len(T), len(X), len(U), len(L), len(V))  # an interrupt may fall between the appends
        st = integ.stats()
        st["simulated_s"] = float(T[n - 1] - t0) if n else 0.0
        st["wall_s"] = time.perf_counter() - wall0
        return DynamicResult(np.array(T[:n], dtype=float), np.array(X[:n], dtype=float).reshape(n, len(x0)),
                             np.array(U[:n], dtype=float).reshape(n, len(u0)),
                             np.array(L[:n], dtype=float).reshape(n, system.m), st, st["wall_s"],
                             np.array(V[:n], dtype=float))

    try:
        k = 0
        while k < len(ts_out) and ts_out[k] <= t0 + 1e-14:
            sample(t0, x0, u0, None if fast is not None else violation(t0, x0))
            k += 1
        t_prev = t0
        stopped = False
        while integ.status == "running" and not stopped:
            msg = integ.step_until(float(ts_out[k]) if k < len(ts_out) else integ.t_bound)
            if msg is not None:
                if bar is not None:
                    bar.close()
                x, u = integ.state()
                raise IntegrationFailed(
                    f"system {system.name}: integration failed at t = {integ.t:.6g} s ({msg}); state there: "
                    f"{_largest_state(system, x, u)}; the {len(T)} samples up to t = {T[-1] if T else t0:.6g} s are kept; "
                    "try a smaller rtol/atol or max_step, or another integrator", partial())
            t_now = integ.t
            if k < len(ts_out) and ts_out[k] <= t_now + 1e-14:
                dense = integ.dense_output()
                xr, ur = integ.state()
                viol = None if fast is not None else violation(t_now, xr)
                while k < len(ts_out) and ts_out[k] <= t_now + 1e-14:
                    tk = ts_out[k]
                    if abs(tk - t_now) <= 1e-14 * max(1.0, abs(t_now)):
                        xk, uk = xr, ur
                    else:
                        xk, uk = dense(tk)
                        if viol is None:
                            viol = violation(t_now, xr)
                    viol = sample(tk, xk, uk, viol)
                    k += 1
                    if stop is not None and stop(T[-1], X[-1], U[-1]):
                        stopped = True
                        break
            if bar is not None:
                bar.update(t_now - t_prev)
            t_prev = t_now
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - wall0
        st = integ.stats()
        st["simulated_s"] = float(T[-1] - t0) if T else 0.0
        st["wall_s"] = wall
        st["wall_per_simulated_s"] = wall / max(st["simulated_s"], 1e-300)
        return DynamicResult(np.array(T), np.array(X), np.array(U), np.array(L).reshape(len(T), -1), st, wall,
                             np.array(V))
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
        exc.partial = partial()
        raise
