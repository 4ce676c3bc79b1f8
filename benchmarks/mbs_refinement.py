"""Step refinement of flexsid's generalized-alpha on the flexible pendulum of mbs_speed.py.

The pendulum: 2 m x 0.02 m x 0.02 m (E 7e10 Pa, rho 8400 kg/m^3) pinned at one end (revolute about
z), released from rest along x under gravity -9.81 m/s^2 along y. ``--model frame``: the frame1d beam
of mbs_speed.py (20 elements, mode set clamped8: 1 axial + 7 in-plane bending modes clamped at the
pivot); ``--model solid``: the hexahedron20 beam of ``mbs_speed.py --peer exudyn`` (20 bricks, rigid
end ties, the 8 lowest eigenmodes clamped at the pivot). Undamped (``--beta`` adds stiffness-
proportional modal damping to the frame model), with and without geometric stiffening (the system
file's ``geometric_stiffening``), generalized-alpha at the fixed steps ``--steps``, spectral radius
``--rho``. One JSON line per run: stiffening, h, the tip at t_end, its distance to the next finer run
d(h), the observed order from d(h) and d(h'), h' the next finer step (for a step ratio r = h / h':
log(d(h) / d(h')) / log r where the ratios are equal; else the p solving d(h) / d(h') = r^p (1 -
r^-p) / (1 - r'^-p), r' the next ratio), energy drift (max - min of the total energy at the
samples), Newton iterations per step, the failure (the IntegrationFailed message) or null, CPU time
of the integration (after an untimed warm-up run of 10 steps); then one summary line per stiffening: monotone (d falls with every refinement), monotone_to_finest
(the distance to the finest run falls with every refinement),
orders, failures.

    python benchmarks/mbs_refinement.py [--model frame|solid] [--steps 5e-3,2e-3,...] [--rho 0.9]
        [--t-end 1.0] [--stiffening on,off] [--beta 0] [--kernel reference]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import mbs_speed  # noqa: E402

STEPS = (5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
TIP_OUTPUT = '\n[[outputs]]\nname = "tip"\ntype = "position"\nmarker = "link0.tip"\n'


def build_model(model: str, tmp: Path) -> dict:
    """The pendulum's SID in ``tmp``: {"sid": path, "nq": modes, "mesh_nodes": points or None}."""
    if model == "solid":
        name, _, L, nx, tip_forces = mbs_speed.PEER_CASES["pendulum"]
        b = mbs_speed.solid_body(name, L, nx, tip_forces, tmp)
        return {"sid": b["sid"], "nq": b["nq"], "mesh_nodes": b["mesh_nodes"]}
    from preprocess.model_file import load_model
    from reducer.reduce import reduce_to_file

    (tmp / "frame.toml").write_text(mbs_speed.MODEL.format(L=2.0, ne=20))
    (tmp / "clamped8.toml").write_text(mbs_speed.MODESET)
    sid = reduce_to_file(load_model(str(tmp / "frame.toml")), tmp / "clamped8.toml", tmp / "frame.sid.h5", fields=False)
    return {"sid": tmp / "frame.sid.h5", "nq": sid.nq, "mesh_nodes": None}


def system_text(model: str, sid: Path, h: float, args) -> str:
    out = mbs_speed.output_step(args.t_end, h)
    if model == "solid":
        return mbs_speed.solid_system(1, 2.0, sid, args.t_end, h, args.rho, out, args.kernel)
    text = mbs_speed.chain_system(1, 2.0, str(sid), "generalized-alpha", 1e-6, args.t_end, args.beta, h, args.rho)
    text = text.replace(f"output_step = {args.t_end / 10}", f"output_step = {out!r}")
    if args.kernel is not None:
        text += f'kernel = "{args.kernel}"\n'
    return text + TIP_OUTPUT


def one_run(sysfile: Path, stiffening: bool) -> dict:
    """mbs_speed.flexsid_solid_run, or the failure's message and how far the run got."""
    from flexsid.errors import FlexsidError

    try:
        r = mbs_speed.flexsid_solid_run(sysfile, stiffening)
        r["failure"] = None
        return r
    except FlexsidError as exc:
        part = getattr(exc, "partial", None)
        t = float(part.t[-1]) if part is not None and len(part.t) else None
        return {"failure": str(exc), "t": t, "tip": None, "energy": np.zeros(1), "cpu_s": None,
                "steps": 0, "newton_iterations": 0, "kernel": None}


def observed_order(d0: float, d1: float, r0: float, r1: float) -> float | None:
    """The p of d0 / d1 = r0^p (1 - r0^-p) / (1 - r1^-p) (module docstring); None where undefined."""
    if not (d0 > 0 and d1 > 0) or not (math.isfinite(d0) and math.isfinite(d1)):
        return None
    if abs(r0 - r1) < 1e-9 * r0:
        return math.log(d0 / d1) / math.log(r0)

    def f(p):
        return p * math.log(r0) + math.log((1 - r0 ** -p) / (1 - r1 ** -p)) - math.log(d0 / d1)

    lo, hi = 1e-3, 12.0
    if f(lo) * f(hi) > 0:
        return None
    for _ in range(200):  # bisection: f is monotone in p here
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def study(args, built: dict, tmp: Path, stiffening: bool):
    """Runs coarse to fine; yields one record per step, then the summary."""
    runs = []
    for h in args.steps:
        f = tmp / f"pend_h{h:g}_{int(stiffening)}.toml"
        f.write_text(system_text(args.model, built["sid"], h, args))
        print(f"stiffening {stiffening}: h = {h:g} s", file=sys.stderr, flush=True)
        runs.append((h, one_run(f, stiffening)))
    tips = [np.asarray(r["tip"][:2]) if r["tip"] is not None else None for _, r in runs]
    d = [float(np.linalg.norm(tips[i] - tips[i + 1])) if i + 1 < len(runs) and tips[i] is not None
         and tips[i + 1] is not None else None for i in range(len(runs))]
    ratios = [runs[i][0] / runs[i + 1][0] if i + 1 < len(runs) else None for i in range(len(runs))]
    orders = [observed_order(d[i], d[i + 1], ratios[i], ratios[i + 1])
              if i + 2 < len(runs) and d[i] is not None and d[i + 1] is not None else None for i in range(len(runs))]
    finest = tips[-1]
    for i, (h, r) in enumerate(runs):
        yield {"model": args.model, "stiffening": stiffening, "h": h, "t_end": args.t_end, "spectral_radius": args.rho,
               "modes": built["nq"], "mesh_nodes": built["mesh_nodes"],
               "tip_x": None if tips[i] is None else float(tips[i][0]),
               "tip_y": None if tips[i] is None else float(tips[i][1]),
               "d_next_finer_m": d[i], "step_ratio": ratios[i], "observed_order": orders[i],
               "distance_to_finest_m": None if tips[i] is None or finest is None else float(np.linalg.norm(tips[i] - finest)),
               "energy_drift_J": float(np.ptp(r["energy"])) if r["failure"] is None else None,
               "newton_iterations_per_step": r["newton_iterations"] / r["steps"] if r["steps"] else None,
               "failure": r["failure"], "t_reached": r["t"], "cpu_s": r["cpu_s"], "kernel": r["kernel"]}
    ds = [x for x in d if x is not None]
    # the error against the finest run, which a crossing of two coarse runs (d small by chance) does not hide
    ef = [float(np.linalg.norm(tips[i] - finest)) for i in range(len(runs) - 1)
          if tips[i] is not None and finest is not None]
    yield {"summary": True, "model": args.model, "stiffening": stiffening, "steps": list(args.steps),
           "monotone": bool(len(ds) == len(runs) - 1 and all(a > b for a, b in zip(ds, ds[1:]))),
           "monotone_to_finest": bool(len(ef) == len(runs) - 1 and all(a > b for a, b in zip(ef, ef[1:]))),
           "distance_to_finest_m": ef,
           "d_next_finer_m": d[:-1], "orders": orders[:-2],
           "failures": [{"h": h, "failure": r["failure"]} for h, r in runs if r["failure"] is not None]}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", choices=("frame", "solid"), default="frame")
    p.add_argument("--steps", default=",".join(f"{h:g}" for h in STEPS), help="fixed steps [s], coarse to fine")
    p.add_argument("--rho", type=float, default=0.9, help="spectral radius at infinity")
    p.add_argument("--t-end", type=float, default=1.0, help="simulated time [s]")
    p.add_argument("--stiffening", default="on,off", help="comma list of on, off")
    p.add_argument("--beta", type=float, default=0.0, help="frame model: stiffness-proportional modal damping [s]")
    p.add_argument("--kernel", default=None, help="the generalized-alpha option kernel (default: left out)")
    args = p.parse_args(argv)
    try:
        args.steps = sorted((float(s) for s in args.steps.split(",") if s.strip()), reverse=True)
        stiff = [{"on": True, "off": False}[s.strip()] for s in args.stiffening.split(",") if s.strip()]
    except (ValueError, KeyError):
        raise SystemExit(f"--steps: comma list of steps [s]; --stiffening: on, off; got {args.steps!r}, "
                         f"{args.stiffening!r}") from None
    if not args.steps or not stiff:
        raise SystemExit("--steps and --stiffening must name at least one value")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        built = build_model(args.model, tmp)
        for s in stiff:  # untimed warm-up, 10 steps (a compiled kernel loads or compiles here)
            warm = tmp / f"warm_{int(s)}.toml"
            h = args.steps[0]
            warm.write_text(system_text(args.model, built["sid"], h, argparse.Namespace(**{**vars(args), "t_end": 10 * h})))
            one_run(warm, s)
        for s in stiff:
            for rec in study(args, built, tmp, s):
                print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
