"""Reproduce the paper's examples (Schwertassek, v. Dombrowski, Wallrapp 1999): ``flexsid paper example1|example2``.

``flexsid paper example1 --model C7 --config II [--param NAME=VALUE ...] [--no-geometric-stiffening]
[--route dynamic|static|hanging] [-o/--json OUT.json] [--plot PNG]``: reduce data/models/paper_beam.toml with
the mode set of the model (``--param youngs_modulus=...`` reaches the reduction; SID files made into the
user cache folder), run the system of data/paper/example1/ and print the quantities of the paper's Table 1
and eqs. (8)-(11) in SI units (m, rad, N, N m). Configuration I: statics on the spring; configuration II:
the damped motion after the spring is cut, polished by statics (``--route static``: statics from I).

``flexsid paper example2 --model A --config I|II|motion [...] [--csv OUT.csv]``: the slider crank's
equilibria (Table 3) or its motion over one crank revolution.

``--all``: every entry of the paper's tables against data/paper/paper_values.json (the values transcribed
from the paper), printed and written as ``example1.md`` / ``example2.md`` with the figures in ``figures/``
into the current folder or ``-o/--output DIR`` (``--doc MD`` and ``--figures DIR`` name other places;
nothing goes into the source tree unless named).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexsid import console
from flexsid.atomic import write_json, write_text
from flexsid.console import say
from flexsid.errors import UsageError

EXAMPLES = ("example1", "example2")


def _common(sp, example: str) -> None:
    sp.add_argument("--param", metavar="NAME=VALUE", action="append", default=[],
                    help=("Override a parameter: spring_stiffness [N/m], body2_mass [kg], body2_inertia [kg m^2], "
                          "youngs_modulus [Pa], t_release [s] (repeatable)." if example == "example1" else
                          "Override a parameter: crank_angle [rad], slider_mass [kg], slider_inertia [kg m^2], "
                          "youngs_modulus [Pa], coupler_length [m], crank_speed [rad/s], ... (repeatable)."))
    sp.add_argument("--no-geometric-stiffening", action="store_true",
                    help="Switch off the first-order (geometric stiffening) terms of the beams.")
    sp.add_argument("-o", "--output", metavar="PATH",
                    help="Without --all: write the quantities (SI units) to this JSON file. With --all: the "
                         "folder for the document and its figures (default: the current folder).")
    sp.add_argument("--json", metavar="OUT.json",
                    help="Write the quantities (SI units) to this JSON file (alias of -o without --all).")
    sp.add_argument("--all", action="store_true",
                    help="Run every model against the paper's tables and write the comparison document "
                         f"({example}.md) and its figures.")
    sp.add_argument("--doc", metavar="MD", default=None,
                    help=f"With --all: write the document here (default: {example}.md in the output folder).")
    sp.add_argument("--figures", metavar="DIR", default=None,
                    help="With --all: write the figures (PNG) here (default: figures/ in the output folder).")
    sp.add_argument("--no-figures", action="store_true", help="With --all: make no figures.")


def add_arguments(p):
    from flexsid.cli import global_flags

    sub = p.add_subparsers(dest="example", metavar="EXAMPLE", parser_class=type(p))
    e1 = sub.add_parser("example1", help="The rotating beam supported by a spring (Table 1, eqs. (8)-(11)).",
                        description="The paper's example 1: the rotating beam supported by a spring (Table 1, "
                                    "eqs. (8)-(11)).")
    e1.add_argument("--model", metavar="MODEL",
                    help="The beam model: C1..C7, T2, T7, B2, B7, B8 or ref (10 flexible elements).")
    e1.add_argument("--config", choices=("I", "II"),
                    help="Configuration I (on the spring) or II (after the spring is cut).")
    e1.add_argument("--route", choices=("dynamic", "static", "hanging"),
                    help="How configuration II is reached: damped motion and a static polish (default), statics "
                         "from I (default of ref) or statics from the hanging beam (default of T2, T7).")
    e1.add_argument("--plot", metavar="PNG",
                    help="Plot the configuration and F_n(x), L_b(x) to this PNG file.")
    _common(e1, "example1")
    e2 = sub.add_parser("example2", help="The slider crank (Table 3, Figures 14-16).",
                        description="The paper's example 2: the slider crank (Table 3, Figures 14-16).")
    e2.add_argument("--model", metavar="MODEL", help="The model of Table 2: A, B, C, D or ref.")
    e2.add_argument("--config", choices=("I", "II", "motion"),
                    help="Configuration I (at crank_angle), II (at 1 rad) or motion (one crank revolution with "
                         "dry friction).")
    e2.add_argument("--plot", metavar="PNG",
                    help="Plot the configuration, or the time histories of the motion, to this PNG file.")
    e2.add_argument("--csv", metavar="OUT.csv", help="With --config motion: write the time series (SI units) as CSV.")
    _common(e2, "example2")
    for sp, name in ((e1, "example1"), (e2, "example2")):
        global_flags(sp, suppress=True)
        sp.set_defaults(example=name)


def _json_path(args) -> str | None:
    """The JSON record of a single case: -o/--output or --json (one of them)."""
    if args.output and args.json and args.output != args.json:
        raise UsageError("-o/--output and --json name the same JSON file; give one of them")
    return args.output or args.json


def _params(items) -> dict:
    from flexsid.paper.example1 import PARAMETERS
    from mbs.parameters import parse_overrides

    out = parse_overrides(items)
    allowed = PARAMETERS + ("t_release", "release_step", "beta_damping", "damping", "spring_length")
    for k in out:
        if k not in allowed:
            raise UsageError(f"--param {k!r} is not a parameter of example 1 (parameters: {', '.join(allowed)})")
    return out


def _check_all_flags(args) -> None:
    if not args.all:
        for flag, v in (("--doc", args.doc), ("--figures", args.figures), ("--no-figures", args.no_figures)):
            if v:
                raise UsageError(f"{flag} belongs to --all")
    elif args.model or args.config:
        raise UsageError("--all runs every model and configuration; leave out --model and --config")


def run(args) -> int:
    if getattr(args, "example", None) not in EXAMPLES:
        raise UsageError("name the example: flexsid paper example1 ... or flexsid paper example2 ... "
                         "(flexsid paper example1 --help lists its options)")
    _check_all_flags(args)
    if args.example == "example2":
        return _run_example2(args)
    from flexsid.paper import example1 as ex

    params = _params(args.param)
    if args.all:
        return _run_all(args, params)
    if not args.model or not args.config:
        raise UsageError("give --model and --config (or --all)")
    if args.model not in ex.MODELS:
        raise UsageError(f"--model must be one of {', '.join(ex.MODELS)} for example1, got {args.model!r}")
    json_path = _json_path(args)
    case = ex.run_case(args.model, args.config, params, stiffening=not args.no_geometric_stiffening,
                       route=args.route, history=bool(args.plot) and args.config == "II")
    how = {"static": "statics" + (" from I" if case.config == "II" else ""),
           "hanging": "statics from the hanging beam",
           "dynamic": f"damped motion {case.extra.get('t_release', 0):g} s + static polish"}[case.route]
    print(f"example 1, model {case.model}, configuration {case.config} ({how}), geometric stiffening "
          f"{'on' if case.stiffening else 'off'}, {case.wall_s:.1f} s wall")
    for k, v in case.values.items():
        unit = "m" if k.startswith("rho") else "rad" if k.startswith("alpha") else "N" if k.startswith("F") else "N m"
        print(f"  {k:13s} {v: .6g} {unit}")
    print(f"  (F_n with the w2'^2/2 term: {case.extra['Fn_quadratic_0']:.4g} / {case.extra['Fn_quadratic_half']:.4g} / "
          f"{case.extra['Fn_quadratic_l']:.4g} N at 0 / l/2 / l)")
    if json_path:
        write_json(json_path, case.values)
        console.wrote(json_path, "quantities (JSON)")
    if args.plot:
        from flexsid.paper.example1_plots import plot_case

        plot_case(case, args.plot)
        console.wrote(args.plot, "figure (PNG)")
    return 0


def all_locations(args, name: str) -> tuple[Path, Path | None]:
    """Where --all writes its document and its figures: ``--doc`` (default ``<output>/<name>``) and
    ``--figures`` (default ``<output>/figures``; None with ``--no-figures``); ``<output>`` is -o/--output or
    the current folder, never the source tree unless named."""
    base = Path(args.output) if args.output else Path.cwd()
    if base.exists() and not base.is_dir():
        raise UsageError(f"-o/--output names a folder with --all, and {base} is a file")
    doc = Path(args.doc) if args.doc else base / name
    figs = None if args.no_figures else (Path(args.figures) if args.figures else base / "figures")
    return doc, figs


def _doc_and_figures(args, name: str, make_figures):
    """The document's path and the figures made by ``make_figures(folder)``, their paths relative to the
    document where they can be."""

    doc, figdir = all_locations(args, name)
    if figdir is None:
        return doc, None
    figs = make_figures(figdir)
    for what, f in figs.items():
        console.wrote(f, f"figure {what} (PNG)")
    out = {}
    for k, v in figs.items():
        try:
            out[k] = Path(v).resolve().relative_to(doc.parent.resolve()).as_posix()
        except ValueError:
            out[k] = str(Path(v).resolve())
    return doc, out


def _run_all(args, params) -> int:
    import time

    from flexsid.paper import example1 as ex
    from flexsid.paper.example1_doc import document

    t0 = time.perf_counter()
    all_locations(args, "example1.md")  # a bad output folder is refused before minutes of work
    print("example 1: running every model of Table 1 and eqs. (8)-(11)", flush=True)
    cases = ex.run_all(params, log=say)
    pv = ex.paper_values()
    rows = ex.comparison_rows(pv, cases)
    print(ex.format_table(rows))
    from flexsid.paper.example1_plots import all_figures

    doc, figs = _doc_and_figures(args, "example1.md", lambda figdir: all_figures(cases, figdir))
    if args.json:
        write_json(args.json, {f"{r['source']} {r['model']} {r['key']}": {k: r[k] for k in ("unit", "paper",
                               "computed", "deviation")} for r in rows})
        console.wrote(args.json, "comparison (JSON)")
    write_text(doc, document(pv, cases, rows, figs, time.perf_counter() - t0))
    console.wrote(doc, f"comparison document ({time.perf_counter() - t0:.0f} s wall)")
    return 0


# ----------------------------------------------------------------------------------------------------------
# example 2: the slider crank (flexsid/paper/example2.py)


def _params2(items) -> dict:
    from flexsid.paper.example2 import PARAMETERS
    from mbs.parameters import parse_overrides

    out = parse_overrides(items)
    for k in out:
        if k not in PARAMETERS:
            raise UsageError(f"--param {k!r} is not a parameter of example 2 (parameters: {', '.join(PARAMETERS)})")
    return out


MOTION_UNITS = {"t": "s", "crank_angle": "rad", "slider_x": "m", "drive_torque": "N m", "friction_force": "N",
                "normal_force": "N", "slider_velocity": "m/s", "Lb_node1_1": "N m", "Lb_node4_2": "N m"}


def _run_example2(args) -> int:
    """``flexsid paper example2 --model M --config I|II|motion [--param ...] [-o OUT] [--csv OUT] [--plot PNG]``;
    ``--all``: Table 3 against the paper, example2.md and Figures 14-16."""
    from flexsid.paper import example2 as ex

    params = _params2(args.param)
    stiff = not args.no_geometric_stiffening
    if args.all:
        if args.csv:
            raise UsageError("--csv writes the time series of --config motion, not of --all")
        return _run_all2(args, params, stiff)
    if not args.model or not args.config:
        raise UsageError("give --model and --config (or --all)")
    if args.model not in ex.MODELS:
        raise UsageError(f"--model must be one of {', '.join(ex.MODELS)} for example2, got {args.model!r}")
    if args.csv and args.config != "motion":
        raise UsageError("--csv writes the time series of --config motion")
    json_path = _json_path(args)
    if args.config == "motion":
        if not stiff:
            raise UsageError("--no-geometric-stiffening is for the equilibria (configurations I and II)")
        m = ex.run_motion(args.model, params)
        s = m.series
        print(f"example 2, model {m.model}, motion over one crank revolution (crank speed "
              f"{m.params.get('crank_speed', 0.2):g} rad/s, {m.integrator['steps']} steps of generalized-alpha), "
              f"{m.wall_s:.1f} s wall")
        for k in ex.MOTION_COLUMNS[2:]:
            v = np.asarray(s[k], float)
            u = MOTION_UNITS.get(k, "")
            print(f"  {k:16s} min {v.min(): .6g} {u}  max {v.max(): .6g} {u}  end {v[-1]: .6g} {u}")
        if json_path:
            write_json(json_path, {"model": m.model, "params": m.params, "series": s,
                                   "integrator": {k: v for k, v in m.integrator.items() if not isinstance(v, dict)}})
            console.wrote(json_path, "motion (JSON)")
        if args.csv:
            ex.write_motion_csv(m, args.csv)
            console.wrote(args.csv, "time series (CSV)")
        if args.plot:
            from flexsid.paper.example2_plots import plot_motion_series

            plot_motion_series({m.model: m}, args.plot, f"example 2, model {m.model}: one crank revolution")
            console.wrote(args.plot, "time histories (PNG)")
        return 0
    case = ex.run_case(args.model, args.config, params, stiffening=stiff)
    print(f"example 2, model {case.model}, configuration {case.config} (statics at crank angle "
          f"{case.params['crank_angle']:g} rad), geometric stiffening {'on' if stiff else 'off'}, "
          f"{case.wall_s:.1f} s wall")
    for k, v in case.values.items():
        print(f"  {k:15s} {v: .6g} {ex.unit(k)}")
    if json_path:
        write_json(json_path, case.values)
        console.wrote(json_path, "quantities (JSON)")
    if args.plot:
        from flexsid.paper.example2_plots import plot_configurations

        plot_configurations({f"{case.model}, configuration {case.config}": case}, args.plot,
                            f"example 2, model {case.model}, configuration {case.config}")
        console.wrote(args.plot, "figure (PNG)")
    return 0


def _run_all2(args, params, stiff) -> int:
    import time

    from flexsid.paper import example2 as ex
    from flexsid.paper.example2_doc import document, figures, run_all

    t0 = time.perf_counter()
    all_locations(args, "example2.md")  # a bad output folder is refused before minutes of work
    print("example 2: Table 3 (configuration I of every model), configuration II, the motion", flush=True)
    res = run_all(params, stiffening=stiff, log=say)
    pv = ex.paper_values()
    for model in ex.MODELS:
        case = res["cases"][(model, "I")]
        print(f"example 2, model {model}, configuration I (crank angle {case.params['crank_angle']:g} rad), "
              f"{case.wall_s:.1f} s wall")
        for r in ex.comparison(case, pv):
            print(f"  {r['key']:15s} paper {r['paper']: 9.4g} {r['unit']}  computed {r['computed']: 9.4f} {r['unit']}  "
                  f"deviation {r['deviation']:+.4f} {r['unit']}")
    doc, figs = _doc_and_figures(args, "example2.md", lambda figdir: figures(res, figdir))
    if args.json:
        write_json(args.json, {m: res["cases"][(m, "I")].values for m in ex.MODELS})
        console.wrote(args.json, "Table 3 values (JSON)")
    write_text(doc, document(pv, res, figs, time.perf_counter() - t0))
    console.wrote(doc, f"comparison document ({time.perf_counter() - t0:.0f} s wall)")
    return 0
