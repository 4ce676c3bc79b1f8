"""Size limits checked before anything is allocated: a memory estimate against a budget.

Every command that would allocate in proportion to a number from its input (elements, output
samples, bodies, compare stations, requested modes, pipeline tasks, declared array shapes of a SID
file) asks :func:`check_memory` first. Above the budget it refuses with the estimate, so no
``MemoryError`` reaches a user. The budget is ``FLEXSID_MAX_MEMORY`` (bytes, or with a unit:
``8G``, ``512M``); default 4 GiB, or half the machine's memory where that is smaller.
Counts that allocate little each but make work that never ends have their own caps in
:data:`COUNT_LIMITS`, raised with ``FLEXSID_MAX_<NAME>`` (e.g. ``FLEXSID_MAX_OUTPUT_SAMPLES``).
"""

from __future__ import annotations

import os
import re

from .errors import InputError

ENV_MEMORY = "FLEXSID_MAX_MEMORY"
DEFAULT_MEMORY = 4 * 2**30
# count caps: name -> default (raise with FLEXSID_MAX_<NAME upper>)
COUNT_LIMITS = {
    "elements": 2_000_000,
    "output_samples": 1_000_000,
    "bodies": 1_000,
    "stations": 100_000,
    "modes": 2_000,
    "tasks": 10_000,
    "nodes": 100_000,
}
_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def _parse_bytes(text: str) -> int:
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)i?b?\s*", str(text), re.IGNORECASE)
    if not m:
        raise InputError(f"must be a size in bytes such as 8G or 512M, got {text!r}", field=ENV_MEMORY)
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def memory_budget() -> int:
    """The memory [bytes] one command may plan to allocate."""
    if os.environ.get(ENV_MEMORY):
        return _parse_bytes(os.environ[ENV_MEMORY])
    phys = _physical_memory()
    return min(DEFAULT_MEMORY, phys // 2) if phys else DEFAULT_MEMORY


def count_limit(name: str) -> int:
    """The cap on a count (``COUNT_LIMITS[name]``, or ``FLEXSID_MAX_<NAME>``)."""
    env = f"FLEXSID_MAX_{name.upper()}"
    if os.environ.get(env):
        try:
            return int(os.environ[env])
        except ValueError:
            raise InputError(f"must be an integer, got {os.environ[env]!r}", field=env) from None
    return COUNT_LIMITS[name]


def _human(nbytes: float) -> str:
    for unit, div in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= div:
            return f"{nbytes / div:.3g} {unit}"
    return f"{nbytes:.0f} B"


def check_memory(estimate_bytes: float, what: str, *, file: str | None = None, field: str | None = None) -> None:
    """Refuse (InputError) when ``estimate_bytes`` exceeds :func:`memory_budget`.

    ``what`` says what would be allocated, e.g. ``"60000 x 60000 float64 array"``.
    """
    budget = memory_budget()
    if not (estimate_bytes <= budget):  # also refuses NaN
        raise InputError(f"would need about {_human(estimate_bytes)} for {what}, above the limit of "
                         f"{_human(budget)} (raise it with {ENV_MEMORY}=<bytes>, e.g. {ENV_MEMORY}=16G)",
                         file=file, field=field)


def check_count(count: float, name: str, *, file: str | None = None, field: str | None = None) -> int:
    """Refuse (InputError) a count above ``count_limit(name)``; returns the count as an int."""
    cap = count_limit(name)
    if not (count <= cap):
        env = f"FLEXSID_MAX_{name.upper()}"
        raise InputError(f"asks for {count:.6g} {name.replace('_', ' ')}, above the limit of {cap} "
                         f"(raise it with {env}=<n>)", file=file, field=field)
    return int(count)
