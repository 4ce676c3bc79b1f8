"""The paper's second example: the slider crank's static equilibria (Table 3).

Schwertassek, v. Dombrowski, Wallrapp (1999), section 3: the crank AB (0.6 m, body 1), the coupler BD
(2 m, body 2), the rigid slider (body 3, 8.4 kg, 0.028 kg m^2, mass centre at O3 = D), revolute joints
at A (crank angle beta prescribed by a drive), B and D, the slider on a horizontal prismatic joint through
E = (2.6, 0); gravity -9.81 m/s^2 in y; friction zero for the equilibria (geometry reconstruction:
data/paper/paper_values.json, "geometry_reconstruction"). Configuration I: the static equilibrium at beta = crank_angle (default 0),
configuration II: at beta = 1 rad.

Models of Table 2 (system files data/paper/example2/<model>.toml; bending modes only, longitudinal
deformation neglected):

- ``A``: crank one body, tangent frame, 1 cantilever bending mode; coupler one body, chord frame,
  1 simply-supported bending mode.
- ``B``: crank as A; coupler two bodies of 1 m joined by a bracket, chord frame, 1 SS mode each.
- ``C``: crank as A; coupler two bodies, tangent frames, 1 cantilever mode each.
- ``D``: crank one body, chord frame, 1 SS mode; coupler as B.
- ``ref``: crank two bodies of 0.3 m, coupler three bodies of 2/3 m, brackets between them; every
  sub-body chord frame, 1 SS mode + 2 static modes under unit end torques (the paper's crank sub-bodies:
  a force F2 and a torque L3 at the end; a lateral end force is taken by the chord support, and a
  chord-corrected cantilever force and torque mode span the same space as the two end-torque modes).

The SID files (beam models data/paper/example2/{crank,coupler,half}.toml, mode sets
data/paper/example2/modesets/) are made here and cached outside the data folder, as in example 1.

Quantities (SI; keys of Table 3): rho2_node2_1, rho2_node4_2, rho1_node6_3 (inertial positions);
alpha3_* (orientation of the node frame w.r.t. the inertial frame: the solver's ``angle`` output; with
the default ``node_rotation = "exponential"`` of mbs it is the body frame's angle plus the rotational
deformation theta3 of the node, the paper's linearised node frame, and ``extra`` has that sum as a check);
theta3_* (rotational deformation psi0 q at the node relative to its body frame); Lb_node1_1 = -mu3 (mu3
the driving torque at A, the paper's definition in Table 3); Lb_node4_2 the modal bending moment at
node 4,2 (model A: the mean of both sides of the section at the node; B, C, D, where node 4,2 is the
bracket between the coupler's halves: the value at the root of the second half, the first half's tip value
in ``extra``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.paths import data_dir

MODELS = ("A", "B", "C", "D", "ref")
PARAMETERS = ("crank_angle", "slider_mass", "slider_inertia", "youngs_modulus", "coupler_length", "crank_speed",
              "friction_coefficient", "friction_velocity_scale", "beam_damping", "motion_step", "motion_ramp")
COUPLER_LENGTH = 2.0
# the part of the coupler each coupler beam model stands for (its SID is made for coupler_length x this)
COUPLER_PART = {"coupler": 1.0, "half": 0.5, "coupler_third": 1.0 / 3.0}
KEYS = ("rho2_node2_1", "rho2_node4_2", "rho1_node6_3", "alpha3_node2_1", "alpha3_node3_2", "alpha3_node4_2",
        "alpha3_node5_2", "theta3_node2_1", "theta3_node3_2", "theta3_node5_2", "Lb_node1_1", "Lb_node4_2")
YOUNGS = 7.0e10
CONFIG_ANGLE = {"I": 0.0, "II": 1.0}

# per model: system-file parameter -> (beam model file, mode set), both in data/paper/example2/
SIDS = {
    "A": {"crank_sid": ("crank", "tangent_bending1"), "coupler_sid": ("coupler", "chord_bending1")},
    "B": {"crank_sid": ("crank", "tangent_bending1"), "half_sid": ("half", "chord_bending1")},
    "C": {"crank_sid": ("crank", "tangent_bending1"), "half_sid": ("half", "tangent_bending1")},
    "D": {"crank_sid": ("crank", "chord_bending1"), "half_sid": ("half", "chord_bending1")},
    "ref": {"crank_sid": ("crank_half", "ref_chord"), "coupler_sid": ("coupler_third", "ref_chord")},
}
# where the paper's nodes are in each model: (body, node label)
NODES = {
    "A": {"2,1": ("crank", "2"), "3,2": ("coupler", "3"), "4,2": ("coupler", "4"), "5,2": ("coupler", "5")},
    "B": {"2,1": ("crank", "2"), "3,2": ("coupler1", "1"), "4,2": ("coupler1", "2"), "5,2": ("coupler2", "2")},
}
NODES["C"] = NODES["B"]
NODES["D"] = NODES["B"]
NODES["ref"] = {"2,1": ("crank2", "2"), "3,2": ("coupler1", "1"), "4,2": ("coupler2", "3"), "5,2": ("coupler3", "2")}


def example_dir() -> Path:
    return data_dir() / "paper" / "example2"


def system_path(model: str) -> Path:
    return example_dir() / f"{model}.toml"


def cache_dir() -> Path:
    """The cache folder of example 2's SID files (:func:`flexsid.cache.cache_dir`)."""
    from flexsid.cache import cache_dir as user_cache

    return user_cache("paper_example2")


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise InputError(f"--model must be one of {', '.join(MODELS)}, got {model!r}")


def sid_file(beam: str, modeset: str, youngs_modulus: float = YOUNGS, coupler_length: float = COUPLER_LENGTH) -> Path:
    """The SID of data/paper/example2/<beam>.toml with modesets/<modeset>.toml, made once and cached; the
    coupler beams are made for ``coupler_length`` (the whole coupler, or its half / third)."""
    from .sid_cache import cached_sid

    over = {"material.youngs_modulus": float(youngs_modulus)}
    if beam in COUPLER_PART and float(coupler_length) != COUPLER_LENGTH:
        over["geometry.length"] = float(coupler_length) * COUPLER_PART[beam]
    return cached_sid(example_dir() / f"{beam}.toml", example_dir() / "modesets" / f"{modeset}.toml",
                      over, cache_dir(), f"{beam}_{modeset}")


def load_doc(model: str, params: dict, *, stiffening: bool = True, node_rotation: str | None = None):
    """The system document of ``model`` with ``params`` (PARAMETERS) and its SIDs made for them."""
    from mbs.system_file import load_system_file

    _check_model(model)
    for k in params:
        if k not in PARAMETERS:
            raise InputError(f"{k!r} is not a parameter of example 2 (parameters: {', '.join(PARAMETERS)})")
    overrides = dict(params)
    E = float(overrides.pop("youngs_modulus", YOUNGS))
    Lc = float(overrides.get("coupler_length", COUPLER_LENGTH))
    if not 0.6 < Lc < 100.0:
        raise InputError(f"coupler_length must exceed the crank length 0.6 m (and be below 100 m), got {Lc}")
    for name, (beam, ms) in SIDS[model].items():
        overrides[name] = str(sid_file(beam, ms, E, Lc))
    return load_system_file(system_path(model), overrides, stiffening=None if stiffening else False,
                            node_rotation=node_rotation), E


@dataclass
class Case:
    model: str
    config: str
    params: dict
    values: dict
    extra: dict = field(default_factory=dict)
    wall_s: float = 0.0


def _sid_paths(doc) -> dict:
    """body name -> its SID file (the flexible bodies of the document)."""
    out = {}
    for b in doc.data.get("bodies", []):
        if b.get("type") == "flexible":
            p = Path(str(b["sid"]))
            out[b["name"]] = p if p.is_absolute() else doc.folder / p
    return out


def shapes(doc, states: dict) -> dict:
    """Inertial (x, y) polylines of the bodies for plots: flexible bodies along their SID mesh points, the
    slider as its origin. ``states``: body -> (position, alpha3, q)."""
    from .example1 import _beam_shape

    paths = _sid_paths(doc)
    out = {}
    for name, (pos, a3, q) in states.items():
        if name in paths:
            out[name] = _beam_shape(paths[name], {"position": pos, "alpha3": a3, "q": q}).tolist()
        else:
            out[name] = [list(pos[:2])]
    return out


def _station(bf: dict, key: str, x: float) -> float:
    xs = np.asarray(bf["x"], float)
    i = np.flatnonzero(np.isclose(xs, x))
    if not i.size:
        raise InputError(f"no section station at x = {x} m")
    return float(0.5 * (np.asarray(bf[key + "_left"], float)[i[0]] + np.asarray(bf[key + "_right"], float)[i[-1]]))


def run_case(model: str, config: str, params: dict | None = None, *, stiffening: bool = True,
             node_rotation: str | None = None) -> Case:
    """Configuration ``I`` (crank_angle, default 0) or ``II`` (crank_angle 1 rad) of ``model``."""
    from mbs.runner import run_analyses

    _check_model(model)
    if config not in CONFIG_ANGLE:
        raise InputError(f"--config must be I or II, got {config!r}")
    params = dict(params or {})
    if config == "II":
        if "crank_angle" in params and float(params["crank_angle"]) != CONFIG_ANGLE["II"]:
            raise InputError("configuration II is the equilibrium at crank_angle = 1 rad; give another "
                             "crank_angle with configuration I")
        params["crank_angle"] = CONFIG_ANGLE["II"]
    params.setdefault("crank_angle", CONFIG_ANGLE["I"])
    t0 = time.perf_counter()
    doc, E = load_doc(model, params, stiffening=stiffening, node_rotation=node_rotation)
    params.pop("youngs_modulus", None)
    res = run_analyses(doc, "equilibrium", progress=False).analyses["equilibrium"].record
    fin = res["final"]
    out, bodies = fin["outputs"], fin["bodies"]
    nodes = NODES[model]
    v: dict = {}
    pos = out["nodes"]
    v["rho2_node2_1"] = float(pos[".".join(nodes["2,1"])][1])
    v["rho2_node4_2"] = float(pos[".".join(nodes["4,2"])][1])
    v["rho1_node6_3"] = float(pos["slider.origin"][0])
    extra: dict = {}
    for k in ("2,1", "3,2", "4,2", "5,2"):
        tag = "node" + k.replace(",", "_")
        body = nodes[k][0]
        th = float(out[f"theta_{tag}"]["theta"][2])
        v[f"alpha3_{tag}"] = float(out[f"alpha_{tag}"]["alpha3"])
        extra[f"alpha3_{tag}_body_plus_theta"] = float(bodies[body]["alpha3"]) + th
        extra[f"theta3_{tag}"] = th
    for k in ("2,1", "3,2", "5,2"):
        tag = "node" + k.replace(",", "_")
        v[f"theta3_{tag}"] = extra.pop(f"theta3_{tag}")
    extra.pop("theta3_node4_2", None)
    if model == "ref":
        # the crank tip's rotation relative to crank2's root node frame (the tangent at the bracket C12):
        # what the paper's theta3 at node 2,1 of ref measures (docs/example2.md)
        extra["theta3_node2_1_vs_crank_bracket"] = v["alpha3_node2_1"] - float(out["alpha_crank_bracket"]["alpha3"])
    ra = out["reaction_A"]
    v["Lb_node1_1"] = -float(ra["drive_torque"])
    extra["Lb_node1_1_modal"] = _station(out["crank_forces"], "L_b", 0.0)
    Lc = float(params.get("coupler_length", COUPLER_LENGTH))
    if model == "A":
        v["Lb_node4_2"] = _station(out["coupler_forces"], "L_b", Lc / 2.0)
    elif model == "ref":
        v["Lb_node4_2"] = _station(out["coupler_forces"], "L_b", Lc / 6.0)
    else:
        # node 4,2 is the bracket: the tip of coupler1 and the root of coupler2; reported: the root of
        # coupler2 (a cantilever mode's moment vanishes at its tip, so coupler1's value is 0 in model C,
        # where the paper has 34.6 N m; in B and D both are 0, simply-supported modes)
        l1 = float(np.asarray(out["coupler1_forces"]["L_b_left"], float)[-1])
        r2 = float(np.asarray(out["coupler2_forces"]["L_b_right"], float)[0])
        v["Lb_node4_2"] = r2
        extra["Lb_node4_2_coupler1_end"], extra["Lb_node4_2_coupler2_root"] = l1, r2
    extra["newton_iterations"] = res["newton"]["iterations"]
    extra["body_alpha3"] = {b: float(bodies[b]["alpha3"]) for b in bodies}
    extra["shapes"] = shapes(doc, {b: (bodies[b]["position"], bodies[b]["alpha3"], bodies[b]["q"]) for b in bodies})
    v = {k: v[k] for k in KEYS}
    return Case(model, config, {**params, "youngs_modulus": E}, v, extra, time.perf_counter() - t0)


def paper_values() -> dict:
    """paper_values.json, example 2 (the same lookup as example 1: $FLEXSID_PAPER_VALUES, else the copy
    shipped in data/paper/)."""
    import json

    from .example1 import paper_values_path

    return json.loads(paper_values_path().read_text())["example2_slider_crank"]


def unit(key: str) -> str:
    return "m" if key.startswith("rho") else "rad" if key[:5] in ("alpha", "theta") else "N m"


def comparison(case: Case, pv: dict | None = None) -> list[dict]:
    """Table 3 (configuration I) against ``case``: rows of key, paper, computed, deviation."""
    pv = pv or paper_values()
    tab = pv["table3_configuration_I"][case.model]
    return [{"key": k, "unit": unit(k), "paper": tab[k], "computed": case.values[k],
             "deviation": case.values[k] - tab[k]} for k in KEYS]


# ----------------------------------------------------------------------------------------------------------
# the motion over one crank revolution (Figures 14, 15 of the paper for model A; here also for ref)

MOTION_OUTPUTS = ("nodes", "reaction_A", "friction", "crank_forces", "coupler_forces", "coupler2_forces")
MOTION_COLUMNS = ("t", "crank_angle", "slider_x", "drive_torque", "friction_force", "normal_force", "slider_velocity",
                  "Lb_node1_1", "Lb_node4_2")


@dataclass
class Motion:
    model: str
    params: dict
    series: dict  # column -> list (MOTION_COLUMNS)
    integrator: dict
    shapes: list = field(default_factory=list)  # [(t, {body: xy (n, 2)})] at a few times
    wall_s: float = 0.0
    error: str | None = None  # the integrator's message where the run stopped early (``partial=True``)


def _lb(cols: dict, prefix: str, x: float) -> np.ndarray:
    """L_b at station x (mean of both sides) from the flattened internal-force columns of a time series."""
    head = f"{prefix}.x."
    n = sum(1 for c in cols if c.startswith(head))  # stations x.0 ... x.(n-1)
    xs = np.array([cols[f"{head}{k}"][0] for k in range(n)])
    i = np.flatnonzero(np.isclose(xs, x))
    if not i.size:
        raise InputError(f"no section station at x = {x} m")
    return 0.5 * (np.asarray(cols[f"{prefix}.L_b_left.{i[0]}"]) + np.asarray(cols[f"{prefix}.L_b_right.{i[-1]}"]))


def run_motion(model: str = "ref", params: dict | None = None, *, shapes_at=None, partial: bool = False,
               stiffening: bool = True) -> Motion:
    """One crank revolution from configuration I (crank_angle): the crank speed ramps up from 0 to crank_speed in
    motion_ramp (spin-up profile), dry friction in the guide (friction_coefficient, regularisation
    friction_velocity_scale), generalized-alpha with motion_step. ``partial``: where the integration fails,
    return what was computed (``error`` says why) instead of raising.

    Series (SI): crank angle beta = crank_angle + crank_speed t, slider position x of O3, the driving
    torque mu3 at A, the friction force on the slider (along x), the guide's normal force |N|, the slider
    velocity, the bending torques L_b at node 1,1 (modal, crank root) and at node 4,2 (modal, coupler
    midpoint, as in Table 3)."""
    from mbs.runner import run_analyses

    t0 = time.perf_counter()
    params = dict(params or {})
    doc, E = load_doc(model, params, stiffening=stiffening)
    doc.outputs = [o for o in doc.outputs if o.get("name") in MOTION_OUTPUTS]
    bodies = [b["name"] for b in doc.data.get("bodies", [])]
    doc.outputs += [{"name": f"state_{b}", "type": "coordinates", "body": b} for b in bodies]
    from mbs.dynamics import IntegrationFailed

    error = None
    try:
        run = run_analyses(doc, "motion", progress=False)
    except IntegrationFailed as exc:
        stopped = exc.results.analyses.get("motion")
        if not partial or stopped is None or "time_series" not in stopped.record:
            raise
        run, error = exc.results, exc.message
    mo = run.analyses["motion"].record
    ts = mo["time_series"]
    c = ts["columns"]
    t = np.asarray(ts["t"], float)
    beta0 = float(params.get("crank_angle", CONFIG_ANGLE["I"]))
    from mbs.joints import Drive

    drive = Drive("spinup", angle0=beta0, omega=float(doc.params["crank_speed"]),
                  ramp_time=float(doc.params["motion_ramp"]))
    Lc = float(params.get("coupler_length", COUPLER_LENGTH))
    series = {
        "t": t, "crank_angle": np.array([drive(tk)[0] for tk in t]), "slider_x": np.asarray(c["nodes.slider.origin.x"]),
        "drive_torque": np.asarray(c["reaction_A.drive_torque"]),
        "friction_force": np.asarray(c["friction.force"]), "normal_force": np.asarray(c["friction.normal"]),
        "slider_velocity": np.asarray(c["friction.velocity"]), "Lb_node1_1": _lb(c, "crank_forces", 0.0),
    }
    if model == "A":
        series["Lb_node4_2"] = _lb(c, "coupler_forces", Lc / 2.0)
    elif model == "ref":
        series["Lb_node4_2"] = _lb(c, "coupler_forces", Lc / 6.0)
    else:  # node 4,2 is the bracket: the root of the second half, as in Table 3
        series["Lb_node4_2"] = _lb(c, "coupler2_forces", 0.0)
    snaps = []
    for tk in (shapes_at if shapes_at is not None else np.linspace(0.0, t[-1], 13)):
        k = int(np.argmin(np.abs(t - tk)))
        st = {}
        for b in bodies:
            pre = f"state_{b}."
            q = [c[f"{pre}q{i}"][k] for i in range(1, 100) if f"{pre}q{i}" in c]
            st[b] = ([c[pre + "position.x"][k], c[pre + "position.y"][k], 0.0], c[pre + "alpha3"][k], q)
        snaps.append((float(t[k]), shapes(doc, st)))
    return Motion(model, {**params, "youngs_modulus": E}, {k: np.asarray(v).tolist() for k, v in series.items()},
                  mo["integrator"], snaps, time.perf_counter() - t0, error)


def write_motion_csv(motion: Motion, path) -> None:
    """The motion's series as CSV (one row per sample, columns MOTION_COLUMNS, SI units), atomically."""
    from flexsid.atomic import write_csv

    cols = [np.asarray(motion.series[k], float).tolist() for k in MOTION_COLUMNS]
    write_csv(path, MOTION_COLUMNS, zip(*cols), float_format=".10g")


def reaction_work(model: str = "A", t_end: float = 6.0, params: dict | None = None) -> dict:
    """The work [J] that the joint reactions do on the motion through Gf - G (reactions act through
    phi(q) = phi0 + phi1 q, the joints hold the linear node positions) over the first ``t_end`` s of the
    motion, against the work the beams' damping De takes out, from the output samples (every 0.05 s)."""
    from mbs.dynamics import IntegrationFailed
    from mbs.runner import run_analyses

    doc, _ = load_doc(model, dict(params or {}))
    doc.outputs = []
    next(a for a in doc.analyses if a["name"] == "motion")["t_end"] = float(t_end)
    try:
        mo = run_analyses(doc, "motion", progress=False, time_series=False).analyses["motion"]
    except IntegrationFailed as exc:
        mo = exc.results.analyses["motion"]
    dr, sysm = mo.dynamic, mo.built.system
    p_react, p_damp = [], []
    for t, xx, uu, ll in zip(dr.t, dr.x, dr.u, dr.lam):
        ev = sysm.evaluate(float(t), xx, uu, lam=ll)
        p_react.append(-float(ll @ ((ev["Gf"] - ev["G"]) @ uu)))
        p_damp.append(sum(float(uu[sysm.iv[k][6:]] @ b.data.De @ uu[sysm.iv[k][6:]])
                          for k, b in enumerate(sysm.bodies) if b.data.nq))
    t = np.asarray(dr.t, float)
    return {"t_end": float(t[-1]), "reaction_work": float(np.trapezoid(p_react, t)),
            "damping_work": float(np.trapezoid(p_damp, t))}
