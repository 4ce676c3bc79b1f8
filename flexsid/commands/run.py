"""Run the analyses of a multibody system file: statics, dynamics, reactions, internal forces.

``flexsid run SYSTEM.toml [--analysis NAME] [--param NAME=VALUE ...] [--json OUT] [--csv DIR]
[--plot PNG] [--no-geometric-stiffening]``. A system file is a TOML file or the name of one in
data/systems (schema: docs/mbs.md). Prints a summary per analysis; --json writes every number,
--csv one file per dynamic analysis (time series; beside the JSON file when --csv is not given),
--plot the configurations (PNG) and, when there are dynamic analyses, their time histories
(PNG_history.png).
"""

from __future__ import annotations

from pathlib import Path


def add_arguments(p):
    p.add_argument("system", help="system file (TOML) or the name of a shipped one (data/systems)")
    p.add_argument("--analysis", metavar="NAME", help="run only this analysis (and those it starts from)")
    p.add_argument("--param", metavar="NAME=VALUE", action="append", default=[],
                   help="override a [parameters] entry (repeatable)")
    p.add_argument("--json", metavar="OUT", help="write every number to this JSON file")
    p.add_argument("--csv", metavar="DIR", help="write the time series of dynamic analyses as CSV files here")
    p.add_argument("--plot", metavar="PNG", help="plot the configurations (and time histories to PNG_history.png)")
    p.add_argument("--no-geometric-stiffening", action="store_true",
                   help="switch off the first-order (geometric stiffening) terms of all flexible bodies")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _write_csv(path: Path, ts: dict) -> None:
    from flexsid.atomic import write_text

    cols = list(ts["columns"])
    lines = [",".join(["t"] + cols)]
    for k, t in enumerate(ts["t"]):
        lines.append(",".join([repr(float(t))] + [repr(float(ts["columns"][c][k])) for c in cols]))
    write_text(path, "\n".join(lines) + "\n")


def run(args) -> int:
    import time

    from flexsid.atomic import write_json
    from flexsid.paths import resolve_data_file
    from mbs.parameters import parse_overrides
    from mbs.runner import public, run_analyses
    from mbs.system_file import load_system_file

    t0 = time.perf_counter()
    path = resolve_data_file(args.system, "systems")
    doc = load_system_file(path, parse_overrides(args.param),
                           stiffening=False if args.no_geometric_stiffening else None)
    progress = None if not args.no_progress else False
    from flexsid.errors import NumericalError

    failure = None
    try:
        results = run_analyses(doc, args.analysis, progress=progress)
    except NumericalError as exc:
        if not hasattr(exc, "results"):
            raise
        failure, results = exc, exc.results  # a dynamic run that blew up: keep and write what it computed
    print(f"{doc.name}: {len(results)} analysis(es), geometric stiffening {'on' if doc.stiffening else 'off'}")
    for name, r in results.items():
        if r.get("status") == "failed":
            n = len(r.get("time_series", {}).get("t", []))
            print(f"  {name} ({r['type']}): FAILED, {n} samples kept")
            continue
        fin = r["final"]
        line = f"  {name} ({r['type']}"
        if r["type"] == "static":
            line += f", {r['newton']['iterations']} Newton iterations, residual {r['newton']['residual']:.2e}"
        else:
            st = r["integrator"]
            line += (f", t = {r['t']:.6g} s, {st['steps']} steps, {st['wall_s']:.2f} s wall, "
                     f"max constraint violation {r['constraint_violation_max']:.1e}")
        line += f"): energy {fin['energy']['total']:.6g} J"
        print(line)
        if r["redundant_constraints"]:
            print(f"    redundant constraint rows switched off: {', '.join(r['redundant_constraints'])}")
        for oname, val in fin["outputs"].items():
            print(f"    {oname}: {_short(val)}")
    out = {"system": doc.name, "system_file": str(path), "parameters": doc.params,
           "geometric_stiffening": doc.stiffening, "analyses": public(results),
           "wall_time_s": time.perf_counter() - t0}
    if args.json:
        write_json(args.json, out)
    csv_dir = Path(args.csv) if args.csv else (Path(args.json).parent if args.json else None)
    if csv_dir is not None:
        stem = Path(args.json).stem if args.json else doc.name
        for name, r in results.items():
            if "time_series" in r:
                _write_csv(csv_dir / f"{stem}_{name}.csv", r["time_series"])
    if args.plot:
        from mbs.plots import plot_configurations, plot_histories

        plot_configurations(results, args.plot, title=doc.name)
        p = Path(args.plot)
        plot_histories(results, p.with_name(p.stem + "_history" + (p.suffix or ".png")))
    if failure is not None:
        raise failure
    return 0


def _short(v, depth=0) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        if len(v) > 6:
            return f"[{len(v)} values]"
        return "[" + ", ".join(_short(a, depth + 1) for a in v) + "]"
    if isinstance(v, dict):
        if depth >= 2:
            return "{...}"
        items = [(k, a) for k, a in v.items() if not isinstance(a, str) and "inertial" not in k]
        return "{" + ", ".join(f"{k}: {_short(a, depth + 1)}" for k, a in items[:8]) + "}"
    return str(v)
