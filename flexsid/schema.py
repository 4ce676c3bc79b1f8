"""Small helpers to read TOML input with messages that name the file, the field and what was expected.

``Table`` wraps one TOML table with its file and dotted path; its getters raise
:class:`flexsid.errors.InputError` (``paper_beam.toml: section.area must be > 0, got -0.0006``),
and :meth:`Table.finish` rejects keys that nobody read, with a "did you mean" hint.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

from .errors import InputError

_MISSING = object()
REQUIRED = _MISSING  # default meaning "no default: the key must be there"


def load_toml(path: str | Path, what: str = "file") -> dict:
    """Parse a TOML file; a missing file or a syntax error becomes an InputError naming it."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what} not found: {p}", file=str(p))
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"is not valid TOML: {exc}", file=str(p)) from None
    except UnicodeDecodeError:
        raise InputError("is not a UTF-8 text file", file=str(p)) from None


class Table:
    """A TOML table with its file and dotted path, for checked access."""

    def __init__(self, data: Any, file: str, path: str = ""):
        if not isinstance(data, dict):
            raise InputError(f"must be a table, got {type(data).__name__}", file=file, field=path or "<root>")
        self.data = data
        self.file = str(file)
        self.path = path
        self._used: set[str] = set()

    # -- paths -----------------------------------------------------------------------------
    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def error(self, key: str | None, message: str) -> InputError:
        return InputError(message, file=self.file, field=self.field(key) if key else (self.path or None))

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def keys(self):
        return self.data.keys()

    # -- getters ---------------------------------------------------------------------------
    def raw(self, key: str, default: Any = _MISSING) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "is required")
            return default
        return self.data[key]

    def table(self, key: str, required: bool = True) -> "Table | None":
        if key not in self.data and not required:
            self._used.add(key)
            return None
        return Table(self.raw(key), self.file, self.field(key))

    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        lt: float | None = None,
        gt: float | None = None,
        integer: bool = False,
    ) -> Any:
        v = self.raw(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            kind = "an integer" if integer else "a number"
            raise self.error(key, f"must be {kind}, got {v!r}")
        if integer and not isinstance(v, int):
            raise self.error(key, f"must be an integer, got {v!r}")
        if not math.isfinite(v):
            raise self.error(key, f"must be finite, got {v!r}")
        if positive and not v > 0:
            raise self.error(key, f"must be > 0, got {v!r}")
        if nonnegative and not v >= 0:
            raise self.error(key, f"must be >= 0, got {v!r}")
        if lt is not None and not v < lt:
            raise self.error(key, f"must be < {lt}, got {v!r}")
        if gt is not None and not v > gt:
            raise self.error(key, f"must be > {gt}, got {v!r}")
        return int(v) if integer else float(v)

    def string(self, key: str, default: Any = _MISSING, choices: tuple[str, ...] | None = None) -> Any:
        v = self.raw(key, default)
        if v is None:
            return None
        if not isinstance(v, str):
            raise self.error(key, f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            hint = _did_you_mean(v, choices)
            raise self.error(key, f"must be one of {', '.join(choices)}, got {v!r}{hint}")
        return v

    def boolean(self, key: str, default: Any = _MISSING) -> Any:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.error(key, f"must be true or false, got {v!r}")
        return v

    def vector(self, key: str, length: int | None = None, default: Any = _MISSING) -> Any:
        v = self.raw(key, default)
        if v is None:
            return None
        ok = isinstance(v, list) and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in v)
        if not ok or (length is not None and len(v) != length):
            want = f"a list of {length} numbers" if length else "a list of numbers"
            raise self.error(key, f"must be {want}, got {v!r}")
        if not all(math.isfinite(a) for a in v):
            raise self.error(key, f"must hold finite numbers, got {v!r}")
        return [float(a) for a in v]

    def finish(self) -> None:
        """Raise for keys that were never read: unknown keys are errors, not silently ignored."""
        unknown = [k for k in self.data if k not in self._used]
        if unknown:
            k = unknown[0]
            hint = _did_you_mean(k, [a for a in self._known_keys() if a not in self.data])
            raise self.error(k, f"is not a known key{hint}")

    def allow(self, *keys: str) -> None:
        """Declare keys as known (read elsewhere or optional) for :meth:`finish` hints."""
        self._declared = getattr(self, "_declared", set()) | set(keys)

    def _known_keys(self):
        return sorted(set(self._used) | getattr(self, "_declared", set()))


def _did_you_mean(word: str, choices) -> str:
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
