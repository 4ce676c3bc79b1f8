"""Model files (TOML): read, validate, build the FE model of the family they name.

Schema (documented in docs/model-files.md)::

    [model]          name, family = "frame1d" | "plane2d" | "mesh", description
    [geometry]       length [m] (frame1d, plane2d)
    [section]        area [m^2], izz [m^4], height [m]; thickness [m] for 2D (default area/height);
                     or width [m] and height [m] of a rectangle (area and izz derived)
    [material]       youngs_modulus [Pa], density [kg/m^3], poisson_ratio [-]
    [discretisation] family-specific (elements; elements_x, elements_y, element; ...)
    [mesh]           family "mesh": file, thickness, element
    [nodes]          label = { x = ..., interface = ... } or label = x; { s = ... } is x / length;
                     mesh: { set = "name" }

``overrides`` (dotted path -> value, e.g. ``{"section.height": 0.01}``) are applied to the
parsed TOML before validation; batch studies and ``--param`` use them.
"""

from __future__ import annotations

import copy
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from flexsid.errors import InputError
from flexsid.paths import resolve_data_file
from flexsid.schema import REQUIRED, Table, load_toml

from .fe_model import FEModel, Material, Section

FAMILIES = ("frame1d", "plane2d", "mesh")
INTERFACES = ("rigid", "averaging")


@dataclass
class NodeSpec:
    """A named node as the file gives it: position along the axis or a node set of a mesh."""

    label: str
    x: float | None = None
    y: float = 0.0
    set: str | None = None
    interface: str | None = None  # None: the family's default


@dataclass
class ModelSpec:
    """A validated model file, before assembly."""

    file: str
    name: str
    family: str
    material: Material
    section: Section | None
    length: float | None
    nodes: list[NodeSpec]
    discretisation: Table
    mesh: Table | None
    description: str = ""
    sha256: str = ""
    raw: dict = field(default_factory=dict)


def apply_overrides(raw: dict, overrides: dict | None, file: str) -> dict:
    """Return a copy of ``raw`` with dotted-path overrides set (only existing tables are entered)."""
    if not overrides:
        return raw
    out = copy.deepcopy(raw)
    for dotted, value in overrides.items():
        parts = str(dotted).split(".")
        node = out
        for p in parts[:-1]:
            if p not in node or not isinstance(node[p], dict):
                node[p] = {} if p not in node else node[p]
                if not isinstance(node[p], dict):
                    raise InputError(f"cannot override {dotted!r}: {p!r} is not a table", file=file)
            node = node[p]
        node[parts[-1]] = value
    return out


def read_model_spec(path: str | Path, overrides: dict | None = None) -> ModelSpec:
    """Parse and validate the family-independent parts of a model file."""
    p = resolve_data_file(str(path), "models")
    raw0 = load_toml(p, "model file")
    raw = apply_overrides(raw0, overrides, str(p))
    file = str(p)
    top = Table(raw, file)
    mt = top.table("model")
    name = mt.string("name", p.stem)
    family = mt.string("family", choices=FAMILIES)
    description = mt.string("description", "")
    mt.finish()

    mat_t = top.table("material")
    material = Material(
        youngs_modulus=mat_t.number("youngs_modulus", positive=True),
        density=mat_t.number("density", positive=True),
        poisson_ratio=mat_t.number("poisson_ratio", 0.3, gt=-1.0, lt=0.5),
    )
    mat_t.finish()

    section = None
    sec_t = top.table("section", required=family != "mesh")
    if sec_t is not None:
        height = sec_t.number("height", None, positive=True)
        width = sec_t.number("width", None, positive=True)
        rect = width is not None and height is not None
        # a rectangle b x h may be given by width and height alone: A = b h, I = b h^3 / 12
        area = sec_t.number("area", width * height if rect else REQUIRED, positive=True)
        izz = sec_t.number("izz", width * height**3 / 12 if rect else REQUIRED, positive=True)
        thickness = sec_t.number("thickness", width, positive=True)
        if family == "plane2d" and height is None:
            raise sec_t.error("height", "is required for a plane2d model")
        if family == "plane2d" and thickness is None:
            thickness = area / height
        section = Section(area=area, izz=izz, height=height, thickness=thickness)
        sec_t.finish()

    length = None
    geo_t = top.table("geometry", required=family != "mesh")
    if geo_t is not None:
        length = geo_t.number("length", positive=True)
        geo_t.finish()

    disc = top.table("discretisation", required=False) or Table({}, file, "discretisation")
    mesh = top.table("mesh", required=family == "mesh")

    nodes_t = top.table("nodes")
    nodes: list[NodeSpec] = []
    for label in list(nodes_t.keys()):
        v = nodes_t.raw(label)
        fld = nodes_t.field(label)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            nodes.append(NodeSpec(label=str(label), x=float(v)))
            continue
        nt = Table(v, file, fld)
        x = nt.number("x", None)
        rel = nt.number("s", None, nonnegative=True)
        if rel is not None:
            if x is not None or length is None:
                raise InputError("s (position as a fraction of the length) needs geometry.length and no x",
                                 file=file, field=fld + ".s")
            if rel > 1:
                raise InputError(f"must lie in [0, 1], got {rel}", file=file, field=fld + ".s")
            x = rel * length
        spec = NodeSpec(
            label=str(label),
            x=x,
            y=nt.number("y", 0.0),
            set=nt.string("set", None),
            interface=nt.string("interface", None, choices=INTERFACES),
        )
        nt.finish()
        if family != "mesh" and spec.x is None:
            raise InputError("needs x (position along the beam axis, m)", file=file, field=fld)
        if family == "mesh" and spec.set is None and spec.x is None:
            raise InputError("needs set (a node set or physical group of the mesh) or x", file=file, field=fld)
        if length is not None and spec.x is not None and not (-1e-12 <= spec.x <= length * (1 + 1e-12)):
            raise InputError(f"x must lie in [0, {length}], got {spec.x}", file=file, field=fld + ".x")
        nodes.append(spec)
    if not nodes:
        raise InputError("must name at least one node", file=file, field="nodes")
    top.allow("discretisation", "mesh")
    top.finish()
    return ModelSpec(
        file=file,
        name=name,
        family=family,
        material=material,
        section=section,
        length=length,
        nodes=nodes,
        discretisation=disc,
        mesh=mesh,
        description=description,
        sha256=hashlib.sha256(Path(p).read_bytes()).hexdigest(),
        raw=raw,
    )


def load_model(path: str | Path, overrides: dict | None = None) -> FEModel:
    """Read a model file and assemble its FE model (K, M, named nodes, interface ties)."""
    spec = read_model_spec(path, overrides)
    if spec.family == "frame1d":
        from .frame1d import build_frame1d

        model = build_frame1d(spec)
    elif spec.family == "plane2d":
        from .plane2d import build_plane2d

        model = build_plane2d(spec)
    else:
        from .mesh_import import build_from_mesh

        model = build_from_mesh(spec)
    model.meta.setdefault("file_sha256", spec.sha256)
    model.meta.setdefault("description", spec.description)
    return model
