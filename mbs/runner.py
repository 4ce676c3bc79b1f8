"""Running the analyses of a system file in order, each from the state another one left.

An analysis starts from the file's initial state (assembled onto the constraints) or, with
``from = "NAME"``, from the final state of an earlier analysis. ``remove`` and ``set`` change the
system for it (a spring cut, a drive angle changed); the changes of the analysis it starts from
carry over. Static analyses run Newton with load stepping (``mbs.statics``); dynamic ones
integrate (``mbs.dynamics``), optionally until the kinetic energy falls below ``until_rest`` [J]
and optionally end with a static Newton polish (``final_static``): the two routes to the
equilibrium after a change of the system.
"""

from __future__ import annotations

import time

import numpy as np

from flexsid.errors import InputError

from .dynamics import IntegrationFailed, simulate
from .outputs import evaluate_outputs, flatten
from .statics import StaticSolver, assemble
from .system_file import SystemDoc, build_system


def _chain(doc: SystemDoc, name: str) -> list[dict]:
    by = {a["name"]: a for a in doc.analyses}
    out = []
    while name is not None:
        a = by[name]
        out.append(a)
        name = a["from"]
    return out[::-1]


def run_analyses(doc: SystemDoc, only: str | None = None, *, progress: bool | None = None,
                 time_series: bool = True) -> dict:
    """Run all analyses (or ``only`` one and those it starts from). Returns name -> result dict."""
    names = [a["name"] for a in doc.analyses]
    if only is not None and only not in names:
        raise InputError(f"--analysis {only!r} is not an analysis of this file (analyses: {', '.join(names)})",
                         file=str(doc.path))
    todo = [a["name"] for a in _chain(doc, only)] if only else names
    results: dict = {}
    states: dict = {}
    effective: dict = {}
    for a in doc.analyses:
        if a["name"] not in todo:
            continue
        src = a["from"]
        remove = list(effective[src]["remove"]) if src else []
        setv = dict(effective[src]["set"]) if src else {}
        remove += [r for r in a["remove"] if r not in remove]
        setv.update(a["set"])
        effective[a["name"]] = {"remove": remove, "set": setv}
        k = next(i for i, b in enumerate(doc.analyses) if b["name"] == a["name"])
        built = build_system(doc, remove=remove, set_values=setv, field=f"analyses[{k}].set")
        sysm = built.system
        t0 = 0.0
        if src:
            st = states[src]
            x0, u0 = st["x"], st["u"]
            if doc_type(doc, src) == "dynamic" and a["type"] == "dynamic":
                t0 = st["t"]
        else:
            x0, u0 = sysm.x0(), sysm.u0()
        wall0 = time.perf_counter()
        if a["type"] == "static":
            u0 = np.zeros_like(u0)
        x, u = assemble(sysm, t0, x0, u0)
        res = {"type": a["type"], "from": src, "removed": remove, "set": setv,
               "redundant_constraints": list(sysm.redundant_rows)}
        if a["type"] == "static":
            solver = StaticSolver(sysm, t0, tol=a["tol"], maxiter=a["maxiter"])
            sr = solver.solve(x, None, load_steps=a["load_steps"], label=f"analysis {a['name']!r}")
            x, lam, u = sr.x, sr.lam, np.zeros(sysm.nv)
            res["newton"] = {"iterations": sr.iterations, "load_steps": sr.load_steps, "residual": sr.residual,
                             "history": sr.history}
            t_end = t0
        else:
            stop = None
            if a["until_rest"] is not None:
                thr = a["until_rest"]

                def stop(t, xx, uu, thr=thr, sysm=sysm):
                    return t > 0.0 and sysm.energy(t, xx, uu)["kinetic"] < thr

            try:
                dr = simulate(sysm, t0 + a["t_end"], t0=t0, x0=x, u0=u, output_step=a["output_step"],
                              method=a["method"], rtol=a["rtol"], atol=a["atol"], max_step=a["max_step"],
                              step=a.get("step"), spectral_radius=a.get("spectral_radius"),
                              project=a["project"], progress=progress, stop=stop)
            except IntegrationFailed as exc:
                # keep what was computed: the samples so far become this analysis's (failed) result
                dr = exc.partial
                res["status"] = "failed"
                res["error"] = str(exc)
                if len(dr.t) and time_series:
                    res["time_series"] = _series(built, doc, sysm, dr)
                res["integrator"] = dr.stats
                res["_built"] = built
                res["_dynamic"] = dr
                results[a["name"]] = res
                exc.results = results
                raise
            x, u, lam = dr.x[-1], dr.u[-1], dr.lam[-1]
            t_end = float(dr.t[-1])
            res["integrator"] = dr.stats
            res["_dynamic"] = dr  # the samples with their multipliers (DynamicResult)
            res["constraint_violation_max"] = float(np.max(dr.constraint_violation)) if len(dr.t) else 0.0
            if time_series:
                res["time_series"] = _series(built, doc, sysm, dr)
            if a["final_static"]:
                solver = StaticSolver(sysm, t_end)
                sr = solver.solve(x, lam, label=f"analysis {a['name']!r} (final static)")
                x, lam, u = sr.x, sr.lam, np.zeros(sysm.nv)
                res["final_static"] = {"iterations": sr.iterations, "residual": sr.residual}
        res["t"] = t_end
        res["final"] = evaluate_outputs(built, t_end, x, u, lam, doc.outputs)
        res["wall_s"] = time.perf_counter() - wall0
        res["_built"] = built
        res["_state"] = {"t": t_end, "x": x, "u": u, "lam": lam}
        states[a["name"]] = {"t": t_end, "x": x, "u": u}
        results[a["name"]] = res
    return results


def _series(built, doc, sysm, dr) -> dict:
    """Time series of the named outputs (or the energy) at the samples of a dynamic result."""
    cols: dict[str, list] = {}
    for kk in range(len(dr.t)):
        vals = evaluate_outputs(built, float(dr.t[kk]), dr.x[kk], dr.u[kk], dr.lam[kk], doc.outputs, full=False)
        if not doc.outputs:
            vals = {"energy": sysm.energy(float(dr.t[kk]), dr.x[kk], dr.u[kk])}
        for c, v in flatten(vals).items():
            cols.setdefault(c, []).append(v)
    return {"t": dr.t.tolist(), "columns": cols, "constraint_violation": dr.constraint_violation.tolist()}


def doc_type(doc, name):
    return next(a["type"] for a in doc.analyses if a["name"] == name)


def public(results: dict) -> dict:
    """The results without the private objects, for JSON."""
    out = {}
    for name, r in results.items():
        d = {k: v for k, v in r.items() if not k.startswith("_")}
        st = r.get("_state")
        if st is not None:  # a failed dynamic run has its samples only
            d["state"] = {"x": np.asarray(st["x"]).tolist(), "u": np.asarray(st["u"]).tolist(),
                          "multipliers": np.asarray(st["lam"]).tolist()}
        out[name] = d
    return out
