"""Outputs named in a system file, evaluated at a state (t, x, u, lambda).

Details: docs/mbs.md, section "The module `mbs/outputs.py`".
"""

from __future__ import annotations

import numpy as np

from flexsid.errors import InputError
from .parameters import short
from .rotations import planar_angle, rotvec_from_matrix

# The unit of each value of an output: output type -> key -> unit (SI; "1": dimensionless). The
# key of a flattened column (flatten) is its last name that is not an axis letter, an index, a
# marker or a joint side; "" is the type's default. Modal coordinates q carry the unit of the
# SID's shape normalisation: flexsid's SIDs have unit modal mass (Phi^T M Phi = 1 kg per kg),
# so q = sqrt(modal mass) x amplitude, kg^1/2 m.
UNITS: dict[str, dict[str, str]] = {
    "position": {"": "m"},
    "angle": {"": "rad"},
    "deformation": {"theta": "rad", "displacement": "m"},
    "reaction": {"F": "N", "L": "N m", "F_inertial": "N", "L_inertial": "N m", "point_inertial": "m",
                 "drive_torque": "N m", "multipliers": "N or N m"},
    "internal_forces": {"x": "m", "F_n": "N", "F_n_left": "N", "F_n_right": "N", "L_b": "N m",
                        "L_b_left": "N m", "L_b_right": "N m", "Q": "N", "Q_left": "N", "Q_right": "N",
                        "N_linear_left": "N", "N_linear_right": "N", "w2_prime": "1", "EA": "N"},
    "energy": {"": "J"},
    "coordinates": {"q": "kg^1/2 m", "position": "m", "alpha3": "rad"},
    "force_element": {"force": "N", "torque": "N m", "length": "m", "angle": "rad", "rate": "m/s",
                      "normal": "N", "velocity": "m/s", "potential": "J"},
}
_AXES = ("x", "y", "z", "i", "j")


def unit_of(output_type: str, component: str = "", components=()) -> str:
    """The unit of one value of an output of ``output_type``: ``component`` is its flattened
    column within the output (``"i.F.x"``, ``"theta.z"``, ``"q3"``, ``"F_n.12"``); ``components``
    the output's other keys (a force element's ``rate`` is rad/s beside an ``angle``). "" when the
    type is unknown."""
    table = UNITS.get(output_type)
    if table is None:
        return ""
    parts = [p for p in str(component).split(".") if p]
    for i in range(len(parts) - 1, -1, -1):
        p = parts[i]
        if p.isdigit() or (p in _AXES and (i > 0 or p not in table)):  # an index, a component, a side
            continue
        key = "q" if output_type == "coordinates" and p[:1] == "q" and p[1:].isdigit() else p
        if key in table:
            if output_type == "force_element" and key == "rate" and any(
                    str(c).split(".")[0] == "angle" for c in components):
                return "rad/s"
            return table[key]
    return table.get("", "")


def output_units(specs: list[dict], values: dict) -> dict[str, dict[str, str]]:
    """Output name -> flattened column (as :func:`flatten` names it, without the output's name)
    -> unit, for the evaluated outputs ``values`` of the [[outputs]] tables ``specs``."""
    out = {}
    for k, o in enumerate(specs):
        name = o.get("name") or f"output_{k}"
        if name not in values:
            continue
        cols = list(flatten(values[name]))
        out[name] = {c: unit_of(o.get("type", ""), c, cols) for c in cols}
    return out


def _body_R(ev, system, b):
    return ev["Rg"][system.body_group[b]][system.body_slot[b]]


def _body_q(system, x, b):
    return x[system.ix[b][7:]]


def reactions(built, ev, lam):
    """Per joint: {"i": {...}, "j": {...}} with F, L in body axes and inertial axes."""
    sysm = built.system
    full = sysm._full_lam(lam)
    rx = sysm.joints.reactions(ev["ms"], ev["grads"], full)
    out = {}
    for name, k in built.joint_index.items():
        jt = sysm.joint_list[k]
        d = {}
        for side, mid in (("i", jt.i), ("j", jt.j)):
            F, L = rx[k][side]
            mk = sysm.marker_list[mid]
            if mk.body >= 0:
                R = _body_R(ev, sysm, mk.body)
                body = sysm.body_names[mk.body]
            else:
                R = np.eye(3)
                body = "ground"
            d[side] = {"marker": mk.name, "body": body, "F": (R.T @ F).tolist(), "L": (R.T @ L).tolist(),
                       "F_inertial": F.tolist(), "L_inertial": L.tolist(),
                       "point_inertial": ev["ms"].p[mid].tolist()}
        rows = sysm.joints.row0[k] + np.arange(jt.nrows)
        d["multipliers"] = full[rows].tolist()
        d["rows"] = jt.row_names()
        if jt.drive is not None:
            d["drive_torque"] = float(-full[rows[-1]])
        out[name] = d
    return out


def _axial_stiffness(bd, g, xs):
    """EA at the stations: from the group when stated, else recovered from an axial mode's
    normal force and displacement field (exact for linear axial elements)."""
    if "EA" in g:
        return np.asarray(g["EA"], dtype=float)
    if bd.mode_fields is None or "displacement" not in bd.mode_fields or bd.mesh_points is None:
        return None
    pts = np.asarray(bd.mesh_points)[:, 0]
    order = np.array([int(np.argmin(np.abs(pts - x))) for x in xs])
    U = np.asarray(bd.mode_fields["displacement"])[:, order, 0]  # (mode, station)
    N = np.asarray(g["N_right"], dtype=float)  # (station, mode)
    j = int(np.argmax(np.abs(np.diff(U, axis=1)).sum(axis=1)))
    du = np.diff(U[j]) / np.diff(xs)
    ea_el = N[:-1, j] / np.where(np.abs(du) > 1e-300, du, np.nan)
    ea = np.empty(len(xs))
    ea[:-1] = ea_el
    ea[-1] = ea_el[-1]
    return ea


def internal_forces(bd, q):
    """F_n(x), L_b(x), Q(x) along a flexible beam at the SID's stations (both sides of each)."""
    g = bd.section_forces
    if g is None:
        # node sigma only
        xs, Fn, Lb, Qs, labels = [], [], [], [], []
        for lab, nd in bd.nodes.items():
            if nd.sigma1 is None:
                continue
            s = nd.sigma0 + nd.sigma1 @ q
            xs.append(float(nd.origin0[0]))
            Fn.append(float(s[0]))
            Qs.append(float(s[1]))
            Lb.append(float(s[5]))
            labels.append(lab)
        return {"x": xs, "nodes": labels, "F_n": Fn, "L_b": Lb, "Q": Qs, "source": "node sigma (linear)"}
    xs = np.asarray(g["x"], dtype=float)
    out = {"x": xs.tolist()}
    theta = None
    if bd.mode_fields is not None and "rotation" in bd.mode_fields and bd.mesh_points is not None:
        pts = np.asarray(bd.mesh_points)[:, 0]
        order = np.array([int(np.argmin(np.abs(pts - x))) for x in xs])
        theta = np.asarray(bd.mode_fields["rotation"])[:, order].T @ q  # (station,)
    ea = _axial_stiffness(bd, g, xs)
    for side in ("left", "right"):
        N = np.asarray(g[f"N_{side}"], dtype=float) @ q
        M = np.asarray(g[f"M_{side}"], dtype=float) @ q
        Qv = np.asarray(g[f"Q_{side}"], dtype=float) @ q
        quad = 0.5 * ea * theta**2 if (theta is not None and ea is not None) else np.zeros_like(N)
        out[f"F_n_{side}"] = (N + quad).tolist()
        out[f"L_b_{side}"] = M.tolist()
        out[f"Q_{side}"] = Qv.tolist()
        out[f"N_linear_{side}"] = N.tolist()
    # one value per station: right side, left at the last station
    out["F_n"] = out["F_n_right"][:-1] + out["F_n_left"][-1:]
    out["L_b"] = out["L_b_right"][:-1] + out["L_b_left"][-1:]
    if theta is not None:
        out["w2_prime"] = theta.tolist()
    if ea is not None:
        out["EA"] = ea.tolist()
    out["source"] = "section_forces group; F_n = EA (w1' + w2'^2/2)"
    return out


def evaluate_outputs(built, t: float, x: np.ndarray, u: np.ndarray, lam: np.ndarray, specs: list[dict],
                     *, full: bool = True) -> dict:
    """Values of the named outputs and, with ``full``, the state of every body, every joint's
    reactions and the energy.

    Parameters
    ----------
    built : BuiltSystem
        The system and its name indices.
    t : float
        Time [s].
    x, u, lam : ndarray (nx,), (nv,), (m,)
        The state and the multipliers.
    specs : list of dict
        The [[outputs]] tables.
    full : bool
        Add the bodies, reactions, energy and units (a final state); False for a time-series sample.
    """
    sysm = built.system
    ev = sysm.evaluate(t, x, u, jets=False, lam=lam if len(lam) == sysm.m else None)
    ms = ev["ms"]
    res = {}
    rx = reactions(built, ev, lam) if sysm.m_all else {}
    for k, o in enumerate(specs):
        name = o.get("name") or f"output_{k}"
        typ = o["type"]
        where = f"outputs[{k}]"
        if typ == "position":
            refs = [o["marker"]] if o.get("marker") else list(o.get("markers") or [])
            if not refs:
                raise InputError("needs marker or markers", file=str(built.doc.path), field=where)
            vals = {r: ms.p[built.marker_index[r]].tolist() for r in refs}
            res[name] = vals[refs[0]] if len(refs) == 1 and o.get("marker") else vals
        elif typ == "angle":
            mid = built.marker_index[o["marker"]]
            A = ms.A[mid]
            res[name] = {"alpha3": float(planar_angle(A)), "rotation_vector": rotvec_from_matrix(_orth(A)).tolist()}
        elif typ == "deformation":
            b, nd = _body_node(built, o, where)
            q = _body_q(sysm, x, b)
            res[name] = {"theta": (nd.psi0 @ q).tolist(), "displacement": (nd.phi0 @ q).tolist()}
        elif typ == "reaction":
            jn = o.get("joint")
            if jn not in rx:
                raise InputError(f"names no joint of the system: {short(jn)}", file=str(built.doc.path),
                                 field=f"{where}.joint")
            res[name] = rx[jn]
        elif typ == "internal_forces":
            b = _body(built, o, where)
            res[name] = internal_forces(sysm.bodies[b].data, _body_q(sysm, x, b))
        elif typ == "energy":
            res[name] = sysm.energy(t, x, u)
        elif typ == "coordinates":
            b = _body(built, o, where)
            R = _body_R(ev, sysm, b)
            res[name] = {f"q{i + 1}": float(v) for i, v in enumerate(_body_q(sysm, x, b))}
            res[name].update({"position": x[sysm.ix[b][:3]].tolist(), "alpha3": float(planar_angle(R))})
        elif typ == "force_element":
            fn = o.get("force")
            if fn not in built.force_index:
                raise InputError(f"names no force element of the system: {short(fn)}", file=str(built.doc.path),
                                 field=f"{where}.force")
            _, info = sysm.forces.evaluate(ms, sysm.nv, lam=sysm._full_lam(lam), values=True)
            res[name] = info[fn]
    if not full:
        return res
    bodies = {}
    for b, bs in enumerate(sysm.bodies):
        R = _body_R(ev, sysm, b)
        bodies[bs.data.name] = {"position": x[sysm.ix[b][:3]].tolist(), "rotation_vector": rotvec_from_matrix(R).tolist(),
                                "alpha3": float(planar_angle(R)), "velocity": u[sysm.iv[b][:3]].tolist(),
                                "angular_velocity_inertial": (R @ u[sysm.iv[b][3:6]]).tolist(),
                                "q": _body_q(sysm, x, b).tolist()}
    return {"outputs": res, "units": output_units(specs, res), "bodies": bodies, "reactions": rx,
            "energy": sysm.energy(t, x, u),
            "constraint_violation": float(np.abs(ev["g"]).max(initial=0.0))}


def _orth(A):
    U, _, Vt = np.linalg.svd(A)
    return U @ Vt


def _body(built, o, where):
    bn = o.get("body")
    if bn not in built.body_index:
        raise InputError(f"names no body of the system: {short(bn)}", file=str(built.doc.path), field=f"{where}.body")
    return built.body_index[bn]


def _listing(names, n: int = 8) -> str:
    return ", ".join(names[:n]) + (f", ... ({len(names)} in all)" if len(names) > n else "")


def _body_node(built, o, where):
    b = _body(built, o, where)
    bd = built.system.bodies[b].data
    lab = str(o.get("node"))
    if lab not in bd.nodes:
        raise InputError(f"names node {short(lab, 40)}, which body {bd.name!r} has not "
                         f"(nodes: {_listing(list(bd.nodes))})",
                         file=str(built.doc.path), field=f"{where}.node")
    return b, bd.nodes[lab]


def flatten(d, prefix: str = "") -> dict:
    """Nested dicts/lists of numbers -> {"a.b.0": value} (strings dropped)."""
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(d, (list, tuple)):
        if len(d) == 3 and all(isinstance(v, (int, float)) for v in d):
            for c, v in zip("xyz", d):
                out[f"{prefix}{c}"] = float(v)
        else:
            for i, v in enumerate(d):
                out.update(flatten(v, f"{prefix}{i}."))
    elif isinstance(d, (int, float, np.floating, np.integer)) and not isinstance(d, bool):
        out[prefix[:-1]] = float(d)
    return out
