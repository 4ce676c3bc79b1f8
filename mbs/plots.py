"""PNG plots (matplotlib, Agg): configurations in the x-y plane and time histories.

Configurations (inertial x, y [m]): a flexible body is drawn deformed, at its final q. From the
SID's mesh when the file has one (mesh points + sum_k displacement_k q_k in body axes, placed by
r + R (.)): line cells as polylines, 2D cells (triangles, quads, their quadratic forms) as the
deformed outline with the cell edges faint. Without a mesh, from the node fields: node origins
o + phi q joined by cubic Hermite curves whose end tangents the node rotations psi q turn, when
the nodes lie on one line (a beam); otherwise the nodes as dots. Rigid bodies through their
origin, centre of mass and points; joints as circles.

Time histories: one panel per output of the system file (or those chosen), time t [s] on x, each
value on an axis labelled with its unit (``mbs.outputs.UNITS``); values of another unit on extra
y axes at the right of the same panel.
"""

from __future__ import annotations

import logging
import math
import re

import numpy as np

from flexsid.atomic import atomic_path
from flexsid.errors import InputError
from flexsid.hermite import hermite_cubic

from .outputs import unit_of
from .rotations import quat_to_matrix

log = logging.getLogger(__name__)

# the boundary ring of each meshio cell type (corners and midside nodes in order)
_RINGS = {"triangle": [0, 1, 2], "triangle6": [0, 3, 1, 4, 2, 5], "quad": [0, 1, 2, 3],
          "quad8": [0, 4, 1, 5, 2, 6, 3, 7], "quad9": [0, 4, 1, 5, 2, 6, 3, 7]}
_LINES = {"line": [0, 1], "line3": [0, 2, 1]}
_HERMITE_SAMPLES = 16
ZERO_RTOL = 1e-9  # a vector component (x, y, z) whose peak is below this fraction of its output's largest
# value is not drawn (the out-of-plane components of a planar system)  # points per node-to-node segment of a beam drawn from its node fields


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ------------------------------------------------------------------------------------------
# configurations
# ------------------------------------------------------------------------------------------

def _segments_of_cells(cells: dict) -> tuple[np.ndarray, np.ndarray]:
    """(outline, inner): (n, 2) point pairs. Outline: ring edges of 2D cells that belong to one
    cell, and every segment of line cells; inner: the other edges of 2D cells (once each)."""
    outline, inner = [], []
    for ctype, conn in cells.items():
        conn = np.asarray(conn)
        if conn.ndim != 2 or not conn.shape[0]:
            continue
        if ctype in _LINES:
            ring = conn[:, _LINES[ctype]]
            outline.append(np.stack([ring[:, :-1], ring[:, 1:]], axis=2).reshape(-1, 2))
        elif ctype in _RINGS:
            ring = conn[:, _RINGS[ctype]]
            e = np.stack([ring, np.roll(ring, -1, axis=1)], axis=2).reshape(-1, 2)
            _, first, cnt = np.unique(np.sort(e, axis=1), axis=0, return_index=True, return_counts=True)
            outline.append(e[first[cnt == 1]])
            inner.append(e[first[cnt > 1]])
    empty = np.zeros((0, 2), dtype=np.int64)
    return (np.concatenate(outline) if outline else empty), (np.concatenate(inner) if inner else empty)


def body_drawing(bd, r, R, q, deformation_scale: float = 1.0) -> dict:
    """What to draw of one body at the state (r [m], R, q), in inertial coordinates [m]:
    ``{"lines": [(k, 3) polylines], "segments": (n, 2, 3) outline segments, "inner": (n, 2, 3)
    faint cell edges, "points": (k, 3) dots, "source": "mesh" | "nodes" | "rigid",
    "max_elastic": largest elastic displacement of a drawn point [m] (true scale)}``.

    Parameters
    ----------
    bd : BodyData
        The body.
    r, R, q : ndarray (3,), (3, 3), (nq,)
        Position [m] and rotation of its frame, its elastic coordinates.
    deformation_scale : float
        The elastic displacements are drawn this many times their size.
    """
    r = np.asarray(r, dtype=float)
    R = np.asarray(R, dtype=float)
    q = np.asarray(q, dtype=float)
    out = {"lines": [], "segments": np.zeros((0, 2, 3)), "inner": np.zeros((0, 2, 3)), "points": np.zeros((0, 3)),
           "max_elastic": 0.0}
    fields = bd.mode_fields
    if bd.nq and bd.mesh_points is not None and fields is not None and "displacement" in fields:
        cells = {k: v for k, v in (bd.mesh_cells or {}).items() if k in _RINGS or k in _LINES}
        outline, inner = _segments_of_cells(cells)
        if outline.size:
            pts = np.asarray(bd.mesh_points, dtype=float)
            disp = np.tensordot(q, np.asarray(fields["displacement"], dtype=float), axes=(0, 0))
            out["max_elastic"] = float(np.linalg.norm(disp, axis=1).max(initial=0.0))
            world = r + (pts - bd.mesh_origin + deformation_scale * disp) @ R.T
            out["segments"] = world[outline]
            out["inner"] = world[inner]
            out["source"] = "mesh"
            return out
        log.warning("body %r: its SID's mesh has no line, triangle or quad cells (cell types: %s); "
                    "drawn from its node fields", bd.name, ", ".join(bd.mesh_cells or {}) or "none")
    if bd.nq:
        out.update(_node_drawing(bd, r, R, q, deformation_scale))
        return out
    pts = [np.zeros(3)]
    if bd.mass > 0:
        pts.append(bd.mdCM0 / bd.mass)
    pts.extend(nd.origin0 for nd in bd.nodes.values())
    out["lines"] = [r + np.array(pts) @ R.T]
    out["source"] = "rigid"
    return out


def _node_drawing(bd, r, R, q, k: float = 1.0) -> dict:
    """A flexible body without a mesh, from its node fields: Hermite curves through collinear
    nodes, otherwise dots (and a warning)."""
    nodes = list(bd.nodes.values())
    origin0 = np.array([nd.origin0 for nd in nodes]) if nodes else np.zeros((0, 3))
    el = np.array([nd.origin1 @ q for nd in nodes]) if nodes else np.zeros((0, 3))
    pos = origin0 + k * el
    big = float(np.linalg.norm(el, axis=1).max(initial=0.0))
    if len(nodes) >= 2:
        c = origin0 - origin0.mean(axis=0)
        _, s, vt = np.linalg.svd(c, full_matrices=False)
        span = float(s[0]) if s.size else 0.0
        if span > 0 and (s.size < 2 or s[1] <= 1e-9 * span):
            e = vt[0]
            order = np.argsort(origin0 @ e)
            # deformed tangent at each node: the undeformed line direction turned by psi q
            tang = np.array([e + k * np.cross(nodes[i].psi0 @ q, e) for i in order])
            P, T = pos[order], tang
            L = np.linalg.norm(np.diff(origin0[order], axis=0), axis=1)
            h00, h10, h01, h11 = hermite_cubic(np.linspace(0.0, 1.0, _HERMITE_SAMPLES + 1)[:, None])
            parts = [h00 * P[i] + h10 * L[i] * T[i] + h01 * P[i + 1] + h11 * L[i] * T[i + 1]
                     for i in range(len(L)) if L[i] > 0]
            curve = np.vstack(parts) if parts else P
            return {"lines": [r + curve @ R.T], "source": "nodes", "max_elastic": big}
    log.warning("body %r: no mesh in its SID and its %d node(s) do not lie on one line: drawn as its "
                "deformed node positions only", bd.name, len(nodes))
    return {"points": r + pos @ R.T if len(nodes) else r[None, :], "source": "nodes", "max_elastic": big}


def configuration_figure(results, title: str = "", deformation_scale: float = 1.0):
    """The matplotlib Figure of :func:`plot_configurations` (not saved); ``results``: a
    :class:`mbs.run_result.RunResult`."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7, 5.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    drawn = 0
    for n, (name, ar) in enumerate(results.analyses.items()):
        if ar.state is None:  # a failed run has no final configuration
            continue
        sysm = ar.built.system
        x = ar.state.x
        c = colors[n % len(colors)]
        drawings = []
        for b, bs in enumerate(sysm.bodies):
            ix = sysm.ix[b]
            r, R, q = x[ix[:3]], quat_to_matrix(x[ix[3:7]]), x[ix[7:]]
            drawings.append(body_drawing(bs.data, r, R, q, deformation_scale))
        big = max((d["max_elastic"] for d in drawings), default=0.0)
        label = name + (f" (largest elastic displacement {big:.3g} m)" if any(bs.data.nq for bs in sysm.bodies) else "")
        for d in drawings:
            lw = 3 if d.get("source") == "rigid" else 1.8
            if len(d["inner"]):
                ax.add_collection(LineCollection(d["inner"][:, :, :2], colors=c, linewidths=0.3, alpha=0.35))
            if len(d["segments"]):
                ax.add_collection(LineCollection(d["segments"][:, :, :2], colors=c, linewidths=lw, label=label))
                label = None
            for P in d["lines"]:
                ax.plot(P[:, 0], P[:, 1], "-", color=c, lw=lw, label=label)
                label = None
            if len(d["points"]):
                ax.plot(d["points"][:, 0], d["points"][:, 1], "o", color=c, ms=4, label=label)
                label = None
            drawn += 1
        ms = sysm.evaluate(ar.record["t"], x, np.zeros(sysm.nv), jacobian=False, jets=False, forces=False)["ms"]
        for jt in sysm.joint_list:
            p = ms.p[jt.j]
            ax.plot(p[0], p[1], "o", mfc="white", mec=c, ms=6)
    if not drawn:
        log.warning("configuration plot: no analysis reached a final configuration; the figure is empty")
        ax.text(0.5, 0.5, "no final configuration\n(every analysis failed)", ha="center", va="center",
                transform=ax.transAxes, color="C3")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    if drawn:
        ax.legend(loc="best", fontsize=8)
    scale = "" if deformation_scale == 1.0 else f", elastic displacements x {deformation_scale:g}"
    ax.set_title((title + ": " if title else "") + "final configurations (inertial frame" + scale + ")")
    return fig


def plot_configurations(results, path, title: str = "", deformation_scale: float = 1.0):
    """The final configuration of every analysis of ``results`` (a :class:`mbs.run_result.RunResult`),
    projected on the x-y plane; flexible bodies
    deformed (elastic displacements drawn ``deformation_scale`` times their size, 1 = true
    scale). Returns ``path``."""
    plt = _pyplot()
    fig = configuration_figure(results, title, deformation_scale)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------
# time histories
# ------------------------------------------------------------------------------------------

def _output_types(dyn: dict, specs: list[list[dict]]) -> dict[str, str]:
    """Output name -> type, in the system file's order, of the outputs in the time series (``dyn``:
    analysis name -> record; ``specs``: the [[outputs]] tables each analysis's system was built with)."""
    types: dict[str, str] = {}
    for outputs in specs:
        for k, o in enumerate(outputs):
            types.setdefault(o.get("name") or f"output_{k}", o.get("type", ""))
    cols = [c for r in dyn.values() for c in r["time_series"]["columns"]]
    names = sorted(types, key=len, reverse=True)
    extra: dict[str, str] = {}
    for c in cols:
        if any(c == nm or c.startswith(nm + ".") for nm in names):
            continue
        head = c.split(".")[0]
        extra.setdefault(head, "energy" if head == "energy" else "")  # the runner's default series
    present = {nm: t for nm, t in types.items() if any(c == nm or c.startswith(nm + ".") for c in cols)}
    return {**present, **extra}


def _choose(available: list[str], outputs) -> list[str]:
    if outputs is None:
        return list(available)
    if isinstance(outputs, str):
        outputs = [s.strip() for s in outputs.split(",")]
    chosen = [str(o) for o in outputs if str(o)]
    have = ", ".join(available) or "none"
    if not chosen:
        raise InputError(f"names no output; the time series have: {have}", field="--plot-outputs")
    bad = [o for o in chosen if o not in available]
    if bad:
        raise InputError(f"names {', '.join(repr(b) for b in bad)}, not an output of the time series; "
                         f"available: {have}", field="--plot-outputs")
    return list(dict.fromkeys(chosen))


_SKIP = re.compile(r"(^|\.)(multipliers|rows)(\.|$)|inertial")
# internal forces along a beam: the per-station values shown (left/right copies and constants left out)
_INTERNAL = ("F_n", "L_b", "Q")


def _components(name: str, typ: str, dyn: dict) -> list[tuple[str, str, str]]:
    """(column, component, label) of the values of one output drawn in its panel."""
    cols: list[str] = []
    for r in dyn.values():
        for c in r["time_series"]["columns"]:
            if (c == name or c.startswith(name + ".")) and c not in cols:
                cols.append(c)
    comps = [(c, c[len(name) + 1:] if c != name else "") for c in cols]
    keep = [(c, k) for c, k in comps if not _SKIP.search(k)]
    if typ == "internal_forces":
        keep = _stations(name, keep, dyn)
    else:
        keep = [(c, k, k) for c, k in keep]
    if len(keep) > 1:  # planar systems: vector components out of the plane are zero (or round-off)
        peak = {e[0]: max((float(np.nanmax(np.abs(r["time_series"]["columns"][e[0]]), initial=0.0))
                           for r in dyn.values() if r["time_series"]["columns"].get(e[0])), default=0.0)
                for e in keep}
        top = max(peak.values())
        nz = [e for e in keep if e[1].rpartition(".")[2] not in ("x", "y", "z") or peak[e[0]] > ZERO_RTOL * top]
        keep = nz or keep[:1]
    return keep


def _stations(name: str, comps: list, dyn: dict) -> list[tuple[str, str, str]]:
    """F_n, L_b (and Q) of an internal_forces output at its first, middle and last station."""
    r0 = next(iter(dyn.values()))["time_series"]["columns"]
    by_key: dict[str, list[tuple[str, str]]] = {}
    for c, k in comps:
        head, _, idx = k.partition(".")
        if head in _INTERNAL and idx:
            by_key.setdefault(head, []).append((c, idx))
    out = []
    for head in _INTERNAL:
        entries = by_key.get(head, [])
        if not entries:
            continue
        sel = sorted({0, len(entries) // 2, len(entries) - 1})
        for i in sel:
            c, idx = entries[i]
            xcol = f"{name}.x.{idx}"
            where = f"x = {r0[xcol][0]:.4g} m" if xcol in r0 and len(r0[xcol]) else f"station {idx}"
            out.append((c, head + "." + idx, f"{head} at {where}"))
    return out


def history_figure(results, outputs=None, title: str = ""):
    """The matplotlib Figure of :func:`plot_histories` (not saved), or None when no analysis has
    a time series. ``results``, ``outputs``: as :func:`plot_histories`."""
    runs = {k: ar for k, ar in results.analyses.items()
            if ar.record.get("time_series") and ar.record["time_series"].get("columns")}
    if not runs:
        return None
    dyn = {k: ar.record for k, ar in runs.items()}
    types = _output_types(dyn, [ar.built.doc.outputs or [] for ar in runs.values() if ar.built is not None])
    names = _choose(list(types), outputs)
    plt = _pyplot()
    n = len(names)
    ncols = 1 if n <= 5 else (2 if n <= 12 else 3)
    nrows = math.ceil(n / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(10.5 * ncols, 2.2 * nrows + 0.8), squeeze=False, sharex=True)
    styles = ["-", "--", ":", "-."]
    multi = len(dyn) > 1
    for p, name in enumerate(names):
        ax = axs[p // ncols][p % ncols]
        ax.set_label(f"history:{name}")
        typ = types[name]
        comps = _components(name, typ, dyn)
        allk = [k for _, k, _ in comps]
        units: list[str] = []
        for _, k, _ in comps:
            u = unit_of(typ, k, allk) or "unit unknown"
            if u not in units:
                units.append(u)
        axes = [ax]
        for g in range(1, len(units)):
            tw = ax.twinx()
            tw.set_label(f"history:{name}:{units[g]}")
            if g > 1:
                tw.spines["right"].set_position(("axes", 1.0 + 0.09 * (g - 1)))
            axes.append(tw)
        handles = []
        for i, (col, k, lab) in enumerate(comps):
            u = unit_of(typ, k, allk) or "unit unknown"
            a = axes[units.index(u)]
            for s, (an, r) in enumerate(dyn.items()):
                ts = r["time_series"]
                if col not in ts["columns"]:
                    continue
                text = (lab or name) + f" [{u}]" + (f" ({an})" if multi else "")
                h, = a.plot(ts["t"], ts["columns"][col], styles[s % len(styles)], color=f"C{i % 10}", lw=1.2,
                            label=text)
                handles.append(h)
        ax.set_ylabel(f"{name} [{units[0]}]" if units else name, fontsize=8)
        for a, u in zip(axes[1:], units[1:]):
            a.set_ylabel(f"[{u}]", fontsize=8)
            a.tick_params(labelsize=7)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{name} ({typ or 'output'})", fontsize=8, loc="left")
        if handles:
            # outside the axes, right of any extra y axes: it hides no curve
            right = 1.02 + (0.1 + 0.09 * (len(units) - 2) if len(units) > 1 else 0.0)
            ax.legend(handles=handles, fontsize=6, loc="upper left", bbox_to_anchor=(right, 1.0), borderaxespad=0.0)
        else:
            log.warning("time history plot: output %r has no values in the time series; its panel notes it", name)
            ax.text(0.5, 0.5, "no values", ha="center", va="center", transform=ax.transAxes, color="C3")
    for p in range(n, nrows * ncols):
        axs[p // ncols][p % ncols].axis("off")
    fig.suptitle((title + ": " if title else "") + "time histories", fontsize=10)
    fig.tight_layout()
    return fig


def plot_histories(results, path, outputs=None, title: str = ""):
    """Time histories of the outputs of the dynamic analyses of ``results`` (a
    :class:`mbs.run_result.RunResult`) to a PNG, one panel per output.

    ``outputs``: None for every output of the time series (the system file's [[outputs]], or the
    energy when it names none), or a list of output names (a comma-separated string is split);
    a name that is no output raises InputError listing the available ones. Returns ``path``
    when a figure was written, False when no analysis has a time series.
    """
    fig = history_figure(results, outputs, title)
    if fig is None:
        return False
    plt = _pyplot()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    return path
