"""SID scaling: the complete SID of 2D plane-stress beams of 1e4 to 1e6 DOFs, 30 modes + 6 static modes.

Model: data/models/paper_beam_2d.toml (quad9 strip L = 2 m, h = 3 mm) with elements_x, elements_y
set for the target DOF count (ny the even number nearest 2 sqrt(DOFs / 1e4), nx to match).
Mode set: tangent frame, the 30 lowest cantilever eigenmodes + static modes for unit forces x, y
and a unit torque at nodes 2 and 3 (36 columns), Ritz-orthonormalised (next to 30 eigenmodes the
tip static modes are nearly dependent in mass: Me would have a condition number near 1e15). Each size runs in its own process, so its peak
memory (ru_maxrss) is its own; stages timed: assembly, basis (eigen + static solves), stiffening
(one factorisation, 16 unit loads, K_G projections), mass objects, modal stresses, and the HDF5
write (without the full-field shapes unless --fields).

The floor: right after the reduction, in the same process and with the same backend, one
factorisation of the cantilever-constrained K and the solves the reduction made (every block of
right-hand sides it passed, replayed with its width on that factor): ``floor_s``, and
``ratio_to_floor`` = total_s / floor_s (total_s: assembly + reduction + HDF5 write). The checks:
the SID's Ritz frequencies against the FE eigen solve the reduction made (``f_fe_hz``,
``f_rel_err``, the lowest ``--modes`` of them) and its mass against rho L h t (``mass_rel_err``).

One JSON line per size on stdout; at the end the fitted exponent p of t_total ~ (DOFs x modes^2)^p
(least squares in log-log). Progress on stderr.

``--solid hex20|tet10``: the 3D bars of benchmarks/fe_scaling.py (steel, 1 x 0.2 x 0.2 m, 5n x n x n
bricks) as a mesh model, root face rigidly tied and clamped, tip face averaged into the node "tip";
mode set: ``--modes`` cantilever eigenmodes + static modes of unit tip forces and torques x, y, z,
Ritz (data/modesets/blade3d_tangent.toml's layout); times per reduce stage (eigen, static modes,
stiffening, stresses) and peak memory; a size whose SID would not fit the memory available
(SID_FACTOR_MULTIPLE x the factor estimate of preprocess/factor_memory.py) is refused in one line
``"refused"`` before it starts.

Usage: python benchmarks/sid_scaling.py [--sizes 1e4,3e4,1e5,3e5,1e6] [--modes 30] [--fields]
       [--solid hex20|tet10] [--backend auto|superlu|cholmod|pardiso]

``--backend``: every factorisation of the reduction (which asks for "auto") takes this backend
instead; the 3D rows say which one ran (``backend``) and carry the checks of the 2D rows (Ritz
frequencies against the FE eigen solve, mass against rho L B^2).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

MODESET = """name = "bench_tangent_{n}_plus_6"
frame = "tangent"
orthonormalise = true
[[eigenmodes]]
support = "cantilever"
direction = "any"
count = {n}
[[static]]
name = "forces"
support = "cantilever"
load = "node_force"
node = ["2", "3"]
direction = "*"
[[static]]
name = "torques"
support = "cantilever"
load = "node_torque"
node = ["2", "3"]
"""


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def mesh_for(target: float) -> tuple[int, int]:
    """(nx, ny) of the quad9 strip nearest ``target`` DOFs: ny even, nx from (2 nx + 1)(2 ny + 1) 2."""
    ny = max(2, 2 * int(round(np.sqrt(target / 1e4))))
    nx = max(1, int(round((target / (2 * (2 * ny + 1)) - 1) / 2)))
    return nx, ny


def run_one(target: float, modes: int, fields: bool) -> dict:
    import resource

    from flexsid.sid import write_sid_hdf5
    from preprocess.model_file import load_model
    import preprocess.plane2d  # noqa: F401  (scikit-fem's import, about 1 s, is not the assembly's time)
    import h5py  # noqa: F401  (nor is h5py's the write's)
    import reducer.reduce as rr

    times: dict[str, float] = {}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                times[name] = times.get(name, 0.0) + time.perf_counter() - t0
        return wrapper

    import preprocess.linalg as la

    solves: list[int] = []  # columns of every solve call the reduction makes, in order
    fac_init, fac_solve = la.Factorization.__init__, la.Factorization.solve

    def init(self, *a, **k):
        t0 = time.perf_counter()
        fac_init(self, *a, **k)
        times["factor_s"] = times.get("factor_s", 0.0) + time.perf_counter() - t0

    def solve(self, b):
        t0 = time.perf_counter()
        try:
            return fac_solve(self, b)
        finally:
            times["solve_s"] = times.get("solve_s", 0.0) + time.perf_counter() - t0
            solves.append(1 if np.ndim(b) == 1 else int(np.shape(b)[1]))

    la.Factorization.__init__, la.Factorization.solve = init, solve
    fe_modes, restore_modes = record_fe_modes()
    rr._prewarm_eigen = timed("eigen_s", rr._prewarm_eigen)
    rr.build_basis = timed("basis_s", rr.build_basis)
    rr.stiffening_projections = timed("stiffening_s", rr.stiffening_projections)
    rr.mass_objects = timed("mass_objects_s", rr.mass_objects)
    rr.stress.node_sigma = timed("stress_s", rr.stress.node_sigma)
    rr.stress.element_end_forces = timed("stress_s", rr.stress.element_end_forces)
    nx, ny = mesh_for(target)
    t0 = time.perf_counter()
    model = load_model("paper_beam_2d", {"discretisation.elements_x": nx, "discretisation.elements_y": ny})
    times["assembly_s"] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        ms = Path(tmp) / "bench.toml"
        ms.write_text(MODESET.format(n=modes))
        t1 = time.perf_counter()
        sid = rr.reduce(model, ms, fields=fields)
        times["reduce_s"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        out = Path(tmp) / "bench.sid.h5"
        write_sid_hdf5(sid, out)
        times["write_s"] = time.perf_counter() - t2
        size = out.stat().st_size
    la.Factorization.__init__, la.Factorization.solve = fac_init, fac_solve
    restore_modes()
    checks = frequency_and_mass_checks(model, sid, fe_modes, modes)
    ncalls, ncols = len(solves), int(sum(solves))
    del sid
    fe_modes.clear()
    floor = floor_time(model, solves)
    total = times["assembly_s"] + times["reduce_s"] + times["write_s"]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"target_dofs": target, "ndof": int(model.ndof), "elements_x": nx, "elements_y": ny, "nq": checks.pop("nq"),
            "total_s": total, **{k: round(v, 4) for k, v in times.items()}, "file_mb": round(size / 2**20, 3),
            "peak_rss_mb": round(rss, 1), "f1_hz": checks.pop("f1_hz"), "fields": fields,
            "solve_calls": ncalls, "solve_columns": ncols,
            **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in floor.items()},
            "ratio_to_floor": round(total / floor["floor_s"], 3), **checks}


def floor_time(model, solves: list[int]) -> dict:
    """floor_s = floor_factor_s + floor_solve_s: one factorisation of the cantilever-constrained K
    (the backend the reduction took) and the solve calls the reduction made, replayed with their
    widths on it (random right-hand sides)."""
    from preprocess.linalg import Factorization
    from preprocess.supports import constrain, make_support

    system = constrain(model, make_support(model, "cantilever"))
    t0 = time.perf_counter()
    fac = Factorization(system.K)
    t1 = time.perf_counter()
    rng = np.random.default_rng(0)
    blocks = {w: np.asfortranarray(rng.standard_normal((system.K.shape[0], w))) for w in set(solves)}
    t_solve = 0.0
    for w in solves:
        b = blocks[w][:, 0] if w == 1 else blocks[w]
        t2 = time.perf_counter()
        fac.solve(b)
        t_solve += time.perf_counter() - t2
    return {"floor_factor_s": t1 - t0, "floor_solve_s": t_solve, "floor_s": t1 - t0 + t_solve,
            "backend": fac.backend}


def frequency_and_mass_checks(model, sid, fe_modes: list, modes: int) -> dict:
    """The SID's lowest ``modes`` Ritz frequencies against the FE eigen solve the reduction made
    (f_fe_hz, relative errors), and its mass against rho * volume (the strip L x h x t)."""
    s, mat, L = model.section, model.material, model.length
    checks = ritz_and_mass_checks(sid, fe_modes, modes, mat.density * L * s.height * s.thickness)
    ritz0 = checks["f_ritz_hz"][0]
    # first cantilever bending frequency of the Euler-Bernoulli beam, (beta L)^2 = 3.5160 (h / L = 1.5e-3: shear
    # and rotary inertia below 1e-5): an independent value for f_fe_hz[0] and the Ritz one
    f_eb = 1.8751040687119611**2 / (2 * np.pi) * np.sqrt(mat.youngs_modulus * s.izz / (mat.density * s.area * L**4))
    return {"nq": sid.nq, "f1_hz": float(np.min(sid.frequencies_hz)), "f1_euler_bernoulli_hz": float(f_eb),
            "f1_rel_err_euler_bernoulli": float(abs(ritz0 - f_eb) / f_eb), **checks}


def ritz_and_mass_checks(sid, fe_modes: list, modes: int, m_ref: float) -> dict:
    """The SID's lowest ``modes`` Ritz frequencies against the FE eigen solve the reduction made
    (the first of ``fe_modes``) and its mass against ``m_ref`` = rho * volume [kg]."""
    ritz = np.sort(np.asarray(sid.groups["modes"]["ritz_frequencies_hz"], dtype=float))[:modes]
    f_fe = np.sort(np.asarray(fe_modes[0].frequencies_hz, dtype=float))[:modes] if fe_modes else np.full(modes, np.nan)
    rel = np.abs(ritz - f_fe) / f_fe
    return {"f_fe_hz": [float(v) for v in f_fe], "f_ritz_hz": [float(v) for v in ritz],
            "f_rel_err": [float(v) for v in rel], "f_rel_err_max": float(np.max(rel)),
            "mass_kg": float(sid.refmod.mass), "mass_rho_volume_kg": m_ref,
            "mass_rel_err": abs(float(sid.refmod.mass) - m_ref) / m_ref}


def record_fe_modes():
    """Make reducer.basis keep every FE eigen solution it makes: (the list they go to, a function
    that undoes it)."""
    import reducer.basis as rb

    fe_modes: list = []
    solve_modes = rb.solve_modes

    def recorded_modes(*a, **k):
        m = solve_modes(*a, **k)
        fe_modes.append(m)
        return m

    rb.solve_modes = recorded_modes

    def restore():
        rb.solve_modes = solve_modes

    return fe_modes, restore


# -- 3D solids (--solid hex20|tet10): the bars of benchmarks/fe_scaling.py ---------------------------

SOLID_MODEL = """[model]
name = "bench_{solid}_bar"
family = "mesh"
description = "steel bar 1 x 0.2 x 0.2 m, 5n x n x n bricks of {cell} (benchmarks/fe_scaling.py)"
[mesh]
file = "bar.vtu"
[material]
youngs_modulus = 2.1e11
density = 7850.0
poisson_ratio = 0.3
[nodes]
root = {{ plane = {{ point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }} }}
tip = {{ plane = {{ point = [1.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }}, interface = "averaging" }}
"""
SOLID_MODESET = """name = "bench3d_tangent_{n}_plus_6"
frame = "tangent"
orthonormalise = "ritz"
[[eigenmodes]]
support = "cantilever"
count = {n}
[[static]]
name = "tip forces"
support = "cantilever"
load = "node_force"
node = "tip"
direction = "*"
[[static]]
name = "tip torques"
support = "cantilever"
load = "node_torque"
node = "tip"
axis = "*"
"""


# peak memory of the complete SID / the stiffness factor's estimate (preprocess.factor_memory), with
# the tie stresses from the tie cells only (before, the full point stress field made the stress stage
# the peak: SuperLU 2.64 hex20 / 2.91 tet10 at 3e4 DOFs, PARDISO 2.34 / 3.09 at 1e5). Measured since:
# SuperLU 1.93 (hex20, 25 740 DOFs, 831 MB) and 1.63 (tet10, 30 939 DOFs, 745 MB); PARDISO 1.55
# (hex20, 92 316 DOFs, 2143 MB, peak in the stiffening stage) and 1.32 (tet10, 98 565 DOFs, 1471 MB).
# One factorisation, shared by the eigen solve and the statics; the rest is K, M, their constrained
# copies, the shapes and the process's own 0.25-0.3 GB. CHOLMOD's complete SID was not measured: it
# keeps the old, larger multiple.
SID_FACTOR_MULTIPLE = {"superlu": 2.3, "pardiso": 2.0, "cholmod": 3.5}


def solid_refusal(solid: str, target: float, backend: str = "auto") -> str | None:
    """One line when the complete SID of the ``solid`` bar would not fit the memory available
    (FLEXSID_MAX_MEMORY where set, else MemAvailable), else None; the factor's estimate is that of
    ``backend`` ("auto": the one preprocess.linalg's "auto" takes here)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import fe_scaling as fs
    from flexsid.limits import ENV_MEMORY, _human, memory_budget
    from preprocess.factor_memory import available_memory, estimate_backend, factor_bytes

    _, ndof = fs.solid_mesh_for(solid, target)
    backend = estimate_backend(backend)
    est = SID_FACTOR_MULTIPLE[backend] * factor_bytes(ndof, fs.SOLIDS[solid], (fs.L3, fs.B3, fs.B3), backend)
    avail = memory_budget() if os.environ.get(ENV_MEMORY) else available_memory()
    if avail is None or est <= avail:
        return None
    src = ENV_MEMORY if os.environ.get(ENV_MEMORY) else "MemAvailable"
    return (f"{solid} bar of {ndof} DOFs refused: the complete SID would need about {_human(est)} "
            f"({SID_FACTOR_MULTIPLE[backend]:g} x the stiffness factor's estimate for {backend}, preprocess.factor_memory), "
            f"{_human(avail)} available ({src})")


def use_backend(chosen: str) -> list[tuple[str, int | None]]:
    """Make every Factorization of this process that asks for "auto" (the reduction's) take
    ``chosen`` instead; returns the list that (backend used, stored factor entries) of each
    factorisation are appended to."""
    import preprocess.linalg as la

    used: list[tuple[str, int | None]] = []
    init = la.Factorization.__init__

    def init_with(self, A, backend="auto", what="matrix"):
        init(self, A, chosen if backend == "auto" else backend, what)
        used.append((self.backend, self.nnz))

    la.Factorization.__init__ = init_with
    return used


def run_one_solid(solid: str, target: float, modes: int, fields: bool, backend: str = "auto") -> dict:
    """The complete SID of the ``solid`` bar (root face clamped through a rigid tie, tip face
    averaged into the interface node "tip"): ``modes`` eigenmodes + tip forces and torques x, y, z,
    Ritz; time per reduce stage, peak memory of this process, the factorisation backend(s) used
    (``backend``: the one every "auto" factorisation takes), the Ritz frequencies against the FE
    eigen solve and the mass against rho L B^2."""
    import resource

    import meshio

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import fe_scaling as fs
    import reducer.reduce as rr
    from flexsid.sid import write_sid_hdf5
    from preprocess.model_file import load_model

    used = use_backend(backend)
    fe_modes, restore_modes = record_fe_modes()
    n, _ = fs.solid_mesh_for(solid, target)
    pts, conn = fs.bar_hex20(n) if solid == "hex20" else fs.bar_tet10(n)
    times: dict[str, float] = {}
    marks: list = []

    peaks: dict[str, float] = {}

    def stage(name):  # the peak RSS of the stage that ends here (VmHWM, reset where the kernel allows)
        peaks[marks[-1][0].replace(" ", "_") if marks else "assembly"] = round(_vmhwm_mb(), 1)
        _reset_peak()
        marks.append((name, time.perf_counter()))

    with tempfile.TemporaryDirectory() as tmp:
        meshio.Mesh(pts, [(fs.SOLIDS[solid], conn)]).write(Path(tmp) / "bar.vtu")
        del pts, conn
        (Path(tmp) / "bar.toml").write_text(SOLID_MODEL.format(solid=solid, cell=fs.SOLIDS[solid]))
        (Path(tmp) / "set.toml").write_text(SOLID_MODESET.format(n=modes))
        t0 = time.perf_counter()
        model = load_model(Path(tmp) / "bar.toml")
        times["assembly_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        sid = rr.reduce(model, Path(tmp) / "set.toml", fields=fields, stage=stage)
        t2 = time.perf_counter()
        times["reduce_s"] = t2 - t1
        stage("end")
        marks.pop()
        ends = [t for _, t in marks[1:]] + [t2]
        for (name, t), e in zip(marks, ends):
            times[name.replace(" ", "_") + "_s"] = times.get(name.replace(" ", "_") + "_s", 0.0) + e - t
        out = Path(tmp) / "bench.sid.h5"
        write_sid_hdf5(sid, out)
        times["write_s"] = time.perf_counter() - t2
        size = out.stat().st_size
    # ru_maxrss is the peak since the last reset (clear_refs resets it with VmHWM): the stages' largest
    rss = max([resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, *peaks.values()])
    restore_modes()
    checks = ritz_and_mass_checks(sid, fe_modes, modes, 7850.0 * fs.L3 * fs.B3 * fs.B3)  # SOLID_MODEL's rho V
    return {"solid": solid, "target_dofs": target, "ndof": int(model.ndof), "n": n, "bricks": [5 * n, n, n],
            "nq": sid.nq, "total_s": times["assembly_s"] + times["reduce_s"] + times["write_s"],
            **{k: round(v, 4) for k, v in times.items()}, "file_mb": round(size / 2**20, 3),
            "peak_rss_mb": round(rss, 1), "stage_peak_mb": peaks, "backend": sorted({b for b, _ in used}), "factor_nnz": [e for _, e in used],
            "f1_hz": float(np.min(sid.frequencies_hz)), **checks, "fields": fields}


def _vmhwm_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def fit_exponent(rows: list[dict]) -> float | None:
    """p in t = c (ndof nq^2)^p, least squares in log-log (None for fewer than 2 sizes)."""
    if len(rows) < 2:
        return None
    x = np.log([r["ndof"] * r["nq"] ** 2 for r in rows])
    y = np.log([r["total_s"] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,3e4,1e5,3e5,1e6", help="target DOF counts, comma separated")
    ap.add_argument("--modes", type=int, default=30, help="eigenmodes (plus 6 static modes)")
    ap.add_argument("--fields", action="store_true", help="include the full-field shapes and 2D stresses")
    ap.add_argument("--solid", choices=("hex20", "tet10"), default=None,
                    help="a 3D solid bar (benchmarks/fe_scaling.py's) instead of the 2D strip: eigenmodes + "
                    "tip forces and torques x, y, z at the averaged tip face")
    ap.add_argument("--backend", default="auto", choices=("auto", "superlu", "cholmod", "pardiso"),
                    help="the factorisation backend of the reduction (preprocess.linalg; auto: the first "
                    "installed of pardiso, cholmod, superlu)")
    ap.add_argument("--one", type=float, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        if a.solid:
            row = run_one_solid(a.solid, a.one, a.modes, a.fields, a.backend)
        else:
            use_backend(a.backend)
            row = run_one(a.one, a.modes, a.fields)
        print(json.dumps(row), flush=True)
        return 0
    rows = []
    for s in (float(v) for v in a.sizes.split(",")):
        log(f"size {s:.0e} ...")
        why = solid_refusal(a.solid, s, a.backend) if a.solid else None
        if why:
            log(why)
            print(json.dumps({"solid": a.solid, "target_dofs": s, "refused": why}), flush=True)
            continue
        cmd = [sys.executable, __file__, "--one", repr(s), "--modes", str(a.modes)] + (["--fields"] if a.fields else [])
        cmd += (["--solid", a.solid] if a.solid else []) + ["--backend", a.backend]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            log(res.stderr.strip().splitlines()[-1] if res.stderr.strip() else f"exit {res.returncode}")
            print(json.dumps({"target_dofs": s, "error": res.stderr.strip().splitlines()[-1:]}), flush=True)
            continue
        line = res.stdout.strip().splitlines()[-1]
        rows.append(json.loads(line))
        print(line, flush=True)
    p = fit_exponent(rows)
    if p is not None:
        print(f"fitted exponent of total time vs DOFs x modes^2: {p:.3f} ({len(rows)} sizes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
