"""The contract of an integration method: what :func:`mbs.dynamics.simulate` asks of one.

:class:`Integrator` is the base class (as scipy's ``OdeSolver``): it owns the status, the end time,
the options with their defaults and checks, and the statistics keys; a method provides one step, the
state, the interpolant of the last step and its counts. The table of methods is ``mbs.integrators``;
docs/mbs.md ("The integrator contract") says what a new method must provide.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from flexsid.errors import InputError, NumericalError

# the statistics every method reports (None where it does not count the thing); the JSON of a dynamic
# analysis writes them under "integrator", with simulate's simulated_s, wall_s, wall_per_simulated_s
STATS_KEYS = ("integrator", "steps", "rejected", "newton_iterations", "jacobians", "newton_failures",
              "projections", "rhs_evaluations", "lu_decompositions", "step_size", "kernel")


@dataclass(frozen=True)
class Option:
    """One option of a method: its default, a check (value -> why it is refused, None when accepted) and
    what it is, in a few words (for messages)."""

    default: object
    check: Callable[[object], str | None] | None = None
    doc: str = ""


def _is_number(v) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)


def positive(v) -> str | None:
    """A number > 0 (inf allowed)."""
    return None if _is_number(v) and v > 0 else f"must be a number > 0, got {v!r}"


def positive_integer(v) -> str | None:
    """An integer > 0."""
    return None if isinstance(v, Integral) and not isinstance(v, bool) and v > 0 else \
        f"must be an integer > 0, got {v!r}"


def boolean(v) -> str | None:
    """true or false."""
    return None if isinstance(v, (bool, np.bool_)) else f"must be true or false, got {v!r}"


def one_of(choices) -> Callable[[object], str | None]:
    """One of the strings ``choices``."""
    def check(v) -> str | None:
        return None if v in choices else f"must be one of {', '.join(map(repr, choices))}, got {v!r}"

    return check


def within(lo: float, hi: float) -> Callable[[object], str | None]:
    """A number in [lo, hi]."""
    def check(v) -> str | None:
        return None if _is_number(v) and lo <= v <= hi else f"must lie in [{lo:g}, {hi:g}], got {v}"

    return check


class Integrator:
    """One run of one integration method, stepped by :func:`mbs.dynamics.simulate`.

    A method subclasses this, sets ``name`` (its key in ``mbs.integrators.METHODS``, the system file's
    ``method``) and ``OPTIONS`` (name -> :class:`Option`), calls ``super().__init__`` first and then
    reads its settings from ``self.options``; it provides ``t`` (float, the time of the current state),
    :meth:`state`, :meth:`_step_impl`, :meth:`dense_output` and :meth:`_stats`.

    Parameters
    ----------
    system : mbs.assembly.System
        The assembled system (its index-1 form, descriptor form and projections).
    t0 : float
        Start time [s].
    x0, u0 : ndarray
        Consistent initial positions (nx) and velocities (nv), e.g. from ``mbs.statics.assemble``.
    t_end : float
        End time [s] (``t_bound``); the last step ends there.
    **options
        The method's options (``OPTIONS``); the missing ones take their defaults, None stands for
        "not given", an unknown or bad one is an :class:`InputError` naming it.
    """

    name: str = ""
    OPTIONS: Mapping[str, Option] = {}

    def __init__(self, system, t0: float, x0: np.ndarray, u0: np.ndarray, t_end: float, **options):
        self.options = self.check_options(options)
        self.system = system
        self.t_bound = float(t_end)
        self.status = "finished" if self._at_end(float(t0)) else "running"
        self.message: str | None = None

    # -- options ------------------------------------------------------------------------------------
    @classmethod
    def check_options(cls, options: Mapping, *, file: str | None = None, where: str | None = None) -> dict:
        """``options`` with the defaults filled in. An option the method does not know or a value its
        check refuses is an InputError (one line) whose field is ``<where>.<option>`` (or the option)."""
        out = {k: o.default for k, o in cls.OPTIONS.items()}
        for key, value in options.items():
            field = f"{where}.{key}" if where else key
            opt = cls.OPTIONS.get(key)
            if opt is None:
                raise InputError(f'is not an option of method = "{cls.name}" (options: '
                                 f"{', '.join(cls.OPTIONS) or 'none'})", file=file, field=field)
            if value is None:
                continue
            problem = opt.check(value) if opt.check is not None else None
            if problem:
                raise InputError(problem, file=file, field=field)
            out[key] = value
        return out

    # -- the time loop's contract -------------------------------------------------------------------
    t: float

    def _at_end(self, t: float) -> bool:
        """t has reached t_bound (to round-off: 1e-14 relative)."""
        return not t < self.t_bound - 1e-14 * max(1.0, abs(self.t_bound))

    def step(self) -> str | None:
        """Advance one accepted step; None, or the message why the method failed (then ``status`` is
        "failed": a step-size floor, a NumericalError of the system, a state that is not finite)."""
        return self._run(self._step_impl)

    def step_until(self, t_target: float) -> str | None:
        """Advance accepted steps until one reaches t_target (or t_bound): :meth:`step` for a method
        without :meth:`_advance_impl`; a compiled method takes them in one call. Returns as :meth:`step`,
        and :meth:`dense_output` covers the last step taken."""
        return self._run(lambda: self._advance_impl(t_target))

    def _advance_impl(self, t_target: float) -> str | None:
        """Steps until t_target; by default one step (the caller asks again)."""
        return self._step_impl()

    def _run(self, impl) -> str | None:
        if self.status != "running":
            raise RuntimeError(f"step() of a {self.status} integrator")
        try:
            msg = impl()
        except NumericalError as exc:  # e.g. a singular mass/constraint matrix in a right-hand side
            msg = exc.message
        if msg is None:
            x, u = self.state()
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
                msg = "the state is no longer finite"
        if msg is not None:
            self.status, self.message = "failed", msg
            return msg
        if self._at_end(self.t):
            self.status = "finished"
        return None

    def stats(self) -> dict:
        """The counts of the run so far: every key of ``STATS_KEYS`` (None where the method does not count
        it), the method's own order first."""
        own = self._stats()
        extra = set(own) - set(STATS_KEYS)
        if extra:
            raise KeyError(f"integrator {self.name!r} reports statistics outside STATS_KEYS: {sorted(extra)}")
        return {**own, **{k: None for k in STATS_KEYS if k not in own}}

    # -- what a method provides ---------------------------------------------------------------------
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current (x, u)."""
        raise NotImplementedError

    def _step_impl(self) -> str | None:
        """One accepted step from ``t``; None, or a message when the method cannot go on."""
        raise NotImplementedError

    def dense_output(self) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
        """The interpolant over the last step: t -> (x, u) for t in [t - h, t]."""
        raise NotImplementedError

    def _stats(self) -> dict:
        """The method's counts: a subset of ``STATS_KEYS``, "integrator" a description of the method."""
        raise NotImplementedError
