"""Figures of the FE side: mode shapes along the beam axis in the style of the paper's Figure 5
(axial component dotted, lateral solid; each mode scaled to a maximum of 1)."""

from __future__ import annotations

import numpy as np

from flexsid.atomic import atomic_path
from flexsid.errors import InputError

from .axis import axis_samples


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("plots need matplotlib: pip install 'flexsid[plot]'", field="--plot") from None
    return plt


def plot_mode_shapes(model, shapes: np.ndarray, labels: list[str], path, title: str = "", ncols: int = 4):
    """Write a PNG with one panel per shape: W1(x) dotted (axial), W2(x) solid (lateral)."""
    plt = _pyplot()
    x, iu, iv = axis_samples(model)
    fields_at = model.meta.get("fields_at")
    if fields_at is not None:  # frame elements: sample the Hermite interpolation finely
        x = np.linspace(x[0], x[-1], 401)
        f = fields_at(shapes, x)
        W1, W2 = f["u"], f["v"]
    else:
        W1, W2 = shapes[iu], shapes[iv]
    n = shapes.shape[1]
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.3 * nrows), squeeze=False, sharex=True)
    for j in range(n):
        ax = axes[j // ncols][j % ncols]
        w1, w2 = W1[:, j], W2[:, j]
        s = max(np.abs(w1).max(), np.abs(w2).max(), 1e-300)
        ax.plot(x, w1 / s, ":", color="C0", lw=1.6, label="axial $W_1$")
        ax.plot(x, w2 / s, "-", color="C3", lw=1.4, label="lateral $W_2$")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.set_title(labels[j], fontsize=9)
        ax.set_ylim(-1.15, 1.15)
        ax.tick_params(labelsize=7)
    for j in range(n, nrows * ncols):
        axes[j // ncols][j % ncols].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("x [m]", fontsize=8)
    axes[0][0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)
