"""Eigenmodes on MPI ranks with SLEPc: K x = omega^2 M x for bodies whose factorisation outgrows one machine.

The same problem as :func:`preprocess.eigen.solve_modes` (the constrained K, M of a support; the
rigid fields it leaves deflated in the M-inner product; mass-normalised shapes, omega^2 [rad^2/s^2]
as Rayleigh quotients), solved by SLEPc's Krylov-Schur with shift-and-invert about ``sigma``,
(K - sigma M) factorised by MUMPS (Cholesky) across the ranks of one ``mpiexec``.

Two halves in one file:

- the driver (flexsid's Python): :func:`solve_modes_distributed` writes the reduced K, M and the
  rigid fields as PETSc binary files into a job folder, runs ``mpiexec -n RANKS PYTHON
  eigen_distributed.py FOLDER`` and reads the modes back; :func:`write_petsc_matrix` and
  :func:`write_petsc_vectors` are numpy-only writers of PETSc's binary format, for other codes.
- the worker (``python eigen_distributed.py FOLDER`` under ``mpiexec``): needs numpy, petsc4py
  and slepc4py only, never flexsid, so it runs on any interpreter that has them (on Debian 12:
  ``apt-get install python3-slepc4py``, the system ``/usr/bin/python3``; on a cluster: a conda
  environment with ``slepc4py``). Each rank loads its rows of K and M from the files.

The job folder (also what a user copies to a cluster and runs the worker on by hand):
``K.petsc``, ``M.petsc`` (PETSc binary AIJ, reduced), ``R.petsc`` (the M-orthonormal rigid
fields, optional), ``job.json`` (count, sigma [rad^2/s^2], tol, max_it); the worker writes
``modes.petsc`` (one Vec per mode), ``result.json`` (omega^2 of each mode, its residual, SLEPc's
iterations, times [s]) and ``rank<i>.json`` (rows and peak resident memory [MB] of rank i).
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

MAT_CLASSID = 1211216  # PETSc's binary file class ids (petscmat.h, petscvec.h)
VEC_CLASSID = 1211214
ENGINE_PYTHON_ENV = "FLEXSID_SLEPC_PYTHON"  # the interpreter with petsc4py + slepc4py
MPIEXEC_ENV = "FLEXSID_MPIEXEC"
INSTALL_HINT = ("install SLEPc for Python: on Debian 12 `apt-get install python3-slepc4py openmpi-bin` "
                f"(the system python3, found by itself), elsewhere a conda-forge environment with slepc4py "
                f"and set {ENGINE_PYTHON_ENV} to its python")
FALLBACK_PYTHONS = ("/usr/bin/python3",)


# -- PETSc binary files (numpy only; big-endian, 32- or 64-bit indices) -----------------------------

def _int_dtype(int_bytes: int) -> str:
    return ">i8" if int_bytes == 8 else ">i4"


def petsc_matrix_bytes(A, int_bytes: int = 4) -> bytes:
    """The sparse A (any scipy format) as one PETSc binary AIJ matrix (classid, rows, cols, nnz,
    row lengths, column indices, values as big-endian float64)."""
    import scipy.sparse as sp

    C = sp.csr_matrix(A)
    C.sort_indices()
    it = _int_dtype(int_bytes)
    head = np.array([MAT_CLASSID, C.shape[0], C.shape[1], C.nnz], dtype=it)
    return b"".join((head.tobytes(), np.diff(C.indptr).astype(it).tobytes(), C.indices.astype(it).tobytes(),
                     C.data.astype(">f8").tobytes()))


def petsc_vectors_bytes(X: np.ndarray, int_bytes: int = 4) -> bytes:
    """The columns of X (n, k) as k PETSc binary Vecs, one after the other."""
    X = np.asarray(X, dtype=float).reshape(X.shape[0], -1)
    head = np.array([VEC_CLASSID, X.shape[0]], dtype=_int_dtype(int_bytes)).tobytes()
    return b"".join(head + X[:, j].astype(">f8").tobytes() for j in range(X.shape[1]))


def write_petsc_matrix(path, A, int_bytes: int = 4) -> None:
    """Write the sparse A to ``path`` in PETSc's binary format (atomically; MatLoad reads it)."""
    from flexsid.atomic import atomic_open

    with atomic_open(path, "wb") as fh:
        fh.write(petsc_matrix_bytes(A, int_bytes))


def write_petsc_vectors(path, X: np.ndarray, int_bytes: int = 4) -> None:
    """Write the columns of X to ``path`` as PETSc binary Vecs (atomically; VecLoad reads them in turn)."""
    from flexsid.atomic import atomic_open

    with atomic_open(path, "wb") as fh:
        fh.write(petsc_vectors_bytes(X, int_bytes))


def read_petsc_vectors(path, n: int, int_bytes: int = 4) -> np.ndarray:
    """The Vecs of length n in the PETSc binary file ``path``, as the columns of an (n, k) array."""
    from flexsid.errors import InputError

    raw = Path(path).read_bytes()
    step = 2 * int_bytes + 8 * n
    if len(raw) % step:
        raise InputError(f"holds {len(raw)} bytes, not a whole number of PETSc Vecs of length {n} "
                         f"({step} bytes each)", file=str(path), field="vectors")
    it = _int_dtype(int_bytes)
    cols = []
    for off in range(0, len(raw), step):
        cid, m = np.frombuffer(raw, dtype=it, count=2, offset=off)
        if cid != VEC_CLASSID or m != n:
            raise InputError(f"has a record with class id {cid} and length {m}, expected a PETSc Vec "
                             f"({VEC_CLASSID}) of length {n}", file=str(path), field="vectors")
        cols.append(np.frombuffer(raw, dtype=">f8", count=n, offset=off + 2 * int_bytes))
    return np.array(cols, dtype=float).T.reshape(n, len(cols))


# -- the driver --------------------------------------------------------------------------------------

def find_engine(python: str | None = None) -> tuple[str, str, int]:
    """(mpiexec, python, PETSc index bytes) of an installed SLEPc engine, or InputError saying how to get one.

    ``python``: the interpreter to run the ranks on; else ``$FLEXSID_SLEPC_PYTHON``, this one, or
    Debian's ``/usr/bin/python3``, the first that imports petsc4py and slepc4py. ``mpiexec``:
    ``$FLEXSID_MPIEXEC``, else the one beside that python, else the one on PATH. Probed once per
    process (each probe starts an interpreter, about a second).
    """
    from flexsid.errors import InputError

    tried = (python,) if python else tuple(p for p in (os.environ.get(ENGINE_PYTHON_ENV), sys.executable,
                                                        *FALLBACK_PYTHONS) if p)
    tried = tuple(dict.fromkeys(tried))
    found = _probe(tried, os.environ.get(MPIEXEC_ENV))
    if found is None:
        raise InputError(f"no Python with petsc4py and slepc4py among {', '.join(tried)}; " + INSTALL_HINT,
                         field="engine")
    if not found[0]:
        raise InputError(f"{found[1]} has SLEPc but no mpiexec was found; install the MPI it was built "
                         f"with (Debian: openmpi-bin) or set {MPIEXEC_ENV}", field="engine")
    return found


# where mpi4py is there, it goes first: the MPICH of a pip wheel (dolfinx-solver-real) is found only once
# mpi4py has loaded it
_MPI_FIRST = "try:\n    from mpi4py import MPI\nexcept ImportError:\n    pass\n"


@functools.lru_cache(maxsize=8)
def _probe(pythons: tuple[str, ...], mpiexec: str | None):
    """(mpiexec or "", python, index bytes) of the first of ``pythons`` that imports SLEPc, else None."""
    import shutil
    import subprocess

    code = (_MPI_FIRST + "from petsc4py import PETSc; from slepc4py import SLEPc; import numpy as np; "
            "print(np.dtype(PETSc.IntType).itemsize)")
    for exe in pythons:
        if not shutil.which(exe):
            continue
        try:
            out = subprocess.run([exe, "-c", code], capture_output=True, text=True, timeout=120,  # noqa: S603
                                 env=_worker_env())  # found interpreters, a fixed script
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0:
            mpi = mpiexec or shutil.which("mpiexec", path=str(Path(exe).parent)) or shutil.which("mpiexec") or ""
            return mpi, exe, int(out.stdout.split()[-1])
    return None


def engine_available(python: str | None = None) -> bool:
    """Whether :func:`find_engine` finds SLEPc (for tests and ``--method`` choices)."""
    from flexsid.errors import InputError

    try:
        find_engine(python)
    except InputError:
        return False
    return True


def _worker_env() -> dict:
    """This environment, with one BLAS thread per rank and Open MPI allowed to run as root and on
    more ranks than cores (a laptop or CI box); nothing that is already set is changed."""
    env = dict(os.environ)
    for k, v in (("OMPI_ALLOW_RUN_AS_ROOT", "1"), ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
                 ("OMPI_MCA_rmaps_base_oversubscribe", "1"), ("OPENBLAS_NUM_THREADS", "1"),
                 ("OMP_NUM_THREADS", "1")):
        env.setdefault(k, v)
    return env


def write_job(folder, K, M, R: np.ndarray | None, count: int, sigma: float, tol: float = 1e-12,
              max_it: int = 1000, int_bytes: int = 4) -> Path:
    """Write the job folder of the worker (K, M reduced; R the M-orthonormal rigid fields or None)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for old in ("R.petsc", "modes.petsc", "result.json", *(p.name for p in folder.glob("rank*.json"))):
        (folder / old).unlink(missing_ok=True)  # nothing of an earlier job is read as this one's
    write_petsc_matrix(folder / "K.petsc", K, int_bytes)
    write_petsc_matrix(folder / "M.petsc", M, int_bytes)
    if R is not None and R.shape[1]:
        write_petsc_vectors(folder / "R.petsc", R, int_bytes)
    (folder / "job.json").write_text(json.dumps({"count": int(count), "sigma": float(sigma), "tol": float(tol),
                                                  "max_it": int(max_it), "n": int(K.shape[0])}))
    return folder


def run_job(folder, ranks: int = 2, python: str | None = None, timeout: float | None = None) -> dict:
    """Run the worker on ``ranks`` MPI ranks on ``folder``; its result.json, with the ranks' memory
    and the wall time of the whole ``mpiexec`` [s] added."""
    import subprocess

    from flexsid.errors import InputError, NumericalError

    if ranks < 1:
        raise InputError(f"must be >= 1, got {ranks}", field="ranks")
    mpi, exe, _ = find_engine(python)
    folder = Path(folder)
    cmd = [mpi, "-n", str(int(ranks)), exe, str(Path(__file__).resolve()), str(folder)]
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,  # noqa: S603
                             env=_worker_env())  # found executables and this file, no shell
    except subprocess.TimeoutExpired:
        raise NumericalError(f"the SLEPc solve on {ranks} ranks ran past {timeout} s") from None
    wall = time.perf_counter() - t0
    res_path = folder / "result.json"
    if out.returncode != 0 or not res_path.exists():
        lines = (out.stderr + out.stdout).strip().splitlines()
        tail = [ln.strip() for ln in lines if "Error" in ln][:2] or lines[-3:]
        raise NumericalError(f"the SLEPc solve ({' '.join(cmd)}) failed with exit code {out.returncode}: "
                             + " | ".join(tail))
    res = json.loads(res_path.read_text())
    res["ranks"] = [json.loads((folder / f"rank{i}.json").read_text()) for i in range(int(ranks))]
    res["mpiexec_wall_s"] = wall
    res["command"] = cmd
    return res


def solve_modes_distributed(model, support, count: int, *, ranks: int = 2, sigma: float | None = None,
                            tol: float = 1e-12, python: str | None = None, workdir=None,
                            timeout: float | None = None):
    """The lowest ``count`` elastic modes of ``model`` under ``support``, solved by SLEPc on MPI ranks.

    Returns :class:`preprocess.eigen.Modes` like :func:`preprocess.eigen.solve_modes` (full-length
    shapes, phi^T M phi = I, sign: largest translational entry positive; omega^2 the Rayleigh
    quotients); ``info`` holds the ranks, SLEPc's times and iterations and each rank's peak memory
    [MB]. ``workdir``: the job folder to keep (else a temporary one, removed after).
    """
    import tempfile

    from flexsid.errors import InputError, NumericalError

    from .eigen import Modes, _normalise_with_mass, classify, estimate_first_omega2, kind_scheme
    from .strain_energy import stiffness_gram
    from .supports import constrain, make_support

    if isinstance(support, str):
        support = make_support(model, support)
    if count is None or count < 1:
        raise InputError(f"must be >= 1, got {count}", field="count")
    _, _, int_bytes = find_engine(python)
    sys_ = constrain(model, support)
    nr = sys_.n_rigid
    n = sys_.K.shape[0]
    if count > n - nr - 1:
        raise InputError(f"asks for {count} modes but the support leaves {n - nr} elastic DOFs "
                         f"(at most {n - nr - 1} for Krylov-Schur)", field="count")
    if sigma is None:
        sigma = -0.05 * estimate_first_omega2(model) if nr else 0.0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="flexsid-slepc-") as tmp:
        folder = Path(workdir) if workdir is not None else Path(tmp)
        write_job(folder, sys_.K, sys_.M, sys_.rigid_reduced() if nr else None, count, sigma, tol,
                  int_bytes=int_bytes)
        t_write = time.perf_counter() - t0
        res = run_job(folder, ranks, python, timeout)
        Y = read_petsc_vectors(folder / "modes.petsc", n, int_bytes)
    if Y.shape[1] < count:
        raise NumericalError(f"SLEPc converged {Y.shape[1]} of {count} modes in {res['iterations']} iterations")
    X, MX = _normalise_with_mass(model, sys_.reduction.expand(Y[:, :count]))
    lam = stiffness_gram(model, X, diagonal=True)
    order = np.argsort(lam)
    lam, X, MX = lam[order], X[:, order], MX[:, order]
    kinds, share = classify(model, X, MX)
    shares = None
    if model.dim == 3:
        from .mode_kinds import classify_spatial

        kinds, shares, _ = classify_spatial(model, X)
    info = {"n_reduced": int(n), "n_rigid": int(nr), "sigma": float(sigma), "subspace": None,
            "method": "SLEPc Krylov-Schur, shift-invert, MUMPS Cholesky", "ranks": len(res["ranks"]),
            "write_s": t_write, "total_s": time.perf_counter() - t0,
            **{k: res[k] for k in ("iterations", "setup_s", "solve_s", "mpiexec_wall_s", "versions")},
            "peak_rss_mb_per_rank": [r["peak_rss_mb"] for r in res["ranks"]]}
    return Modes(support, lam, X, kinds, share, sys_.rigid, sys_.rigid_names, info, kind_scheme(model), shares)


# -- the worker (petsc4py, slepc4py, numpy; run by mpiexec) -----------------------------------------

def _worker(folder: Path) -> int:
    """Solve the job in ``folder`` on the ranks of COMM_WORLD; write modes.petsc, result.json, rank<i>.json."""
    import resource

    try:  # as _MPI_FIRST
        from mpi4py import MPI  # noqa: F401
    except ImportError:
        pass
    import petsc4py

    petsc4py.init(sys.argv[:1])
    from petsc4py import PETSc
    from slepc4py import SLEPc

    comm = PETSc.COMM_WORLD
    job = json.loads((folder / "job.json").read_text())
    t0 = time.perf_counter()

    def load_mat(name):
        viewer = PETSc.Viewer().createBinary(str(folder / name), "r", comm=comm)
        A = PETSc.Mat().create(comm=comm)
        A.setType(PETSc.Mat.Type.AIJ)
        A.load(viewer)
        viewer.destroy()
        return A

    K, M = load_mat("K.petsc"), load_mat("M.petsc")
    deflate = []
    if (folder / "R.petsc").exists():
        viewer = PETSc.Viewer().createBinary(str(folder / "R.petsc"), "r", comm=comm)
        nfile = (folder / "R.petsc").stat().st_size
        step = 2 * np.dtype(PETSc.IntType).itemsize + 8 * job["n"]
        for _ in range(nfile // step):
            v = K.createVecRight()
            v.load(viewer)
            deflate.append(v)
        viewer.destroy()

    eps = SLEPc.EPS().create(comm=comm)
    eps.setOperators(K, M)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev=job["count"])
    eps.setTolerances(tol=job["tol"], max_it=job["max_it"])
    eps.setTarget(job["sigma"])
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    if deflate:
        eps.setDeflationSpace(deflate)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    st.setShift(job["sigma"])
    ksp = st.getKSP()
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType(PETSc.PC.Type.CHOLESKY)
    pc.setFactorSolverType("mumps")
    eps.setFromOptions()
    eps.setUp()
    t1 = time.perf_counter()
    eps.solve()
    t2 = time.perf_counter()

    nconv = min(eps.getConverged(), job["count"])
    X = [K.createVecRight() for _ in range(nconv)]
    for i, x in enumerate(X):
        eps.getEigenpair(i, x)
    resid0 = [float(eps.computeError(i, SLEPc.EPS.ErrorType.RELATIVE)) for i in range(nconv)]
    vals, X = _refine(st, K, M, X, deflate)
    t3 = time.perf_counter()
    viewer = PETSc.Viewer().createBinary(str(folder / "modes.tmp"), "w", comm=comm)
    resid, r = [], K.createVecLeft()
    for lam, x in zip(vals, X):
        M.mult(x, r)
        r.scale(-lam)
        K.multAdd(x, r, r)  # r = K x - lam M x
        resid.append(r.norm() / max(abs(lam), 1e-300) / x.norm())
        x.view(viewer)
    viewer.destroy()
    rank = comm.getRank()
    lo, hi = K.getOwnershipRange()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    (folder / f"rank{rank}.json").write_text(json.dumps({"rank": rank, "rows": [lo, hi], "peak_rss_mb": rss}))
    comm.barrier()
    if rank == 0:
        os.replace(folder / "modes.tmp", folder / "modes.petsc")
        for extra in ("modes.tmp.info", "modes.petsc.info"):
            if (folder / extra).exists():
                os.remove(folder / extra)
        res = {"omega2": [float(v) for v in vals], "relative_residual": [float(v) for v in resid],
               "relative_residual_slepc": resid0, "converged": int(eps.getConverged()),
               "iterations": int(eps.getIterationNumber()), "setup_s": t1 - t0, "solve_s": t2 - t1,
               "refine_s": t3 - t2,
               "versions": {"petsc": ".".join(map(str, PETSc.Sys.getVersion())),
                            "slepc": ".".join(map(str, SLEPc.Sys.getVersion()))}}
        (folder / "result.tmp").write_text(json.dumps(res))
        os.replace(folder / "result.tmp", folder / "result.json")
    comm.barrier()
    return 0


def _refine(st, K, M, X, R):
    """One more shift-invert step Y = (K - sigma M)^-1 M X and Rayleigh-Ritz on span(Y): as
    preprocess/block_eigen.py's ``refine``, it damps what is left of the high modes in SLEPc's
    vectors (round-off that K amplifies; without it omega^2 of the first mode of a thin strip,
    cond(K) 1e13, was 1e-4 off). Y is projected M-orthogonally off the rigid fields R (M-orthonormal)
    as SLEPc's deflation keeps its basis. Returns omega^2 ascending and the M-orthonormal vectors."""
    MR = [M.createVecLeft() for _ in R]
    for r, mr in zip(R, MR):
        M.mult(r, mr)
    Y = []
    for x in X:
        y = x.duplicate()
        st.apply(x, y)
        for r, mr in zip(R, MR):
            y.axpy(-y.dot(mr), r)
        Y.append(y)
    k = len(Y)
    KY, MY = [K.createVecLeft() for _ in Y], [M.createVecLeft() for _ in Y]
    for y, ky, my in zip(Y, KY, MY):
        K.mult(y, ky)
        M.mult(y, my)
    A = np.array([[Y[i].dot(KY[j]) for j in range(k)] for i in range(k)])
    B = np.array([[Y[i].dot(MY[j]) for j in range(k)] for i in range(k)])
    Lc = np.linalg.cholesky(0.5 * (B + B.T))
    Li = np.linalg.inv(Lc)
    lam, W = np.linalg.eigh(Li @ (0.5 * (A + A.T)) @ Li.T)
    S = Li.T @ W  # Y S is M-orthonormal
    out = []
    for j in range(k):
        x = Y[0].duplicate()
        x.set(0.0)
        x.maxpy(S[:, j].tolist(), Y)
        out.append(x)
    return lam, out


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: mpiexec -n RANKS python eigen_distributed.py JOB_FOLDER", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(_worker(Path(sys.argv[1])))
