"""System files (TOML): bodies, markers, joints, force elements, outputs, analyses.

Schema: docs/mbs.md ("System files"). Every value is checked with ``flexsid.schema.Table``:
messages name the file and the field (``pendulum.toml: joints[0].type must be one of ...``),
unknown keys are errors. Parameters (``[parameters]``, ``"$name"``, ``"${expr}"``, ``--param``)
are resolved first (``mbs.parameters``). SID paths are relative to the system file. A flexible body
may instead name what its SID is made of, ``sid = { model = "paper_beam", modeset = "T2" }`` (optional
``overrides``, a table of dotted model fields): such a SID is made by the ``sid_resolver`` the caller
passes to :func:`load_system_file` (the command line passes ``flexsid.shipped_sids.SidResolver``, which
reduces into the user cache); mbs itself never reduces, and without a resolver the entry is an input error.

:func:`load_system_file` reads and validates the document; :func:`build_system` makes a
:class:`mbs.assembly.System` from it, optionally with force elements or joints removed (the
"change of the system" of an analysis) or settings changed.

A system file is hostile data until checked: names and labels (bodies, joints, forces, outputs,
analyses, points, markers) are non-empty printable text of at most :data:`MAX_NAME_CHARS`
characters without ``.``, ``/``, ``\\`` (they make marker references, CSV file names and column
names); every number is finite; inertia, rotations and points are lists of numbers of the right
shape; the body count and the output samples of a dynamic analysis (t_end / output_step) are
checked against ``flexsid.limits`` before anything is allocated.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexsid import schema
from flexsid.errors import InputError
from flexsid.limits import check_count
from flexsid.schema import Table, load_toml

from .assembly import BodyInSystem, System
from .bodies_rigid import inertia_matrix, rigid_body_data
from .body_flexible import NodeData
from .forces import ForceElement
from .joints import Drive, Joint
from .markers import NODE_ROTATIONS, Marker
from .parameters import is_finite_number, resolve_parameters, short, substitute
from .rotations import matrix_from_rotvec

BODY_TYPES = ("rigid", "flexible")
JOINT_TYPES = ("revolute", "prismatic", "spherical", "fixed")
DRIVE_TYPES = ("angle", "angular_velocity", "spinup", "smooth_angle")
FORCE_TYPES = ("spring_damper", "rotational_spring_damper", "friction", "node_load")
OUTPUT_TYPES = ("position", "angle", "deformation", "reaction", "internal_forces", "energy", "coordinates",
                "force_element")
ANALYSIS_TYPES = ("static", "dynamic")
INTEGRATORS = ("BDF", "Radau", "LSODA", "DOP853", "RK45", "generalized-alpha")
MAX_NAME_CHARS = 100  # longest name or label
MAX_ABS = getattr(schema, "MAX_ABS", 1e30)  # largest magnitude of a number read as a list (inertia, points)
MAX_LOAD_STEPS = 100_000  # load steps of a static analysis
MAX_NEWTON_ITERATIONS = 10_000  # Newton iterations per load step
MIN_T_END = 1e-200  # shortest dynamic analysis [s]
MAX_STEPS = 1e9  # most integration steps that t_end / max_step or t_end / step may ask for
# most entries of [[joints]], [[forces]], [[outputs]] and [[analyses]] (bodies: flexsid.limits "bodies")
MAX_ENTRIES = {"joints": 10_000, "forces": 10_000, "outputs": 10_000, "analyses": 200}


def name_problem(v, *, dots: bool = False) -> str | None:
    """Why ``v`` cannot be a name or label (None when it can): empty, too long, not printable,
    or holding ``/``, ``\\`` or (unless ``dots``) ``.``."""
    if not isinstance(v, str):
        return f"must be a string, got {short(v)}"
    if not v:
        return 'must not be empty ("")'
    if len(v) > MAX_NAME_CHARS:
        return f"must have at most {MAX_NAME_CHARS} characters, got {len(v)}"
    if not v.isprintable():
        return f"must be printable text (no control characters such as NUL or newline), got {short(v)}"
    bad = [c for c in ("/", "\\") + (() if dots else (".",)) if c in v]
    if bad:
        return (f"must not hold {' or '.join(repr(c) for c in bad)} (names become marker references, "
                f"file and column names), got {short(v)}")
    if v.startswith("."):
        return f"must not start with '.', got {short(v)}"
    return None


def _check_label(t: Table, key: str, v, *, dots: bool = False):
    why = name_problem(v, dots=dots)
    if why:
        raise t.error(key, why)
    return v


def _labels(t: Table, key: str, table: dict) -> None:
    """The keys of a table of labels (``points``, ``markers``) are names."""
    for lab in table:
        why = name_problem(lab)
        if why:
            raise t.error(key, f"label {short(lab, 40)} {why}")


def number_array(v, shapes: tuple) -> np.ndarray | None:
    """``v`` (lists of numbers) as a float array when its shape is one of ``shapes`` and every entry is
    a finite number (no bool, no string) of magnitude <= MAX_ABS; else None."""
    if not isinstance(v, list):
        return None
    rows = v if v and all(isinstance(r, list) for r in v) else [v]
    if len({len(r) for r in rows}) != 1:
        return None
    if not all(is_finite_number(a) and abs(a) <= MAX_ABS for r in rows for a in r):
        return None
    a = np.array(v, dtype=float)
    return a if a.shape in shapes else None


def _listing(names, n: int = 8) -> str:
    names = [short(x, 40) if not isinstance(x, str) or len(x) > 40 else x for x in names]
    return ", ".join(names[:n]) + (f", ... ({len(names)} in all)" if len(names) > n else "") if names else "none"


@dataclass
class SystemDoc:
    """A validated system file: the substituted document and what was read from it."""

    path: Path
    data: dict
    params: dict
    name: str
    description: str
    gravity: np.ndarray
    stiffening: bool
    node_rotation: str = "exponential"
    analyses: list[dict] = field(default_factory=list)
    outputs: list[dict] = field(default_factory=list)
    sid_resolver: object = None  # callable(spec, base=, file=, field=) -> Path of a SID named by model/mode set

    @property
    def folder(self) -> Path:
        return self.path.parent


@dataclass
class BuiltSystem:
    system: System
    doc: SystemDoc
    body_index: dict
    marker_index: dict
    joint_index: dict
    force_index: dict
    removed: list = field(default_factory=list)


def load_system_file(path, overrides: dict | None = None, *, stiffening: bool | None = None,
                     node_rotation: str | None = None, sid_resolver=None) -> SystemDoc:
    """Read, substitute parameters and validate a system file (everything but the SID files).

    ``stiffening=False`` switches the first-order stiffening terms off; ``node_rotation`` overrides the
    file's [system] node_rotation ("exponential" | "linear", see ``mbs.markers``); ``sid_resolver``
    (``resolver(spec, base=folder, file=..., field=...) -> Path``) makes the SIDs that bodies name as
    ``sid = { model = ..., modeset = ... }``."""
    p = Path(path)
    raw = load_toml(p, "system file")
    file = str(p)
    params = resolve_parameters(raw, overrides or {}, file=file)
    data = {k: (v if k == "parameters" else substitute(v, params, file=file, field=k)) for k, v in raw.items()}
    root = Table(data, file)
    root.allow("parameters")
    root.raw("parameters", {})
    st = root.table("system")
    name = st.string("name", None)
    if name is None:
        name = "".join(c if c.isprintable() and c not in "/\\" else "_" for c in p.stem.replace(".toml", ""))
    else:
        _check_label(st, "name", name, dots=True)
    description = st.string("description", "")
    gravity = np.array(st.vector("gravity", 3, [0.0, 0.0, 0.0]))
    stiff = st.boolean("geometric_stiffening", True)
    node_rotation_file = st.string("node_rotation", "exponential", choices=NODE_ROTATIONS)
    st.finish()
    if stiffening is not None:
        stiff = stiff and stiffening
    if node_rotation is not None and node_rotation not in NODE_ROTATIONS:
        raise InputError(f"node_rotation must be one of {', '.join(NODE_ROTATIONS)}, got {node_rotation!r}")
    doc = SystemDoc(p, data, params, name, description, gravity, stiff, node_rotation or node_rotation_file,
                    sid_resolver=sid_resolver)
    # validate all parts once by building the tables (SID files are opened by build_system)
    _check_structure(root, doc)
    root.finish()
    return doc


def _names(root: Table, key: str) -> list[str]:
    items = root.raw(key, [])
    if not isinstance(items, list) or not all(isinstance(it, dict) for it in items):
        raise root.error(key, "must be an array of tables ([[" + key + "]])")
    return items


def _check_structure(root: Table, doc: SystemDoc):
    seen = {}
    check_count(len(_names(root, "bodies")), "bodies", file=str(doc.path), field="bodies")
    for key in ("bodies", "joints", "forces", "outputs", "analyses"):
        items = _names(root, key)
        if len(items) > MAX_ENTRIES.get(key, len(items)):
            raise root.error(key, f"has {len(items)} entries, more than the {MAX_ENTRIES[key]} allowed")
        names = set()
        for k, it in enumerate(items):
            t = Table(it, doc.path, f"{key}[{k}]")
            nm = t.string("name", None if key != "outputs" else f"output_{k}")
            if nm is None:
                raise t.error("name", "is required")
            _check_label(t, "name", nm)
            if nm in names:
                raise t.error("name", f"{short(nm)} is used twice in [[{key}]]")
            if key == "bodies" and nm == "ground":
                raise t.error("name", "'ground' is reserved for the inertial frame")
            names.add(nm)
        seen[key] = names
    root.raw("ground", {})
    if not _names(root, "bodies"):
        raise root.error("bodies", "needs at least one body ([[bodies]])")
    doc.outputs = _names(root, "outputs")
    analyses = _names(root, "analyses")
    if not analyses:
        analyses = [{"name": "static", "type": "static"}]
    done = set()
    checked = []
    for k, a in enumerate(analyses):
        t = Table(a, doc.path, f"analyses[{k}]")
        nm = t.string("name")
        typ = t.string("type", choices=ANALYSIS_TYPES)
        frm = t.string("from", None)
        if frm is not None and frm not in done:
            raise t.error("from", f"must name an earlier analysis, got {short(frm)}" +
                          (f" (earlier: {_listing(sorted(done))})" if done else ""))
        rem = t.raw("remove", [])
        if not isinstance(rem, list) or not all(isinstance(r, str) for r in rem):
            raise t.error("remove", f"must be a list of force element or joint names, got {short(rem)}")
        for r in rem:
            if r not in seen["forces"] and r not in seen["joints"]:
                raise t.error("remove", f"names no force element or joint: {short(r)}")
        setv = t.raw("set", {})
        if not isinstance(setv, dict):
            raise t.error("set", "must be a table of dotted fields, e.g. {\"joints.A.drive.angle\" = 1.0}")
        out = {"name": nm, "type": typ, "from": frm, "remove": rem, "set": setv}
        if typ == "static":
            out["load_steps"] = t.number("load_steps", 1, integer=True, positive=True)
            out["tol"] = t.number("tol", 1e-10, positive=True)
            out["maxiter"] = t.number("maxiter", 40, integer=True, positive=True)
            for key, cap in (("load_steps", MAX_LOAD_STEPS), ("maxiter", MAX_NEWTON_ITERATIONS)):
                if out[key] > cap:
                    raise t.error(key, f"must be at most {cap}, got {short(out[key])}")
        else:
            out["t_end"] = t.number("t_end", positive=True)
            if out["t_end"] < MIN_T_END:
                raise t.error("t_end", f"must be at least {MIN_T_END:g} s, got {out['t_end']!r}")
            out["output_step"] = t.number("output_step", None, positive=True)
            dt = out["output_step"] or out["t_end"] / 200.0
            check_count(out["t_end"] / dt + 1, "output_samples", file=str(doc.path),
                        field=t.field("output_step" if out["output_step"] else "t_end"))
            out["method"] = t.string("method", "BDF", choices=INTEGRATORS)
            out["rtol"] = t.number("rtol", 1e-6, positive=True)
            out["atol"] = t.number("atol", 1e-8, positive=True)
            out["max_step"] = t.number("max_step", None, positive=True) or float("inf")
            out["step"] = t.number("step", None, positive=True)
            for key in ("max_step", "step"):
                if out[key] is not None and not out["t_end"] / out[key] <= MAX_STEPS:
                    raise t.error(key, f"asks for {out['t_end'] / out[key]:.3g} integration steps (t_end / {key}), "
                                       f"more than {MAX_STEPS:g}")
            out["spectral_radius"] = t.number("spectral_radius", None)
            if out["method"] != "generalized-alpha" and (out["step"] is not None or out["spectral_radius"] is not None):
                raise t.error("step" if out["step"] is not None else "spectral_radius",
                              "belongs to method = \"generalized-alpha\" (fixed step [s], spectral radius in [0, 1])")
            if out["spectral_radius"] is not None and not 0.0 <= out["spectral_radius"] <= 1.0:
                raise t.error("spectral_radius", f"must lie in [0, 1], got {out['spectral_radius']}")
            out["until_rest"] = t.number("until_rest", None, positive=True)
            out["final_static"] = t.boolean("final_static", False)
            out["project"] = t.boolean("project", True)
        t.finish()
        done.add(nm)
        checked.append(out)
    doc.analyses = checked
    for k, o in enumerate(doc.outputs):
        t = Table(o, doc.path, f"outputs[{k}]")
        t.string("name", None)
        typ = t.string("type", choices=OUTPUT_TYPES)
        _check_output(t, typ, seen)
        for key in ("marker", "markers", "joint", "body", "node", "force", "nodes"):
            t.raw(key, None)
        t.finish()


# what each output type needs: key -> the [[...]] whose names it refers to (None: a marker or node)
_OUTPUT_KEYS = {"position": {}, "angle": {"marker": None}, "deformation": {"body": "bodies", "node": None},
                "reaction": {"joint": "joints"}, "internal_forces": {"body": "bodies"}, "energy": {},
                "coordinates": {"body": "bodies"}, "force_element": {"force": "forces"}}


def _check_output(t: Table, typ: str, seen: dict) -> None:
    """The references of an [[outputs]] entry have the right type and name what the file defines."""
    if typ == "position":
        mk, mks = t.raw("marker", None), t.raw("markers", None)
        if (mk is None) == (mks is None):
            raise t.error("marker", "a position output needs marker = \"body.marker\" or markers = [...] (one of them)")
        if mk is not None:
            t.string("marker")
        elif not (isinstance(mks, list) and mks and all(isinstance(m, str) for m in mks)):
            raise t.error("markers", f"must be a non-empty list of marker names 'body.marker', got {short(mks)}")
    for key, section in _OUTPUT_KEYS[typ].items():
        v = t.raw(key, None)
        if v is None:
            raise t.error(key, f"is required for an output of type {typ}")
        if key == "node" and isinstance(v, int) and not isinstance(v, bool):
            continue
        t.string(key)
        if section is not None and v not in seen[section]:
            raise t.error(key, f"names no entry of [[{section}]]: {short(v)} "
                               f"(defined: {_listing(sorted(seen[section]))})")


# ------------------------------------------------------------------------------------------

def _apply_set(data: dict, setv: dict, file: str, field: str):
    """Apply {"joints.A.drive.angle": 1.0} to the document (array tables addressed by name)."""
    for dotted, value in setv.items():
        parts = dotted.split(".")
        if len(parts) < 3 or parts[0] not in ("bodies", "joints", "forces"):
            raise InputError(f"key {short(dotted)} must look like 'joints.NAME.field' (bodies, joints or forces)",
                             file=file, field=field)
        items = data.get(parts[0], [])
        tgt = next((it for it in items if it.get("name") == parts[1]), None)
        if tgt is None:
            raise InputError(f"key {short(dotted)}: no {parts[0][:-1]} named {parts[1]!r}", file=file, field=field)
        for p in parts[2:-1]:
            tgt = tgt.setdefault(p, {})
            if not isinstance(tgt, dict):
                raise InputError(f"key {short(dotted)}: {p!r} is not a table", file=file, field=field)
        tgt[parts[-1]] = value


def _rotation(t: Table, prefix: str = "") -> np.ndarray:
    """A rotation from ``rotation`` (rotation vector [rad] or 3x3 matrix with the axes as columns),
    ``angle`` (about z [rad]) or ``angle_deg`` (about z [deg])."""
    keys = [k for k in ("rotation", "angle", "angle_deg") if k in t]
    if len(keys) > 1:
        raise t.error(keys[1], f"conflicts with {keys[0]}: give one of rotation, angle, angle_deg")
    if "rotation" in t:
        v = t.raw("rotation")
        a = number_array(v, ((3,), (3, 3)))
        if a is not None and a.shape == (3,):
            if not np.isfinite(np.linalg.norm(a)):
                raise t.error("rotation", f"must be a rotation vector of finite length [rad], got {short(v)}")
            return matrix_from_rotvec(a)
        if a is not None and a.shape == (3, 3):
            if not np.abs(a.T @ a - np.eye(3)).max() <= 1e-9 or not np.linalg.det(a) > 0:
                raise t.error("rotation", "must be a rotation matrix (orthonormal, det +1)")
            return a
        raise t.error("rotation", f"must be a rotation vector [rx, ry, rz] [rad] or a 3x3 matrix of finite numbers "
                                  f"of magnitude at most {MAX_ABS:g}, got {short(v)}")
    if "angle" in t:
        return matrix_from_rotvec([0.0, 0.0, t.number("angle")])
    if "angle_deg" in t:
        return matrix_from_rotvec([0.0, 0.0, np.radians(t.number("angle_deg"))])
    return np.eye(3)


def build_system(doc: SystemDoc, *, remove=(), set_values: dict | None = None, field: str = "analyses") -> BuiltSystem:
    """The System of a document, with ``remove`` (force/joint names) taken out and ``set_values``
    applied (dotted fields)."""
    from .sid_adapter import load_sid_body

    data = copy.deepcopy(doc.data)
    file = str(doc.path)
    if set_values:
        _apply_set(data, set_values, file, field)
    bodies, body_index, markers_decl = [], {}, {}
    for k, b in enumerate(data.get("bodies", [])):
        t = Table(b, file, f"bodies[{k}]")
        name = t.string("name")
        typ = t.string("type", choices=BODY_TYPES)
        if typ == "rigid":
            mass = t.number("mass", positive=True)
            com = t.vector("com", 3, [0.0, 0.0, 0.0])
            iv = t.raw("inertia")
            ia = number_array(iv, ((3,), (6,), (3, 3)))
            if ia is None:
                raise t.error("inertia", "must be 3 principal values, 6 values [xx, yy, zz, xy, yz, zx] or a 3x3 "
                                         f"list of finite numbers of magnitude at most {MAX_ABS:g} [kg m^2], "
                                         f"got {short(iv)}")
            inertia = inertia_matrix(ia)
            about = t.string("inertia_about", "com", choices=("com", "origin"))
            pts = t.raw("points", {})
            if not isinstance(pts, dict):
                raise t.error("points", "must be a table label = [x, y, z]")
            check_count(len(pts), "nodes", file=file, field=t.field("points"))
            _labels(t, "points", pts)
            if "origin" in pts:
                raise t.error("points", "label 'origin' is reserved for the body frame origin")
            points = {}
            for lab, pv in pts.items():
                pa = number_array(pv, ((3,),))
                if pa is None:
                    raise t.error(f"points.{lab}", f"must be [x, y, z] of finite numbers of magnitude at most "
                                                   f"{MAX_ABS:g} [m], got {short(pv)}")
                points[lab] = pa
            bd = rigid_body_data(name, mass, com, inertia, about=about, nodes=points)
            if not (np.all(np.isfinite(bd.J0)) and np.all(np.isfinite(bd.mdCM0))):
                raise t.error(None, "mass, com and inertia give a non-finite inertia about the body origin "
                                    "(values too large: the products overflow)")
            if np.linalg.eigvalsh(bd.J0).min() < -1e-12 * max(1.0, np.abs(bd.J0).max()):
                raise t.error("inertia", "is not positive semi-definite")
        else:
            sp = _sid_path(doc, t)
            bd = load_sid_body(sp, name)
            zeta = t.number("damping_ratio", 0.0, nonnegative=True)
            ray = t.vector("rayleigh", 2, [0.0, 0.0])
            if zeta or any(ray):
                bd = copy.copy(bd)
                d = np.diag(bd.Me)
                w = np.sqrt(np.maximum(np.diag(bd.Ke), 0.0) / d)
                bd.De = bd.De + np.diag(2 * zeta * w * d) + ray[0] * bd.Me + ray[1] * bd.Ke
            if not doc.stiffening:
                bd = bd.without_stiffening()
        R0 = _rotation(t)
        pos = np.array(t.vector("position", 3, [0.0, 0.0, 0.0]))
        vel = np.array(t.vector("velocity", 3, [0.0, 0.0, 0.0]))
        w_in = np.array(t.vector("angular_velocity", 3, [0.0, 0.0, 0.0]))
        q = np.zeros(bd.nq)
        qd = np.zeros(bd.nq)
        if bd.nq:
            q = np.array(t.vector("q", bd.nq, [0.0] * bd.nq))
            qd = np.array(t.vector("qdot", bd.nq, [0.0] * bd.nq))
        from .rotations import quat_from_matrix

        x0 = np.concatenate([pos, quat_from_matrix(R0), q])
        u0 = np.concatenate([vel, R0.T @ w_in, qd])
        mk = t.raw("markers", {})
        if not isinstance(mk, dict):
            raise t.error("markers", "must be a table label = { node = ... }")
        _labels(t, "markers", mk)
        markers_decl[name] = (mk, f"bodies[{k}].markers", bd)
        t.finish()
        body_index[name] = len(bodies)
        bodies.append(BodyInSystem(bd, x0, u0))
    gt = Table(data.get("ground", {}), file, "ground")
    gmk = gt.raw("markers", {})
    if not isinstance(gmk, dict):
        raise gt.error("markers", f"must be a table of named markers, got {short(gmk)}")
    _labels(gt, "markers", gmk)
    gt.finish()
    markers: list[Marker] = []
    marker_index: dict = {}

    def marker(ref, fieldname):
        if not isinstance(ref, str) or "." not in ref or not ref.isprintable() or len(ref) > 2 * MAX_NAME_CHARS + 1:
            raise InputError(f"must name a marker as 'body.marker' (or 'ground.marker'), got {short(ref)}", file=file,
                             field=fieldname)
        if ref in marker_index:
            return marker_index[ref]
        bname, mname = ref.split(".", 1)
        if bname == "ground":
            decl = gmk.get(mname)
            if decl is None:
                raise InputError(f"names ground marker {short(mname, 40)}, which [ground.markers] does not define "
                                 f"(defined: {_listing(list(gmk))})", file=file, field=fieldname)
            mt = Table(decl, file, f"ground.markers.{mname}")
            node = NodeData.rigid(mname, mt.vector("position", 3, [0.0, 0.0, 0.0]))
            rot = _rotation(mt)
            mt.finish()
            body = -1
        else:
            if bname not in body_index:
                raise InputError(f"names body {short(bname, 40)}, which is not defined "
                                 f"(bodies: {_listing(list(body_index))})", file=file, field=fieldname)
            body = body_index[bname]
            mk, mfield, bd = markers_decl[bname]
            if mname in mk:
                mt = Table(mk[mname], file, f"{mfield}.{mname}")
                if "node" in mt and "position" in mt:
                    raise mt.error("position", "conflicts with node: a marker sits at a node or at a position")
                if "position" in mt:
                    if bd.nq:
                        raise mt.error("position", "a marker on a flexible body must sit at a SID node (node = ...)")
                    node = NodeData.rigid(mname, mt.vector("position", 3))
                else:
                    lab = mt.raw("node")
                    if isinstance(lab, bool) or not isinstance(lab, (str, int)):
                        raise mt.error("node", f"must be a node label, got {short(lab)}")
                    lab = str(lab)
                    node = _node(bd, lab, file, f"{mfield}.{mname}.node")
                rot = _rotation(mt)
                mt.finish()
            else:
                node = _node(bd, mname, file, fieldname)
                rot = np.eye(3)
        marker_index[ref] = len(markers)
        markers.append(Marker(ref, body, node, rot))
        return marker_index[ref]

    def marker_pair(t: Table, what: str) -> tuple[int, int]:
        """The two markers named by ``t``'s ``markers`` entry."""
        mlist = t.raw("markers")
        if not (isinstance(mlist, list) and len(mlist) == 2):
            raise t.error("markers", f"must be {what}, got {short(mlist)}")
        return marker(mlist[0], t.field("markers") + "[0]"), marker(mlist[1], t.field("markers") + "[1]")

    joints, joint_index = [], {}
    for k, j in enumerate(data.get("joints", [])):
        t = Table(j, file, f"joints[{k}]")
        name = t.string("name")
        typ = t.string("type", choices=JOINT_TYPES)
        if name in remove:
            continue
        i, jj = marker_pair(t, "[base, follower] marker names")
        if markers[i].body == markers[jj].body:
            raise t.error("markers", "joins a body to itself")
        axis = np.array(t.vector("axis", 3, [1.0, 0.0, 0.0] if typ == "prismatic" else [0.0, 0.0, 1.0]))
        if not np.linalg.norm(axis) > 0 or not np.isfinite(np.linalg.norm(axis)):
            raise t.error("axis", f"must be a non-zero vector of finite length, got {short(list(axis))}")
        drive = None
        if "drive" in t:
            if typ != "revolute":
                raise t.error("drive", "is only for revolute joints")
            dt = t.table("drive")
            kind = dt.string("type", choices=DRIVE_TYPES)
            if kind == "angle":
                drive = Drive("angle", angle0=dt.number("angle"))
            elif kind == "angular_velocity":
                drive = Drive("angular_velocity", angle0=dt.number("angle0", 0.0), omega=dt.number("omega"))
            elif kind == "spinup":
                drive = Drive("spinup", angle0=dt.number("angle0", 0.0), omega=dt.number("omega"),
                              ramp_time=dt.number("ramp_time", positive=True))
            else:
                drive = Drive("smooth_angle", angle0=dt.number("angle0", 0.0), angle1=dt.number("angle1"),
                              ramp_time=dt.number("ramp_time", positive=True))
            dt.finish()
        t.finish()
        joint_index[name] = len(joints)
        joints.append(Joint(name, typ, i, jj, axis, drive))
    forces, force_index = [], {}
    for k, f in enumerate(data.get("forces", [])):
        t = Table(f, file, f"forces[{k}]")
        name = t.string("name")
        typ = t.string("type", choices=FORCE_TYPES)
        if name in remove:
            continue
        fe = ForceElement(name, typ)
        if typ == "spring_damper":
            fe.i, fe.j = marker_pair(t, "two marker names")
            fe.stiffness = t.number("stiffness", 0.0, nonnegative=True)
            fe.damping = t.number("damping", 0.0, nonnegative=True)
            fe.length = t.number("length", 0.0, nonnegative=True)
            fe.preload = t.number("preload", 0.0)
        elif typ in ("rotational_spring_damper", "friction"):
            jn = t.string("joint")
            if jn not in joint_index:
                raise t.error("joint", f"names no joint of the system: {short(jn)}"
                              + (" (removed)" if jn in remove else ""))
            jt = joints[joint_index[jn]]
            want = "revolute" if typ == "rotational_spring_damper" else "prismatic"
            if jt.type != want:
                raise t.error("joint", f"must be a {want} joint, {jn!r} is {jt.type}")
            fe.i, fe.j, fe.axis, fe.joint = jt.i, jt.j, jt.axis, joint_index[jn]
            if typ == "rotational_spring_damper":
                fe.stiffness = t.number("stiffness", 0.0, nonnegative=True)
                fe.damping = t.number("damping", 0.0, nonnegative=True)
                fe.length = t.number("angle0", 0.0)
                fe.preload = t.number("preload", 0.0)
            else:
                fe.coefficient = t.number("coefficient", nonnegative=True)
                fe.velocity_scale = t.number("velocity_scale", 1e-3, positive=True)
        else:
            fe.i = marker(t.string("marker"), t.field("marker"))
            fe.force = np.array(t.vector("force", 3, [0.0, 0.0, 0.0]))
            fe.torque = np.array(t.vector("torque", 3, [0.0, 0.0, 0.0]))
            fe.frame = t.string("frame", "inertial", choices=("inertial", "marker"))
        t.finish()
        force_index[name] = len(forces)
        forces.append(fe)
    # markers named by outputs
    for k, o in enumerate(doc.outputs):
        for key in ("marker",):
            if o.get(key) is not None:
                marker(o[key], f"outputs[{k}].{key}")
        for ref in o.get("markers", None) or []:
            marker(ref, f"outputs[{k}].markers")
    system = System(doc.name, bodies, markers, joints, forces, gravity=doc.gravity,
                    node_rotation=doc.node_rotation)
    # rows of the prismatic joints' normal reactions for friction
    for fe in forces:
        if fe.type == "friction":
            r0 = system.joints.row0[fe.joint]
            fe.normal_rows = np.array([r0, r0 + 1])
    return BuiltSystem(system, doc, body_index, marker_index, joint_index, force_index, list(remove))


def _sid_path(doc: SystemDoc, t: Table) -> Path:
    """The SID file of a flexible body: ``sid = "file"`` (relative to the system file) or
    ``sid = { model = ..., modeset = ..., overrides = {...} }`` made by the document's resolver."""
    sid = t.raw("sid")
    if isinstance(sid, dict):
        st = Table(sid, str(doc.path), t.field("sid"))
        spec = {"model": st.string("model"), "modeset": st.string("modeset")}
        ov = st.raw("overrides", {})
        if not isinstance(ov, dict) or not all(isinstance(v, (int, float, str, bool, list)) for v in ov.values()):
            raise st.error("overrides", f"must be a table of dotted model fields and values, got {short(ov)}")
        spec["overrides"] = ov
        st.finish()
        for key in ("model", "modeset"):
            v = spec[key]
            if not v or not v.isprintable() or len(v) > 1000:
                raise st.error(key, "must be a file or the name of a shipped one (printable text of 1 to 1000 "
                                    f"characters), got {short(v)}")
        if doc.sid_resolver is None:
            raise t.error("sid", f"names a SID by model {spec['model']!r} and mode set {spec['modeset']!r}, which "
                                 "only a caller that reduces can make (flexsid run does); give a SID file instead")
        sp = Path(doc.sid_resolver(spec, base=doc.folder, file=str(doc.path), field=t.field("sid")))
    elif isinstance(sid, str):
        sp = Path(sid)
        if not sp.is_absolute():
            sp = doc.folder / sp
    else:
        raise t.error("sid", "must be a SID file (a string) or a table { model = ..., modeset = ... }, "
                             f"got {short(sid)}")
    if not sp.is_file():
        raise t.error("sid", f"SID file not found: {sp}")
    return sp


def _node(bd, label, file, fieldname):
    if label in bd.nodes:
        return bd.nodes[label]
    raise InputError(f"names node {short(label, 40)} of body {bd.name!r}, which has none such "
                     f"(nodes: {_listing(list(bd.nodes))})", file=file, field=fieldname)
