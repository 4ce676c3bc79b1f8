"""Reduce a model with a mode set to the SID of the body, written as HDF5."""

from __future__ import annotations

import json
import time
import warnings

from flexsid.errors import UsageError


def add_arguments(p):
    p.add_argument("model", help="A model file (TOML) or the name of a shipped model (data/models).")
    p.add_argument("--modeset", required=True, metavar="NAME_OR_FILE",
                   help="A mode-set file, or a name in data/modesets (C1..C7, T2, T7, B2, B7, B8, ...).")
    p.add_argument("-o", "--output", required=True, metavar="OUT.sid.h5", help="The SID file to write: HDF5 (OUT.sid.h5), or the format its suffix names "
                        "(.sid_fem: SID_FEM text, .vtu: mode shapes for ParaView).")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="Override a model field, e.g. discretisation.elements=80 (repeatable).")
    p.add_argument("--no-fields", action="store_true", help="Leave the mesh and full-field shapes out of the SID.")


def _overrides(items: list[str]) -> dict:
    out = {}
    for it in items:
        if "=" not in it:
            raise UsageError(f"--param needs KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        if len(v) > 10_000:
            raise UsageError(f"--param {k.strip()[:40]}: the value has {len(v)} characters, more than 10000")
        try:
            out[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            out[k.strip()] = v
        except (ValueError, RecursionError):  # integers beyond Python's digit limit, deep nesting
            raise UsageError(f"--param {k.strip()[:40]}: the value is not a usable number or JSON value") from None
    return out


def run(args) -> int:
    from flexsid.commands._stages import Stages
    from flexsid.console import wrote
    from flexsid.sid import printable
    from preprocess.interface import ties_lines
    from preprocess.model_file import load_model
    from reducer.basis import BasisWarning
    from reducer.modeset import check_against_model, load_modeset
    from reducer.reduce import STAGES, reduce_to_file

    t0 = time.perf_counter()
    overrides = _overrides(args.param)
    modeset = load_modeset(args.modeset)
    with Stages(("assembly", *STAGES), "reduce") as stages:
        stages("assembly")
        model = load_model(args.model, overrides or None)
        if overrides:
            model.meta["overrides"] = overrides
        check_against_model(modeset, model)
        with warnings.catch_warnings():  # the reducer's warnings are printed below as notes, one line each
            warnings.simplefilter("ignore", BasisWarning)
            sid = reduce_to_file(model, modeset, args.output, fields=not args.no_fields, stage=stages)
    wall = time.perf_counter() - t0
    f = ", ".join(f"{x:.4g}" for x in sid.frequencies_hz)
    print(f"{args.output}: {sid.provenance['modeset_name']} on {model.name}, {sid.frame_type} frame, "
          f"{sid.nq} elastic coordinates, mass {sid.mass:.6g} kg ({wall:.2f} s)")
    print(f"  frequencies of the columns [Hz]: {f}")
    print(f"  mode kinds: {sid.conventions.get('mode_kinds', '?')}")
    if sid.provenance.get("mesh_file"):
        print(f"  mesh file: {printable(sid.provenance['mesh_file'], 400)} "
              f"(sha256 {sid.provenance.get('mesh_sha256', '?')})")
    for line in ties_lines(json.loads(sid.provenance.get("interface_ties", "[]"))):
        print(f"  {printable(line, 400)}")
    for note in json.loads(sid.provenance.get("notes", "[]")):
        print(f"  note: {note}")
    wrote(args.output, "SID")
    return 0
