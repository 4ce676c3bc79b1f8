"""Static load-case files (TOML) for mode-set comparisons: loads on one body in its body frame.

Details: docs/loadcases.md, section "The module `reducer/loadcase.py`".
Spatial models also take ``fz`` [N] in a node force, ``mx``, ``my`` [N m] in a node torque (``mz``
then defaults to 0) and ``g = [gx, gy, gz]``; a planar model refuses nonzero ones.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.paths import resolve_data_file
from flexsid.schema import Table, is_label, load_toml, show
from preprocess import loads

# the tables of a load-case file and their keys (declared before reading, for "did you mean" hints)
KEYS = {
    "loadcase": ("name", "description"),
    "node_force": ("node", "fx", "fy", "fz"),
    "node_torque": ("node", "mz", "mx", "my"),
    "line_load": ("direction", "q0", "q1", "x0", "x1"),
    "gravity": ("g",),
    "prestress": ("normal_force", "balance_lateral"),
}


@dataclass
class LoadCase:
    """Loads on a body: node loads, line loads, gravity; optional prestress for K_G."""

    name: str
    file: str
    node_forces: list[tuple[str, float, float]] = field(default_factory=list)  # (node, fx, fy)
    node_torques: list[tuple[str, float]] = field(default_factory=list)  # (node, mz)
    line_loads: list[dict] = field(default_factory=list)
    gravity: tuple[float, ...] | None = None  # [gx, gy] or (spatial models) [gx, gy, gz] m/s^2
    prestress: str | tuple[float, float] | None = None  # "self" or (N0, N1)
    balance_lateral: list[str] = field(default_factory=list)
    description: str = ""
    # out-of-plane components, spatial models only: (node, fz [N], mx [N m], my [N m], field)
    spatial: list[tuple[str, float, float, float, str]] = field(default_factory=list)

    def rotated(self, phi: float) -> LoadCase:
        """The same physical loads resolved in a frame rotated by ``phi`` [rad] about z (forces,
        gravity and line-load vectors turn by -phi; torques stay)."""
        c, s = np.cos(phi), np.sin(phi)
        rot = lambda fx, fy: (c * fx + s * fy, -s * fx + c * fy)
        out = dataclasses.replace(self, node_forces=[(n, *rot(fx, fy)) for n, fx, fy in self.node_forces],
                                  line_loads=[], gravity=None if self.gravity is None else rot(*self.gravity[:2]))
        for ll in self.line_loads:
            ex, ey = (1.0, 0.0) if ll["direction"] == "x" else (0.0, 1.0)
            for d, comp in zip(("x", "y"), rot(ex, ey)):
                if abs(comp) > 1e-15:
                    out.line_loads.append({**ll, "direction": d, "q0": comp * ll["q0"], "q1": comp * ll["q1"]})
        return out

    def vector(self, model) -> np.ndarray:
        """The full-length load vector (ndof,) [N, N m] on ``model``."""
        f = np.zeros(model.ndof)
        for i, (node, fx, fy) in enumerate(self.node_forces):
            model.node(node, file=self.file, field=f"node_force[{i}].node")
            f += loads.node_force(model, node, "x", fx) + loads.node_force(model, node, "y", fy)
        for i, (node, mz) in enumerate(self.node_torques):
            model.node(node, file=self.file, field=f"node_torque[{i}].node")
            f += loads.node_torque(model, node, mz)
        for ll in self.line_loads:
            f += loads.line_load(model, ll["direction"], ll["q0"], ll["q1"], ll["x0"], ll["x1"])
        if self.gravity is not None:
            g = tuple(self.gravity) + (0.0,) * (model.dim - len(self.gravity))
            if model.dim != 3 and len(g) > 2 and g[2] != 0.0:
                raise InputError(f"has gz = {g[2]:g} m/s^2: a planar model takes [gx, gy]", file=self.file,
                                 field="gravity.g")
            f += loads.gravity(model, g if model.dim == 3 else g[:2])
        for node, fz, mx, my, where in self.spatial:
            model.node(node, file=self.file, field=f"{where}.node")
            if model.dim != 3:
                if fz or mx or my:
                    raise InputError("fz, mx and my act on spatial (3D) models; this model is planar",
                                     file=self.file, field=where)
                continue
            f += loads.node_force(model, node, "z", fz) + loads.node_torque(model, node, mx, "x") \
                + loads.node_torque(model, node, my, "y")
        return f

    def node_load(self, label: str) -> tuple[float, float, float]:
        """Sum of the (fx, fy, mz) applied at node ``label``."""
        fx = sum(a for n, a, _ in self.node_forces if n == label)
        fy = sum(b for n, _, b in self.node_forces if n == label)
        mz = sum(m for n, m in self.node_torques if n == label)
        return fx, fy, mz


def read_loadcase(path: str | Path) -> LoadCase:
    """Parse and validate a load-case file (a path, or a name in data/loadcases)."""
    p = resolve_data_file(str(path), "loadcases")
    raw = load_toml(p, "load-case file")
    file = str(p)
    top = Table(raw, file)
    top.allow(*KEYS)
    lt = top.table("loadcase", required=False) or Table({}, file, "loadcase")
    lt.allow(*KEYS["loadcase"])
    name = lt.string("name", p.stem)
    if not is_label(name):
        raise lt.error("name", f"must be a printable name of 1 to 200 characters, got {show(name)}")
    lc = LoadCase(name=name, file=file, description=lt.string("description", ""))
    lt.finish()
    for i, item in enumerate(_array(top, "node_force")):
        t = Table(item, file, f"node_force[{i}]")
        t.allow(*KEYS["node_force"])
        lc.node_forces.append((_label(t), t.number("fx", 0.0), t.number("fy", 0.0)))
        if "fz" in t:
            lc.spatial.append((lc.node_forces[-1][0], t.number("fz"), 0.0, 0.0, f"node_force[{i}]"))
        t.finish()
    for i, item in enumerate(_array(top, "node_torque")):
        t = Table(item, file, f"node_torque[{i}]")
        t.allow(*KEYS["node_torque"])
        spatial = "mx" in t or "my" in t  # a spatial torque: mz defaults to 0
        lc.node_torques.append((_label(t), t.number("mz", 0.0) if spatial else t.number("mz")))
        if spatial:
            lc.spatial.append((lc.node_torques[-1][0], 0.0, t.number("mx", 0.0), t.number("my", 0.0),
                               f"node_torque[{i}]"))
        t.finish()
    for i, item in enumerate(_array(top, "line_load")):
        t = Table(item, file, f"line_load[{i}]")
        t.allow(*KEYS["line_load"])
        q0 = t.number("q0")
        lc.line_loads.append({"direction": t.string("direction", "y", choices=("x", "y")), "q0": q0,
                              "q1": t.number("q1", q0), "x0": t.number("x0", 0.0), "x1": t.number("x1", None)})
        t.finish()
    gt = top.table("gravity", required=False)
    if gt is not None:
        gt.allow(*KEYS["gravity"])
        g = gt.vector("g")
        if len(g) not in (2, 3):
            raise gt.error("g", f"must be [gx, gy] or [gx, gy, gz] m/s^2, got {show(g)}")
        lc.gravity = tuple(g)
        gt.finish()
    pt = top.table("prestress", required=False)
    if pt is not None:
        pt.allow(*KEYS["prestress"])
        v = pt.raw("normal_force")
        if v == "self":
            lc.prestress = "self"
        elif isinstance(v, list) and len(v) == 2:
            lc.prestress = tuple(pt.vector("normal_force", 2))
        else:
            raise pt.error("normal_force", f"must be \"self\" or [N0, N1] (N(x) = N0 + N1 x), got {show(v)}")
        bal = pt.raw("balance_lateral", [])
        if not (isinstance(bal, list) and all(isinstance(b, (str, int)) and not isinstance(b, bool)
                                              and is_label(b) for b in bal) and len(bal) in (0, 2)):
            raise pt.error("balance_lateral", f"must be a list of two node labels, got {show(bal)}")
        lc.balance_lateral = [str(b) for b in bal]
        pt.finish()
    top.finish()
    if not (lc.node_forces or lc.node_torques or lc.line_loads or lc.gravity):
        raise InputError("defines no load (node_force, node_torque, line_load or gravity)", file=file)
    return lc


def _array(top: Table, key: str) -> list:
    v = top.raw(key, [])
    if not isinstance(v, list):
        raise top.error(key, f"must be an array of tables ([[{key}]]), got {type(v).__name__}")
    if len(v) > 10_000:
        raise top.error(key, f"has {len(v)} entries, more than 10000")
    return v


def _label(t: Table) -> str:
    v = t.raw("node")
    if isinstance(v, bool) or not isinstance(v, (str, int)) or not is_label(v):
        raise t.error("node", f"must be a node label, got {show(v)}")
    return str(v)
