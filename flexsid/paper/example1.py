"""The paper's first example end to end: reduce the beam, run the system, read the paper's quantities.

Schwertassek, v. Dombrowski, Wallrapp (1999), section 2.1: a flexible beam AB (2 m) on a revolute
joint with a rotational damper at A, the rigid body 2 bracketed to beam node 3 through the node
frame 3,1 (+90 deg), the spring C-D; configuration I is the equilibrium on the spring, configuration
II the one after the spring is cut.

Models: C1..C7, T2, T7, B2, B7, B8 (one flexible body, the SID of data/models/paper_beam.toml with
data/modesets/<model>.toml; system file data/paper/example1/beam.toml) and ``ref`` (10 flexible bodies
of one element each, tangent frames, the clamped element's static modes; data/paper/example1/ref.toml).
The SID files are made here, with ``material.youngs_modulus`` overridden, and cached in a user cache
folder (:mod:`flexsid.cache`: ``$FLEXSID_CACHE_DIR``, else the platform's user cache folder), never
inside the data folder or the source tree.

Routes to configuration II: ``dynamic`` (the damped motion from I for ``t_release`` s with Radau, then a
static Newton polish: the paper's route, Figure 7) and ``static`` (Newton from I with the spring removed,
load stepping) and ``hanging`` (Newton from the straight beam hanging down, the spring removed).
``dynamic`` is the default of the one-body chord and Buckens models, ``static`` that of ``ref`` (10 bodies:
the motion costs minutes and the Radau run failed at t = 0.71 s), ``hanging`` that of T2, T7 (their
configuration I is far outside the linear range of the tangent frame, node 3 2.3 m from A; neither the
motion nor statics from there reach configuration II), see docs/example1.md.

Internal forces: F_n and L_b from the modal stresses (section_forces of the SID) with the linearised
strain of eq. (6) ("The forces F_n and moments L_b are obtained using the linearized strain-displacement
relations (6)", paper section 2.3): F_n = EA w1'. The solver's F_n = EA (w1' + w2'^2 / 2) is reported
beside it (``Fn_quadratic``); in a floating-frame model whose axial coordinates do not carry the
foreshortening it is not a stress (tens of kN here), see docs/example1.md.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.paths import data_dir
from flexsid.sid import read_sid_hdf5

BEAM_MODELS = ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "T2", "T7", "B2", "B7", "B8")
MODELS = BEAM_MODELS + ("ref",)
PARAMETERS = ("spring_stiffness", "body2_mass", "body2_inertia", "youngs_modulus")
KEYS = ("rho1_node2", "rho2_node2", "rho1_node3", "rho2_node3", "alpha3_node1", "alpha3_node3",
        "F1_node1", "F1_node3", "L3_node1", "L3_node3", "Fn_0", "Fn_half", "Fn_l", "Lb_0", "Lb_half", "Lb_l")
ELEMENT_OVERRIDES = {"geometry.length": 0.2, "discretisation.elements": 1,
                     "nodes": {"1": {"s": 0.0}, "2": {"s": 1.0}}}
YOUNGS = 7.0e10


def example_dir() -> Path:
    return data_dir() / "paper" / "example1"


def system_path(model: str) -> Path:
    return example_dir() / ("ref.toml" if model == "ref" else "beam.toml")


def cache_dir() -> Path:
    """The cache folder of example 1's SID files (:func:`flexsid.cache.cache_dir`)."""
    from flexsid.cache import cache_dir as user_cache

    return user_cache("paper_example1")


ROUTES = ("dynamic", "static", "hanging")


def default_route(model: str) -> str:
    """Configuration II: the damped motion from I (chord / Buckens models and ref), statics from the hanging
    beam (tangent models: their configuration I lies outside their linear range)."""
    if model.startswith("T"):
        return "hanging"
    return "dynamic"


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise InputError(f"--model must be one of {', '.join(MODELS)}, got {model!r}")


def sid_file(model: str, youngs_modulus: float = YOUNGS) -> Path:
    """The beam's SID for ``model`` (for ``ref``: one element), made once and cached."""
    from .sid_cache import cached_sid

    _check_model(model)
    mfile = data_dir() / "models" / "paper_beam.toml"
    if model == "ref":
        msfile = example_dir() / "modesets" / "element.toml"
        overrides = dict(ELEMENT_OVERRIDES)
    else:
        msfile = data_dir() / "modesets" / f"{model}.toml"
        overrides = {}
    overrides["material.youngs_modulus"] = float(youngs_modulus)
    name = "element" if model == "ref" else model
    return cached_sid(mfile, msfile, overrides, cache_dir(), f"paper_beam_{name}")


@dataclass
class Case:
    """One run: the paper's quantities (``values``, SI) and what they came from."""

    model: str
    config: str
    route: str
    stiffening: bool
    params: dict
    values: dict
    extra: dict = field(default_factory=dict)
    curves: dict = field(default_factory=dict)
    shape: dict = field(default_factory=dict)
    history: dict | None = None
    wall_s: float = 0.0


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _side(rec: dict, body: str) -> dict:
    for k in ("i", "j"):
        if rec[k].get("body") == body:
            return rec[k]
    raise KeyError(body)


def _stations(bf: dict, key: str, x0: float) -> dict:
    """Station values of an internal_forces output: x=0 from the right, x=l from the left, inside the mean."""
    x = np.asarray(bf["x"], float)
    left = np.asarray(bf[key + "_left"], float)
    right = np.asarray(bf[key + "_right"], float)
    return {"x": x + x0, "left": left, "right": right}


@functools.lru_cache(maxsize=32)
def _mesh_and_shapes(sid_path: Path, stamp: tuple) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 2) [m], displacement shapes (nq, n, 2)) of a SID file; ``stamp`` (size, mtime, inode)
    makes a rewritten file a new entry: a motion's snapshots read each body's SID once."""
    sid = read_sid_hdf5(sid_path)
    return (np.asarray(sid.mesh["points"], float)[:, :2], np.asarray(sid.fields["displacement"], float)[:, :, :2])


def _beam_shape(sid_path: Path, body: dict, npts: int | None = None) -> np.ndarray:
    """Inertial (x, y) of the SID mesh points of a planar body in the given state."""
    st = os.stat(sid_path)
    pts, disp = _mesh_and_shapes(Path(sid_path), (st.st_size, st.st_mtime_ns, st.st_ino))
    q = np.asarray(body["q"], float)
    u = np.tensordot(q, disp, axes=(0, 0)) if q.size else 0.0
    xy = (_rot(body["alpha3"]) @ (pts + u).T).T + np.asarray(body["position"][:2])
    return xy[np.argsort(pts[:, 0])]


def run_case(model: str, config: str, params: dict | None = None, *, stiffening: bool = True,
             node_rotation: str | None = None, route: str | None = None, history: bool = False) -> Case:
    """Configuration ``I`` or ``II`` of ``model``; ``params`` overrides PARAMETERS (and t_release)."""
    import time

    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    _check_model(model)
    if config not in ("I", "II"):
        raise InputError(f"--config must be I or II, got {config!r}")
    params = dict(params or {})
    if route is None:
        route = default_route(model)
    if route not in ROUTES:
        raise InputError(f"route must be one of {', '.join(ROUTES)}, got {route!r}")
    t0 = time.perf_counter()
    E = float(params.get("youngs_modulus", YOUNGS))
    sp = sid_file(model, E)
    overrides = {**params, "sid_file": str(sp)}
    if config == "II" and route == "hanging":
        overrides["beam_angle_deg"] = -90.0
    doc = load_system_file(system_path(model), overrides, stiffening=None if stiffening else False,
                           node_rotation=node_rotation)
    analysis = "configuration_I" if config == "I" else {"dynamic": "configuration_II", "static":
                                                        "configuration_II_static",
                                                        "hanging": "configuration_II_hanging"}[route]
    res = run_analyses(doc, analysis, progress=False, time_series=history).analyses[analysis].record
    fin = res["final"]
    out = fin["outputs"]
    bodies = fin["bodies"]
    ref = model == "ref"
    b1 = "el1" if ref else "beam"
    bl = "el10" if ref else "beam"
    n2, n3 = ("el5.2", "el10.2") if ref else ("beam.2", "beam.3")
    v: dict = {}
    p2, p3 = out["nodes"][n2], out["nodes"][n3]
    v["rho1_node2"], v["rho2_node2"] = float(p2[0]), float(p2[1])
    v["rho1_node3"], v["rho2_node3"] = float(p3[0]), float(p3[1])
    v["alpha3_node1"] = float(out["alpha_node1"]["alpha3"])
    v["alpha3_node3"] = float(out["alpha_node3"]["alpha3"])
    # loads on the beam from joint A and bracket B, in the frame of body 1 (ref: el1, the tangent frame at A)
    Ra = _rot(bodies[b1]["alpha3"]).T
    ra = _side(out["reaction_A"], b1)
    rb = _side(out["reaction_B"], bl)
    Fa = Ra @ np.asarray(ra["F_inertial"][:2], float)
    Fb = Ra @ np.asarray(rb["F_inertial"][:2], float)
    v["F1_node1"], v["L3_node1"] = float(Fa[0]), float(ra["L_inertial"][2])
    v["F1_node3"], v["L3_node3"] = float(Fb[0]), float(rb["L_inertial"][2])
    extra = {"F2_node1": float(Fa[1]), "F2_node3": float(Fb[1])}
    # internal forces
    curves: dict = {}
    if ref:
        segs = [(f"forces_el{k}", 0.2 * (k - 1)) for k in range(1, 11)]
    else:
        segs = [("beam_forces", 0.0)]
    for key, lab in (("N_linear", "Fn"), ("F_n", "Fn_quadratic"), ("L_b", "Lb")):
        xs, ls, rs = [], [], []
        for name, x0 in segs:
            st = _stations(out[name], key, x0)
            xs.append(st["x"]), ls.append(st["left"]), rs.append(st["right"])
        x = np.concatenate(xs)
        left = np.concatenate(ls)
        right = np.concatenate(rs)
        curves[lab] = {"x": x.tolist(), "left": left.tolist(), "right": right.tolist()}
        # x = 0: the section just right of A; x = l: just left of B; x = l/2: mean of both sides
        i_half = np.flatnonzero(np.isclose(x, 1.0))
        half = 0.5 * (left[i_half[0]] + right[i_half[-1]])
        d = extra if lab == "Fn_quadratic" else v
        e0, el = float(right[0]), float(left[-1])
        if key == "N_linear" and not ref:
            # the FE axial field is linear per element (N constant): the end values of the smooth modal
            # N(x) by linear extrapolation of the two outermost element values (O(h^2))
            e0 = float(1.5 * right[0] - 0.5 * right[1])
            el = float(1.5 * left[-1] - 0.5 * left[-2])
        d[f"{lab}_0"], d[f"{lab}_half"], d[f"{lab}_l"] = e0, float(half), el
    v = {k: v[k] for k in KEYS}
    # shape of the beam and body 2
    shape = {}
    if ref:
        xy = [_beam_shape(sp, bodies[f"el{k}"]) for k in range(1, 11)]
        shape["beam"] = np.concatenate(xy).tolist()
    else:
        shape["beam"] = _beam_shape(sp, bodies["beam"]).tolist()
    shape["body2"] = [p3[:2], out["nodes"]["body2.C"][:2]]
    hist = None
    if history and "time_series" in res:
        ts = res["time_series"]
        c = ts["columns"]
        hist = {"t": ts["t"], "alpha3_node1": c["alpha_node1.alpha3"], "alpha3_node3": c["alpha_node3.alpha3"],
                "rho1_node3": c[f"nodes.{n3}.x"], "rho2_node3": c[f"nodes.{n3}.y"],
                "rho1_node2": c[f"nodes.{n2}.x"], "rho2_node2": c[f"nodes.{n2}.y"]}
    if "newton" in res:
        extra["newton_iterations"] = res["newton"]["iterations"]
    if "integrator" in res:
        extra["integrator"] = {k: res["integrator"][k] for k in ("steps", "wall_s") if k in res["integrator"]}
        extra["t_release"] = res["t"]
    return Case(model, config, route if config == "II" else "static", stiffening, params, v, extra, curves,
                shape, hist, time.perf_counter() - t0)


# ----------------------------------------------------------------------------------------------------------
# the paper's numbers and the comparison


def paper_values_path() -> Path:
    """Where paper_values.json is: $FLEXSID_PAPER_VALUES, else the copy shipped in data/paper/ (the
    paper's tables and equations, transcribed from the paper and checked)."""
    from flexsid.paths import data_dir

    cands = [os.environ.get("FLEXSID_PAPER_VALUES", ""), str(data_dir() / "paper" / "paper_values.json")]
    for c in cands:
        if c and Path(c).is_file():
            return Path(c)
    raise InputError("paper_values.json not found (set FLEXSID_PAPER_VALUES)")


def paper_values() -> dict:
    """paper_values.json, example 1."""
    import json

    return json.loads(paper_values_path().read_text())["example1_rotating_beam"]


POS = ("rho1_node2", "rho2_node2", "rho1_node3", "rho2_node3")
ANG = ("alpha3_node1", "alpha3_node3")


def paper_units(key: str, value: float) -> float:
    """SI -> the paper's table units (mm, mrad; N, N m unchanged)."""
    return value * 1000.0 if key in POS + ANG else value


UNIT = {**{k: "mm" for k in POS}, **{k: "mrad" for k in ANG}}


def comparison_rows(pv: dict, cases: dict) -> list[dict]:
    """Every entry of Table 1 and eqs. (8)-(11) with the computed value: list of rows."""
    rows = []
    t1 = pv["table1"]
    for cfg, tkey in (("I", "configuration_I"), ("II", "configuration_II")):
        for model, vals in t1[tkey].items():
            if (model, cfg) not in cases:
                continue
            for k, pval in vals.items():
                rows.append({"source": f"Table 1, {cfg}", "model": model, "config": cfg, "key": k,
                             "unit": UNIT.get(k, ""), "paper": pval,
                             "computed": paper_units(k, cases[(model, cfg)].values[k])})
    nl = pv["node_loads"]
    for src, model, cfg in (("eq8_C1_configuration_I", "C1", "I"), ("eq9_C1_configuration_II", "C1", "II"),
                            ("eq10_ref_configuration_II", "ref", "II"), ("eq11_ref_configuration_II", "ref", "II")):
        if (model, cfg) not in cases:
            continue
        for k, pval in nl[src].items():
            if k == "note":
                continue
            unit = "N" if k.startswith("F") else "N m"
            rows.append({"source": f"eq. ({src[2:4].strip('_')})", "model": model, "config": cfg, "key": k,
                         "unit": unit, "paper": pval, "computed": cases[(model, cfg)].values[k]})
    for r in rows:
        r["deviation"] = r["computed"] - r["paper"]
    return rows


ALL_CASES = ([(m, "I") for m in ("C1", "C7")]
             + [(m, "II") for m in BEAM_MODELS + ("ref",)])


def run_all(params: dict | None = None, *, log=print) -> dict:
    """Every case of docs/example1.md (Table 1, eqs. (8)-(11), the routes and variants of C7), with a
    progress bar over the cases (flexsid.console.progress)."""
    from flexsid.console import progress

    bar = progress(total=len(ALL_CASES) + 8, desc="example 1", unit="case")

    def case(*a, **kw):
        c = run_case(*a, **kw)
        bar.update(1)
        return c

    cases = {}
    for model, cfg in ALL_CASES:
        if (model, cfg) == ("C7", "II"):  # the motion of Figure 7: 15 s instead of 6 s
            c = case(model, cfg, {"t_release": 15.0, **(params or {})}, history=True)
        else:
            c = case(model, cfg, params)
        log(f"  {model:4s} configuration {cfg:2s} ({c.route}): {c.wall_s:6.1f} s")
        cases[(model, cfg)] = c
    c = case("C7", "II", params, stiffening=False)
    log(f"  C7   configuration II without geometric stiffening ({c.route}): {c.wall_s:6.1f} s")
    cases[("C7", "II", "no-stiffening")] = c
    c = case("C7", "II", params, route="static")
    log(f"  C7   configuration II by statics from I: {c.wall_s:6.1f} s")
    cases[("C7", "II", "static")] = c
    c = case("C7", "II", params, route="hanging")
    log(f"  C7   configuration II by statics from the hanging beam: {c.wall_s:6.1f} s")
    cases[("C7", "II", "hanging")] = c
    c = case("C7", "II", {**(params or {}), "youngs_modulus": YOUNGS * 1e6}, route="static")
    log(f"  C7   configuration II, rigid beam (E x 1e6, statics from I): {c.wall_s:6.1f} s")
    cases[("C7", "II", "rigid")] = c
    c = case("C7", "II", params, route="static", node_rotation="linear")
    log(f"  C7   configuration II with linear (Taylor) node frames, statics from I: {c.wall_s:6.1f} s")
    cases[("C7", "II", "linear-node-frames")] = c
    c = case("C7", "I", params, node_rotation="linear")
    cases[("C7", "I", "linear-node-frames")] = c
    c = case("C7", "I", {**(params or {}), "youngs_modulus": YOUNGS * 1e6})
    cases[("C7", "I", "rigid")] = c
    c = case("C7", "I", params, stiffening=False)
    cases[("C7", "I", "no-stiffening")] = c
    bar.close()
    return cases


def format_table(rows: list[dict]) -> str:
    head = "| source | model | quantity | unit | paper | computed | deviation |\n|---|---|---|---|---|---|---|\n"
    body = "".join(f"| {r['source']} | {r['model']} | {r['key']} | {r['unit']} | {r['paper']:g} | "
                   f"{r['computed']:.1f} | {r['deviation']:+.1f} |\n" if r["unit"] in ("mm", "mrad") else
                   f"| {r['source']} | {r['model']} | {r['key']} | {r['unit']} | {r['paper']:g} | "
                   f"{r['computed']:.2f} | {r['deviation']:+.2f} |\n" for r in rows)
    return head + body


# ----------------------------------------------------------------------------------------------------------
# the qualitative findings of the paper's section 2.4, measured on the configuration-II solutions


def _curve(case, key: str):
    """(x, value) at the distinct stations of a curve: the mean of both sides, and of the bodies that meet
    at a station (``ref``: the two elements at a node)."""
    cv = case.curves[key]
    x = np.asarray(cv["x"], float)
    y = 0.5 * (np.asarray(cv["left"], float) + np.asarray(cv["right"], float))
    xu, inv = np.unique(np.round(x, 12), return_inverse=True)
    return xu, np.bincount(inv, y) / np.bincount(inv)


def _extrema(y: np.ndarray) -> int:
    d = np.sign(np.diff(y))
    d = d[d != 0]
    return int(np.sum(d[1:] != d[:-1]))


def findings(cases: dict) -> dict:
    """Section 2.4 of the paper, measured: ``cases`` maps (model, "II") -> Case (those present are used).

    Per model: the largest deviation of F_n(x) and L_b(x) from ``ref`` (at ref's stations, N and N m), the
    number of local extrema of L_b(x), the deviation of L_b from ref on [1.5, 1.8] m and on [0, 0.5] m (the
    oscillation near x = l), F_n(0) - F_n(l), and |L_b(0)| (the dynamical boundary condition at A)."""
    ref = cases.get(("ref", "II"))
    out = {}
    if ref is None:
        return out
    xr, Fr = _curve(ref, "Fn")
    _, Lr = _curve(ref, "Lb")
    for (model, cfg, *tag), c in cases.items():
        if cfg != "II" or tag or model == "ref":
            continue
        x, F = _curve(c, "Fn")
        _, Lb = _curve(c, "Lb")
        eL = Lb - np.interp(x, xr, Lr)
        near, far = (x >= 1.5) & (x <= 1.8), x <= 0.5
        out[model] = {
            "Fn_max_dev_vs_ref": float(np.abs(np.interp(xr, x, F) - Fr).max()),
            "Lb_max_dev_vs_ref": float(np.abs(np.interp(xr, x, Lb) - Lr).max()),
            "Lb_extrema": _extrema(Lb),
            "Lb_dev_near_l": float(np.abs(eL[near]).max()),
            "Lb_dev_near_0": float(np.abs(eL[far]).max()),
            "Fn_0_minus_Fn_l": float(c.values["Fn_0"] - c.values["Fn_l"]),
            "Lb_0_abs": float(abs(c.values["Lb_0"])),
            "Fn_l": float(c.values["Fn_l"]), "Lb_l": float(c.values["Lb_l"]),
            "F1_node3": float(c.values["F1_node3"]), "L3_node3": float(c.values["L3_node3"]),
        }
    out["ref"] = {"Fn_0_minus_Fn_l": float(ref.values["Fn_0"] - ref.values["Fn_l"]), "Lb_extrema": _extrema(Lr)}
    return out
