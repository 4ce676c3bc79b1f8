"""Figures of the FE side: one panel per mode shape.

Two styles, chosen per model (``style="auto"``):

- ``axis``, for 1D frames and straight strips along x (a plane2d strip, an imported rectangle):
  the shape along the beam axis in the style of the paper's Figure 5, axial component W1(x)
  dotted, lateral W2(x) solid, each mode scaled to a maximum of 1; x [m] in the model frame.
- ``mesh``, for every other 2D part (an imported L-bracket, a plate with holes): the undeformed
  outline in light grey and the deformed mesh, cells coloured by the displacement magnitude
  |u| / max |u| of that mode, the largest displacement drawn as 10 % of the part's size; named
  nodes as black dots; x, y [m] in the model frame, equal aspect.

A panel that cannot be drawn (no mesh, a shape that is zero or not finite on the mesh) says so
in the panel and in a logged warning: no panel is left silently empty.
"""

from __future__ import annotations

import logging

import numpy as np

from flexsid.atomic import atomic_path
from flexsid.errors import InputError

from .axis import axis_samples

log = logging.getLogger(__name__)

STYLES = ("auto", "axis", "mesh")
DEFORMATION_SCALE = 0.10  # largest displacement drawn as this fraction of the part's size
# the boundary ring of each meshio cell type: corners and midside nodes in order around the cell
RINGS = {
    "line": [0, 1],
    "line3": [0, 2, 1],
    "triangle": [0, 1, 2],
    "triangle6": [0, 3, 1, 4, 2, 5],
    "quad": [0, 1, 2, 3],
    "quad8": [0, 4, 1, 5, 2, 6, 3, 7],
    "quad9": [0, 4, 1, 5, 2, 6, 3, 7],
}
LINE_CELLS = ("line", "line3")


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("plots need matplotlib: pip install 'flexsid[plot]'", field="--plot") from None
    return plt


def cell_rings(cells: dict) -> list[np.ndarray]:
    """(ncell, k) point indices around each 2D cell, one array per cell block (line cells left out)."""
    out = []
    for ctype, conn in (cells or {}).items():
        conn = np.asarray(conn)
        if ctype in RINGS and ctype not in LINE_CELLS and conn.ndim == 2 and conn.shape[0]:
            out.append(conn[:, RINGS[ctype]])
    return out


def boundary_segments(cells: dict) -> np.ndarray:
    """(nseg, 2) point pairs of the mesh outline: ring edges of 2D cells that belong to one cell
    only, and every segment of line cells."""
    segs = []
    for ring in cell_rings(cells):
        e = np.stack([ring, np.roll(ring, -1, axis=1)], axis=2).reshape(-1, 2)
        key = np.sort(e, axis=1)
        _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        segs.append(e[cnt[inv.ravel()] == 1])
    for ctype, conn in (cells or {}).items():
        if ctype in LINE_CELLS:
            ring = np.asarray(conn)[:, RINGS[ctype]]
            segs.append(np.stack([ring[:, :-1], ring[:, 1:]], axis=2).reshape(-1, 2))
    return np.concatenate(segs) if segs else np.zeros((0, 2), dtype=np.int64)


def point_displacements(model, shapes: np.ndarray) -> np.ndarray:
    """(npoints, 2, nshape) in-plane displacement of every mesh point [m per unit shape]."""
    pd = model.point_dofs
    out = np.zeros((pd.shape[0], 2, shapes.shape[1]))
    for c in (0, 1):
        ok = pd[:, c] >= 0
        out[ok, c] = shapes[pd[ok, c]]
    return out


def is_straight_strip(model) -> bool:
    """True when the beam-axis style shows the whole model: a 1D frame, or a 2D mesh that fills
    its bounding box (a rectangle), longer along x than high, with a sample row on the axis that
    runs from one end to the other."""
    if model.fe.line_elements:
        return True
    pts, rings = model.mesh_points, cell_rings(model.mesh_cells)
    if pts is None or model.point_dofs is None or not rings:
        return False
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = hi - lo
    if not (span[0] > span[1] > 0):
        return False
    area = 0.0
    for ring in rings:  # shoelace over each cell's boundary ring
        x, y = pts[ring, 0], pts[ring, 1]
        area += 0.5 * float(np.abs(np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)).sum())
    if abs(area - span[0] * span[1]) > 1e-6 * span[0] * span[1]:
        return False
    try:
        x, _, _ = axis_samples(model)
    except ValueError:
        return False
    tol = 1e-6 * span[0]
    return x.size >= 2 and abs(x[0] - lo[0]) < tol and abs(x[-1] - hi[0]) < tol


def plot_mode_shapes(model, shapes: np.ndarray, labels: list[str], path, title: str = "", ncols: int = 4,
                     style: str = "auto"):
    """Write a PNG with one panel per column of ``shapes`` (ndof, n), titled by ``labels``.

    Parameters
    ----------
    model : FEModel
        The model the shapes belong to (its mesh, named nodes and DOF map).
    shapes : (ndof, n) array
        Mode shapes, any normalisation (each panel scales its own).
    labels : list of str
        Panel titles, e.g. ``"mode 1: 257.5 Hz (bending)"``.
    path : str or Path
        The PNG to write (atomically).
    title : str
        Figure title.
    ncols : int
        Panels per row at most.
    style : {"auto", "axis", "mesh"}
        ``axis``: along the beam axis (1D frames, straight strips); ``mesh``: the deformed 2D mesh;
        ``auto``: ``axis`` where :func:`is_straight_strip`, else ``mesh``.

    Returns the path written.
    """
    plt = _pyplot()
    fig = mode_shape_figure(model, shapes, labels, title=title, ncols=ncols, style=style)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=130, format="png", bbox_inches="tight")
    plt.close(fig)
    return path


def mode_shape_figure(model, shapes: np.ndarray, labels: list[str], title: str = "", ncols: int = 4,
                      style: str = "auto"):
    """The matplotlib Figure of :func:`plot_mode_shapes` (not saved); ``fig.flexsid_style`` says
    which style was drawn.

    Parameters
    ----------
    model : FEModel
        The model the shapes belong to.
    shapes : (ndof, n) array
        Mode shapes, any normalisation.
    labels : list of str
        Panel titles.
    title : str
        Figure title.
    ncols : int
        Panels per row at most.
    style : {"auto", "axis", "mesh"}
        As :func:`plot_mode_shapes`.
    """
    if style not in STYLES:
        raise ValueError(f"style must be one of {', '.join(STYLES)}, got {style!r}")
    plt = _pyplot()
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim == 1:
        shapes = shapes[:, None]
    n = shapes.shape[1]
    labels = list(labels) + [f"shape {j + 1}" for j in range(len(labels), n)]
    if style == "auto":
        style = "axis" if is_straight_strip(model) else "mesh"
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    if style == "axis":
        fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.3 * nrows), squeeze=False, sharex=True)
        _axis_panels(model, shapes, labels, axes)
    else:
        pts = model.mesh_points
        span = np.ptp(pts, axis=0) if pts is not None and len(pts) else np.ones(2)
        aspect = float(np.clip(span[1] / span[0], 0.25, 2.0)) if span[0] > 0 else 1.0
        w = 3.4
        fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols + 0.8, (w * aspect + 0.7) * nrows), squeeze=False)
        mappable = _mesh_panels(model, shapes, labels, axes)
        if mappable is not None:
            cb = fig.colorbar(mappable, ax=axes.ravel().tolist(), shrink=0.8, pad=0.02)
            cb.set_label("|u| / max |u| [1]", fontsize=8)
            cb.ax.tick_params(labelsize=7)
    for j in range(n, nrows * ncols):
        axes[j // ncols][j % ncols].axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    if style == "axis":
        fig.tight_layout()
    fig.flexsid_style = style
    return fig


def _cannot_draw(ax, label: str, why: str) -> None:
    log.warning("mode shape plot, %s: %s; the panel shows this note instead of a shape", label, why)
    ax.text(0.5, 0.5, "not drawn:\n" + why, ha="center", va="center", fontsize=7, color="C3",
            transform=ax.transAxes, wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def _axis_panels(model, shapes, labels, axes) -> None:
    """W1(x) dotted, W2(x) solid along the beam axis, each panel scaled to a maximum of 1."""
    ncols = axes.shape[1]
    n = shapes.shape[1]
    line = model.fe.line_elements
    try:
        x, iu, iv = axis_samples(model)
    except ValueError as exc:
        x = iu = iv = None
        why = str(exc)
    if line and x is not None:  # frame elements: sample the Hermite interpolation finely
        x = np.linspace(x[0], x[-1], 401)
        f = model.fe.fields_at(shapes, x)
        W1, W2 = f["u"], f["v"]
    elif x is not None:
        W1, W2 = shapes[iu], shapes[iv]
        if x.size < 2:
            x, why = None, "fewer than two sample points on the beam axis"
    for j in range(n):
        ax = axes[j // ncols][j % ncols]
        ax.set_title(labels[j], fontsize=9)
        if x is None:
            _cannot_draw(ax, labels[j], why)
            continue
        w1, w2 = W1[:, j], W2[:, j]
        s = max(np.abs(w1).max(), np.abs(w2).max())
        if not np.isfinite(s) or s <= 0:
            _cannot_draw(ax, labels[j], "the shape is zero or not finite on the beam axis")
            continue
        ax.plot(x, w1 / s, ":", color="C0", lw=1.6, label="axial $W_1$")
        ax.plot(x, w2 / s, "-", color="C3", lw=1.4, label="lateral $W_2$")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.set_ylim(-1.15, 1.15)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]", fontsize=8)
    for row in axes:
        row[0].set_ylabel("W / max |W| [1]", fontsize=8)
    axes[0][0].legend(fontsize=7, loc="lower left")


def _mesh_panels(model, shapes, labels, axes):
    """Undeformed outline (light grey), deformed cells coloured by |u| / max |u|; returns the
    last PolyCollection drawn (for the colour bar) or None."""
    from matplotlib.collections import LineCollection, PolyCollection

    ncols = axes.shape[1]
    n = shapes.shape[1]
    pts = model.mesh_points
    why = None
    if pts is None or model.point_dofs is None:
        why = "the model has no mesh points"
    rings = cell_rings(model.mesh_cells) if why is None else []
    segs = boundary_segments(model.mesh_cells) if why is None else np.zeros((0, 2), int)
    if why is None and not rings and not segs.size:
        why = f"the mesh has no drawable cells (cell types: {', '.join(model.mesh_cells) or 'none'})"
    mappable = None
    if why is None:
        disp = point_displacements(model, shapes)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        size = float(np.max(hi - lo)) or 1.0
        nodes = list(model.named_nodes.values())
        many = sum(len(r) for r in rings) > 4000
    for j in range(n):
        ax = axes[j // ncols][j % ncols]
        ax.set_title(labels[j], fontsize=9)
        if why is not None:
            _cannot_draw(ax, labels[j], why)
            continue
        d = disp[:, :, j]
        mag = np.hypot(d[:, 0], d[:, 1])
        s = float(mag.max())
        if not np.isfinite(s) or s <= 0:
            _cannot_draw(ax, labels[j], "the shape is zero or not finite on the mesh points")
            continue
        k = DEFORMATION_SCALE * size / s
        deformed = pts + k * d
        ax.add_collection(LineCollection(pts[segs], colors="0.75", linewidths=1.0, zorder=1))
        for ring in rings:
            pc = PolyCollection(deformed[ring], array=mag[ring].mean(axis=1) / s, cmap="viridis",
                                edgecolors="0.15" if not many else "face", linewidths=0.15, zorder=2)
            pc.set_clim(0.0, 1.0)
            ax.add_collection(pc)
            mappable = pc
        if not rings:  # line cells only: the deformed outline
            ax.add_collection(LineCollection(deformed[segs], colors="C3", linewidths=1.4, zorder=2))
        for nd in nodes:
            p = np.asarray(nd.position, dtype=float)
            dof = np.asarray(nd.dofs)[:2]
            dp = shapes[dof, j] if np.all(dof >= 0) else np.zeros(2)
            q = p + k * dp
            ax.plot(q[0], q[1], "o", color="k", ms=3, zorder=3)
            ax.annotate(nd.label, q, fontsize=6, xytext=(3, 3), textcoords="offset points", zorder=3)
        allp = np.vstack([pts, deformed])
        pad = 0.05 * size
        ax.set_xlim(allp[:, 0].min() - pad, allp[:, 0].max() + pad)
        ax.set_ylim(allp[:, 1].min() - pad, allp[:, 1].max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x [m]", fontsize=8)
        if j % ncols == 0:
            ax.set_ylabel("y [m]", fontsize=8)
        ax.text(0.02, 0.02, f"max |u| drawn as {DEFORMATION_SCALE * size:.3g} m", fontsize=6,
                transform=ax.transAxes, color="0.3")
    return mappable
