"""Figures of a mode-set comparison in the style of the paper's Figures 9-11: one row per set with
F_n(x) [N] and L_b(x) [N m] along the beam (x [m], model axes), the FE reference dashed, the
boundary values implied by the loads (support reactions included) as dots at x = 0 and x = l.

Each row has its own legend, outside the data (right of the row), naming that row's set; the row's
title names the set, its shape count and frame. A panel whose curves vary by less than
:data:`FLAT_RTOL` of the figure's scale of that quantity is round-off about a constant: its
y-limits are fixed around it, so that a zero curve is drawn flat instead of autoscaled noise.
"""

from __future__ import annotations

import numpy as np

from flexsid.atomic import atomic_path, csv_string
from flexsid.atomic import write_csv as _write
from preprocess.plots import _pyplot

from .compare import REFERENCE_LABEL

FLAT_RTOL = 1e-9  # a panel's range below this share of the figure's scale of its quantity: drawn flat
QUANTITIES = (("Fn", "$F_n$", "N"), ("Lb", "$L_b$", "N m"))


def _panel_data(comp, s, key) -> list[np.ndarray]:
    """(x, y) of what a panel draws: FE reference, the set's curve, the two boundary values."""
    st, ref = s.static, comp.reference[s.support]
    if "nodal_x" in ref:
        fe = (np.asarray(ref["nodal_x"]), np.asarray(ref[f"nodal_{key}"]))
    else:
        fe = (np.asarray(comp.x), np.asarray(st[f"fe_{key}"]))
    bv = st["boundary"]
    ends = (np.array([comp.x[0], comp.x[-1]]), np.array([bv[f"{key}_0"], bv[f"{key}_l"]]))
    return [fe, (np.asarray(comp.x), np.asarray(st[key])), ends]


def flat_limits(values: np.ndarray, scale: float, rtol: float = FLAT_RTOL) -> tuple[float, float] | None:
    """y-limits for a panel whose ``values`` vary by less than ``rtol`` x ``scale`` (round-off about a
    constant): the constant +- 5 % of ``scale`` (+- 1 where the scale is zero); None otherwise."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    if np.ptp(v) > rtol * scale and scale > 0:
        return None
    half = 0.05 * scale if scale > 0 else 1.0
    mid = 0.5 * (v.max() + v.min())
    if abs(mid) <= rtol * scale:
        mid = 0.0
    return mid - half, mid + half


def figure_internal_forces(comp, title: str | None = None):
    """The matplotlib Figure of the comparison's internal forces (see the module docstring)."""
    plt = _pyplot()
    sets = [s for s in comp.sets if s.static is not None]
    n = len(sets)
    fig, axes = plt.subplots(n, 2, figsize=(11.5, 2.0 * n + 0.8), squeeze=False, sharex=True, layout="constrained")
    data = {s.name: {key: _panel_data(comp, s, key) for key, _, _ in QUANTITIES} for s in sets}
    # the figure's scale of each quantity: its largest value in any panel, or that of the other one
    # converted by the beam's length (F_n x l, L_b / l) where larger, so that a quantity that is
    # round-off everywhere (L_b of an axial pull) is measured against the loads
    length = float(np.ptp(comp.x)) or 1.0
    peak = {key: max((float(np.nanmax(np.abs(y))) for d in data.values() for _, y in d[key] if y.size), default=0.0)
            for key, _, _ in QUANTITIES}
    scale = {"Fn": max(peak["Fn"], peak["Lb"] / length), "Lb": max(peak["Lb"], peak["Fn"] * length)}
    for i, s in enumerate(sets):
        for j, (key, label, unit) in enumerate(QUANTITIES):
            ax = axes[i][j]
            (xf, yf), (xs, ys), (xe, ye) = data[s.name][key]
            ax.plot(xf, yf, "--", color="0.35", lw=1.2, label="FE reference")
            ax.plot(xs, ys, "-", color="C3", lw=1.3, label=f"{s.name} ({s.nq} shapes)")
            ax.plot(xe, ye, "o", color="k", ms=4, label=REFERENCE_LABEL, zorder=5, clip_on=False)
            ax.set_ylabel(f"{label} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.margins(x=0.03, y=0.08)  # the end markers clear of the spines
            lim = flat_limits(np.concatenate([yf, ys, ye]), scale[key])
            if lim is not None:
                ax.set_ylim(*lim)
                ax.ticklabel_format(axis="y", useOffset=False, style="plain")
            if j == 0:
                ax.set_title(f"{s.name}: {s.nq} shapes, {s.frame} frame", loc="left", fontsize=8, weight="bold")
        # one legend per row, outside the data: right of the row's right panel
        axes[i][1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7, frameon=False,
                          borderaxespad=0.0)
    for ax in axes[-1]:
        ax.set_xlabel("x [m] (along the beam, model axes)", fontsize=8)
    fig.suptitle(title or f"{comp.model.name}: {comp.loadcase.name}", fontsize=9)
    return fig


def plot_internal_forces(comp, path, title: str | None = None) -> None:
    """Write :func:`figure_internal_forces` to ``path`` (PNG, atomically)."""
    fig = figure_internal_forces(comp, title)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    _pyplot().close(fig)


def csv_table(comp):
    """``(header, rows)``: x, FE F_n and L_b (of the first set's support), then F_n and L_b of every set."""
    cols = ["x_m"]
    data = [comp.x]
    first = comp.sets[0].static
    cols += ["fe_Fn_N", "fe_Lb_Nm"]
    data += [first["fe_Fn"], first["fe_Lb"]]
    for s in comp.sets:
        cols += [f"{s.name}_Fn_N", f"{s.name}_Lb_Nm"]
        data += [s.static["Fn"], s.static["Lb"]]
    return cols, np.column_stack(data).tolist()


def csv_text(comp) -> str:
    """The table of :func:`csv_table` as CSV text (csv module: set names with commas are quoted)."""
    return csv_string(*csv_table(comp), float_format=".10g")


def write_csv(comp, path) -> None:
    """The table of :func:`csv_table` as a CSV file, atomically."""
    _write(path, *csv_table(comp), float_format=".10g")
