"""Compare mode sets of a model: reduced frequencies and MAC against the FE model, and, for a
static load case, the Ritz displacements and internal forces F_n(x), L_b(x) of every set."""

from __future__ import annotations

import numpy as np

from flexsid.atomic import write_json, write_text
from flexsid.errors import UsageError


def add_arguments(p):
    p.add_argument("model", help="model file (TOML) or shipped model name")
    p.add_argument("--modesets", required=True, help="comma-separated mode-set names or files, e.g. C1,C2,C7,B8")
    p.add_argument("--load", metavar="LOADCASE", help="static load case (TOML file or name in data/loadcases)")
    p.add_argument("--reference", choices=("fe",), default="fe", help="reference solution (the full FE model)")
    p.add_argument("--json", metavar="OUT", help="write every number to JSON")
    p.add_argument("--plot", metavar="PNG", help="internal forces per set, paper Figures 9-11 style")
    p.add_argument("--csv", metavar="OUT", help="internal forces along the beam as CSV")
    p.add_argument("--stations", default="201", help="stations along 1D beams, a positive integer (default 201)")


def stations_arg(text) -> int:
    """``--stations``: a positive integer within the "stations" cap; else a one-line usage error (exit 2)
    or, above the cap, an input error naming the limit and how to raise it."""
    from flexsid.limits import check_count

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


def run(args) -> int:
    from preprocess.model_file import load_model
    from reducer.compare import compare
    from reducer.loadcase import read_loadcase

    names = [s.strip() for s in args.modesets.split(",") if s.strip()]
    if not names:
        raise UsageError("--modesets needs at least one mode set")
    if (args.plot or args.csv) and not args.load:
        raise UsageError("--plot and --csv show internal forces: give a static load case with --load")
    nstations = stations_arg(args.stations)
    model = load_model(args.model)
    lc = read_loadcase(args.load) if args.load else None
    comp = compare(model, names, lc, nstations=nstations)

    print(f"{model.name}: {model.family}, {model.ndof} DOFs; {len(comp.sets)} mode sets in {comp.timing_s:.2f} s")
    print(f"{'set':>6} {'frame':>8} {'nq':>3}  {'f1 [Hz]':>10} {'FE f1':>10}  {'max |df/f|':>10}  {'min MAC':>7}"
          "   (over the reduced modes matched to FE modes)")
    for s in comp.sets:
        ok = s.fe_mode_index >= 0
        rel = np.abs(s.frequencies_hz[ok] / s.fe_frequencies_hz[ok] - 1)
        print(f"{s.name:>6} {s.frame:>8} {s.nq:>3}  {s.frequencies_hz[0]:10.5f} {s.fe_frequencies_hz[0]:10.5f}  "
              f"{rel.max(initial=0.0):10.2e}  {np.min(s.mac[ok], initial=1.0):7.4f}"
              + (f"  ({np.sum(~ok)} above the FE modes computed)" if np.any(~ok) else ""))
    if lc is not None:
        print(f"\nload case: {lc.name}")
        print(f"{'set':>6}  {'Fn(0)':>8} {'Fn(l)':>8} {'Lb(0)':>8} {'Lb(l)':>8}   {'Fn max err':>10} {'Fn L2':>8}"
              f" {'Lb max err':>10} {'Lb L2':>8}")
        s0 = comp.sets[0]
        bv = s0.static["boundary"]
        print(f"{'eq.(7)':>6}  {bv['Fn_0']:8.2f} {bv['Fn_l']:8.2f} {bv['Lb_0']:8.3f} {bv['Lb_l']:8.3f}")
        for s in comp.sets:
            st = s.static
            e = st["errors_vs_fe"]
            print(f"{s.name:>6}  {st['Fn'][0]:8.2f} {st['Fn'][-1]:8.2f} {st['Lb'][0]:8.3f} {st['Lb'][-1]:8.3f}   "
                  f"{e['Fn']['max']:10.3f} {e['Fn']['l2']:8.3f} {e['Lb']['max']:10.3f} {e['Lb']['l2']:8.3f}")
    if args.json:
        out = {
            "model": model.summary(), "model_file": model.source,
            "loadcase": None if lc is None else {"name": lc.name, "file": lc.file},
            "timing_s": comp.timing_s,
            "x": comp.x,
            "reference": comp.reference,
            "sets": [{
                "name": s.name, "frame": s.frame, "support": s.support, "nq": s.nq, "shapes": s.shape_names,
                "frequencies_hz": s.frequencies_hz, "fe_frequencies_hz": s.fe_frequencies_hz,
                "fe_mode_index": s.fe_mode_index, "mac": s.mac,
                "static": None if s.static is None else {k: v for k, v in s.static.items()},
            } for s in comp.sets],
            "mac_between_sets": {f"{a.name}|{b.name}": comp.mac_between(a.name, b.name)
                                 for i, a in enumerate(comp.sets) for b in comp.sets[i + 1:]},
        }
        write_json(args.json, _tolist(out))
    if args.plot:
        from reducer.compare_plots import plot_internal_forces

        plot_internal_forces(comp, args.plot)
    if args.csv:
        from reducer.compare_plots import csv_text

        write_text(args.csv, csv_text(comp))
    return 0
