"""Eigenmodes of a model under a support: frequencies, mode kinds, JSON, plot (paper Fig. 5 style), VTU."""

from __future__ import annotations

import math
import time

from flexsid.atomic import write_json
from flexsid.errors import UsageError
from flexsid.limits import check_count, check_memory

BCS = ("free", "cantilever", "simply-supported", "pinned")


def add_arguments(p):
    p.add_argument("model", help="model file (TOML) or the name of a shipped model (data/models)")
    p.add_argument("--bc", required=True, choices=BCS, help="support (frame) of the eigenproblem")
    p.add_argument("--count", type=int, default=None, help="number of elastic modes (lowest first)")
    p.add_argument("--fmax", type=float, default=None, help="all elastic modes below this frequency [Hz]")
    p.add_argument("--root", default=None, help="named node held at the root (default: smallest x)")
    p.add_argument("--tip", default=None, help="named node held laterally for simply-supported (default: largest x)")
    p.add_argument("--json", metavar="OUT", help="write every number to this JSON file")
    p.add_argument("--plot", metavar="PNG", help="plot the mode shapes (axial dotted, lateral solid)")
    p.add_argument("--vtu", metavar="OUT", help="write the mode shapes as point fields of a VTU file")


def run(args) -> int:
    from preprocess.eigen import solve_modes
    from preprocess.model_file import load_model
    from preprocess.supports import make_support

    if args.count is None and args.fmax is None:
        args.count = 6
    if args.count is not None and args.count < 1:
        raise UsageError(f"--count must be >= 1, got {args.count}")
    if args.fmax is not None and not 0 < args.fmax < math.inf:
        raise UsageError(f"--fmax must be a finite frequency > 0 [Hz], got {args.fmax}")
    if args.count is not None:
        check_count(args.count, "modes", field="--count")
    t0 = time.perf_counter()
    model = load_model(args.model)
    if args.count is not None:
        if args.count > model.ndof:
            raise UsageError(f"--count asks for {args.count} modes, but {model.name} has only {model.ndof} DOFs")
        # the solver holds a few blocks of (ndof x count) float64 vectors
        check_memory(6 * 8.0 * model.ndof * args.count, f"{args.count} mode shapes of {model.ndof} DOFs",
                     field="--count")
    support = make_support(model, args.bc, root=args.root, tip=args.tip)
    for label, _ in support.holds:
        model.node(label, field="--root/--tip")
    modes = solve_modes(model, support, count=args.count, fmax=args.fmax)
    wall = time.perf_counter() - t0

    print(f"{model.name}: {model.family}, {model.ndof} DOFs, mass {model.mass:.6g} kg")
    print(f"support {support.describe()}; rigid modes removed: {', '.join(modes.rigid_names) or 'none'}")
    print(f"{'mode':>4}  {'f [Hz]':>14}  kind")
    for i, (f, k) in enumerate(zip(modes.frequencies_hz, modes.kinds), start=1):
        print(f"{i:>4}  {f:14.6f}  {k}")
    labels = [f"mode {i + 1}: {f:.4g} Hz ({k})" for i, (f, k) in enumerate(zip(modes.frequencies_hz, modes.kinds))]
    if args.json:
        out = {
            "model": model.summary(),
            "model_file": model.source,
            "bc": args.bc,
            **modes.to_dict(),
            "solver": modes.info,
            "wall_time_s": wall,
        }
        write_json(args.json, out)
    if args.plot:
        from preprocess.plots import plot_mode_shapes

        plot_mode_shapes(model, modes.shapes, labels, args.plot, title=f"{model.name}, {args.bc}")
    if args.vtu:
        from preprocess.vtu import write_fields_vtu

        names = [f"mode_{i + 1}" for i in range(modes.count)]
        write_fields_vtu(model, modes.shapes, names, args.vtu,
                         field_data={"frequencies_hz": modes.frequencies_hz.reshape(1, -1)})
    return 0
