"""Speed of the multibody solver: CPU time per simulated second of Exudyn's FFRF anchor cases:
a 2 m x 0.02 m x 0.02 m pendulum (E 7e10, rho 8400) pinned at one end and released horizontally,
8 modes of the beam clamped at the pivot; and a chain of 10 such links of 0.2 m, 8 modes each.
Prints one JSON line per case (time per simulated second, real-time factor, steps, evaluations).

The anchors in the JSON (``exudyn_anchor_s_per_simulated_s``) are Exudyn 1.13.6
(ObjectFFRFreducedOrder, C++, generalized-alpha, fixed step, CPU time) measured once on a 2-core,
24 GiB machine of the kind the project runs on: 0.10 / 0.023 s per simulated second for the
pendulum at h = 1 / 5 ms, 9.3 / 4.0 for the chain. A later run on the same kind of machine,
interleaved with flexsid, gave 0.054 / 0.015 and 3.16 / 1.18: these numbers move by 2-3x between
machines, so compare with Exudyn run on the same machine (pip install exudyn==1.13.6).

``--peer exudyn`` runs Exudyn itself beside flexsid on the same reduced models. Beam SIDs (frame1d)
cannot go to Exudyn's ObjectFFRFreducedOrder (no node rotations), so both codes take one solid
model: the beam as hexahedron20 bricks (one across, 20 along the 2 m pendulum: 248 mesh points; 4
along each 0.2 m link: 56), E 7e10 Pa, nu 0.3, rho 8400 kg/m^3, both end faces rigidly tied to the
named nodes root and tip (so Exudyn's MarkerSuperElementRigid on the face's points turns exactly as
flexsid's node); mode set: tangent frame at root, the 8 lowest eigenmodes clamped there (the
pendulum: the 4 lowest bending pairs, 2.35-81.3 Hz), for the chain's links + the static modes of
unit forces x, y, z at tip, Ritz-orthonormalised (11 modes: the tip carries the next joint).
Undamped, gravity -9.81 m/s^2 along y, released from rest along x, revolute joints about z (flexsid:
``revolute``; Exudyn: ObjectJointRevoluteZ), flexsid without geometric stiffening (Exudyn's object
has none; ``--stiffening`` turns it on), generalized-alpha at the fixed step h, spectral radius 0.9
(``--rho``) in both. Per (case, step) one JSON line: interleaved runs (flexsid, Exudyn, ...),
median CPU time (time.process_time) of the integration alone, Newton iterations per step, tips at
t_end, energy drift (max - min of kinetic + elastic + gravity at the samples), the distance of each
tip to its code's converged run (h = 0.25 ms, ``--converged-step``).

    python benchmarks/mbs_speed.py [--t-end 1.0] [--chain-t-end 0.2] [--method M] [--step H] [--rtol 1e-5]
    python benchmarks/mbs_speed.py --peer exudyn [--cases pendulum,chain] [--step H] [--repeats 3]
        [--t-end 1.0] [--chain-t-end 1.0] [--rho 0.9] [--converged-step 2.5e-4 | 0] [--stiffening]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MODEL = """
[model]
name = "link"
family = "frame1d"
[geometry]
length = {L}
[section]
area = 4.0e-4
izz = 1.3333333333333333e-8
height = 0.02
[material]
youngs_modulus = 7.0e10
density = 8400.0
[discretisation]
elements = {ne}
[nodes]
"root" = {{ x = 0.0 }}
"tip" = {{ x = {L} }}
"""

MODESET = """
name = "clamped8"
description = "tangent frame: the 8 lowest in-plane cantilever modes (1 axial, 7 bending)"
frame = "tangent"
[[eigenmodes]]
support = "cantilever"
direction = "axial"
count = 1
[[eigenmodes]]
support = "cantilever"
direction = "bending"
count = 7
"""


def chain_system(n: int, L: float, sid: str, method: str, rtol: float, t_end: float, beta: float,
                 step: float | None = None, rho: float | None = None) -> str:
    parts = ["[system]", 'name = "chain"', "gravity = [0.0, -9.81, 0.0]", "[ground]",
             'markers = { O = { position = [0.0, 0.0, 0.0] } }']
    for k in range(n):
        parts += ["[[bodies]]", f'name = "link{k}"', 'type = "flexible"', f'sid = "{sid}"',
                  f"position = [{k * L}, 0.0, 0.0]", f"rayleigh = [0.0, {beta}]"]
    parts += ["[[joints]]", 'name = "j0"', 'type = "revolute"', 'markers = ["ground.O", "link0.root"]']
    for k in range(1, n):
        parts += ["[[joints]]", f'name = "j{k}"', 'type = "revolute"', f'markers = ["link{k - 1}.tip", "link{k}.root"]']
    parts += ["[[analyses]]", 'name = "fall"', 'type = "dynamic"', f"t_end = {t_end}", f"output_step = {t_end / 10}",
              f'method = "{method}"', f"rtol = {rtol}", f"atol = {rtol * 1e-2}"]
    if step is not None:
        parts.append(f"step = {step}")
    if rho is not None:
        parts.append(f"spectral_radius = {rho}")
    return "\n".join(parts) + "\n"


def run_case(name, n, L, t_end, args, tmp: Path):
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file
    from preprocess.model_file import load_model
    from reducer.reduce import reduce_to_file

    mfile = tmp / f"{name}_model.toml"
    mfile.write_text(MODEL.format(L=L, ne=20 if n == 1 else 8))
    sfile = tmp / "clamped8.toml"
    sfile.write_text(MODESET)
    sid = tmp / f"{name}.sid.h5"
    reduce_to_file(load_model(str(mfile)), sfile, sid, fields=False)
    sysf = tmp / f"{name}.toml"
    sysf.write_text(chain_system(n, L, str(sid), args.method, args.rtol, t_end, args.beta, args.step, args.rho))
    doc = load_system_file(sysf)
    t0 = time.process_time()
    w0 = time.perf_counter()
    res = run_analyses(doc, progress=False, time_series=False).analyses["fall"].record
    cpu = time.process_time() - t0
    wall = time.perf_counter() - w0
    st = res["integrator"]
    sim = st["simulated_s"]
    return {"case": name, "bodies": n, "modes_per_body": 8, "method": args.method, "rtol": args.rtol,
            "step": args.step, "spectral_radius": args.rho,
            "rayleigh_beta": args.beta, "simulated_s": sim, "cpu_s": cpu, "wall_s": wall,
            "cpu_per_simulated_s": cpu / sim, "real_time_factor": sim / wall, "steps": st["steps"],
            "rhs_evaluations": st["rhs_evaluations"], "jacobians": st["jacobians"],
            "exudyn_anchor_s_per_simulated_s": {"h=1ms": 0.10 if n == 1 else 9.3, "h=5ms": 0.023 if n == 1 else 4.0}}


# ------------------------------------------------------------------------------------------
# --peer exudyn: the same solid (hexahedron20) models in flexsid and in Exudyn
# ------------------------------------------------------------------------------------------

SIDE = 0.02  # m, square section of every beam
SOLID_MODEL = """
[model]
name = "{name}"
family = "mesh"
description = "beam {L} m x 0.02 m x 0.02 m, {nx} hexahedron20 bricks, rigid end ties"
[mesh]
file = "{name}.vtu"
[material]
youngs_modulus = 7.0e10
density = 8400.0
poisson_ratio = 0.3
[nodes]
root = {{ plane = {{ point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }}, interface = "rigid" }}
tip = {{ plane = {{ point = [{L}, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }}, interface = "rigid" }}
"""
SOLID_MODESET = """
name = "{name}"
description = "tangent frame at root: the 8 lowest eigenmodes clamped there{extra_text}"
frame = "tangent"
root = "root"
tip = "tip"
orthonormalise = "ritz"
[[eigenmodes]]
support = "cantilever"
count = 8
"""
TIP_FORCES = """
[[static]]
name = "tip forces"
support = "cantilever"
load = "node_force"
node = "tip"
direction = "*"
"""
# the peer cases: (name, bodies, link length [m], bricks along each link, tip-force modes)
PEER_CASES = {"pendulum": ("flexible_pendulum", 1, 2.0, 20, False), "chain": ("chain_10", 10, 0.2, 4, True)}
HEX_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
HEX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))


def hex20_beam(L: float, nx: int):
    """A beam along x [0, L] of square section SIDE centred on the x axis as nx hexahedron20 bricks
    (meshio node order: corners, then the edge midpoints of HEX_EDGES), one brick across."""
    import meshio

    xs, ys = np.linspace(0.0, L, nx + 1), np.array([-SIDE / 2, SIDE / 2])
    X, Y, Z = np.meshgrid(xs, ys, ys, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    i = np.arange(nx)
    hexes = np.column_stack([((i + a) * 2 + b) * 2 + c for a, b, c in HEX_CORNERS])
    a, b = hexes[:, [e[0] for e in HEX_EDGES]], hexes[:, [e[1] for e in HEX_EDGES]]
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=-1).reshape(-1, 2)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    pts_all = np.vstack([pts, 0.5 * (pts[uniq[:, 0]] + pts[uniq[:, 1]])])
    cells = np.hstack([hexes, len(pts) + inv.reshape(a.shape)])
    return meshio.Mesh(pts_all, [("hexahedron20", cells.astype(np.int64))])


def solid_body(name: str, L: float, nx: int, tip_forces: bool, tmp: Path) -> dict:
    """Mesh, reduce and export one solid beam body: its SID (HDF5) and Exudyn body (.npz) in
    ``tmp``; returns paths, sizes and the times of each stage [s CPU]."""
    import meshio

    from flexsid.sid import write
    from flexsid.sid_exudyn import write_exudyn_model
    from preprocess.model_file import load_model
    from reducer.reduce import reduce

    c0 = time.process_time()
    meshio.write(tmp / f"{name}.vtu", hex20_beam(L, nx))
    (tmp / f"{name}.toml").write_text(SOLID_MODEL.format(name=name, L=L, nx=nx))
    extra = " + the static modes of unit forces x, y, z at tip, Ritz-orthonormalised" if tip_forces else ""
    (tmp / f"{name}_modes.toml").write_text(SOLID_MODESET.format(name=f"{name}_modes", extra_text=extra)
                                            + (TIP_FORCES if tip_forces else ""))
    model = load_model(str(tmp / f"{name}.toml"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sid = reduce(model, str(tmp / f"{name}_modes.toml"))
    c1 = time.process_time()
    h5 = write(sid, tmp / f"{name}.sid.h5", "hdf5")
    npz = write_exudyn_model(sid, model, tmp / f"{name}.npz")
    c2 = time.process_time()
    return {"sid": h5, "npz": npz, "nq": sid.nq, "mesh_nodes": int(len(model.mesh_points)),
            "frequencies_hz": [round(float(f), 3) for f in sid.frequencies_hz],
            "mesh_and_reduce_cpu_s": c1 - c0, "export_cpu_s": c2 - c1}


def solid_system(n: int, L: float, sid: Path, t_end: float, h: float, rho: float, out_step: float,
                 kernel: str | None = None) -> str:
    """flexsid's system file of the chain of ``n`` solid links (n = 1: the pendulum), undamped,
    gravity -y, released along x, revolute joints about z at the links' rigid end faces; ``kernel``:
    the generalized-alpha option of that name (None: left out, the integrator's default)."""
    parts = ["[system]", 'name = "chain"', "gravity = [0.0, -9.81, 0.0]", "[ground]",
             'markers = { O = { position = [0.0, 0.0, 0.0] } }']
    for k in range(n):
        parts += ["[[bodies]]", f'name = "link{k}"', 'type = "flexible"', f'sid = "{sid}"',
                  f"position = [{k * L}, 0.0, 0.0]"]
    parts += ["[[joints]]", 'name = "j0"', 'type = "revolute"', 'markers = ["ground.O", "link0.root"]']
    for k in range(1, n):
        parts += ["[[joints]]", f'name = "j{k}"', 'type = "revolute"', f'markers = ["link{k - 1}.tip", "link{k}.root"]']
    parts += ["[[outputs]]", 'name = "tip"', 'type = "position"', f'marker = "link{n - 1}.tip"',
              "[[analyses]]", 'name = "fall"', 'type = "dynamic"', f"t_end = {t_end!r}", f"output_step = {out_step!r}",
              'method = "generalized-alpha"', f"step = {h!r}", f"spectral_radius = {rho!r}"]
    if kernel is not None:
        parts.append(f'kernel = "{kernel}"')
    return "\n".join(parts) + "\n"


def output_step(t_end: float, h: float) -> float:
    """Samples about every t_end / 100, on the steps."""
    return h * max(1, round(t_end / 100.0 / h))


def flexsid_solid_run(sysfile: Path, stiffening: bool) -> dict:
    """One flexsid run of ``sysfile``: CPU time of the integration alone (system build, assembly
    of the initial state and the outputs after it excluded), tip at the end, energy along the run."""
    from mbs.dynamics import Sampling, simulate
    from mbs.outputs import evaluate_outputs
    from mbs.statics import assemble
    from mbs.system_file import build_system, load_system_file

    c0 = time.process_time()
    doc = load_system_file(sysfile, stiffening=stiffening)
    built = build_system(doc)
    sysm = built.system
    a = doc.analyses[0]
    x, u = assemble(sysm, 0.0, sysm.x0(), sysm.u0())
    c1 = time.process_time()
    dr = simulate(sysm, a["t_end"], t0=0.0, x0=x, u0=u, method=a["method"], options=a["options"],
                  sampling=Sampling(step=a["output_step"], multipliers=False, progress=False))
    cpu = time.process_time() - c1
    t = float(dr.t[-1])
    tip = evaluate_outputs(built, t, dr.x[-1], dr.u[-1], dr.lam[-1], doc.outputs, full=False)["tip"]
    energy = np.array([sysm.energy(float(tt), xx, uu)["total"] for tt, xx, uu in zip(dr.t, dr.x, dr.u)])
    st = dr.stats
    return {"cpu_s": cpu, "setup_cpu_s": c1 - c0, "t": t, "tip": [float(v) for v in np.ravel(tip)[:3]],
            "energy": energy, "steps": int(st["steps"]), "newton_iterations": int(st["newton_iterations"]),
            "kernel": str(st.get("kernel", "reference"))}


def exudyn_energy(d: dict, r, v, A, w, q, qd, g) -> np.ndarray:
    """Total energy [J] of one ObjectFFRFreducedOrder body at n samples, from its states (r, v (n, 3)
    world; A (n, 9) rotation rows; w (n, 3) body axes; q, qd (n, nq)): 1/2 u^T M(q) u with Exudyn's
    mass matrix blocks (exudyn.FEM.ObjectFFRFreducedOrderInterface.UFmassFFRFreducedOrder) + 1/2 q^T Ke q
    - g . (m r + A (m chi + mPhitTPsi q)); tests/test_exudyn_export.py's exudyn_energy, over all samples."""
    m = float(d["mass"])
    nq = q.shape[1]
    A = A.reshape(-1, 3, 3)

    def qsum(mat):  # sum_k q_k mat[:, 3k:3k+3] for a (r, 3 nq) matrix: (n, r, 3)
        return np.einsum("rkc,nk->nrc", np.asarray(mat).reshape(-1, nq, 3), q)

    Mtr = -np.einsum("nab,nbc->nac", A, m * d["centerOfMassTilde"] + qsum(d["mPhitTPsiTilde"]))
    Mrf = -(d["mXRefTildePsi"] + np.einsum("kcl,nk->ncl", d["mPsiTildePsi"].reshape(nq, 3, nq), q))
    X = qsum(d["mXRefTildePsiTilde"])
    Mrr = (d["inertia"] + X + X.transpose(0, 2, 1)
           + np.einsum("kcld,nk,nl->ncd", d["mPsiTildePsiTilde"].reshape(nq, 3, nq, 3), q, q))
    T = (0.5 * (m * np.einsum("na,na->n", v, v) + np.einsum("na,nab,nb->n", w, Mrr, w)
                + np.einsum("nk,kl,nl->n", qd, d["massMatrixReduced"], qd))
         + np.einsum("na,nab,nb->n", v, Mtr, w) + np.einsum("na,nab,bk,nk->n", v, A, d["mPhitTPsi"], qd)
         + np.einsum("na,nak,nk->n", w, Mrf, qd))
    com = m * d["centerOfMass"] + q @ d["mPhitTPsi"].T
    U = (0.5 * np.einsum("nk,kl,nl->n", q, d["stiffnessMatrixReduced"], q)
         - (m * r + np.einsum("nab,nb->na", A, com)) @ np.asarray(g, dtype=float))
    return T + U


def _left_out_torque(exu, b, g):
    """Exudyn load user function: (mPhitTPsi q) x A^T g [N m, body axes] of the body ``b``."""
    P, gv = np.asarray(b.data["mPhitTPsi"], dtype=float), np.asarray(g, dtype=float)
    OV, CT = exu.OutputVariableType, exu.ConfigurationType

    def uf(mbs, t, load):
        q = np.asarray(mbs.GetNodeOutput(b.node_modal, OV.Coordinates, CT.Current))
        A = np.asarray(mbs.GetNodeOutput(b.node_rigid, OV.RotationMatrix, CT.Current)).reshape(3, 3)
        return list(np.cross(P @ q, A.T @ gv))

    return uf


def exudyn_solid_run(npz: Path, n: int, L: float, t_end: float, h: float, rho: float, out_step: float,
                     gravity_torque: bool = False) -> dict:
    """The same chain (n = 1: pendulum) in Exudyn: ObjectFFRFreducedOrder bodies (flexsid's loader),
    a MarkerSuperElementRigid on the rigid tie of each end face (its mesh points and weights from
    the export), ObjectJointRevoluteZ joints, gravity as LoadMassProportional; generalized-alpha
    at the fixed step h with Exudyn's default Newton (modified Newton, relative 1e-8, absolute
    1e-10). CPU time of SolveDynamic alone. ``gravity_torque``: add, per body, the gravity torque
    LoadMassProportional leaves out, (mPhitTPsi q) x A^T g in body axes (docs/exports.md), as a
    LoadTorqueVector with a Python user function (a check of the model difference, not for timing)."""
    import exudyn as exu
    import exudyn.itemInterface as eii

    from flexsid.exudyn_body import add_exudyn_body

    c0 = time.process_time()
    g = (0.0, -9.81, 0.0)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    prev = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    OV = exu.OutputVariableType
    bodies, sensors = [], []
    for k in range(n):
        b = add_exudyn_body(mbs, npz, position=(k * L, 0.0, 0.0), gravity=g, name=f"link{k}")
        d = b.data
        labels = [str(s) for s in d["interface_labels"]]
        off = d["tie_offsets"]
        rigid = {}
        for lb in ("root", "tip"):
            i = labels.index(lb)
            nodes, wts = d["tie_nodes"][off[i]:off[i + 1]], d["tie_weights"][off[i]:off[i + 1]]
            rigid[lb] = mbs.AddMarker(eii.MarkerSuperElementRigid(
                bodyNumber=b.body, offset=[0.0, 0.0, 0.0], meshNodeNumbers=[int(j) for j in nodes],
                weightingFactors=[float(x) for x in wts]))
        mbs.AddObject(eii.ObjectJointRevoluteZ(markerNumbers=[prev, rigid["root"]]))
        if gravity_torque:
            mbs.AddLoad(eii.LoadTorqueVector(markerNumber=mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=b.node_rigid)),
                                             loadVector=[0.0, 0.0, 0.0], bodyFixed=True,
                                             loadVectorUserFunction=_left_out_torque(exu, b, g)))
        prev = rigid["tip"]
        bodies.append(b)
        sens = {key: mbs.AddSensor(eii.SensorNode(nodeNumber=b.node_rigid, outputVariableType=var, storeInternal=True,
                                                 writeToFile=False))
                for key, var in (("r", OV.Position), ("v", OV.Velocity), ("A", OV.RotationMatrix),
                                 ("w", OV.AngularVelocityLocal))}
        sens.update({key: mbs.AddSensor(eii.SensorNode(nodeNumber=b.node_modal, outputVariableType=var,
                                                      storeInternal=True, writeToFile=False))
                     for key, var in (("q", OV.Coordinates), ("qd", OV.Coordinates_t))})
        sensors.append(sens)
    tip = mbs.AddSensor(eii.SensorMarker(markerNumber=bodies[-1].markers["tip"], outputVariableType=OV.Position,
                                         storeInternal=True, writeToFile=False))
    mbs.Assemble()
    st = exu.SimulationSettings()
    st.timeIntegration.endTime = t_end
    st.timeIntegration.numberOfSteps = int(round(t_end / h))
    st.timeIntegration.generalizedAlpha.spectralRadius = rho
    st.timeIntegration.verboseMode = 0
    st.solution.file.write = False
    st.solution.sensors.writePeriod = out_step
    c1 = time.process_time()
    console = exu.config.printToConsole
    if gravity_torque:  # Exudyn warns on stdout of the user function's memory allocations
        exu.config.printToConsole = False
    try:
        ok = exu.SolveDynamic(mbs, st, solverType=exu.DynamicSolverType.GeneralizedAlpha, storeSolver=True)
    finally:
        exu.config.printToConsole = console
    cpu = time.process_time() - c1
    it = mbs.sys["dynamicSolver"].it
    data = mbs.GetSensorStoredData(tip)
    energy = 0.0
    for b, sens in zip(bodies, sensors):
        s = {key: mbs.GetSensorStoredData(i)[:, 1:] for key, i in sens.items()}
        energy = energy + exudyn_energy(b.data, s["r"], s["v"], s["A"], s["w"], s["q"], s["qd"], g)
    return {"cpu_s": cpu, "setup_cpu_s": c1 - c0, "ok": bool(ok), "t": float(data[-1, 0]),
            "tip": [float(x) for x in data[-1, 1:4]], "energy": np.atleast_1d(energy),
            "steps": int(st.timeIntegration.numberOfSteps), "step_index_end": int(it.currentStepIndex),
            "newton_iterations": int(it.newtonStepsCount),
            "jacobians": int(it.newtonJacobiCount),
            "use_modified_newton": bool(st.timeIntegration.newton.useModifiedNewton)}


def _median(xs):
    return float(np.median(np.asarray(xs, dtype=float)))


def _dist(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def peer_case(key: str, args, tmp: Path):
    """Yield one JSON record per step of the peer case ``key`` (PEER_CASES): interleaved runs of
    flexsid and Exudyn on the same solid model, medians of the CPU time, a converged reference."""
    name, n, L, nx, tip_forces = PEER_CASES[key]
    t_end = args.t_end if n == 1 else (1.0 if args.chain_t_end is None else args.chain_t_end)
    rho = 0.9 if args.rho is None else args.rho
    steps = [args.step] if args.step is not None else [1e-3, 5e-3]
    print(f"{name}: meshing and reducing", file=sys.stderr, flush=True)
    body = solid_body(name, L, nx, tip_forces, tmp)

    def runs(h: float, te: float):
        out = output_step(te, h)
        sysf = tmp / f"{name}_h{h:g}_t{te:g}.toml"
        sysf.write_text(solid_system(n, L, body["sid"], te, h, rho, out, args.kernel))
        return (lambda: flexsid_solid_run(sysf, args.stiffening),
                lambda: exudyn_solid_run(body["npz"], n, L, te, h, rho, out))

    conv = None
    if args.converged_step:
        print(f"{name}: converged references at h = {args.converged_step:g} s", file=sys.stderr, flush=True)
        f, e = runs(args.converged_step, t_end)
        conv = (f(), e())
        if args.gravity_torque_check:
            conv += (exudyn_solid_run(body["npz"], n, L, t_end, args.converged_step, rho,
                                      output_step(t_end, args.converged_step), gravity_torque=True),)
    for h in steps:
        f, e = runs(h, t_end)
        fw, ew = runs(h, 10 * h)  # untimed warm-up of both (a compiled kernel loads or compiles here)
        fw()
        ew()
        fr, er = [], []
        for r in range(args.repeats):
            print(f"{name}: h = {h:g} s, repeat {r + 1} of {args.repeats}", file=sys.stderr, flush=True)
            fr.append(f())
            er.append(e())
        fs, ex = fr[0], er[0]
        cf, ce = _median([x["cpu_s"] for x in fr]), _median([x["cpu_s"] for x in er])
        rec = {"case": name, "step": h, "t_end": t_end, "spectral_radius": rho, "bodies": n,
               "modes_per_body": body["nq"], "mesh_nodes": body["mesh_nodes"], "mesh_nodes_total": n * body["mesh_nodes"],
               "frequencies_hz": body["frequencies_hz"], "stiffening": bool(args.stiffening),
               "flexsid_cpu_per_simulated_s": cf / fs["t"], "exudyn_cpu_per_simulated_s": ce / ex["t"],
               "ratio": (cf / fs["t"]) / (ce / ex["t"]) if ce > 0 else None,
               "flexsid_newton_iterations_per_step": fs["newton_iterations"] / max(fs["steps"], 1),
               "exudyn_newton_iterations_per_step": ex["newton_iterations"] / max(ex["steps"], 1),
               "exudyn_jacobians_per_step": ex["jacobians"] / max(ex["steps"], 1),
               "flexsid_steps": fs["steps"], "exudyn_steps": ex["steps"], "exudyn_success": ex["ok"],
               "tip_flexsid": fs["tip"], "tip_exudyn": ex["tip"], "tip_distance_m": _dist(fs["tip"], ex["tip"]),
               "energy_start_flexsid_J": float(fs["energy"][0]), "energy_start_exudyn_J": float(ex["energy"][0]),
               "energy_drift_flexsid_J": float(np.ptp(fs["energy"])), "energy_drift_exudyn_J": float(np.ptp(ex["energy"])),
               "repeats": args.repeats, "flexsid_cpu_s": [x["cpu_s"] for x in fr], "exudyn_cpu_s": [x["cpu_s"] for x in er],
               "flexsid_kernel": fs["kernel"],
               "build_cpu_s": {"mesh_and_reduce": body["mesh_and_reduce_cpu_s"], "export": body["export_cpu_s"],
                               "flexsid_setup": _median([x["setup_cpu_s"] for x in fr]),
                               "exudyn_setup": _median([x["setup_cpu_s"] for x in er])},
               "exudyn_settings": {"solver": "SolveDynamic GeneralizedAlpha", "useModifiedNewton": ex["use_modified_newton"],
                                   "newton_relativeTolerance": 1e-8, "newton_absoluteTolerance": 1e-10},
               "flexsid_settings": {"method": "generalized-alpha", "rtol": 1e-6, "atol": 1e-8, "newton_tol": 1.0}}
        if conv is not None:
            rec.update({"converged_step": args.converged_step, "tip_converged_flexsid": conv[0]["tip"],
                        "tip_converged_exudyn": conv[1]["tip"],
                        "converged_tip_distance_m": _dist(conv[0]["tip"], conv[1]["tip"]),
                        "tip_to_converged_flexsid_m": _dist(fs["tip"], conv[0]["tip"]),
                        "tip_to_converged_exudyn_m": _dist(ex["tip"], conv[1]["tip"])})
            if len(conv) > 2:
                rec.update({"tip_converged_exudyn_gravity_torque": conv[2]["tip"],
                            "converged_tip_distance_gravity_torque_m": _dist(conv[0]["tip"], conv[2]["tip"])})
        yield rec


def peer_main(args) -> None:
    if args.peer != "exudyn":
        raise SystemExit(f"--peer: only exudyn, got {args.peer!r}")
    try:
        import exudyn  # noqa: F401
    except ImportError:
        raise SystemExit("--peer exudyn needs Exudyn: pip install exudyn==1.13.6") from None
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    bad = [c for c in cases if c not in PEER_CASES]
    if bad or not cases:
        raise SystemExit(f"--cases: expected a comma list of {', '.join(PEER_CASES)}, got {args.cases!r}")
    with tempfile.TemporaryDirectory() as d:
        for key in cases:
            for rec in peer_case(key, args, Path(d)):
                print(json.dumps(rec), flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=1.0, help="simulated time of the pendulum [s]")
    p.add_argument("--chain-t-end", type=float, default=None,
                   help="simulated time of the chain [s] (default 0.2; with --peer 1.0)")
    p.add_argument("--method", default=None, help="one integrator only (default: generalized-alpha at h = 1 ms "
                   "and 5 ms as Exudyn's anchors, with step control, and Radau rtol 1e-5 for comparison)")
    p.add_argument("--rtol", type=float, default=1e-5)
    p.add_argument("--beta", type=float, default=1e-4, help="stiffness-proportional modal damping [s]")
    p.add_argument("--skip-chain", action="store_true")
    p.add_argument("--step", type=float, default=None, help="generalized-alpha: fixed step [s] (as Exudyn's runs)")
    p.add_argument("--rho", type=float, default=None, help="generalized-alpha: spectral radius at infinity "
                   "(with --peer: default 0.9 in both codes)")
    p.add_argument("--peer", default=None, help="exudyn: the same solid models in flexsid and Exudyn, side by side")
    p.add_argument("--cases", default="pendulum,chain", help="with --peer: comma list of pendulum, chain")
    p.add_argument("--repeats", type=int, default=3, help="with --peer: interleaved runs of each code per step")
    p.add_argument("--converged-step", type=float, default=2.5e-4,
                   help="with --peer: step of the converged reference runs [s]; 0: none")
    p.add_argument("--stiffening", action="store_true", help="with --peer: flexsid with geometric stiffening")
    p.add_argument("--gravity-torque-check", action=argparse.BooleanOptionalAction, default=True,
                   help="with --peer: also the converged Exudyn run with the gravity torque its load leaves out")
    p.add_argument("--kernel", default=None, help="with --peer: the generalized-alpha option kernel "
                   "(e.g. reference, compiled; default: left out, the integrator's default)")
    args = p.parse_args(argv)
    if args.peer is not None:
        return peer_main(args)
    if args.chain_t_end is None:
        args.chain_t_end = 0.2
    if args.method is not None:
        runs = [(args.method, args.step, 1.0)]
    else:
        # Radau on the chain is slow (finite-difference Jacobians of the whole index-1 ODE): a shorter run
        runs = [("generalized-alpha", 1e-3, 1.0), ("generalized-alpha", 5e-3, 1.0), ("generalized-alpha", None, 1.0),
                ("Radau", None, 0.1)]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for method, step, frac in runs:
            a = argparse.Namespace(**{**vars(args), "method": method, "step": step})
            print(json.dumps(run_case("flexible_pendulum", 1, 2.0, args.t_end * max(frac, 0.3), a, tmp)), flush=True)
            if not args.skip_chain:
                print(json.dumps(run_case("chain_10", 10, 0.2, args.chain_t_end * frac, a, tmp)), flush=True)


if __name__ == "__main__":
    main()
