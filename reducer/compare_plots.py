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


# -- spatial models (reducer.compare3d) --------------------------------------------------------
ERR_FLOOR = 1e-16  # |f/f_FE - 1| drawn at least this (an exact Ritz mode reads round-off or 0)


def figure_frequencies_spatial(comp, title: str | None = None):
    """One row per set: |f/f_FE - 1| of each Ritz mode (log scale, by mode number; eigenmodes
    filled, static modes open), and the MAC matrix of its Ritz modes (rows) with the FE modes of
    its frame's support (columns). A fixed layout (no constrained layout: it is slow to draw)."""
    plt = _pyplot()
    from matplotlib import ticker

    n = len(comp.sets)
    height = 2.6 * n + 0.8
    fig, axes = plt.subplots(n, 2, figsize=(11.5, height), squeeze=False, gridspec_kw={"width_ratios": (1, 1.25)})
    fig.subplots_adjust(left=0.07, right=0.97, bottom=0.55 / height, top=1 - 0.6 / height, wspace=0.2,
                        hspace=0.9 / 2.6)
    for i, s in enumerate(comp.sets):
        ax, am = axes[i]
        ok = s.fe_mode_index >= 0
        err = np.maximum(np.abs(s.frequencies_hz[ok] / s.fe_frequencies_hz[ok] - 1.0), ERR_FLOOR)
        eig = np.array([t == "eigen" for t in (s.mode_types or ["eigen"] * s.frequencies_hz.size)])[ok]
        k = np.flatnonzero(ok) + 1
        ax.semilogy(k[eig], err[eig], "o", color="C0", ms=5, label="eigenmodes (vs their FE partner)")
        ax.semilogy(k[~eig], err[~eig], "o", mfc="none", color="C3", ms=5, label="static modes (vs the MAC partner)")
        # plain tick labels (1e-12): mathtext labels of a log axis take most of the drawing time
        ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:.0e}"))
        ax.yaxis.set_minor_locator(ticker.NullLocator())
        ax.set_xlabel("Ritz mode (by frequency)", fontsize=8)
        ax.set_ylabel("|f / f_FE - 1|", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{s.name}: {s.nq} shapes, {s.frame} frame, support {s.support}", loc="left", fontsize=8,
                     weight="bold")
        ax.legend(fontsize=7, frameon=False, loc="best")
        mac = np.asarray(s.spatial["mac_matrix"])
        im = am.imshow(mac, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto", interpolation="nearest",
                       extent=(0.5, mac.shape[1] + 0.5, mac.shape[0] + 0.5, 0.5))
        am.set_xlabel("FE mode of the support (1-based)", fontsize=8)
        am.set_ylabel("Ritz mode", fontsize=8)
        am.tick_params(labelsize=7)
        cb = fig.colorbar(im, ax=am, shrink=0.9)
        cb.set_label("MAC", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    fig.suptitle(title or f"{comp.model.name}: frequencies and MAC of the mode sets against the FE modes", fontsize=9)
    return fig


def figure_section_forces_3d(comp, title: str | None = None):
    """frame3d with a load case: N, Qy, Qz [N], T, My, Mz [N m] along the members (the stations'
    coordinate: members end to end [m]) of every set (solid) against the FE solution recovered as
    the sets are, from the element end forces K_e u_e (dashed: what the errors compare with), and
    the FE solution's exact section forces with the distributed loads in the elements (dotted),
    both of the first set's support."""
    from .stress import FRAME3D_FORCES

    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), squeeze=False, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.85, bottom=0.09, top=0.92, wspace=0.3, hspace=0.12)
    units = {"N": "N", "Qy": "N", "Qz": "N", "T": "N m", "My": "N m", "Mz": "N m"}
    x = np.asarray(comp.x)
    exact = comp.reference[comp.sets[0].support]["section_forces_exact"]
    for j, key in enumerate(FRAME3D_FORCES):
        ax = axes[j // 3][j % 3]
        ax.plot(x, comp.sets[0].static[f"fe_{key}"], "--", color="0.35", lw=1.2, label="FE reference")
        ax.plot(x, exact[key], ":", color="k", lw=1.0, label="FE with the element loads")
        for i, s in enumerate(comp.sets):
            ax.plot(x, s.static[key], "-", color=f"C{(i + 3) % 10}", lw=1.1, label=s.name)
        ax.set_ylabel(f"{key} [{units[key]}]", fontsize=8)
        ax.tick_params(labelsize=7)
        if j >= 3:
            ax.set_xlabel("s [m] (members end to end)", fontsize=8)
    axes[0][2].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7, frameon=False)
    fig.suptitle(title or f"{comp.model.name}: {comp.loadcase.name}, section forces (member local axes)", fontsize=9)
    return fig


def _save(fig, path) -> None:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    _pyplot().close(fig)


def plot_spatial(comp, path) -> list[tuple[str, str]]:
    """Write the spatial figures: ``path`` the frequencies and MAC; a frame3d with a load case
    also ``<stem>_section_forces.png`` beside it. Returns (path, what) of every file written."""
    from pathlib import Path

    _save(figure_frequencies_spatial(comp), path)
    out = [(str(path), "frequency errors and MAC (PNG)")]
    if comp.loadcase is not None and comp.model.family == "frame3d":
        p = Path(path)
        extra = p.with_name(p.stem + "_section_forces.png")
        _save(figure_section_forces_3d(comp), extra)
        out.append((str(extra), "section forces (PNG)"))
    return out


def csv_tables_spatial(comp) -> dict[str, tuple[list, list]]:
    """{table: (header, rows)}: frame3d "section_forces" (x, member, s, FE and every set's six
    section forces); every model "nodes" (per named node and DOF the FE and every set's value
    [m, rad]); solids with stress points "stress_points" (per point and component [Pa])."""
    from .stress import FRAME3D_FORCES, VOIGT

    out = {}
    units = {"N": "N", "Qy": "N", "Qz": "N", "T": "Nm", "My": "Nm", "Mz": "Nm"}
    if comp.model.family == "frame3d":
        first = comp.sets[0].static
        cols = ["x_m", "member", "s_m"] + [f"fe_{k}_{units[k]}" for k in FRAME3D_FORCES]
        data = [comp.x, comp.stations["member"], comp.stations["s"]] + [first[f"fe_{k}"] for k in FRAME3D_FORCES]
        for s in comp.sets:
            cols += [f"{s.name}_{k}_{units[k]}" for k in FRAME3D_FORCES]
            data += [s.static[k] for k in FRAME3D_FORCES]
        out["section_forces"] = (cols, np.column_stack(data).tolist())
    first = comp.sets[0].static["nodes"]
    rows = []
    for label, vals in first.items():
        for k in [k for k in vals if not k.startswith("fe_")]:
            rows.append([label, k, vals[f"fe_{k}"]] + [s.static["nodes"][label][k] for s in comp.sets])
    out["nodes"] = (["node", "dof", "fe"] + [s.name for s in comp.sets], rows)
    sp = comp.sets[0].static.get("stress_points")
    if sp:
        rows = [[label, c, float(v["fe_sigma_pa"][j])] + [float(s.static["stress_points"][label]["sigma_pa"][j])
                                                            for s in comp.sets]
                for label, v in sp.items() for j, c in enumerate(VOIGT)]
        out["stress_points"] = (["point", "component", "fe_Pa"] + [f"{s.name}_Pa" for s in comp.sets], rows)
    return out


def write_csv_spatial(comp, path) -> list[tuple[str, str]]:
    """The tables of :func:`csv_tables_spatial`: the first (section forces of a frame3d, else the
    nodes) to ``path``, the others beside it as ``<stem>_<table>.csv``; returns (path, what)."""
    from pathlib import Path

    tables = csv_tables_spatial(comp)
    p = Path(path)
    out = []
    for i, (name, (cols, rows)) in enumerate(tables.items()):
        target = p if i == 0 else p.with_name(f"{p.stem}_{name}.csv")
        _write(target, cols, rows, float_format=".10g")
        out.append((str(target), f"{name.replace('_', ' ')} (CSV)"))
    return out
