"""Compare mode sets of a model with its FE model: frequencies, MAC and internal forces.

Reduced frequencies and MAC against the FE model, and, for a static load case, the Ritz
displacements and internal forces F_n(x), L_b(x) of every set.

Printed: one frequency line per set, its eigenmodes (the reduced modes in the span of the set's
eigenmodes, compared with the FE modes of the frame's support) apart from its static modes (no FE
eigenfrequency to compare with: their Rayleigh quotient frequency [Hz]); with ``--load``, the load
case's equilibrium (resultant force [N] and moment [N m] about the chord frame's root node, model
axes; a warning when it is not self-equilibrated) and the internal forces at the beam's ends [N,
N m] against the boundary values implied by the loads. Written only when asked: ``-o/--output``
(alias ``--json``) every number as JSON, ``--csv`` the internal forces along the beam, ``--plot``
their figure.

Spatial models (frame3d, solids, imported decks; :mod:`reducer.compare3d`): the same frequency
table, then the FE modes each set captures and the Ritz bound; with ``--load`` the named nodes'
displacements, frame3d's six section forces along the members, a solid's stresses at its stress
points, each against the FE solution. ``--plot`` (no load case needed) draws the frequency errors
and MAC matrices; ``--csv`` writes frame3d's section forces or a solid's node and stress-point table.
"""

from __future__ import annotations

import numpy as np

from flexsid.atomic import write_json
from flexsid.console import wrote
from flexsid.errors import UsageError
from flexsid.limits import check_count


def add_arguments(p):
    p.add_argument("model", help="The model file (TOML) or the name of a shipped model (data/models).")
    p.add_argument("--modesets", required=True,
                   help="The mode sets to compare, comma-separated names (data/modesets) or files, e.g. C1,C2,C7,B8.")
    p.add_argument("--load", metavar="LOADCASE",
                   help="A static load case: a load-case file (TOML, docs/loadcases.md) or the name of a shipped "
                        "one (data/loadcases).")
    p.add_argument("--reference", choices=("fe",), default="fe",
                   help="The reference solution: the full FE model (the only choice).")
    p.add_argument("-o", "--output", "--json", dest="output", metavar="OUT.json",
                   help="Write every number to this JSON file (--json is the same option).")
    p.add_argument("--plot", metavar="PNG",
                   help="Draw the internal forces of every set against the FE solution into this PNG file "
                        "(needs --load); spatial models: the frequency errors and MAC matrices (and, for a "
                        "space frame with --load, its section forces beside it).")
    p.add_argument("--csv", metavar="OUT.csv",
                   help="Write the internal forces along the beam to this CSV file: x, the FE solution's and "
                        "every set's F_n [N] and L_b [N m] (needs --load).")
    p.add_argument("--stations", default="201",
                   help="The number of stations along a 1D beam where internal forces are reported, a positive "
                        "integer (default 201).")


def stations_arg(text) -> int:
    """``--stations``: a positive integer within the "stations" cap; else a one-line usage error (exit 2)
    or, above the cap, an input error naming the limit and how to raise it."""

    try:
        n = int(str(text).strip())
    except ValueError:
        raise UsageError(f"--stations must be a positive integer, got {str(text)[:40]!r}") from None
    if n < 1:
        raise UsageError(f"--stations must be a positive integer, got {n}")
    return check_count(n, "stations", field="--stations")


def _tolist(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, dict):
        return {k: _tolist(a) for k, a in v.items()}
    if isinstance(v, (list, tuple)):
        return [_tolist(a) for a in v]
    return v


def _hz_list(values, n: int = 4) -> str:
    """Frequencies [Hz] for a table cell: at most ``n`` of them, 4 significant digits."""
    if not values:
        return "-"
    text = ", ".join(f"{v:.4g}" for v in values[:n])
    return text + (f", ... ({len(values)})" if len(values) > n else "")


def frequency_lines(comp) -> list[str]:
    """The frequency table: per set its eigenmodes against the FE modes, its static modes apart."""
    w = max([6] + [len(s.name) for s in comp.sets])
    lines = [
        ("frequencies: the Ritz modes of each set's span (the frame's rigid modes removed) matched by the MAC to the "
         "FE modes of the frame's support;"),
        ("  eigenmodes: those in the span of the set's eigenmodes, compared with their FE partners; static modes: the "
         "others, which have no FE eigenfrequency (their Rayleigh quotient frequency, not an error)"),
        f"{'':>{w}} {'':>8} {'':>3}  {' eigenmodes ':-^51}    {' static modes ':-^20}",
        (f"{'set':>{w}} {'frame':>8} {'nq':>3}  {'n':>3} {'f1 [Hz]':>11} {'FE f1 [Hz]':>11} {'max |f/f_FE-1|':>14}"
         f" {'min MAC':>8}    {'n':>3}  Rayleigh f [Hz]"),
    ]
    for s in comp.sets:
        fs = s.frequency_summary()
        e, st = fs["eigen"], fs["static"]
        if e["count"]:
            fe1 = "-" if e["fe_f1_hz"] is None or not np.isfinite(e["fe_f1_hz"]) else f"{e['fe_f1_hz']:11.5f}"
            err = "-" if e["max_rel_error"] is None else f"{e['max_rel_error']:14.2e}"
            mac = "-" if e["min_mac"] is None else f"{e['min_mac']:8.4f}"
            eig = f"{e['count']:>3} {e['f1_hz']:11.5f} {fe1:>11} {err:>14} {mac:>8}"
        else:
            eig = f"{0:>3} {'-':>11} {'-':>11} {'-':>14} {'-':>8}"
        extra = f"  ({e['unmatched']} above the FE modes computed)" if e["unmatched"] else ""
        lines.append(f"{s.name:>{w}} {s.frame:>8} {s.nq:>3}  {eig}    {st['count']:>3}  "
                     f"{_hz_list(st['rayleigh_hz'])}{extra}")
    return lines


def equilibrium_line(eq: dict) -> str:
    fx, fy = eq["force_n"]
    x0, y0 = eq["about_point_m"]
    state = (f"balanced to {eq['rtol']:g} of the loads" if eq["balanced"]
             else "NOT self-equilibrated: the frame's supports take the remainder")
    return (f"resultant of the loads (fx, fy) = ({fx:.4g}, {fy:.4g}) N, mz = {eq['moment_nm']:.4g} N m about node "
            f"{eq['about_node']!r} at ({x0:g}, {y0:g}) m, model axes: {state}")


def load_case_lines(comp) -> list[str]:
    """The internal forces at the ends of every set against the FE solution and the boundary values."""
    from reducer.compare import REFERENCE_LABEL

    lc = comp.loadcase
    lines = [f"load case: {lc.name}"]
    if comp.equilibrium is not None:
        lines.append(equilibrium_line(comp.equilibrium))
    # the boundary values, once, or per frame where the frames' supports carry different reactions
    rows: dict[str, dict] = {}
    for s in comp.sets:
        rows.setdefault(s.frame, s.static["boundary"])
    vals = list(rows.values())
    same = all(np.allclose([v[k] for k in sorted(v)], [vals[0][k] for k in sorted(vals[0])], rtol=1e-9, atol=1e-9)
               for v in vals)
    ref_rows = [(REFERENCE_LABEL, vals[0])] if same else [(f"{REFERENCE_LABEL} ({f})", v)
                                                          for f, v in rows.items()]
    w = max([6] + [len(s.name) for s in comp.sets] + [len(r[0]) for r in ref_rows])
    lines.append(f"{'set':<{w}}  {'Fn(0) [N]':>10} {'Fn(l) [N]':>10} {'Lb(0) [N m]':>12} {'Lb(l) [N m]':>12}   "
                 f"{'Fn max err [N]':>14} {'Fn L2 [N]':>10} {'Lb max err [N m]':>16} {'Lb L2 [N m]':>12}"
                 "   (errors against the FE solution)")
    for label, bv in ref_rows:
        lines.append(f"{label:<{w}}  {bv['Fn_0']:10.2f} {bv['Fn_l']:10.2f} {bv['Lb_0']:12.3f} {bv['Lb_l']:12.3f}")
    for s in comp.sets:
        st = s.static
        e = st["errors_vs_fe"]
        lines.append(f"{s.name:<{w}}  {st['Fn'][0]:10.2f} {st['Fn'][-1]:10.2f} {st['Lb'][0]:12.3f} "
                     f"{st['Lb'][-1]:12.3f}   {e['Fn']['max']:14.3f} {e['Fn']['l2']:10.3f} {e['Lb']['max']:16.3f} "
                     f"{e['Lb']['l2']:12.3f}")
    return lines


def record(comp) -> dict:
    """Every number of a comparison, JSON-ready."""
    from reducer.compare import REFERENCE_LABEL

    model, lc = comp.model, comp.loadcase
    return _tolist({
        "model": model.summary(), "model_file": model.source,
        "loadcase": None if lc is None else {"name": lc.name, "file": lc.file, "equilibrium": comp.equilibrium},
        "timing_s": comp.timing_s,
        "x": comp.x,
        "reference": comp.reference,
        "reference_label": REFERENCE_LABEL,
        "sets": [{
            "name": s.name, "frame": s.frame, "support": s.support, "nq": s.nq, "shapes": s.shape_names,
            "frequencies_hz": s.frequencies_hz, "fe_frequencies_hz": s.fe_frequencies_hz,
            "fe_mode_index": s.fe_mode_index, "mac": s.mac, "mode_types": s.mode_types,
            "frequency_summary": s.frequency_summary(),
            "static": None if s.static is None else {k: v for k, v in s.static.items()},
        } for s in comp.sets],
        "mac_between_sets": {f"{a.name}|{b.name}": comp.mac_between(a.name, b.name)
                             for i, a in enumerate(comp.sets) for b in comp.sets[i + 1:]},
    })


def run(args) -> int:
    from preprocess.model_file import load_model
    from reducer.compare import compare
    from reducer.loadcase import read_loadcase

    names = [s.strip() for s in args.modesets.split(",") if s.strip()]
    if not names:
        raise UsageError("--modesets needs at least one mode set")
    no_load = (args.plot or args.csv) and not args.load
    need_load = "--plot and --csv show internal forces: give a static load case with --load"
    if no_load and args.csv:
        raise UsageError(need_load)
    nstations = stations_arg(args.stations)
    model = load_model(args.model)
    if no_load and model.dim != 3:  # a spatial model's figure shows its frequencies: no load case needed
        raise UsageError(need_load)
    lc = read_loadcase(args.load) if args.load else None
    comp = compare(model, names, lc, nstations=nstations)

    print(f"{model.name}: {model.family}, {model.ndof} DOFs; {len(comp.sets)} mode sets in {comp.timing_s:.2f} s")
    print("\n".join(frequency_lines(comp)))
    if model.dim == 3:
        return _run_spatial(args, comp)
    if lc is not None:
        print()
        print("\n".join(load_case_lines(comp)))
    if args.output:
        write_json(args.output, record(comp))
        wrote(args.output, "comparison (JSON)")
    if args.plot:
        from reducer.compare_plots import plot_internal_forces

        plot_internal_forces(comp, args.plot)
        wrote(args.plot, "internal forces (PNG)")
    if args.csv:
        from reducer.compare_plots import write_csv

        write_csv(comp, args.csv)
        wrote(args.csv, "internal forces (CSV)")
    return 0



def capture_lines(comp) -> list[str]:
    """Spatial models: the FE modes each set captures and the Ritz bound (reducer.compare3d)."""
    from reducer.compare3d import CAPTURE_SHARE

    lines = [f"FE modes captured (M-norm share in the set's span >= {CAPTURE_SHARE:g}, 1-based, of the FE modes "
             "computed) and the Ritz bound (k-th lowest Ritz frequency >= k-th lowest FE frequency):"]
    w = max([6] + [len(s.name) for s in comp.sets])
    for s in comp.sets:
        cap, rb = s.spatial["fe_capture"], s.spatial["ritz_bound"]
        got = [k + 1 for k in cap["captured"]]
        text = _ranges(got) if got else "none"
        bound = ("-" if rb["min_rel"] is None else
                 f"{'holds' if rb['holds'] else 'VIOLATED'} (min f_k/f_FE,k - 1 = {rb['min_rel']:.2e})")
        lines.append(f"{s.name:>{w}}  {len(got)} of {len(cap['share'])}: {text};  Ritz bound {bound}")
    return lines


def _ranges(idx: list[int]) -> str:
    """1, 2, 3, 5 -> '1-3, 5'."""
    out, start = [], idx[0]
    for a, b in zip(idx, idx[1:] + [None]):
        if b != a + 1:
            out.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(out)


def spatial_load_case_lines(comp) -> list[str]:
    """Spatial models: the load case's resultant, then per set its errors against the FE solution."""
    from preprocess.supports import end_nodes
    from reducer.stress import FRAME3D_FORCES

    lc, eq = comp.loadcase, comp.equilibrium
    f, m = eq["force_n"], eq["moment_nm"]
    state = (f"balanced to {eq['rtol']:g} of the loads" if eq["balanced"]
             else "NOT self-equilibrated: the frame's supports take the remainder")
    lines = [f"load case: {lc.name}",
             f"resultant of the loads (fx, fy, fz) = ({f[0]:.4g}, {f[1]:.4g}, {f[2]:.4g}) N, (mx, my, mz) = "
             f"({m[0]:.4g}, {m[1]:.4g}, {m[2]:.4g}) N m about node {eq['about_node']!r}, model axes: {state}"]
    w = max([6] + [len(s.name) for s in comp.sets])
    far = end_nodes(comp.model)[1]  # the named node farthest from the first (a blade's tip)
    if comp.model.family == "frame3d":
        units = {"N": "N", "Qy": "N", "Qz": "N", "T": "N m", "My": "N m", "Mz": "N m"}
        head = " ".join(f"{k + ' [' + units[k] + ']':>11}" for k in FRAME3D_FORCES)
        lines.append("section forces along the members, member local axes: max |set - FE| (FE: max |FE|)")
        lines.append(f"{'set':<{w}}  {head}   |du| at {far!r} [m] (rel)")
        fe = comp.sets[0].static
        lines.append(f"{'FE':<{w}}  " + " ".join(f"{np.max(np.abs(fe['fe_' + k])):11.4g}" for k in FRAME3D_FORCES))
        for s in comp.sets:
            st = s.static
            e, n = st["errors_vs_fe"], st["errors_vs_fe"]["nodes"].get(far, {})
            lines.append(f"{s.name:<{w}}  " + " ".join(f"{e[k]['max']:11.4g}" for k in FRAME3D_FORCES)
                         + f"   {n.get('translation_m', np.nan):.3g} ({n.get('translation_rel', np.nan):.2e})")
        return lines
    lines.append(f"{'set':<{w}}  |du| at {far!r} [m] (rel)   max |sigma - FE| at the stress points [Pa] (/ FE max "
                 "von Mises)")
    for s in comp.sets:
        st = s.static
        n = st["errors_vs_fe"]["nodes"].get(far, {})
        sig = st["errors_vs_fe"].get("sigma")
        stext = "- (no [stress_points])" if sig is None else f"{sig['max_pa']:.4g} ({sig['max_rel']:.2e})"
        lines.append(f"{s.name:<{w}}  {n.get('translation_m', np.nan):.3g} ({n.get('translation_rel', np.nan):.2e})"
                     f"   {stext}")
    return lines


def spatial_record(comp) -> dict:
    """The JSON record of a spatial comparison: the planar keys, each set's ``fe_capture``,
    ``ritz_bound``, ``mac_kind`` and ``mac_matrix``, and frame3d's ``stations``."""
    out = record(comp)
    for d, s in zip(out["sets"], comp.sets):
        d.update(_tolist(s.spatial))
    if comp.stations is not None:
        out["stations"] = _tolist(comp.stations)
    return out


def _run_spatial(args, comp) -> int:
    """The rest of ``run`` for a spatial model: capture, load case, JSON, figures, CSV."""
    print("\n".join(capture_lines(comp)))
    if comp.loadcase is not None:
        print()
        print("\n".join(spatial_load_case_lines(comp)))
    if args.output:
        write_json(args.output, spatial_record(comp))
        wrote(args.output, "comparison (JSON)")
    if args.plot:
        from reducer.compare_plots import plot_spatial

        for path, what in plot_spatial(comp, args.plot):
            wrote(path, what)
    if args.csv:
        from reducer.compare_plots import write_csv_spatial

        for path, what in write_csv_spatial(comp, args.csv):
            wrote(path, what)
    return 0
