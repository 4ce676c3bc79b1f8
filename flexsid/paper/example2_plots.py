"""Figures of the paper's example 2 (PNG, matplotlib): configurations (Figures 14, 16), the motion over one
crank revolution (Figure 15: snapshots) and its time histories (driving torque, friction, bending torques)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .example1_plots import _plt, _save

COLOURS = {"A": "tab:blue", "B": "tab:orange", "C": "tab:green", "D": "tab:red", "ref": "black"}


def _draw(ax, shapes: dict, colour, label, lw=1.6, ls="-"):
    first = True
    for name, xy in shapes.items():
        xy = np.asarray(xy, float)
        if len(xy) == 1:
            ax.plot(xy[:, 0], xy[:, 1], "s", color=colour, ms=7, mfc="none")
            continue
        ax.plot(xy[:, 0], xy[:, 1], ls, color=colour, lw=lw, label=label if first else None)
        first = False


def _frame(ax):
    ax.plot([0.0], [0.0], "k^", ms=9)
    ax.axhline(0.0, color="0.6", lw=0.8, ls=":")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)


def plot_configurations(cases: dict, png, title: str) -> Path:
    """cases: label -> example2.Case (with extra['shapes']); one colour per label."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.2))
    one_model = len({c.model for c in cases.values()}) == 1
    for k, (label, c) in enumerate(cases.items()):
        colour = f"C{k}" if one_model else COLOURS.get(c.model, f"C{k}")
        _draw(ax, c.extra["shapes"], colour, label, ls=("-", "--", "-.", ":")[k % 4] if one_model else "-")
    _frame(ax)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, png)


def plot_motion_snapshots(motion, png, title: str) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.6))
    cmap = plt.get_cmap("viridis")
    n = len(motion.shapes)
    for k, (t, sh) in enumerate(motion.shapes):
        _draw(ax, sh, cmap(k / max(n - 1, 1)), f"t = {t:.1f} s", lw=1.2)
    _frame(ax)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    return _save(fig, png)


def plot_motion_series(motions: dict, png, title: str) -> Path:
    """motions: label -> example2.Motion; the series against the crank angle beta [deg]."""
    plt = _plt()
    keys = [("slider_x", "slider x [m]"), ("drive_torque", "driving torque mu3 [N m]"),
            ("friction_force", "friction force [N]"), ("Lb_node1_1", "L_b at node 1,1 [N m]"),
            ("Lb_node4_2", "L_b at node 4,2 [N m]")]
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 11), sharex=True)
    for k, (label, m) in enumerate(motions.items()):
        s = {kk: np.asarray(v, float) for kk, v in m.series.items()}
        beta = np.degrees(s["crank_angle"])
        for ax, (key, lab) in zip(axes, keys):
            ax.plot(beta, s[key], lw=1.3 if k == 0 else 0.9, ls="-" if k == 0 else "--", label=label)
            ax.set_ylabel(lab, fontsize=8)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("crank angle beta [deg]")
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, png)
