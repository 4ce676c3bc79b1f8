"""``flexsid export --check``: read back what an export wrote and compare it with the SID it came from.

Every quantity of :data:`flexsid.sid.EXPORT_QUANTITIES` that the format carries (its ``carries``)
is compared as the largest absolute difference over the largest absolute value of the SID's
quantity (relative to the matrix as a whole, so that round-off in a zero entry counts against
the scale of the object); the others are listed as not carried. Frequencies come from the
generalized eigenproblem (Ke, Me) of each side, so that a format which rescales or rotates the
modal coordinates (same span) still compares equal; node quantities are compared at the node labels
both sides have (a format that renames nodes maps them in its reader).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexsid.sid import EXPORT_QUANTITIES, GROUP_INERTIA, SID, SIDFormat

DEFAULT_TOLERANCE = 1e-9  # relative; text formats with 17 digits read back to ~1e-16, binary ones exactly


@dataclass
class CheckRow:
    """One line of the table: the quantity, its relative difference (None: not carried or not
    comparable), whether it passed and a note."""

    quantity: str
    error: float | None
    ok: bool | None
    note: str = ""


def _rel(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return float("inf")
    scale = float(np.abs(a).max(initial=0.0))
    diff = float(np.abs(a - b).max(initial=0.0))
    if scale == 0.0:
        return 0.0 if diff == 0.0 else float("inf")
    return diff / scale


def _m1(t, nrow, ncol, nq):
    return np.zeros((nrow, ncol, nq)) if t.M1 is None else np.asarray(t.M1)


def frequencies_hz(sid: SID) -> np.ndarray:
    """Eigenfrequencies [Hz] of (Ke, Me), ascending; zero for rigid or negative eigenvalues."""
    from scipy.linalg import eigh

    if sid.nq == 0:
        return np.zeros(0)
    lam = eigh(0.5 * (sid.Ke.M0 + sid.Ke.M0.T), 0.5 * (sid.Me.M0 + sid.Me.M0.T), eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)


def _values(sid: SID, quantity: str, labels: list[str]):
    n = sid.nq
    if quantity == "mass":
        return np.array([sid.mass])
    if quantity == "center_of_mass":
        return np.asarray(sid.mdCM.M0).reshape(3) / sid.mass
    if quantity == "inertia":
        return sid.J.M0
    if quantity == "modal_mass":
        return sid.Me.M0
    if quantity == "modal_stiffness":
        return sid.Ke.M0
    if quantity == "modal_damping":
        return sid.De.M0
    if quantity == "frequencies":
        return frequencies_hz(sid)
    if quantity == "node_positions":
        return np.array([np.asarray(sid.frames[lb].origin.M0).reshape(3) for lb in labels]).reshape(-1, 3)
    if quantity == "mode_shapes":
        return np.array([sid.frames[lb].phi.M0 for lb in labels]).reshape(-1, 3, n)
    if quantity == "mode_rotations":
        return np.array([sid.frames[lb].psi.M0 for lb in labels]).reshape(-1, 3, n)
    if quantity == "first_order_mass":
        return np.concatenate([_m1(sid.mdCM, 3, 1, n).ravel(), _m1(sid.J, 3, 3, n).ravel(),
                               np.asarray(sid.Ct.M0).ravel(), np.asarray(sid.Cr.M0).ravel(),
                               _m1(sid.Ct, n, 3, n).ravel(), _m1(sid.Cr, n, 3, n).ravel()])
    if quantity == "gyroscopic":
        return np.concatenate([np.asarray(sid.Gr.M0).ravel(), np.asarray(sid.Ge.M0).ravel()])
    if quantity == "centrifugal":
        return np.concatenate([np.asarray(sid.Oe.M0).ravel(), _m1(sid.Oe, n, 6, n).ravel()])
    if quantity == "stiffening":
        return np.concatenate([np.concatenate([_m1(sid.frames[lb].phi, 3, n, n).ravel(),
                                               _m1(sid.frames[lb].psi, 3, n, n).ravel()]) for lb in labels]
                              or [np.zeros(0)])
    if quantity == "modal_stresses":
        return np.array([sid.frames[lb].sigma.M0 for lb in labels]).ravel()
    if quantity == "inertia_second_order":
        g = sid.groups.get(GROUP_INERTIA) or {}
        return None if "A" not in g else np.asarray(g["A"], dtype=float)
    raise KeyError(quantity)


def compare(reference: SID, readback: SID, fmt: SIDFormat, tolerance: float = DEFAULT_TOLERANCE) -> list[CheckRow]:
    """The rows of the check table: every quantity of :data:`EXPORT_QUANTITIES`, compared where the
    format carries it. Node quantities at the labels both SIDs have."""
    carried = set(EXPORT_QUANTITIES) if fmt.carries is None else set(fmt.carries)
    labels = [lb for lb in reference.frames if lb in readback.frames]
    rows = []
    for q in EXPORT_QUANTITIES:
        if q not in carried:
            rows.append(CheckRow(q, None, None, f"not carried by {fmt.name}"))
            continue
        if reference.nq != readback.nq and q not in ("mass", "center_of_mass", "inertia", "node_positions"):
            rows.append(CheckRow(q, None, False, f"{readback.nq} modal coordinates read back for {reference.nq}"))
            continue
        ref = _values(reference, q, labels)
        if ref is None:
            rows.append(CheckRow(q, None, None, "the SID has none"))
            continue
        back = _values(readback, q, labels)
        if back is None:
            rows.append(CheckRow(q, None, False, "missing in the file"))
            continue
        err = _rel(ref, back)
        note = f"{len(labels)} of {len(reference.frames)} nodes" if q.startswith(("node_", "mode_", "stiff", "modal_str")) else ""
        rows.append(CheckRow(q, err, bool(err <= tolerance), note))
    return rows


def table(rows: list[CheckRow], tolerance: float = DEFAULT_TOLERANCE) -> str:
    """The rows as a text table, one quantity per line."""
    width = max(len(r.quantity) for r in rows)
    lines = [f"{'quantity':<{width}}  {'rel. error':>10}  {'result':<12} note",
             f"{'-' * width}  {'-' * 10}  {'-' * 12} ----"]
    for r in rows:
        err = "-" if r.error is None else f"{r.error:10.2e}"
        res = "not carried" if r.ok is None else ("ok" if r.ok else f"FAILED (>{tolerance:.0e})")
        lines.append(f"{r.quantity:<{width}}  {err:>10}  {res:<12} {r.note}".rstrip())
    return "\n".join(lines)


__all__ = ["CheckRow", "DEFAULT_TOLERANCE", "compare", "frequencies_hz", "table"]
