"""Memory estimate of factorising a 3D solid's stiffness, checked before anything is assembled.

3D fill grows much faster than 2D's (about ndof log ndof): SuperLU (MMD on A^T + A, symmetric
mode; preprocess/linalg.py) stores nnz(L + U) = C ndof^p entries on the clamped 5:1:1 bars of
``benchmarks/fe_scaling.py --model hex20|tet10`` (docs/solvers.md): tetra10 p = 1.5, C = 6.6-7.9
(1e4 to 3e5 DOFs), hexahedron20 p = 1.6, C = 3.2-3.5 (1e4 to 1e5 DOFs); the constants below are
the upper envelopes. The factorisation's peak is 9.6-10.9 bytes per stored entry (values, row
indices, SuperLU's work arrays). A slender body fills less (its separators are its
cross-sections): the estimate scales with the bounding box A >= B >= C through
s = (B C / A^2) / (1/25), s^0.22 below the 5:1:1 bar (measured 0.55 at 20:1:1) and s^0.05 above
it (1.16 for a cube). CHOLMOD and PARDISO (METIS orderings) fill less: for them the estimate is an
upper bound.
"""

from __future__ import annotations

import os

from flexsid.errors import InputError
from flexsid.limits import ENV_MEMORY, _human, _physical_memory, memory_budget

# (C, p) of nnz(L + U) = C ndof^p, the 5:1:1 bar (upper envelopes of the measured C)
FILL = {"tetra10": (8.0, 1.5), "hexahedron20": (3.6, 1.6)}
BYTES_PER_ENTRY = 11.0  # peak of the factorisation per stored entry (measured 9.6-10.9)
BAR_SHAPE = 1.0 / 25.0  # B C / A^2 of the 5:1:1 bar of the calibration
SLENDER_POWER, COMPACT_POWER = 0.22, 0.05


def fill_law(cell: str, ndof: float) -> tuple[float, float]:
    """(C, p) of the fill law for ``cell`` (meshio type); a cell not measured takes the law that
    gives the larger fill at ``ndof``."""
    if cell in FILL:
        return FILL[cell]
    return max(FILL.values(), key=lambda cp: cp[0] * float(ndof) ** cp[1])


def shape_factor(extents) -> float:
    """The fill of a body of bounding box ``extents`` (3,) [m] relative to the 5:1:1 bar's."""
    if extents is None:
        return 1.0
    a, b, c = sorted((float(e) for e in extents), reverse=True)
    if not (a > 0 and b > 0 and c > 0):
        return 1.0
    s = (b * c / a**2) / BAR_SHAPE
    return s ** (SLENDER_POWER if s < 1.0 else COMPACT_POWER)


def factor_entries(ndof: float, cell: str = "hexahedron20", extents=None) -> float:
    """Estimated stored entries of the SuperLU factor of a 3D solid's stiffness (``ndof`` DOFs)."""
    c, p = fill_law(cell, ndof)
    return c * float(ndof) ** p * shape_factor(extents)


def factor_bytes(ndof: float, cell: str = "hexahedron20", extents=None) -> float:
    """Estimated peak memory [bytes] of factorising a 3D solid's stiffness."""
    return BYTES_PER_ENTRY * factor_entries(ndof, cell, extents)


def available_memory() -> int | None:
    """Memory [bytes] a run can have now: MemAvailable of /proc/meminfo, else the physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return _physical_memory()


def check_factor_memory(ndof: float, cell: str = "hexahedron20", extents=None, *, file: str | None = None,
                        field: str | None = None, available=None) -> float:
    """Refuse (one-line InputError) a 3D solid whose stiffness factor would not fit: the estimate
    :func:`factor_bytes` against ``FLEXSID_MAX_MEMORY`` where it is set, else against
    ``available()`` (a callable returning bytes; default :func:`available_memory`). Returns the
    estimate [bytes]."""
    est = factor_bytes(ndof, cell, extents)
    c, p = fill_law(cell, ndof)
    if os.environ.get(ENV_MEMORY):
        avail, source = memory_budget(), f"limit of {ENV_MEMORY}"
    else:
        avail, source = (available or available_memory)(), "available on this machine"
    if avail is not None and not est <= avail:
        raise InputError(f"would need about {_human(est)} to factorise the stiffness of this 3D solid "
                         f"({int(ndof)} DOFs, {cell}; fill estimate {c:g} ndof^{p:g} x "
                         f"{shape_factor(extents):.2g} (shape) entries of {BYTES_PER_ENTRY:g} B, docs/solvers.md), "
                         f"above the {_human(avail)} {source} (set {ENV_MEMORY}=<bytes> to change the limit)",
                         file=file, field=field)
    return est
