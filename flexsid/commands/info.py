"""Readable summary of a SID file: mass, frequencies, mode kinds, first-order terms."""

from __future__ import annotations

import numpy as np

from flexsid.sid import printable


def add_arguments(p):
    p.add_argument("file", help="a SID file (.sid.h5)")


def summary_lines(sid) -> list[str]:
    """The lines `flexsid info` prints; text from the file is escaped (control characters) and cut."""
    return [printable(line, 4000) for line in _lines(sid)]


def _lines(sid) -> list[str]:
    def _p(text, limit=200):
        return printable(text, limit)

    prov, conv = sid.provenance, sid.conventions
    out = []
    if "modeset_name" in prov:
        title = f"{_p(prov.get('model_name', '?'))} / {_p(prov['modeset_name'])}"
    else:
        title = f"from {_p(prov.get('source', 'an unknown source'))} {_p(prov.get('source_file', ''))}".strip()
    out.append(f"{title}: {_p(conv.get('frame_type', 'unknown'))} frame, {sid.nq} elastic coordinates")
    m = sid.mass
    c = sid.mdCM.M0[:, 0] / m
    out.append(f"mass {m:.6g} kg; centre of mass ({c[0]:.6g}, {c[1]:.6g}, {c[2]:.6g}) m; "
               f"J about the origin: xx {sid.J.M0[0, 0]:.6g}, yy {sid.J.M0[1, 1]:.6g}, zz {sid.J.M0[2, 2]:.6g} kg m^2")
    if "body_origin" in conv:
        out.append(f"body frame origin {_p(conv['body_origin'])}")
    out.append(f"mode normalisation: {_p(conv.get('mode_normalisation', '?'))}")
    out.append(f"damping: {_p(conv.get('damping', '?'))}")
    out.append(f"{'mode':>4}  {'f [Hz]':>12}  {'kind':8}  name")
    f = sid.frequencies_hz if sid.frequencies_hz is not None else [np.nan] * sid.nq
    kinds = sid.mode_kinds or ["?"] * sid.nq
    for i in range(sid.nq):
        out.append(f"{i + 1:>4}  {f[i]:12.6g}  {_p(kinds[i], 40):8}  {_p(sid.refmod.ielastq[i])}")
    out.append("nodes: " + "; ".join(
        f"{_p(lb, 80)} at ({n.origin.M0[0, 0]:.4g}, {n.origin.M0[1, 0]:.4g}, {n.origin.M0[2, 0]:.4g})"
        for lb, n in sid.frames.items()))
    out.append("first-order terms (order 1; max |M1|, 'zero' where all vanish):")
    for name, t in sid.body_objects().items():
        out.append("  " + _order_text(name, t))
    for lb, node in sid.frames.items():
        parts = [_order_text(on, t) for on, t in node.objects().items()]
        out.append(f"  node {_p(lb, 80)}: " + "; ".join(parts))
    return out


def _order_text(name, t) -> str:
    if t.order < 1 or t.M1 is None:
        return f"{name}: order 0"
    mx = float(np.abs(t.M1).max(initial=0.0))
    return f"{name}: {'zero' if mx == 0 else f'{mx:.3g}'}"


def run(args) -> int:
    from flexsid.sid import read_sid_hdf5

    sid = read_sid_hdf5(args.file)
    print("\n".join(summary_lines(sid)))
    return 0
