"""The table of integration methods (as scipy's ``solve_ivp`` METHODS): name -> :class:`Integrator` class.

The built-in methods are listed here once; :func:`register_integrator` adds another (a subclass of
``mbs.integrator_base.Integrator`` with a new ``name``), which system files can then name as
``method``. :func:`check_options` is the one check of a method's options, for the system file and
for :func:`mbs.dynamics.simulate`.
"""

from __future__ import annotations

from collections.abc import Mapping

from flexsid.errors import InputError

from .integrator_base import STATS_KEYS, Integrator, Option
from .integrator_galpha import GeneralizedAlpha
from .integrator_scipy import BDFIntegrator, DOP853Integrator, LSODAIntegrator, RadauIntegrator, RK45Integrator

__all__ = ["METHODS", "STATS_KEYS", "Integrator", "Option", "check_options", "integrator_class",
           "make_integrator", "register_integrator"]

METHODS: dict[str, type[Integrator]] = {}


def register_integrator(cls: type[Integrator]) -> type[Integrator]:
    """Add ``cls`` to :data:`METHODS` under ``cls.name`` (usable as a class decorator); a name that
    another class holds is a ValueError."""
    if not (isinstance(cls, type) and issubclass(cls, Integrator)):
        raise TypeError(f"an integrator is a subclass of mbs.integrator_base.Integrator, got {cls!r}")
    if not isinstance(cls.name, str) or not cls.name:
        raise ValueError(f"integrator class {cls.__name__} has no name")
    if METHODS.get(cls.name, cls) is not cls:
        raise ValueError(f"integrator name {cls.name!r} is taken by {METHODS[cls.name].__name__}")
    METHODS[cls.name] = cls
    return cls


for _cls in (BDFIntegrator, RadauIntegrator, LSODAIntegrator, DOP853Integrator, RK45Integrator, GeneralizedAlpha):
    register_integrator(_cls)


def integrator_class(method: str) -> type[Integrator]:
    """The class of ``method``; an unknown name is an InputError listing the known ones."""
    cls = METHODS.get(method) if isinstance(method, str) else None
    if cls is None:
        raise InputError(f"unknown integrator {method!r}; one of {', '.join(METHODS)}")
    return cls


def check_options(method: str, options: Mapping, *, file: str | None = None, where: str | None = None) -> dict:
    """The options of ``method`` with its defaults filled in, checked by the method's class. An option
    of another method is refused as belonging to it; the field of an error is ``<where>.<option>``."""
    cls = integrator_class(method)
    for key in options:
        if key not in cls.OPTIONS:
            owners = [name for name, c in METHODS.items() if key in c.OPTIONS]
            if owners:
                names = [f'"{o}"' for o in owners]
                names = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
                doc = METHODS[owners[0]].OPTIONS[key].doc
                raise InputError(f"belongs to method = {names}" + (f" ({doc})" if doc else ""),
                                 file=file, field=f"{where}.{key}" if where else key)
    return cls.check_options(options, file=file, where=where)


def make_integrator(system, method: str, t0: float, x0, u0, t_end: float, options: Mapping | None = None):
    """An integrator of ``method`` from (t0, x0, u0) to t_end with ``options`` (checked by :func:`check_options`).

    Parameters
    ----------
    system : mbs.assembly.System
        The assembled system.
    method : str
        A key of :data:`METHODS`.
    t0 : float
        Start time [s].
    x0, u0 : ndarray
        Consistent initial positions (nx) and velocities (nv).
    t_end : float
        End time [s].
    options : mapping, optional
        The method's options; the missing ones take the method's defaults.
    """
    opts = check_options(method, options or {})
    return integrator_class(method)(system, t0, x0, u0, t_end, **opts)
