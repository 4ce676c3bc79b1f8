"""Sparse direct solver choice: factor time, 36-column block solve, peak memory and accuracy per backend.

Matrices (each the stiffness under its support, positive definite):

- ``strip``: the benchmark strip of benchmarks/sid_scaling.py (data/models/paper_beam_2d.toml,
  quad9, mesh_for(target)), cantilever support, constrained with preprocess.supports.constrain;
- ``hex20`` / ``tet10``: the 5:1:1 steel bar of benchmarks/fe_scaling.py (1 x 0.2 x 0.2 m, bricks of
  hexahedron20, or 6 tetra10 each), assembled with preprocess.solid3d, the face x = 0 clamped.

Candidates (``--backends``, comma separated):

- ``superlu``: preprocess.linalg's SuperLU (MMD on A^T + A, symmetric mode, diagonal pivots);
- ``superlu-colamd``, ``superlu-mmd-ata``, ``superlu-mmd-atpa-lu``: scipy.sparse.linalg.splu with
  COLAMD (scipy's default), MMD on A^T A, MMD on A^T + A, each with scipy's default partial pivoting;
- ``cholmod``: preprocess.linalg's CHOLMOD (scikit-sparse where installed, else sksparse-minimal);
  ``cholmod-openblas``: the same with ``--openblas-dir`` put first on LD_LIBRARY_PATH (CHOLMOD from
  Debian links the reference BLAS unless OpenBLAS is installed; this swaps it for this run only);
  ``cholmod-minimal``: the sksparse-minimal wheel (CHOLMOD with its bundled reference BLAS);
- ``pardiso``: preprocess.linalg's MKL PARDISO (pypardiso's mkl wheel, SPD, METIS);
- ``qdldl``: the qdldl wheel (AMD + non-supernodal LDL^T, one right-hand side at a time).

Per (model, size) the matrix is built once in its own process and saved (scipy .npz) to a temporary
folder; every (repeat, backend) then runs in a fresh process that loads it, factors it (factor_s),
solves a seeded random (n, 36) block three times (after a warm-up factorisation of a 2500-DOF
Laplacian, so that loading the library is not timed) (solve36_s: the median; solve1_s: the median of
five one-column solves), and reports peak_mb (peak resident memory of factor + solves above the
loaded matrix: VmHWM after a reset through /proc/self/clear_refs, else ru_maxrss), factor_nnz
(stored factor entries where the library tells: SuperLU nnz(L + U), CHOLMOD nnz(L), PARDISO
iparm(18)), residual (max over the columns of ||A x - b|| / ||b||) and backward_error (max over
the columns of ||A x - b|| / (||A|| ||x|| + ||b||), infinity norms: about eps for a backward-stable
solve, whatever the condition number). Repeats are interleaved (the
backend order rotates each repeat) so that load from other jobs hits every backend alike.

Output: one JSON line per run, then one ``"kind": "median"`` line per (model, size, backend) with
the medians over the repeats. Threads: ``--threads`` sets OPENBLAS/MKL/OMP_NUM_THREADS in every
child (default 1, as flexsid's command line runs).

Usage: python benchmarks/solver_choice.py [--models strip,hex20] [--sizes 1e4,3e4,1e5]
       [--backends superlu,cholmod,pardiso] [--repeats 3] [--rhs 36] [--threads 1]
       [--openblas-dir DIR] [--timeout 900]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CANDIDATES = ("superlu", "superlu-colamd", "superlu-mmd-ata", "superlu-mmd-atpa-lu", "cholmod", "cholmod-openblas",
              "cholmod-minimal", "pardiso", "qdldl")
SPLU_VARIANTS = {"superlu-colamd": "COLAMD", "superlu-mmd-ata": "MMD_ATA", "superlu-mmd-atpa-lu": "MMD_AT_PLUS_A"}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def _bench_module(name: str):
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# -- matrices ------------------------------------------------------------------------------------

def strip_matrix(target: float):
    """K of the sid_scaling strip under the cantilever support (constrained), and a description."""
    from preprocess.model_file import load_model
    from preprocess.supports import constrain, make_support

    nx, ny = _bench_module("sid_scaling").mesh_for(target)
    model = load_model("paper_beam_2d", {"discretisation.elements_x": nx, "discretisation.elements_y": ny})
    sys_ = constrain(model, make_support(model, "cantilever"))
    return sp.csc_matrix(sys_.K), {"mesh": f"quad9 {nx} x {ny}"}


def solid_matrix(model: str, target: float):
    """K of the fe_scaling 5:1:1 bar (hex20 or tet10) with the face x = 0 clamped (DOFs removed)."""
    fs = _bench_module("fe_scaling")
    if hasattr(fs, "build_solid"):
        n, _ = fs.solid_mesh_for(model, target)
        K, _M, doflocs, ncell, *_ = fs.build_solid(model, n)
    elif model == "tet10":
        n, _ = fs.tet10_mesh_for(target)
        K, _M, doflocs, ncell, *_ = fs.build_tet10(n)
    else:
        raise SystemExit("benchmarks/fe_scaling.py has no hex20 bar here: use --models strip,tet10")
    free = np.flatnonzero(doflocs[0] > 1e-12)
    K = sp.csc_matrix(K)[free][:, free]
    return sp.csc_matrix(K), {"mesh": f"{model} {5 * n} x {n} x {n} bricks, {ncell} cells"}


def build(model: str, target: float, out: Path) -> dict:
    t0 = time.perf_counter()
    K, meta = strip_matrix(target) if model == "strip" else solid_matrix(model, target)
    K.sum_duplicates()
    K.sort_indices()
    sp.save_npz(out, K, compressed=False)
    return {"model": model, "target_dofs": target, "ndof": int(K.shape[0]), "nnz_A": int(K.nnz),
            "build_s": round(time.perf_counter() - t0, 2), **meta}


# -- memory ----------------------------------------------------------------------------------------

from fe_scaling import _status_kb, reset_peak as _reset_peak  # noqa: E402  (one /proc reader for the benchmarks)


# -- one measurement -------------------------------------------------------------------------------

class _Qdldl:
    def __init__(self, A):
        import qdldl

        self._s = qdldl.Solver(A)

    def solve(self, b):
        return self._s.solve(b) if b.ndim == 1 else np.column_stack([self._s.solve(c) for c in b.T])


def factor(A: sp.csc_matrix, backend: str):
    """(object with .solve, factor entries or None, provider) for one candidate."""
    import scipy.sparse.linalg as spla

    import preprocess.linalg as la

    if backend in SPLU_VARIANTS:
        lu = spla.splu(A, permc_spec=SPLU_VARIANTS[backend])
        return lu, int(lu.nnz), "scipy-superlu"
    if backend == "qdldl":
        return _Qdldl(A), None, "qdldl"
    if backend == "cholmod-minimal":
        from sksparse_minimal import SparseCholesky

        la._cholmod_module = lambda: ("sksparse-minimal", SparseCholesky)  # this process only
        backend = "cholmod"
    if backend == "cholmod-openblas":
        backend = "cholmod"
    f = la.Factorization(A, backend=backend, what="stiffness")
    return f, f.nnz, f.provider


def cholmod_nnz(f) -> int | None:
    """nnz(L) of a scikit-sparse factor (after the timings: L() makes a copy)."""
    inner = getattr(f, "_f", None)
    if inner is None or not hasattr(inner, "L"):
        return None
    try:
        return int(inner.L().nnz)
    except Exception:  # noqa: BLE001 - not every factor type converts
        return None


def measure(npz: Path, backend: str, rhs: int) -> dict:
    A = sp.load_npz(npz).tocsc()
    n = A.shape[0]
    B = np.random.default_rng(12345).standard_normal((n, rhs))
    T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(50, 50))
    W = sp.csc_matrix(sp.kronsum(T, T))  # warm-up: load the library and its threads outside the timings
    factor(W, backend)[0].solve(np.ones((W.shape[0], 2)))
    base_kb = _status_kb("VmRSS")
    resettable = _reset_peak()
    t0 = time.perf_counter()
    f, nnz, provider = factor(A, backend)
    t_factor = time.perf_counter() - t0
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        X = f.solve(B)
        times.append(time.perf_counter() - t0)
    ones = []
    for j in range(5):
        t0 = time.perf_counter()
        f.solve(B[:, j])
        ones.append(time.perf_counter() - t0)
    peak_kb = _status_kb("VmHWM") if resettable else None
    if peak_kb is None:
        import resource

        peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    R = A @ X - B
    res = float(np.max(np.linalg.norm(R, axis=0) / np.linalg.norm(B, axis=0)))
    a_inf = float(abs(A).sum(axis=1).max())  # normwise backward error ||r|| / (||A|| ||x|| + ||b||), inf-norms
    berr = float(np.max(np.abs(R).max(axis=0) / (a_inf * np.abs(X).max(axis=0) + np.abs(B).max(axis=0))))
    if nnz is None and backend.startswith("cholmod"):
        nnz = cholmod_nnz(f)
    return {"backend": backend, "provider": provider, "factor_s": round(t_factor, 4),
            "solve36_s": round(statistics.median(times), 4), "solve1_s": round(statistics.median(ones), 5),
            "peak_mb": round((peak_kb - base_kb) / 1024, 1), "peak_from": "VmHWM" if resettable else "ru_maxrss",
            "factor_nnz": nnz, "residual": res, "backward_error": berr, "rhs": rhs}


# -- driver ------------------------------------------------------------------------------------------

def _child_env(backend: str, threads: int, openblas_dir: str | None) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads),
               OMP_NUM_THREADS=str(threads))
    if backend == "cholmod-openblas" and openblas_dir:
        env["LD_LIBRARY_PATH"] = openblas_dir + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    return env


def _run(cmd, env, timeout):
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, f"timeout after {timeout} s"
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
    if res.returncode != 0 or not lines:
        tail = (res.stderr.strip().splitlines() or [f"exit {res.returncode}"])[-1]
        return None, tail
    return json.loads(lines[-1]), None


def median_rows(rows: list[dict]) -> list[dict]:
    out = []
    keys = sorted({(r["model"], r["ndof"], r["backend"]) for r in rows if "error" not in r})
    for model, ndof, backend in keys:
        rs = [r for r in rows if (r["model"], r["ndof"], r["backend"]) == (model, ndof, backend) and "error" not in r]
        med = {k: statistics.median([r[k] for r in rs]) for k in ("factor_s", "solve36_s", "solve1_s", "peak_mb")}
        out.append({"kind": "median", "model": model, "ndof": ndof, "backend": backend, "provider": rs[0]["provider"],
                    "runs": len(rs), **{k: round(v, 4) for k, v in med.items()},
                    "factor_nnz": rs[0]["factor_nnz"], "residual": max(r["residual"] for r in rs),
                    "backward_error": max(r.get("backward_error", float("nan")) for r in rs),
                    "threads": rs[0]["threads"]})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="strip,hex20", help="strip, hex20, tet10 (comma separated)")
    ap.add_argument("--sizes", default="1e4,3e4,1e5", help="target DOF counts, comma separated")
    ap.add_argument("--backends", default="superlu,cholmod,pardiso", help=f"any of {', '.join(CANDIDATES)}")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rhs", type=int, default=36, help="right-hand sides solved as one block")
    ap.add_argument("--threads", type=int, default=1, help="BLAS / MKL / OpenMP threads in every child")
    ap.add_argument("--openblas-dir", help="a folder with OpenBLAS's libblas.so.3 for cholmod-openblas")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per child process")
    ap.add_argument("--build", nargs=3, metavar=("MODEL", "TARGET", "NPZ"), help=argparse.SUPPRESS)
    ap.add_argument("--measure", nargs=2, metavar=("NPZ", "BACKEND"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.build:
        print(json.dumps(build(a.build[0], float(a.build[1]), Path(a.build[2]))), flush=True)
        return 0
    if a.measure:
        print(json.dumps(measure(Path(a.measure[0]), a.measure[1], a.rhs)), flush=True)
        return 0
    backends = a.backends.split(",")
    bad = [b for b in backends if b not in CANDIDATES]
    if bad:
        ap.error(f"unknown backend(s) {bad}: choose from {', '.join(CANDIDATES)}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="solver_choice_") as tmp:
        cases = []
        for model in a.models.split(","):
            for s in (float(v) for v in a.sizes.split(",")):
                npz = Path(tmp) / f"{model}_{s:.0e}.npz"
                log(f"build {model} {s:.0e} ...")
                meta, err = _run([sys.executable, __file__, "--build", model, repr(s), str(npz)], dict(os.environ),
                                 a.timeout)
                if err:
                    print(json.dumps({"model": model, "target_dofs": s, "error": err}), flush=True)
                    continue
                log(f"  {meta}")
                cases.append((meta, npz))
        for r in range(a.repeats):
            order = backends[r % len(backends):] + backends[:r % len(backends)]
            for meta, npz in cases:
                for b in order:
                    cmd = [sys.executable, __file__, "--measure", str(npz), b, "--rhs", str(a.rhs)]
                    res, err = _run(cmd, _child_env(b, a.threads, a.openblas_dir), a.timeout)
                    row = {"model": meta["model"], "ndof": meta["ndof"], "nnz_A": meta["nnz_A"], "mesh": meta["mesh"],
                           "repeat": r, "threads": a.threads, **(res or {"backend": b, "error": err})}
                    log(f"  {meta['model']} {meta['ndof']} {b}: "
                        + (err or f"factor {res['factor_s']:.3f} s, solve36 {res['solve36_s']:.3f} s, "
                           f"peak {res['peak_mb']} MB, residual {res['residual']:.1e}"))
                    print(json.dumps(row), flush=True)
                    rows.append(row)
    for m in median_rows(rows):
        print(json.dumps(m), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
