"""Memory estimate of factorising a 3D solid's stiffness, checked before anything is assembled.

3D fill grows much faster than 2D's (about ndof log ndof). The estimate is per backend
(preprocess/linalg.py): stored factor entries C ndof^p on the clamped 5:1:1 bars of
``benchmarks/fe_scaling.py --solid hex20|tet10``, times the factorisation's peak bytes per entry;
the constants in ``FILL`` are the upper envelopes of the measured C.

- SuperLU (MMD on A^T + A, symmetric mode), nnz(L + U) (docs/solvers.md): tetra10 p = 1.5,
  C = 6.6-7.9 (1e4 to 3e5 DOFs), hexahedron20 p = 1.6, C = 3.2-3.5 (1e4 to 1e5 DOFs); the
  factorisation's peak 9.6-10.9 bytes per entry (values, row indices, SuperLU's work arrays).
- PARDISO (MKL, METIS nested dissection), nnz(L) as MKL reports it in iparm(18): hexahedron20
  p = 1.41, C = 8.73-8.87; tetra10 p = 1.42, C = 5.77-5.80 (9.7e3, 2.5e4-3.0e4, 9.1e4-9.7e4
  DOFs); peak 11.4-15.2 bytes per entry from 3e4 DOFs (22 at 1e4 tetra10: MKL's fixed 20 MB).
- CHOLMOD (scikit-sparse 0.4.16, its default ordering), nnz(L): hexahedron20 p = 1.43,
  C = 6.68-6.80; tetra10 p = 1.45, C = 4.02-4.07; peak 10.9-14.2 bytes per entry.

At 3e5 DOFs PARDISO's estimate is 0.33x (hexahedron20) and 0.40x (tetra10) SuperLU's, CHOLMOD's
0.29x and 0.36x. Reproduce (one thread; one JSON line per run, the fits last)::

    MKL_NUM_THREADS=1 python benchmarks/factor_fill.py --solid hex20,tet10 --sizes 1e4,3e4,1e5 \
        --backends pardiso,cholmod,superlu

The estimate is for the backend that will factorise: ``backend`` where given, else the one
linalg's "auto" takes here (:func:`estimate_backend`: the first installed of AUTO_ORDER; with
SuperLU only, the plain install, SuperLU's law). A slender body fills less (its separators are its
cross-sections): the estimate scales with the bounding box A >= B >= C through
s = (B C / A^2) / (1/25), s^0.22 below the 5:1:1 bar (measured 0.55 at 20:1:1, SuperLU) and
s^0.05 above it (1.16 for a cube), for every backend (measured with SuperLU only).
"""

from __future__ import annotations

import os

from flexsid.errors import InputError
from flexsid.limits import ENV_MEMORY, _human, _physical_memory, memory_budget

# (C, p) of the stored factor entries C ndof^p on the 5:1:1 bar per backend (preprocess.linalg) and
# cell, the upper envelopes of the measured C (docstring above)
FILL = {"superlu": {"tetra10": (8.0, 1.5), "hexahedron20": (3.6, 1.6)},
        "pardiso": {"tetra10": (6.0, 1.42), "hexahedron20": (9.0, 1.41)},
        "cholmod": {"tetra10": (4.2, 1.45), "hexahedron20": (7.0, 1.43)}}
# peak of the factorisation per stored entry [B] (measured: superlu 9.6-10.9, pardiso 11.4-15.2,
# cholmod 10.9-14.2; from 3e4 DOFs, where the libraries' fixed 20 MB no longer count)
BYTES_PER_ENTRY = {"superlu": 11.0, "pardiso": 16.0, "cholmod": 14.0}
BAR_SHAPE = 1.0 / 25.0  # B C / A^2 of the 5:1:1 bar of the calibration
SLENDER_POWER, COMPACT_POWER = 0.22, 0.05


def estimate_backend(backend: str | None = None) -> str:
    """The concrete backend an estimate is for: ``backend`` itself, or for None / "auto" the one
    preprocess.linalg's "auto" takes here (the first installed of AUTO_ORDER)."""
    from . import linalg

    if backend in (None, "auto"):
        return linalg.available_backends()[0]
    if backend not in FILL:
        raise ValueError(f"backend must be one of {linalg.BACKENDS}")
    return backend


def fill_law(cell: str, ndof: float, backend: str | None = None) -> tuple[float, float]:
    """(C, p) of the fill law of ``backend`` (:func:`estimate_backend`) for ``cell`` (meshio type);
    a cell not measured takes the law that gives the larger fill at ``ndof``."""
    laws = FILL[estimate_backend(backend)]
    if cell in laws:
        return laws[cell]
    return max(laws.values(), key=lambda cp: cp[0] * float(ndof) ** cp[1])


def shape_factor(extents) -> float:
    """The fill of a body of bounding box ``extents`` (3,) [m] relative to the 5:1:1 bar's."""
    if extents is None:
        return 1.0
    a, b, c = sorted((float(e) for e in extents), reverse=True)
    if not (a > 0 and b > 0 and c > 0):
        return 1.0
    s = (b * c / a**2) / BAR_SHAPE
    return s ** (SLENDER_POWER if s < 1.0 else COMPACT_POWER)


def factor_entries(ndof: float, cell: str = "hexahedron20", extents=None, backend: str | None = None) -> float:
    """Estimated stored entries of the factor of a 3D solid's stiffness (``ndof`` DOFs) by
    ``backend`` (:func:`estimate_backend`: None or "auto" is the one linalg's "auto" takes)."""
    c, p = fill_law(cell, ndof, backend)
    return c * float(ndof) ** p * shape_factor(extents)


def factor_bytes(ndof: float, cell: str = "hexahedron20", extents=None, backend: str | None = None) -> float:
    """Estimated peak memory [bytes] of factorising a 3D solid's stiffness with ``backend``."""
    backend = estimate_backend(backend)
    return BYTES_PER_ENTRY[backend] * factor_entries(ndof, cell, extents, backend)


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
                        field: str | None = None, available=None, backend: str | None = None) -> float:
    """Refuse (one-line InputError) a 3D solid whose stiffness factor would not fit: the estimate
    :func:`factor_bytes` for ``backend`` (default: the one linalg's "auto" takes) against
    ``FLEXSID_MAX_MEMORY`` where it is set, else against ``available()`` (a callable returning
    bytes; default :func:`available_memory`). Returns the estimate [bytes]."""
    backend = estimate_backend(backend)
    est = factor_bytes(ndof, cell, extents, backend)
    c, p = fill_law(cell, ndof, backend)
    if os.environ.get(ENV_MEMORY):
        avail, source = memory_budget(), f"limit of {ENV_MEMORY}"
    else:
        avail, source = (available or available_memory)(), "available on this machine"
    if avail is not None and not est <= avail:
        raise InputError(f"would need about {_human(est)} to factorise the stiffness of this 3D solid "
                         f"({int(ndof)} DOFs, {cell}; {backend} fill estimate {c:g} ndof^{p:g} x "
                         f"{shape_factor(extents):.2g} (shape) entries of {BYTES_PER_ENTRY[backend]:g} B, "
                         f"docs/solvers.md), "
                         f"above the {_human(avail)} {source} (set {ENV_MEMORY}=<bytes> to change the limit)",
                         file=file, field=field)
    return est
