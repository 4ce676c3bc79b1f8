"""Run the analyses of a multibody system file: statics, dynamics, reactions, internal forces.

``flexsid run SYSTEM.toml [--analysis NAME] [--param NAME=VALUE ...] [--json OUT] [--csv DIR]
[--plot PNG] [--no-geometric-stiffening]``. A system file is a TOML file or the name of one in
data/systems (schema: docs/mbs.md). Prints a summary per analysis; --json writes every number,
--csv one file per dynamic analysis (time series; beside the JSON file when --csv is not given),
--plot the configurations (PNG) and, when there are dynamic analyses, their time histories
(PNG_history.png).

Finished work is kept: when an analysis fails (exit 1 or 3) or the run is interrupted (Ctrl-C,
exit 130; SIGTERM, 143), the JSON and CSV files are still written, with the analyses that
finished, the stopped one (its samples so far) and a ``status`` per analysis (``finished``,
``failed``, ``interrupted``); ``not_run`` lists the rest.
"""

from __future__ import annotations

import sys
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
    """One dynamic analysis's time series as CSV (csv module: names with commas or quotes are quoted)."""
    from flexsid import atomic

    cols = list(ts["columns"])
    header = ["t"] + cols
    rows = ([float(t)] + [float(ts["columns"][c][k]) for c in cols] for k, t in enumerate(ts["t"]))
    if hasattr(atomic, "write_csv"):
        atomic.write_csv(path, header, rows)
        return
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([repr(v) for v in row] for row in rows)
    atomic.write_text(path, buf.getvalue())


def _print_result(name: str, r: dict) -> None:
    """The summary lines of one analysis (stdout, flushed: a long run shows each as it finishes)."""
    if r.get("status") in ("failed", "interrupted"):
        n = len(r.get("time_series", {}).get("t", []))
        kept = f", {n} samples kept" if r["type"] == "dynamic" else ""
        print(f"  {name} ({r['type']}): {r['status'].upper()}{kept}", flush=True)
        return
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
    sys.stdout.flush()


def run(args) -> int:
    import time

    from flexsid.atomic import write_json
    from flexsid.errors import FlexsidError
    from flexsid.paths import resolve_data_file
    from mbs.parameters import parse_overrides
    from mbs.runner import analyses_to_run, public, run_analyses
    from mbs.system_file import load_system_file

    t0 = time.perf_counter()
    path = resolve_data_file(args.system, "systems")
    doc = load_system_file(path, parse_overrides(args.param),
                           stiffening=False if args.no_geometric_stiffening else None)
    todo = analyses_to_run(doc, args.analysis)
    progress = None if not args.no_progress else False
    print(f"{doc.name}: {len(todo)} analysis(es), geometric stiffening {'on' if doc.stiffening else 'off'}",
          flush=True)
    failure = None
    try:
        results = run_analyses(doc, args.analysis, progress=progress, on_done=_print_result)
    except (FlexsidError, KeyboardInterrupt, MemoryError, RecursionError) as exc:
        if not hasattr(exc, "results"):  # stopped before any analysis ran: nothing to keep
            raise
        failure, results = exc, exc.results  # keep and write what was finished (and the stopped run's samples)
        stopped = list(results)[-1]
        _print_result(stopped, results[stopped])
    status = "finished" if failure is None else results[list(results)[-1]]["status"]
    out = {"system": doc.name, "system_file": str(path), "parameters": doc.params,
           "geometric_stiffening": doc.stiffening, "status": status,
           "not_run": [n for n in todo if n not in results], "analyses": public(results),
           "wall_time_s": time.perf_counter() - t0}
    if args.json:
        write_json(args.json, out)
    csv_dir = Path(args.csv) if args.csv else (Path(args.json).parent if args.json else None)
    if csv_dir is not None:
        stem = Path(args.json).stem if args.json else doc.name
        for name, r in results.items():
            if "time_series" in r:
                _write_csv(csv_dir / f"{stem}_{name}.csv", r["time_series"])
    if args.plot and not isinstance(failure, KeyboardInterrupt):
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
