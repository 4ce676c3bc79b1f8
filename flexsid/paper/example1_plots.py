"""Figures of example 1 (PNG): configurations (paper Fig. 6), motion (Fig. 7), F_n(x), L_b(x) (Figs. 9-11)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexsid.atomic import atomic_path
from flexsid.paths import data_dir
from preprocess.model_file import load_model
from reducer.basis import build_basis
from reducer.modeset import load_modeset


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw(ax, case, style, label):
    b = np.asarray(case.shape["beam"])
    ax.plot(b[:, 0], b[:, 1], style, label=label)
    c = np.asarray(case.shape["body2"])
    ax.plot(c[:, 0], c[:, 1], style, lw=3, alpha=0.6)


def _curve(ax, case, lab, style, label, step=False):
    d = case.curves[lab]
    x = np.asarray(d["x"])
    left, right = np.asarray(d["left"]), np.asarray(d["right"])
    if step or lab == "Fn":
        # element-constant (FE linear axial field): draw the element values at the element mid-points;
        # for ref the constant value over each element
        if case.model == "ref":
            xs = np.repeat(x.reshape(-1, 2), 1, axis=0)
            vals = right.reshape(-1, 2)[:, 0]
            for (xa, xb), v in zip(xs, vals):
                ax.plot([xa, xb], [v, v], style, label=label)
                label = None
            return
        xm = 0.5 * (x[:-1] + x[1:])
        ax.plot(xm, right[:-1], style, label=label)
        return
    ax.plot(x, 0.5 * (left + right), style, label=label)


def plot_case(case, png):
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    _draw(axs[0], case, "b-", f"{case.model}, configuration {case.config}")
    axs[0].plot([0, 2], [0, 0], "k:", lw=0.8)
    axs[0].set_aspect("equal")
    axs[0].set_xlabel("x [m]"), axs[0].set_ylabel("y [m]")
    axs[0].legend(fontsize=8)
    _curve(axs[1], case, "Fn", "b-", case.model)
    axs[1].set_xlabel("x [m]"), axs[1].set_ylabel("F_n [N]")
    _curve(axs[2], case, "Lb", "b-", case.model)
    axs[2].set_xlabel("x [m]"), axs[2].set_ylabel("L_b [N m]")
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, png)


def _save(fig, path) -> Path:
    """Write ``fig`` as PNG (atomically) and close it; the figure helpers of both paper examples use this."""
    with atomic_path(path, ".png") as tmp:  # makes the folder; a full disk ends in one InputError line
        fig.savefig(tmp, dpi=110, format="png")
    _plt().close(fig)
    return Path(path)


FIG5_MODELS = ("C2", "C4", "C5", "C6", "T2", "T7", "B2", "B7", "B8")


def plot_shape_functions(path, models=FIG5_MODELS) -> Path:
    """Figure 5: the shape functions of the mode sets on the paper beam, axial W1 dotted, lateral W2 solid,
    each scaled to a largest value of 1 (one panel per mode set)."""
    plt = _plt()
    model = load_model(data_dir() / "models" / "paper_beam.toml")
    x = np.linspace(0.0, 2.0, 401)
    ncols = 3
    nrows = int(np.ceil(len(models) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.0 * ncols, 2.6 * nrows), squeeze=False, sharex=True)
    for k, name in enumerate(models):
        ax = axes[k // ncols][k % ncols]
        basis = build_basis(model, load_modeset(name))
        f = model.fe.fields_at(basis.shapes, x)
        for j, kind in enumerate(basis.kinds):
            w = f["u"][:, j] if kind == "axial" else f["v"][:, j]
            sc = max(float(np.abs(w).max()), 1e-300)
            ax.plot(x, w / sc, ":" if kind == "axial" else "-", lw=1.2, color=f"C{j % 10}")
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.set_title(f"{name}: {basis.count} shape functions", fontsize=9)
        ax.set_ylim(-1.15, 1.15)
        ax.tick_params(labelsize=7)
    for k in range(len(models), nrows * ncols):
        axes[k // ncols][k % ncols].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("x [m]", fontsize=8)
    fig.suptitle("Example 1, Figure 5: shape functions (axial W1 dotted, lateral W2 solid, scaled to 1)", fontsize=10)
    fig.tight_layout()
    _save(fig, path)
    return Path(path)


def all_figures(cases: dict, figdir) -> dict:
    plt = _plt()
    figdir = Path(figdir)
    out = {"fig5": plot_shape_functions(figdir / "example1_fig5_shape_functions.png")}
    # Figure 6: configurations I and II (C7), also without geometric stiffening and with a rigid beam
    fig, ax = plt.subplots(figsize=(7, 7))
    for key, style, lab in ((("C7", "I"), "b-", "C7, I"), (("C7", "II"), "b--", "C7, II"),
                            (("C7", "I", "no-stiffening"), "r-", "C7 no stiffening, I"),
                            (("C7", "II", "no-stiffening"), "r--", "C7 no stiffening, II"),
                            (("C7", "I", "rigid"), "k-", "rigid beam, I"), (("C7", "II", "rigid"), "k--", "rigid beam, II"),
                            (("ref", "II"), "g:", "ref, II")):
        if key in cases:
            _draw(ax, cases[key], style, lab)
    ax.plot([2.0], [0.0], "ko", ms=4)
    ax.annotate("D", (2.0, 0.0), xytext=(4, 4), textcoords="offset points")
    ax.plot([0.0], [0.0], "ko", ms=4)
    ax.annotate("A", (0.0, 0.0), xytext=(4, 4), textcoords="offset points")
    ax.set_aspect("equal"), ax.grid(alpha=0.3), ax.legend(fontsize=8, loc="lower right")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]")
    ax.set_title("Example 1: equilibrium configurations I and II")
    out["fig6"] = figdir / "example1_fig6_configurations.png"
    _save(fig, out["fig6"])
    # Figure 7: motion from I to II (C7)
    c = cases.get(("C7", "II"))
    if c is not None and c.history:
        h = c.history
        fig, axs = plt.subplots(1, 2, figsize=(12, 5))
        axs[0].plot(h["rho1_node3"], h["rho2_node3"], "b-", lw=0.8, label="node 3 (B)")
        axs[0].plot(h["rho1_node2"], h["rho2_node2"], "g-", lw=0.8, label="node 2")
        n = len(h["t"])
        for k in range(0, n, max(1, n // 12)):
            axs[0].plot([0, h["rho1_node2"][k], h["rho1_node3"][k]], [0, h["rho2_node2"][k], h["rho2_node3"][k]],
                        "k-", lw=0.4, alpha=0.5)
        axs[0].set_aspect("equal"), axs[0].grid(alpha=0.3), axs[0].legend(fontsize=8)
        axs[0].set_xlabel("x [m]"), axs[0].set_ylabel("y [m]")
        axs[1].plot(h["t"], h["alpha3_node1"], label="alpha_3 node 1,1")
        axs[1].plot(h["t"], h["alpha3_node3"], label="alpha_3 node 3,1")
        axs[1].set_xlabel("t [s]"), axs[1].set_ylabel("alpha_3 [rad]"), axs[1].grid(alpha=0.3), axs[1].legend()
        fig.suptitle("Example 1 (C7): motion after the spring is cut, from configuration I to II")
        fig.tight_layout()
        out["fig7"] = figdir / "example1_fig7_motion.png"
        _save(fig, out["fig7"])
    # Figures 9-11: F_n(x), L_b(x) in configuration II against ref
    groups = {"fig9": ("chord-frame models", ("C1", "C2", "C3", "C4", "C5", "C6", "C7")),
              "fig10": ("tangent-frame models (and C2, C7)", ("T2", "T7", "C2", "C7")),
              "fig11": ("Buckens-frame models (and C2, C7)", ("B2", "B7", "B8", "C2", "C7"))}
    ref = cases.get(("ref", "II"))
    for fk, (title, models) in groups.items():
        have = [m for m in models if (m, "II") in cases]
        if not have:
            continue
        fig, axs = plt.subplots(2, len(have), figsize=(2.6 * len(have), 5.5), sharex=True, squeeze=False)
        for j, m in enumerate(have):
            for i, lab in enumerate(("Fn", "Lb")):
                a = axs[i, j]
                if ref is not None:
                    _curve(a, ref, lab, "k-", "ref")
                    v = ref.values
                    a.plot([0, 2], [-v["F1_node1"], v["F1_node3"]] if lab == "Fn" else [-v["L3_node1"], v["L3_node3"]],
                           "ko", ms=4)
                _curve(a, cases[(m, "II")], lab, "b-", m)
                a.grid(alpha=0.3)
                if j == 0:
                    a.set_ylabel("F_n [N]" if lab == "Fn" else "L_b [N m]")
                if i == 0:
                    a.set_title(m)
                else:
                    a.set_xlabel("x [m]")
        fig.suptitle(f"Normal force F_n(x) and bending moment L_b(x) in body 1, configuration II: {title}")
        fig.tight_layout()
        out[fk] = figdir / f"example1_{fk}_internal_forces.png"
        _save(fig, out[fk])
    return out
