"""Checks of the values of a system file: names and labels, lists of numbers, rotations.

A system file is hostile data until checked (``mbs.system_file``): these are the checks that both
the reading of the document and the building of its items (``mbs.system_items``) use, with
messages that name the file and the field.
"""

from __future__ import annotations

import numpy as np

from flexsid import schema
from flexsid.schema import Table

from .parameters import is_finite_number, short
from .rotations import matrix_from_rotvec

MAX_NAME_CHARS = 100  # longest name or label
MAX_ABS = getattr(schema, "MAX_ABS", 1e30)  # largest magnitude of a number read as a list (inertia, points)


def name_problem(v, *, dots: bool = False) -> str | None:
    """Why ``v`` cannot be a name or label (None when it can): empty, too long, not printable,
    or holding ``/``, ``\\`` or (unless ``dots``) ``.``."""
    if not isinstance(v, str):
        return f"must be a string, got {short(v)}"
    if not v:
        return 'must not be empty ("")'
    if len(v) > MAX_NAME_CHARS:
        return f"must have at most {MAX_NAME_CHARS} characters, got {len(v)}"
    if not v.isprintable():
        return f"must be printable text (no control characters such as NUL or newline), got {short(v)}"
    bad = [c for c in ("/", "\\") + (() if dots else (".",)) if c in v]
    if bad:
        return (f"must not hold {' or '.join(repr(c) for c in bad)} (names become marker references, "
                f"file and column names), got {short(v)}")
    if v.startswith("."):
        return f"must not start with '.', got {short(v)}"
    return None


def check_label(t: Table, key: str, v, *, dots: bool = False):
    """``v``, the value of ``t``'s ``key``, when it can be a name (:func:`name_problem`); else an InputError."""
    why = name_problem(v, dots=dots)
    if why:
        raise t.error(key, why)
    return v


def check_labels(t: Table, key: str, table: dict) -> None:
    """The keys of a table of labels (``points``, ``markers``) are names."""
    for lab in table:
        why = name_problem(lab)
        if why:
            raise t.error(key, f"label {short(lab, 40)} {why}")


def number_array(v, shapes: tuple) -> np.ndarray | None:
    """``v`` (lists of numbers) as a float array when its shape is one of ``shapes`` and every entry is
    a finite number (no bool, no string) of magnitude <= MAX_ABS; else None."""
    if not isinstance(v, list):
        return None
    rows = v if v and all(isinstance(r, list) for r in v) else [v]
    if len({len(r) for r in rows}) != 1:
        return None
    if not all(is_finite_number(a) and abs(a) <= MAX_ABS for r in rows for a in r):
        return None
    a = np.array(v, dtype=float)
    return a if a.shape in shapes else None


def listing(names, n: int = 8) -> str:
    """The first ``n`` names, comma-separated, for a message ("none" when there are none)."""
    names = [short(x, 40) if not isinstance(x, str) or len(x) > 40 else x for x in names]
    return ", ".join(names[:n]) + (f", ... ({len(names)} in all)" if len(names) > n else "") if names else "none"


def rotation_of(t: Table, prefix: str = "") -> np.ndarray:
    """A rotation from ``rotation`` (rotation vector [rad] or 3x3 matrix with the axes as columns),
    ``angle`` (about z [rad]) or ``angle_deg`` (about z [deg])."""
    keys = [k for k in ("rotation", "angle", "angle_deg") if k in t]
    if len(keys) > 1:
        raise t.error(keys[1], f"conflicts with {keys[0]}: give one of rotation, angle, angle_deg")
    if "rotation" in t:
        v = t.raw("rotation")
        a = number_array(v, ((3,), (3, 3)))
        if a is not None and a.shape == (3,):
            if not np.isfinite(np.linalg.norm(a)):
                raise t.error("rotation", f"must be a rotation vector of finite length [rad], got {short(v)}")
            return matrix_from_rotvec(a)
        if a is not None and a.shape == (3, 3):
            if not np.abs(a.T @ a - np.eye(3)).max() <= 1e-9 or not np.linalg.det(a) > 0:
                raise t.error("rotation", "must be a rotation matrix (orthonormal, det +1)")
            return a
        raise t.error("rotation", f"must be a rotation vector [rx, ry, rz] [rad] or a 3x3 matrix of finite numbers "
                                  f"of magnitude at most {MAX_ABS:g}, got {short(v)}")
    if "angle" in t:
        return matrix_from_rotvec([0.0, 0.0, t.number("angle")])
    if "angle_deg" in t:
        return matrix_from_rotvec([0.0, 0.0, np.radians(t.number("angle_deg"))])
    return np.eye(3)
