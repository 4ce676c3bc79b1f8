"""Eigen stage: flexsid's own solve_modes against SLEPc on 1 and 2 MPI ranks (preprocess/eigen_distributed.py).

Each variant in its own process (peak memory its own). One JSON line per (size, variant).
Usage: python benchmarks/eigen_distributed.py [--sizes 1e4,1e5] [--modes 30] [--model paper_beam_2d] [--variants own,slepc2,slepc1]
"""
import os
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
import argparse, json, subprocess, sys, time  # noqa: E401,E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def mesh_for(target, model):
    import numpy as np
    if model == "stocky_beam_2d":  # h/L = 0.2: ny = nx / 5 keeps square elements
        ny = max(2, int(round(np.sqrt(target / 2 / 4 / 5 / 4)) * 2)); nx = 5 * ny
        return nx, ny
    ny = max(2, 2 * int(round(np.sqrt(target / 1e4))))
    nx = max(1, int(round((target / (2 * (2 * ny + 1)) - 1) / 2)))
    return nx, ny


def one(target, model_name, variant, modes):
    import resource
    import numpy as np
    from preprocess.model_file import load_model
    from preprocess.eigen import solve_modes
    nx, ny = mesh_for(target, model_name)
    m = load_model(model_name, {"discretisation.elements_x": nx, "discretisation.elements_y": ny})
    t0 = time.perf_counter()
    if variant == "own":
        r = solve_modes(m, "cantilever", count=modes); extra = {"method": r.info["method"]}
    else:
        from preprocess.eigen_distributed import solve_modes_distributed
        r = solve_modes_distributed(m, "cantilever", count=modes, ranks=int(variant[5:]))
        extra = {k: r.info[k] for k in ("setup_s", "solve_s", "mpiexec_wall_s", "write_s", "iterations",
                                        "peak_rss_mb_per_rank")}
    t = time.perf_counter() - t0
    np.save(f"/tmp/bench_{model_name}_{int(target)}_{variant}.npy", r.omega2)
    return {"model": model_name, "ndof": int(m.ndof), "variant": variant, "eigen_s": round(t, 3),
            "driver_peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "f1_hz": float(r.frequencies_hz[0]), **extra}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1e4,1e5"); ap.add_argument("--modes", type=int, default=30)
    ap.add_argument("--model", default="paper_beam_2d"); ap.add_argument("--variants", default="own,slepc2,slepc1")
    ap.add_argument("--one", nargs=2)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(float(a.one[0]), a.model, a.one[1], a.modes)), flush=True); sys.exit(0)
    import numpy as np
    for s in a.sizes.split(","):
        for v in a.variants.split(","):
            subprocess.run([sys.executable, __file__, "--model", a.model, "--modes", str(a.modes), "--one", s, v], check=False)
        ref = np.load(f"/tmp/bench_{a.model}_{int(float(s))}_own.npy")
        for v in a.variants.split(","):
            if v != "own":
                o = np.load(f"/tmp/bench_{a.model}_{int(float(s))}_{v}.npy")
                print(json.dumps({"size": s, "variant": v, "max_rel_omega2_vs_own": float(np.abs(o / ref - 1).max()),
                                  "rel_omega2_mode1": float(o[0] / ref[0] - 1)}), flush=True)
