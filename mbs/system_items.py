"""The items of a system file, one function per item type: bodies (rigid, flexible) with their
initial state, markers, joints with their drives, force elements, and the markers that outputs name.

Each function reads the tables of one item type of a validated document (``mbs.system_file``),
checks what only the built item can tell (an inertia that is not positive semi-definite, a joint
that joins a body to itself, a marker at a node the SID does not have) and returns the objects
``mbs.assembly.System`` is made of. Messages name the file and the field, as ``flexsid.schema.Table``
does. The order in which the tables are read is the order of the file, so the markers (and with
them the joint equations) are numbered in the order they are first named.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.limits import check_count
from flexsid.schema import Table

from .assembly import BodyInSystem
from .bodies_rigid import inertia_matrix, rigid_body_data
from .body_flexible import BodyData, NodeData
from .forces import ForceElement
from .joints import DEFAULT_AXIS, DEFAULT_FOLLOWER_AXIS, DRIVEN_TYPES, Drive, Joint
from .markers import Marker
from .parameters import short
from .rotations import quat_from_matrix
from .sid_adapter import load_sid_body
from .system_values import MAX_ABS, MAX_NAME_CHARS, check_labels, listing, number_array, rotation_of

BODY_TYPES = ("rigid", "flexible")
JOINT_TYPES = ("revolute", "prismatic", "spherical", "fixed", "universal", "cylindrical")
DRIVE_TYPES = ("angle", "angular_velocity", "spinup", "smooth_angle")
FORCE_TYPES = ("spring_damper", "rotational_spring_damper", "translational_spring_damper", "friction", "node_load")


# ------------------------------------------------------------------------------------------
# bodies
# ------------------------------------------------------------------------------------------

def bodies(doc, data: dict) -> tuple[list[BodyInSystem], dict, dict]:
    """The [[bodies]] of ``data`` (the document with its ``set`` values applied): the bodies with
    their initial states, body name -> index, and body name -> (its [markers] table, the field
    name of that table, its BodyData) for :class:`MarkerTable`."""
    file = str(doc.path)
    out, index, markers_decl = [], {}, {}
    for k, b in enumerate(data.get("bodies", [])):
        t = Table(b, file, f"bodies[{k}]")
        name = t.string("name")
        typ = t.string("type", choices=BODY_TYPES)
        bd = rigid_body(t, name, file) if typ == "rigid" else flexible_body(t, name, doc)
        x0, u0 = initial_state(t, bd)
        mk = t.raw("markers", {})
        if not isinstance(mk, dict):
            raise t.error("markers", "must be a table label = { node = ... }")
        check_labels(t, "markers", mk)
        markers_decl[name] = (mk, f"bodies[{k}].markers", bd)
        t.finish()
        index[name] = len(out)
        out.append(BodyInSystem(bd, x0, u0))
    return out, index, markers_decl


def rigid_body(t: Table, name: str, file: str) -> BodyData:
    """A rigid body from its mass [kg], ``com`` [m], ``inertia`` [kg m^2] (about the centre of mass
    or the body origin, ``inertia_about``) and named ``points`` [m] (body coordinates)."""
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
    points = rigid_points(t, file)
    bd = rigid_body_data(name, mass, com, inertia, about=about, nodes=points)
    if not (np.all(np.isfinite(bd.J0)) and np.all(np.isfinite(bd.mdCM0))):
        raise t.error(None, "mass, com and inertia give a non-finite inertia about the body origin "
                            "(values too large: the products overflow)")
    if np.linalg.eigvalsh(bd.J0).min() < -1e-12 * max(1.0, np.abs(bd.J0).max()):
        raise t.error("inertia", "is not positive semi-definite")
    return bd


def rigid_points(t: Table, file: str) -> dict[str, np.ndarray]:
    """The named points of a rigid body: label -> [x, y, z] [m] in body coordinates."""
    pts = t.raw("points", {})
    if not isinstance(pts, dict):
        raise t.error("points", "must be a table label = [x, y, z]")
    check_count(len(pts), "nodes", file=file, field=t.field("points"))
    check_labels(t, "points", pts)
    if "origin" in pts:
        raise t.error("points", "label 'origin' is reserved for the body frame origin")
    points = {}
    for lab, pv in pts.items():
        pa = number_array(pv, ((3,),))
        if pa is None:
            raise t.error(f"points.{lab}", f"must be [x, y, z] of finite numbers of magnitude at most "
                                           f"{MAX_ABS:g} [m], got {short(pv)}")
        points[lab] = pa
    return points


def flexible_body(t: Table, name: str, doc) -> BodyData:
    """A flexible body from its SID (:func:`sid_path`), with the beam damping the file adds
    (``damping_ratio`` of every mode, ``rayleigh`` = [alpha [1/s], beta [s]]) and without the
    stiffening terms when the document switches them off."""
    bd = load_sid_body(sid_path(doc, t), name)
    zeta = t.number("damping_ratio", 0.0, nonnegative=True)
    ray = t.vector("rayleigh", 2, [0.0, 0.0])
    if zeta or any(ray):
        bd = copy.copy(bd)
        d = np.diag(bd.Me)
        w = np.sqrt(np.maximum(np.diag(bd.Ke), 0.0) / d)
        bd.De = bd.De + np.diag(2 * zeta * w * d) + ray[0] * bd.Me + ray[1] * bd.Ke
    if not doc.stiffening:
        bd = bd.without_stiffening()
    return bd.with_second_order_inertia(getattr(doc, "inertia", "second_order") == "second_order")


def sid_path(doc, t: Table) -> Path:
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


def initial_state(t: Table, bd: BodyData) -> tuple[np.ndarray, np.ndarray]:
    """The initial state (x0, u0) of a body: its frame's ``position`` [m], rotation (``rotation``,
    ``angle`` or ``angle_deg``), ``velocity`` [m/s] and ``angular_velocity`` [rad/s] (inertial
    axes; u0 holds it in body axes), and for a flexible body ``q``, ``qdot``."""
    R0 = rotation_of(t)
    pos = np.array(t.vector("position", 3, [0.0, 0.0, 0.0]))
    vel = np.array(t.vector("velocity", 3, [0.0, 0.0, 0.0]))
    w_in = np.array(t.vector("angular_velocity", 3, [0.0, 0.0, 0.0]))
    q = np.zeros(bd.nq)
    qd = np.zeros(bd.nq)
    if bd.nq:
        q = np.array(t.vector("q", bd.nq, [0.0] * bd.nq))
        qd = np.array(t.vector("qdot", bd.nq, [0.0] * bd.nq))
    x0 = np.concatenate([pos, quat_from_matrix(R0), q])
    u0 = np.concatenate([vel, R0.T @ w_in, qd])
    return x0, u0


# ------------------------------------------------------------------------------------------
# markers
# ------------------------------------------------------------------------------------------

def ground_markers(data: dict, file: str) -> dict:
    """The [ground.markers] table: label -> { position, rotation }."""
    gt = Table(data.get("ground", {}), file, "ground")
    gmk = gt.raw("markers", {})
    if not isinstance(gmk, dict):
        raise gt.error("markers", f"must be a table of named markers, got {short(gmk)}")
    check_labels(gt, "markers", gmk)
    gt.finish()
    return gmk


class MarkerTable:
    """The markers of a system, made when first named (``"body.marker"`` or ``"ground.marker"``):
    :meth:`index` gives a marker's index in :attr:`markers`, making it on first use."""

    def __init__(self, file: str, ground: dict, body_index: dict, markers_decl: dict):
        self.file = file
        self.ground = ground
        self.body_index = body_index
        self.markers_decl = markers_decl
        self.markers: list[Marker] = []
        self.by_name: dict[str, int] = {}

    def index(self, ref, fieldname: str) -> int:
        """The index of marker ``ref``, named by field ``fieldname`` of the file."""
        if not isinstance(ref, str) or "." not in ref or not ref.isprintable() or len(ref) > 2 * MAX_NAME_CHARS + 1:
            raise InputError(f"must name a marker as 'body.marker' (or 'ground.marker'), got {short(ref)}",
                             file=self.file, field=fieldname)
        if ref in self.by_name:
            return self.by_name[ref]
        bname, mname = ref.split(".", 1)
        if bname == "ground":
            body, node, rot = -1, *self._ground_marker(mname, fieldname)
        else:
            body, node, rot = self._body_marker(bname, mname, fieldname)
        self.by_name[ref] = len(self.markers)
        self.markers.append(Marker(ref, body, node, rot))
        return self.by_name[ref]

    def pair(self, t: Table, what: str) -> tuple[int, int]:
        """The two markers named by ``t``'s ``markers`` entry."""
        mlist = t.raw("markers")
        if not (isinstance(mlist, list) and len(mlist) == 2):
            raise t.error("markers", f"must be {what}, got {short(mlist)}")
        return self.index(mlist[0], t.field("markers") + "[0]"), self.index(mlist[1], t.field("markers") + "[1]")

    def _ground_marker(self, mname: str, fieldname: str) -> tuple[NodeData, np.ndarray]:
        decl = self.ground.get(mname)
        if decl is None:
            raise InputError(f"names ground marker {short(mname, 40)}, which [ground.markers] does not define "
                             f"(defined: {listing(list(self.ground))})", file=self.file, field=fieldname)
        mt = Table(decl, self.file, f"ground.markers.{mname}")
        node = NodeData.rigid(mname, mt.vector("position", 3, [0.0, 0.0, 0.0]))
        rot = rotation_of(mt)
        mt.finish()
        return node, rot

    def _body_marker(self, bname: str, mname: str, fieldname: str) -> tuple[int, NodeData, np.ndarray]:
        if bname not in self.body_index:
            raise InputError(f"names body {short(bname, 40)}, which is not defined "
                             f"(bodies: {listing(list(self.body_index))})", file=self.file, field=fieldname)
        body = self.body_index[bname]
        mk, mfield, bd = self.markers_decl[bname]
        if mname not in mk:
            return body, node_of(bd, mname, self.file, fieldname), np.eye(3)
        mt = Table(mk[mname], self.file, f"{mfield}.{mname}")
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
            node = node_of(bd, lab, self.file, f"{mfield}.{mname}.node")
        rot = rotation_of(mt)
        mt.finish()
        return body, node, rot


def node_of(bd: BodyData, label: str, file: str, fieldname: str) -> NodeData:
    """The node (SID node frame or rigid point) ``label`` of body ``bd``."""
    if label in bd.nodes:
        return bd.nodes[label]
    raise InputError(f"names node {short(label, 40)} of body {bd.name!r}, which has none such "
                     f"(nodes: {listing(list(bd.nodes))})", file=file, field=fieldname)


def output_markers(outputs: list[dict], markers: MarkerTable) -> None:
    """Make the markers that [[outputs]] name (``marker``, ``markers``)."""
    for k, o in enumerate(outputs):
        for key in ("marker",):
            if o.get(key) is not None:
                markers.index(o[key], f"outputs[{k}].{key}")
        for ref in o.get("markers", None) or []:
            markers.index(ref, f"outputs[{k}].markers")


# ------------------------------------------------------------------------------------------
# joints and drives
# ------------------------------------------------------------------------------------------

def named_items(data: dict, key: str, file: str, choices, remove, build) -> tuple[list, dict]:
    """The ``[[key]]`` tables of a system file whose ``name`` is not in ``remove``, each made by
    ``build(table, name, type)`` (``type`` one of ``choices``), and name -> index in that list."""
    out, index = [], {}
    for k, raw in enumerate(data.get(key, [])):
        t = Table(raw, file, f"{key}[{k}]")
        name = t.string("name")
        typ = t.string("type", choices=choices)
        if name in remove:
            continue
        item = build(t, name, typ)
        t.finish()
        index[name] = len(out)
        out.append(item)
    return out, index


def joints(data: dict, file: str, markers: MarkerTable, remove=()) -> tuple[list[Joint], dict]:
    """The [[joints]] not in ``remove``, and joint name -> index."""
    return named_items(data, "joints", file, JOINT_TYPES, remove, lambda t, name, typ: joint(t, name, typ, markers))


def joint(t: Table, name: str, typ: str, markers: MarkerTable) -> Joint:
    """A joint between the [base, follower] ``markers``, along or about ``axis`` (marker axes of the
    base; default z, prismatic and universal x), with an optional ``drive`` (revolute and
    cylindrical joints: a rotation about the axis); a universal joint's ``follower_axis`` (marker
    axes of the follower, default y) is its second cross pin, held normal to ``axis``."""
    i, jj = markers.pair(t, "[base, follower] marker names")
    if markers.markers[i].body == markers.markers[jj].body:
        raise t.error("markers", "joins a body to itself")
    axis = _axis(t, "axis", DEFAULT_AXIS.get(typ, (0.0, 0.0, 1.0)))
    fax = np.array(DEFAULT_FOLLOWER_AXIS)
    if typ == "universal":
        fax = _axis(t, "follower_axis", DEFAULT_FOLLOWER_AXIS)
    elif "follower_axis" in t:
        raise t.error("follower_axis", f"is only for universal joints, {name!r} is {typ}")
    dr = None
    if "drive" in t:
        if typ not in DRIVEN_TYPES:
            raise t.error("drive", f"is only for {' and '.join(DRIVEN_TYPES)} joints, {name!r} is {typ}")
        dr = drive(t.table("drive"))
    return Joint(name, typ, i, jj, axis, dr, fax)


def _axis(t: Table, key: str, default) -> np.ndarray:
    """A non-zero axis vector ``key`` of ``t`` (3 finite numbers, not normalised)."""
    axis = np.array(t.vector(key, 3, list(default)))
    if not np.linalg.norm(axis) > 0 or not np.isfinite(np.linalg.norm(axis)):
        raise t.error(key, f"must be a non-zero vector of finite length, got {short(axis.tolist())}")
    return axis


def drive(dt: Table) -> Drive:
    """The drive of a revolute or cylindrical joint (the rotation about its axis): a fixed ``angle`` [rad], an ``angular_velocity`` (omega [rad/s]
    from angle0), a ``spinup`` to omega over ramp_time [s] or a ``smooth_angle`` from angle0 to
    angle1 over ramp_time."""
    kind = dt.string("type", choices=DRIVE_TYPES)
    if kind == "angle":
        out = Drive("angle", angle0=dt.number("angle"))
    elif kind == "angular_velocity":
        out = Drive("angular_velocity", angle0=dt.number("angle0", 0.0), omega=dt.number("omega"))
    elif kind == "spinup":
        out = Drive("spinup", angle0=dt.number("angle0", 0.0), omega=dt.number("omega"),
                    ramp_time=dt.number("ramp_time", positive=True))
    else:
        out = Drive("smooth_angle", angle0=dt.number("angle0", 0.0), angle1=dt.number("angle1"),
                    ramp_time=dt.number("ramp_time", positive=True))
    dt.finish()
    return out


# ------------------------------------------------------------------------------------------
# force elements
# ------------------------------------------------------------------------------------------

def forces(data: dict, file: str, markers: MarkerTable, joint_list: list[Joint], joint_index: dict,
           remove=()) -> tuple[list[ForceElement], dict]:
    """The [[forces]] not in ``remove``, and force name -> index.

    Parameters
    ----------
    data : dict
        The document, with its ``set`` values applied.
    file : str
        The system file, for messages.
    markers : MarkerTable
        The markers made so far; a force element's markers are made here when first named.
    joint_list, joint_index : list of Joint, dict
        The joints of the system and name -> index (friction and rotational springs act in a joint).
    remove : sequence of str
        Names of force elements (and joints) the analysis takes out.
    """
    def build(t: Table, name: str, typ: str) -> ForceElement:
        fe = ForceElement(name, typ)
        if typ == "spring_damper":
            spring_damper(t, fe, markers)
        elif typ in JOINT_FORCE_JOINTS:
            joint_force(t, fe, joint_list, joint_index, remove, markers)
        else:
            node_load(t, fe, markers)
        return fe

    return named_items(data, "forces", file, FORCE_TYPES, remove, build)


def spring_damper(t: Table, fe: ForceElement, markers: MarkerTable) -> None:
    """A linear spring-damper between two markers: ``stiffness`` [N/m], ``damping`` [N s/m],
    unstretched ``length`` [m], ``preload`` [N]."""
    fe.i, fe.j = markers.pair(t, "two marker names")
    fe.stiffness = t.number("stiffness", 0.0, nonnegative=True)
    fe.damping = t.number("damping", 0.0, nonnegative=True)
    fe.length = t.number("length", 0.0, nonnegative=True)
    fe.preload = t.number("preload", 0.0)


NODE_LOAD_FRAMES = ("inertial", "marker", "body")
# the joints each force element may act in (its axis is the joint's axis)
JOINT_FORCE_JOINTS = {"rotational_spring_damper": ("revolute", "cylindrical"),
                      "translational_spring_damper": ("prismatic", "cylindrical"),
                      "friction": ("prismatic", "cylindrical")}


def joint_force(t: Table, fe: ForceElement, joint_list: list[Joint], joint_index: dict, remove,
                markers: MarkerTable | None = None) -> None:
    """A force element acting in a joint (``joint``, about or along its axis): a
    ``rotational_spring_damper`` in a revolute or cylindrical joint (``stiffness`` [N m/rad],
    ``damping`` [N m s/rad], ``angle0`` [rad], ``preload`` [N m]), a ``translational_spring_damper``
    in a prismatic or cylindrical joint (``stiffness`` [N/m], ``damping`` [N s/m], ``position0``
    [m], ``preload`` [N]) or dry ``friction`` in a prismatic or cylindrical joint
    (``coefficient``, ``velocity_scale`` [m/s]). A rotational spring-damper may instead act
    between two ``markers`` [i, j] about an ``axis`` (marker i axes, default z).

    Parameters
    ----------
    t : Table
        The [[forces]] entry.
    fe : ForceElement
        The element to fill in (its ``type`` says which).
    joint_list, joint_index : list of Joint, dict
        The joints of the system and name -> index.
    remove : sequence of str
        The names the analysis removes (a removed joint is named in the message).
    markers : MarkerTable, optional
        The markers of the system (a rotational spring-damper between two markers).
    """
    if "joint" in t and "markers" in t:
        raise t.error("markers", "conflicts with joint: the element acts in a joint or between two markers")
    if fe.type == "rotational_spring_damper" and "joint" not in t and markers is not None:
        fe.i, fe.j = markers.pair(t, "two marker names [i, j] (or joint = ...)")
        if markers.markers[fe.i].body == markers.markers[fe.j].body:
            raise t.error("markers", "joins a body to itself")
        fe.axis = _axis(t, "axis", (0.0, 0.0, 1.0))
        fe.joint = -1
    else:
        jn = t.string("joint")
        if jn not in joint_index:
            raise t.error("joint", f"names no joint of the system: {short(jn)}"
                          + (" (removed)" if jn in remove else ""))
        jt = joint_list[joint_index[jn]]
        want = JOINT_FORCE_JOINTS[fe.type]
        if jt.type not in want:
            raise t.error("joint", f"must be a {' or '.join(want)} joint, {jn!r} is {jt.type}")
        fe.i, fe.j, fe.axis, fe.joint = jt.i, jt.j, jt.axis, joint_index[jn]
    if fe.type == "rotational_spring_damper":
        fe.stiffness = t.number("stiffness", 0.0, nonnegative=True)
        fe.damping = t.number("damping", 0.0, nonnegative=True)
        fe.length = t.number("angle0", 0.0)
        fe.preload = t.number("preload", 0.0)
    elif fe.type == "translational_spring_damper":
        fe.stiffness = t.number("stiffness", 0.0, nonnegative=True)
        fe.damping = t.number("damping", 0.0, nonnegative=True)
        fe.length = t.number("position0", 0.0)
        fe.preload = t.number("preload", 0.0)
    else:
        fe.coefficient = t.number("coefficient", nonnegative=True)
        fe.velocity_scale = t.number("velocity_scale", 1e-3, positive=True)


def node_load(t: Table, fe: ForceElement, markers: MarkerTable) -> None:
    """A constant ``force`` [N] and ``torque`` [N m] at a marker, in the inertial axes, the marker's
    axes (a follower load) or the axes of the marker's body frame (``frame``)."""
    fe.i = markers.index(t.string("marker"), t.field("marker"))
    fe.force = np.array(t.vector("force", 3, [0.0, 0.0, 0.0]))
    fe.torque = np.array(t.vector("torque", 3, [0.0, 0.0, 0.0]))
    fe.frame = t.string("frame", "inertial", choices=NODE_LOAD_FRAMES)


def friction_rows(system, force_list: list[ForceElement]) -> None:
    """Give every friction element the rows of its joint's normal reactions (the first two rows of a
    prismatic or cylindrical joint)."""
    for fe in force_list:
        if fe.type == "friction":
            r0 = system.joints.row0[fe.joint]
            fe.normal_rows = np.array([r0, r0 + 1])
