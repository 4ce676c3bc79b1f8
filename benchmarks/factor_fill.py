"""Factor fill of the clamped 5:1:1 solid bars per backend: the calibration of preprocess/factor_memory.py.

For each solid (hex20, tet10: benchmarks/fe_scaling.py's bars), size and backend, in its own process:
the condensed stiffness K (face x = 0 clamped), one factorisation (preprocess.linalg.Factorization)
and

- ``factor_nnz``: the stored factor entries (SuperLU: nnz(L + U); PARDISO: iparm(18), nnz(L);
  CHOLMOD: nnz of the L that scikit-sparse hands out, counted after the timing);
- ``factor_peak_mb``: VmHWM during the factorisation less the resident memory before it (the
  factorisation's own peak: the factor, its work arrays, the copy of K the backend takes);
- ``bytes_per_entry``: factor_peak_mb / factor_nnz; for PARDISO also its own report of its peak
  (``pardiso_peak_mb``: max(iparm(15), iparm(16) + iparm(17)) kB);
- ``C`` at the law's exponent (``--p``), and at the end a least-squares fit of C ndof^p per
  (solid, backend).

One JSON line per run on stdout, the fits last. Run with one thread (MKL_NUM_THREADS=1 etc.).

Usage: python benchmarks/factor_fill.py [--solid hex20,tet10] [--sizes 1e4,3e4,1e5]
       [--backends pardiso,cholmod]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def _status_mb(field: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def run_one(solid: str, target: float, backend: str) -> dict:
    """One factorisation of the clamped ``solid`` bar of about ``target`` DOFs with ``backend``."""
    import fe_scaling as fs
    from preprocess.linalg import Factorization

    K, M, n, _ = fs.condensed_solid(solid, target)
    del M
    before = _status_mb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:  # reset VmHWM to the resident memory now
        f.write("5")
    t0 = time.perf_counter()
    fac = Factorization(K, backend=backend, what="stiffness")
    dt = time.perf_counter() - t0
    peak = _status_mb("VmHWM") - before
    row = {"solid": solid, "target": target, "n": n, "ndof": int(K.shape[0]), "nnz_K": int(K.nnz),
           "backend": fac.backend, "provider": fac.provider, "factor_s": round(dt, 3),
           "factor_peak_mb": round(peak, 1)}
    if fac.backend == "pardiso":
        ip = fac._f._iparm
        row["pardiso_peak_mb"] = round(fac._f.peak_kb / 1024.0, 1)
        row["pardiso_factor_mb"] = round(int(ip[16]) / 1024.0, 1)
    nnz = fac.nnz
    if nnz is None and fac.backend == "cholmod":
        nnz = int(fac._f.L().nnz)
    row["factor_nnz"] = int(nnz)
    row["bytes_per_entry"] = round(peak * 2**20 / nnz, 2)
    return row


def fit(rows: list[dict]) -> dict:
    """(C, p) of factor_nnz = C ndof^p, least squares in log-log, per (solid, backend)."""
    out = {}
    for key in sorted({(r["solid"], r["backend"]) for r in rows}):
        sel = [r for r in rows if (r["solid"], r["backend"]) == key]
        x, y = np.log([r["ndof"] for r in sel]), np.log([r["factor_nnz"] for r in sel])
        if len(sel) >= 2:
            p, logc = np.polyfit(x, y, 1)
            out["/".join(key)] = {"C": round(float(np.exp(logc)), 3), "p": round(float(p), 3),
                                  "bytes_per_entry": [r["bytes_per_entry"] for r in sel]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solid", default="hex20,tet10")
    ap.add_argument("--sizes", default="1e4,3e4,1e5")
    ap.add_argument("--backends", default="pardiso,cholmod")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        print(json.dumps(run_one(a.one[0], float(a.one[1]), a.one[2])), flush=True)
        return 0
    rows = []
    for solid in a.solid.split(","):
        for backend in a.backends.split(","):
            for s in a.sizes.split(","):
                res = subprocess.run([sys.executable, __file__, "--one", solid, s, backend], capture_output=True,
                                     text=True)
                if res.returncode != 0:
                    print(json.dumps({"solid": solid, "target": float(s), "backend": backend,
                                      "error": res.stderr.strip().splitlines()[-1:]}), flush=True)
                    continue
                rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
                print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"fits": fit(rows)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
