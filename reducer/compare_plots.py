"""Figures of a mode-set comparison in the style of the paper's Figures 9-11: for each set one
row with F_n(x) and L_b(x), the FE reference dashed, the boundary values of eq. (7) as dots."""

from __future__ import annotations

import numpy as np

from flexsid.atomic import atomic_path


def plot_internal_forces(comp, path, title: str | None = None):
    from preprocess.plots import _pyplot

    plt = _pyplot()
    sets = [s for s in comp.sets if s.static is not None]
    n = len(sets)
    fig, axes = plt.subplots(n, 2, figsize=(9, 1.9 * n + 0.6), squeeze=False, sharex=True)
    x = comp.x
    for i, s in enumerate(sets):
        st = s.static
        ref = comp.reference[s.support]
        bv = st["boundary"]
        for j, (key, label, unit) in enumerate((("Fn", "$F_n$", "N"), ("Lb", "$L_b$", "N m"))):
            ax = axes[i][j]
            if "nodal_x" in ref:
                ax.plot(ref["nodal_x"], ref[f"nodal_{key}"], "--", color="0.35", lw=1.2, label="FE (ref)")
            else:
                ax.plot(x, st[f"fe_{key}"], "--", color="0.35", lw=1.2, label="FE (ref)")
            ax.plot(x, st[key], "-", color="C3", lw=1.3, label=s.name)
            ax.plot([x[0], x[-1]], [bv[f"{key}_0"], bv[f"{key}_l"]], "o", color="k", ms=4, label="eq. (7)")
            ax.set_ylabel(f"{label} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.text(0.02, 0.88, f"{s.name} ({s.nq})", transform=ax.transAxes, fontsize=8, weight="bold")
            if i == 0:
                ax.legend(fontsize=6, loc="lower right" if j == 1 else "upper right")
    for ax in axes[-1]:
        ax.set_xlabel("x [m]", fontsize=8)
    fig.suptitle(title or f"{comp.model.name}: {comp.loadcase.name}", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.25 / (1.9 * n + 0.6)))
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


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
    from flexsid.atomic import csv_string

    return csv_string(*csv_table(comp), float_format=".10g")


def write_csv(comp, path) -> None:
    """The table of :func:`csv_table` as a CSV file, atomically."""
    from flexsid.atomic import write_csv as _write

    _write(path, *csv_table(comp), float_format=".10g")
