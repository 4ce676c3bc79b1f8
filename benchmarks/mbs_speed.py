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

    python benchmarks/mbs_speed.py [--t-end 1.0] [--chain-t-end 0.2] [--method M] [--step H] [--rtol 1e-5]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=1.0, help="simulated time of the pendulum [s]")
    p.add_argument("--chain-t-end", type=float, default=0.2, help="simulated time of the chain [s]")
    p.add_argument("--method", default=None, help="one integrator only (default: generalized-alpha at h = 1 ms "
                   "and 5 ms as Exudyn's anchors, with step control, and Radau rtol 1e-5 for comparison)")
    p.add_argument("--rtol", type=float, default=1e-5)
    p.add_argument("--beta", type=float, default=1e-4, help="stiffness-proportional modal damping [s]")
    p.add_argument("--skip-chain", action="store_true")
    p.add_argument("--step", type=float, default=None, help="generalized-alpha: fixed step [s] (as Exudyn's runs)")
    p.add_argument("--rho", type=float, default=None, help="generalized-alpha: spectral radius at infinity")
    args = p.parse_args(argv)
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
