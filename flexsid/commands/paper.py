"""Reproduce the paper's examples: ``flexsid paper example1 --model M --config I|II`` or ``--all``.

``flexsid paper example1 --model C7 --config II [--param NAME=VALUE ...] [--no-geometric-stiffening]
[--route dynamic|static] [--json OUT] [--plot PNG]``: reduce data/models/paper_beam.toml with the mode
set of the model (``--param youngs_modulus=...`` reaches the reduction; SID files cached outside the data
folder), run the system of data/paper/example1/ and print the quantities of the paper's Table 1 and
eqs. (8)-(11) in SI units (m, rad, N, N m). Configuration I: statics on the spring; configuration II:
the damped motion after the spring is cut, polished by statics (``--route static``: statics from I).
``flexsid paper example1 --all``: every entry of Table 1 and eqs. (8)-(11) against
shared/reference/paper_values.json, printed and written to docs/example1.md (with the figures, when
``--figures DIR`` is given, default docs/figures).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexsid.errors import UsageError


def add_arguments(p):
    p.add_argument("example", choices=("example1", "example2"), help="which example of the paper")
    p.add_argument("--model", help="example1: C1..C7, T2, T7, B2, B7, B8 or ref; example2: A, B, C, D or ref")
    p.add_argument("--config", choices=("I", "II", "motion"),
                   help="example1: I (on the spring) or II (spring cut); example2: I (crank_angle), II (1 rad) or "
                        "motion (one crank revolution with dry friction)")
    p.add_argument("--param", metavar="NAME=VALUE", action="append", default=[],
                   help="spring_stiffness, body2_mass, body2_inertia, youngs_modulus, t_release (repeatable)")
    p.add_argument("--no-geometric-stiffening", action="store_true", help="switch off the first-order terms")
    p.add_argument("--route", choices=("dynamic", "static", "hanging"),
                   help="configuration II: damped motion + static polish (default), statics from I (default of ref) "
                        "or statics from the hanging beam (default of T2, T7)")
    p.add_argument("--json", metavar="OUT", help="write the quantities (SI) to this JSON file")
    p.add_argument("--plot", metavar="PNG", help="plot the configuration and F_n(x), L_b(x) (example2: the "
                   "configuration, or the time histories of the motion)")
    p.add_argument("--csv", metavar="OUT", help="example2 --config motion: write the time series (SI) as CSV")
    p.add_argument("--all", action="store_true", help="the whole Table 1 and eqs. (8)-(11) against the paper")
    p.add_argument("--doc", metavar="MD", default=None,
                   help="with --all: where to write the comparison (default docs/example1.md of the source tree)")
    p.add_argument("--figures", metavar="DIR", default=None,
                   help="with --all: write the figures (PNG) here (default docs/figures of the source tree)")
    p.add_argument("--no-figures", action="store_true", help="with --all: no figures")


def _params(items) -> dict:
    from mbs.parameters import parse_overrides

    from flexsid.paper.example1 import PARAMETERS

    out = parse_overrides(items)
    allowed = PARAMETERS + ("t_release", "release_step", "beta_damping", "damping", "spring_length")
    for k in out:
        if k not in allowed:
            raise UsageError(f"--param {k!r} is not a parameter of example 1 (parameters: {', '.join(allowed)})")
    return out


def run(args) -> int:
    from flexsid.atomic import write_json
    from flexsid.paper import example1 as ex

    if args.example == "example2":
        return _run_example2(args)
    params = _params(args.param)
    if args.all:
        return _run_all(args, params)
    if not args.model or not args.config:
        raise UsageError("give --model and --config (or --all)")
    case = ex.run_case(args.model, args.config, params, stiffening=not args.no_geometric_stiffening,
                       route=args.route, history=bool(args.plot) and args.config == "II")
    how = {"static": "statics" + (" from I" if case.config == "II" else ""),
           "hanging": "statics from the hanging beam",
           "dynamic": f"damped motion {case.extra.get('t_release', 0):g} s + static polish"}[case.route]
    print(f"example 1, model {case.model}, configuration {case.config} ({how}), geometric stiffening "
          f"{'on' if case.stiffening else 'off'}, {case.wall_s:.1f} s")
    for k, v in case.values.items():
        unit = "m" if k.startswith("rho") else "rad" if k.startswith("alpha") else "N" if k.startswith("F") else "N m"
        print(f"  {k:13s} {v: .6g} {unit}")
    print(f"  (F_n with the w2'^2/2 term: {case.extra['Fn_quadratic_0']:.4g} / {case.extra['Fn_quadratic_half']:.4g} / "
          f"{case.extra['Fn_quadratic_l']:.4g} N at 0 / l/2 / l)")
    if args.json:
        write_json(args.json, case.values)
    if args.plot:
        from flexsid.paper.example1_plots import plot_case

        plot_case(case, args.plot)
    return 0


def _doc_and_figures(args, name: str, make_figures):
    """Where --all writes its document (``--doc``, default docs/NAME of the source tree) and the figures made
    by ``make_figures(folder)`` (``--figures``, default docs/figures; none with ``--no-figures``), the figure
    paths relative to the document where they can be."""
    root = Path(__file__).resolve().parents[2]
    doc = Path(args.doc) if args.doc else root / "docs" / name
    if args.no_figures:
        return doc, None
    figs = make_figures(Path(args.figures) if args.figures else root / "docs" / "figures")
    for f in figs.values():
        print(f"  figure {f}")
    try:
        return doc, {k: str(Path(v).relative_to(doc.parent)) for k, v in figs.items()}
    except ValueError:
        return doc, {k: str(v) for k, v in figs.items()}


def _run_all(args, params) -> int:
    import time

    from flexsid.atomic import write_text
    from flexsid.paper import example1 as ex
    from flexsid.paper.example1_doc import document

    t0 = time.perf_counter()
    print("example 1: running every model of Table 1 and eqs. (8)-(11)")
    cases = ex.run_all(params)
    pv = ex.paper_values()
    rows = ex.comparison_rows(pv, cases)
    print(ex.format_table(rows))
    from flexsid.paper.example1_plots import all_figures

    doc, figs = _doc_and_figures(args, "example1.md", lambda figdir: all_figures(cases, figdir))
    write_text(doc, document(pv, cases, rows, figs, time.perf_counter() - t0))
    print(f"wrote {doc} ({time.perf_counter() - t0:.0f} s)")
    return 0


# ----------------------------------------------------------------------------------------------------------
# example 2: the slider crank (flexsid/paper/example2.py)


def _params2(items) -> dict:
    from mbs.parameters import parse_overrides

    from flexsid.paper.example2 import PARAMETERS

    out = parse_overrides(items)
    for k in out:
        if k not in PARAMETERS:
            raise UsageError(f"--param {k!r} is not a parameter of example 2 (parameters: {', '.join(PARAMETERS)})")
    return out


def _run_example2(args) -> int:
    """``flexsid paper example2 --model M --config I|II|motion [--param ...] [--json OUT] [--csv OUT] [--plot PNG]``;
    ``--all``: Table 3 against the paper, docs/example2.md and Figures 14-16."""
    from flexsid.atomic import write_json
    from flexsid.paper import example2 as ex

    params = _params2(args.param)
    stiff = not args.no_geometric_stiffening
    if args.all:
        return _run_all2(args, params, stiff)
    if not args.model or not args.config:
        raise UsageError("give --model and --config (or --all)")
    if args.model not in ex.MODELS:
        raise UsageError(f"--model must be one of {', '.join(ex.MODELS)} for example2, got {args.model!r}")
    if args.route:
        raise UsageError("--route belongs to example1")
    if args.csv and args.config != "motion":
        raise UsageError("--csv writes the time series of --config motion")
    if args.config == "motion":
        if not stiff:
            raise UsageError("--no-geometric-stiffening is for the equilibria (configurations I and II)")
        m = ex.run_motion(args.model, params)
        s = m.series
        print(f"example 2, model {m.model}, motion over one crank revolution (crank speed "
              f"{m.params.get('crank_speed', 0.2):g} rad/s, {m.integrator['steps']} steps of generalized-alpha), "
              f"{m.wall_s:.1f} s")
        for k in ex.MOTION_COLUMNS[2:]:
            v = np.asarray(s[k], float)
            print(f"  {k:16s} min {v.min(): .6g}  max {v.max(): .6g}  end {v[-1]: .6g}")
        if args.json:
            write_json(args.json, {"model": m.model, "params": m.params, "series": s,
                                   "integrator": {k: v for k, v in m.integrator.items() if not isinstance(v, dict)}})
        if args.csv:
            ex.write_motion_csv(m, args.csv)
        if args.plot:
            from flexsid.paper.example2_plots import plot_motion_series

            plot_motion_series({m.model: m}, args.plot, f"example 2, model {m.model}: one crank revolution")
        return 0
    case = ex.run_case(args.model, args.config, params, stiffening=stiff)
    print(f"example 2, model {case.model}, configuration {case.config} (statics at crank angle "
          f"{case.params['crank_angle']:g} rad), geometric stiffening {'on' if stiff else 'off'}, {case.wall_s:.1f} s")
    for k, v in case.values.items():
        print(f"  {k:15s} {v: .6g} {ex.unit(k)}")
    if args.json:
        write_json(args.json, case.values)
    if args.plot:
        from flexsid.paper.example2_plots import plot_configurations

        plot_configurations({f"{case.model}, configuration {case.config}": case}, args.plot,
                            f"example 2, model {case.model}, configuration {case.config}")
    return 0


def _run_all2(args, params, stiff) -> int:
    import time

    from flexsid.atomic import write_json, write_text
    from flexsid.paper import example2 as ex
    from flexsid.paper.example2_doc import document, run_all

    t0 = time.perf_counter()
    print("example 2: Table 3 (configuration I of every model), configuration II, the motion")
    res = run_all(params, stiffening=stiff)
    pv = ex.paper_values()
    for model in ex.MODELS:
        case = res["cases"][(model, "I")]
        print(f"example 2, model {model}, configuration I (crank angle {case.params['crank_angle']:g} rad), "
              f"{case.wall_s:.1f} s")
        for r in ex.comparison(case, pv):
            print(f"  {r['key']:15s} paper {r['paper']: 9.4g}  computed {r['computed']: 9.4f}  "
                  f"deviation {r['deviation']:+.4f} {r['unit']}")
    from flexsid.paper.example2_doc import figures

    doc, figs = _doc_and_figures(args, "example2.md", lambda figdir: figures(res, figdir))
    if args.json:
        write_json(args.json, {m: res["cases"][(m, "I")].values for m in ex.MODELS})
    write_text(doc, document(pv, res, figs, time.perf_counter() - t0))
    print(f"wrote {doc} ({time.perf_counter() - t0:.0f} s)")
    return 0
