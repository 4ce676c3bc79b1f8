"""Worked example (docs/batch.md): a parameter study of the paper beam through the batch pipeline.

Runs data/pipelines/paper_beam_study.toml (rect_beam: height 2, 3, 4 mm x length 1.5, 2, 2.5 m x
mode sets C1, C7, T7 = 27 reductions) with 2 workers, then plots the first bending frequency of
each reduced model against the height, with the Euler-Bernoulli closed form as lines.

    python docs/examples/batch_study.py [OUTPUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from preprocess.closed_form import bending_frequencies  # noqa: E402
from reducer.batch import run  # noqa: E402


def main(out_dir):
    res = run(ROOT / "data/pipelines/paper_beam_study.toml", workers=2, output=out_dir, progress=False)
    assert res.failed == 0
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    marker = {"C1": "o", "C7": "s", "T7": "^"}
    for r in res.rows:
        h, L = r["parameters"]["section.height"], r["parameters"]["geometry.length"]
        ms = r["modeset"]
        f1 = min(r["frequencies_hz"])
        ax = axes[0] if ms != "T7" else axes[1]
        ax.plot(h * 1e3, f1, marker[ms], color={1.5: "C0", 2.0: "C1", 2.5: "C2"}[L], mfc="none" if ms == "C7" else None,
                ms=8 if ms == "C7" else 5)
    hh = np.linspace(0.0018, 0.0042, 50)
    for L, c in ((1.5, "C0"), (2.0, "C1"), (2.5, "C2")):
        for ax, sup in ((axes[0], "simply-supported"), (axes[1], "cantilever")):
            f = [bending_frequencies(sup, 1, L, 7e10, 0.2 * h**3 / 12, 8400, 0.2 * h)[0] for h in hh]
            ax.plot(hh * 1e3, f, "-", color=c, lw=1, label=f"L = {L} m, closed form")
    axes[0].set_title("chord frame: C1 (dots), C7 (squares)")
    axes[1].set_title("tangent frame: T7 (triangles)")
    for ax in axes:
        ax.set_xlabel("section height h [mm]")
        ax.set_ylabel("lowest frequency of the reduced model [Hz]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"paper beam parameter study: {len(res.rows)} reductions in {res.wall_s:.1f} s (2 workers)")
    fig.tight_layout()
    fig.savefig(ROOT / "docs/figures/batch_study.png", dpi=110)
    print(f"{len(res.rows)} tasks in {res.wall_s:.1f} s; manifest {res.manifest}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp())
