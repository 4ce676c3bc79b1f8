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
"change of the system" of an analysis) or settings changed. Each item type is built by its own
function in ``mbs.system_items``; the checks of values both use are in ``mbs.system_values``.

A system file is hostile data until checked: names and labels (bodies, joints, forces, outputs,
analyses, points, markers) are non-empty printable text of at most ``system_values.MAX_NAME_CHARS``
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

from flexsid.errors import InputError
from flexsid.limits import check_count
from flexsid.schema import Table, load_toml

from . import system_items
from .assembly import System
from .integrators import METHODS, check_options
from .markers import NODE_ROTATIONS
from .parameters import resolve_parameters, short, substitute
from .system_values import check_label, listing

OUTPUT_TYPES = ("position", "angle", "deformation", "reaction", "internal_forces", "energy", "coordinates",
                "force_element", "orientation", "stresses")
ANALYSIS_TYPES = ("static", "dynamic", "modal")
MAX_MODES = 100_000  # modes = N of a modal analysis
MAX_LOAD_STEPS = 100_000  # load steps of a static analysis
MAX_NEWTON_ITERATIONS = 10_000  # Newton iterations per load step
MIN_T_END = 1e-200  # shortest dynamic analysis [s]
MAX_STEPS = 1e9  # most integration steps that t_end / max_step or t_end / step may ask for
# most entries of [[joints]], [[forces]], [[outputs]] and [[analyses]] (bodies: flexsid.limits "bodies")
MAX_ENTRIES = {"joints": 10_000, "forces": 10_000, "outputs": 10_000, "analyses": 200}


@dataclass
class SystemDoc:
    """A validated system file: the substituted document and what was read from it.

    Attributes
    ----------
    path : Path
        The system file.
    data : dict
        The document with its parameters substituted (``[parameters]`` kept as written).
    params : dict
        The resolved parameters, name -> value.
    name, description : str
        ``[system]`` name (the file's stem when not given) and description.
    gravity : ndarray (3,)
        Gravity [m/s^2], inertial axes.
    stiffening : bool
        Whether the first-order (geometric stiffening) terms of the flexible bodies are on.
    node_rotation : str
        How node frames rotate, "exponential" or "linear" (``mbs.markers``).
    inertia : str
        "second_order" (default): the kinetic energy of a flexible body exact to second order in q,
        from the SID's side group ``inertia`` where it has one (J(q) and Gr(q) gain their
        second-order parts); "first_order": J and Gr to first order only, as the SID standard's
        Taylor objects state them.
    analyses, outputs : list of dict
        The checked [[analyses]] (with their defaults) and the [[outputs]] tables.
    sid_resolver : callable or None
        ``resolver(spec, base=, file=, field=) -> Path``: makes a SID named by model and mode set.
    """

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
    inertia: str = "second_order"  # "second_order": the SID's inertia group enters J and Gr; "first_order": not

    @property
    def folder(self) -> Path:
        """The folder of the system file (SID paths are relative to it)."""
        return self.path.parent


@dataclass
class BuiltSystem:
    """A document made into a :class:`mbs.assembly.System` (:func:`build_system`): the system, the
    document, body / marker ("body.marker") / joint / force name -> index, and the names of the
    force elements and joints the analysis removed."""

    system: System
    doc: SystemDoc
    body_index: dict
    marker_index: dict
    joint_index: dict
    force_index: dict
    removed: list = field(default_factory=list)


INERTIA_MODELS = ("second_order", "first_order")
DEFAULT_INERTIA = "second_order"


def load_system_file(path, overrides: dict | None = None, *, stiffening: bool | None = None,
                     node_rotation: str | None = None, sid_resolver=None) -> SystemDoc:
    """Read, substitute parameters and validate a system file (everything but the SID files).

    Parameters
    ----------
    path : str or Path
        The system file (TOML).
    overrides : dict, optional
        [parameters] values that replace the file's (``--param NAME=VALUE``).
    stiffening : bool, optional
        False switches the first-order stiffening terms off (None: as the file says).
    node_rotation : str, optional
        Overrides the file's [system] node_rotation ("exponential" | "linear", see ``mbs.markers``).
    sid_resolver : callable, optional
        ``resolver(spec, base=folder, file=..., field=...) -> Path``: makes the SIDs that bodies name
        as ``sid = { model = ..., modeset = ... }``.
    """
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
        check_label(st, "name", name, dots=True)
    description = st.string("description", "")
    gravity = np.array(st.vector("gravity", 3, [0.0, 0.0, 0.0]))
    stiff = st.boolean("geometric_stiffening", True)
    node_rotation_file = st.string("node_rotation", "exponential", choices=NODE_ROTATIONS)
    inertia = st.string("inertia", DEFAULT_INERTIA, choices=INERTIA_MODELS)
    st.finish()
    if stiffening is not None:
        stiff = stiff and stiffening
    if node_rotation is not None and node_rotation not in NODE_ROTATIONS:
        raise InputError(f"node_rotation must be one of {', '.join(NODE_ROTATIONS)}, got {node_rotation!r}")
    doc = SystemDoc(p, data, params, name, description, gravity, stiff, node_rotation or node_rotation_file,
                    sid_resolver=sid_resolver, inertia=inertia)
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
    """Check the parts of the document: the names of every array of tables, then the analyses
    (into ``doc.analyses``, with their defaults) and the outputs (``doc.outputs``)."""
    seen = _check_names(root, doc)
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
        out = _check_analysis(t, doc, seen, done, {c["name"]: c["type"] for c in checked})
        t.finish()
        done.add(out["name"])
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


def _check_names(root: Table, doc: SystemDoc) -> dict[str, set]:
    """The names of [[bodies]], [[joints]], [[forces]], [[outputs]], [[analyses]]: each array within
    its size limit, every name a label used once ("ground" reserved). Returns key -> names."""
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
            check_label(t, "name", nm)
            if nm in names:
                raise t.error("name", f"{short(nm)} is used twice in [[{key}]]")
            if key == "bodies" and nm == "ground":
                raise t.error("name", "'ground' is reserved for the inertial frame")
            names.add(nm)
        seen[key] = names
    return seen


def _check_analysis(t: Table, doc: SystemDoc, seen: dict, done: set, types: dict | None = None) -> dict:
    """One [[analyses]] entry with its defaults: name, type, ``from`` (an earlier analysis of
    ``done``; ``types`` their types), ``remove`` (names of ``seen`` force elements or joints), ``set``,
    and the settings of its type."""
    nm = t.string("name")
    typ = t.string("type", choices=ANALYSIS_TYPES)
    frm = t.string("from", None)
    if frm is not None and frm not in done:
        raise t.error("from", f"must name an earlier analysis, got {short(frm)}" +
                      (f" (earlier: {listing(sorted(done))})" if done else ""))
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
        _check_static(t, out)
    elif typ == "modal":
        _check_modal(t, out, (types or {}).get(frm))
    else:
        _check_dynamic(t, out, doc)
    return out


def _check_modal(t: Table, out: dict, from_type: str | None) -> None:
    """The settings of a modal analysis into ``out``: ``from`` a static analysis (or none: the relative
    equilibrium under the constant-speed drives, or the static equilibrium, by Newton with the static
    settings load_steps, tol, maxiter), ``modes`` (how many to report, default all), ``shapes``."""
    if out["from"] is not None and from_type != "static":
        raise t.error("from", f"must name a static analysis (the equilibrium to linearise about), got "
                              f"{short(out['from'])} of type {from_type}")
    _check_static(t, out)
    out["modes"] = t.number("modes", None, integer=True, positive=True)
    if out["modes"] is not None and out["modes"] > MAX_MODES:
        raise t.error("modes", f"must be at most {MAX_MODES}, got {short(out['modes'])}")
    out["shapes"] = t.boolean("shapes", False)


def _check_static(t: Table, out: dict) -> None:
    """The Newton settings of a static analysis into ``out``: load_steps, tol, maxiter."""
    out["load_steps"] = t.number("load_steps", 1, integer=True, positive=True)
    out["tol"] = t.number("tol", 1e-10, positive=True)
    out["maxiter"] = t.number("maxiter", 40, integer=True, positive=True)
    for key, cap in (("load_steps", MAX_LOAD_STEPS), ("maxiter", MAX_NEWTON_ITERATIONS)):
        if out[key] > cap:
            raise t.error(key, f"must be at most {cap}, got {short(out[key])}")


def _check_dynamic(t: Table, out: dict, doc: SystemDoc) -> None:
    """The settings of a dynamic analysis into ``out``: t_end [s], output_step [s], the method and
    the options the file gives it (checked by the method), until_rest [J], final_static, project, kernel."""
    out["t_end"] = t.number("t_end", positive=True)
    if out["t_end"] < MIN_T_END:
        raise t.error("t_end", f"must be at least {MIN_T_END:g} s, got {out['t_end']!r}")
    out["output_step"] = t.number("output_step", None, positive=True)
    dt = out["output_step"] or out["t_end"] / 200.0
    check_count(out["t_end"] / dt + 1, "output_samples", file=str(doc.path),
                field=t.field("output_step" if out["output_step"] else "t_end"))
    out["method"] = t.string("method", "BDF", choices=tuple(METHODS))
    out["rtol"] = t.number("rtol", 1e-6, positive=True)
    out["atol"] = t.number("atol", 1e-8, positive=True)
    out["max_step"] = t.number("max_step", None, positive=True) or float("inf")
    out["step"] = t.number("step", None, positive=True)
    for key in ("max_step", "step"):
        if out[key] is not None and not out["t_end"] / out[key] <= MAX_STEPS:
            raise t.error(key, f"asks for {out['t_end'] / out[key]:.3g} integration steps (t_end / {key}), "
                               f"more than {MAX_STEPS:g}")
    out["spectral_radius"] = t.number("spectral_radius", None)
    out["until_rest"] = t.number("until_rest", None, positive=True)
    out["final_static"] = t.boolean("final_static", False)
    out["project"] = t.boolean("project", True)
    out["kernel"] = t.string("kernel", None)
    # the options this file gives, checked by the method (mbs.integrators); the others take its defaults
    out["options"] = {k: out[k] for k in ("rtol", "atol", "max_step", "step", "spectral_radius", "project", "kernel")
                      if k in t}
    check_options(out["method"], out["options"], file=str(doc.path), where=t.path)


# what each output type needs: key -> the [[...]] whose names it refers to (None: a marker or node)
_OUTPUT_KEYS = {"position": {}, "angle": {"marker": None}, "deformation": {"body": "bodies", "node": None},
                "reaction": {"joint": "joints"}, "internal_forces": {"body": "bodies"}, "energy": {},
                "coordinates": {"body": "bodies"}, "force_element": {"force": "forces"},
                "orientation": {"marker": None}, "stresses": {"body": "bodies"}}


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
                               f"(defined: {listing(sorted(seen[section]))})")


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


def build_system(doc: SystemDoc, *, remove=(), set_values: dict | None = None, field: str = "analyses") -> BuiltSystem:
    """The System of a document, with ``remove`` (force/joint names) taken out and ``set_values``
    applied (dotted fields). Each item type is built by its function in ``mbs.system_items``, in
    the order of the file: bodies, ground markers, joints, forces, the markers outputs name."""
    data = copy.deepcopy(doc.data)
    file = str(doc.path)
    if set_values:
        _apply_set(data, set_values, file, field)
    bodies, body_index, markers_decl = system_items.bodies(doc, data)
    markers = system_items.MarkerTable(file, system_items.ground_markers(data, file), body_index, markers_decl)
    joints, joint_index = system_items.joints(data, file, markers, remove)
    forces, force_index = system_items.forces(data, file, markers, joints, joint_index, remove)
    system_items.output_markers(doc.outputs, markers)
    system = System(doc.name, bodies, markers.markers, joints, forces, gravity=doc.gravity,
                    node_rotation=doc.node_rotation)
    system_items.friction_rows(system, forces)
    return BuiltSystem(system, doc, body_index, markers.by_name, joint_index, force_index, list(remove))
