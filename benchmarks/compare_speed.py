"""Mode-set comparison speed: the 12 paper mode sets on a 2D plane-stress paper beam of about
1e5 DOFs with the configuration-II load case (goal: under 30 s, one factorisation per support).

Prints one JSON line. Usage: python benchmarks/compare_speed.py [--nx 2500] [--ny 4]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SETS = ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "T2", "T7", "B2", "B7", "B8"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nx", type=int, default=2500)
    ap.add_argument("--ny", type=int, default=4)
    ap.add_argument("--method", choices=("block", "arpack"), default="block", help="eigen method")
    a = ap.parse_args()
    import preprocess.eigen

    preprocess.eigen.DEFAULT_METHOD = a.method
    from preprocess.model_file import load_model
    from reducer.compare import compare
    from reducer.loadcase import read_loadcase

    t0 = time.perf_counter()
    model = load_model("paper_beam_2d", {"discretisation.elements_x": a.nx, "discretisation.elements_y": a.ny})
    t_model = time.perf_counter() - t0
    t1 = time.perf_counter()
    comp = compare(model, SETS, read_loadcase("paper_config2"))
    t_cmp = time.perf_counter() - t1
    c7 = next(s for s in comp.sets if s.name == "C7").static
    print(json.dumps({"bench": "compare_speed", "method": a.method, "ndof": int(model.ndof), "sets": len(SETS),
                      "model_s": round(t_model, 2), "compare_s": round(t_cmp, 2), "goal_s": 30.0,
                      "C7_Lb_l": round(float(c7["Lb"][-1]), 4), "C7_Fn_0": round(float(c7["Fn"][0]), 3)}), flush=True)


if __name__ == "__main__":
    main()
