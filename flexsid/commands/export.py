"""Export a flexible body to another format: SID_FEM text, HDF5, VTU, and the files of other
multibody codes (the formats of the registry :func:`flexsid.sid.formats` that can be written).

``flexsid export SID --format NAME -o OUT`` converts a SID file of any readable format;
``flexsid export MODEL --modeset NAME --format NAME -o OUT`` reduces a model first (in memory, as
``flexsid reduce`` does) and hands the format the FE model too where it carries FE matrices.
``--check`` reads the written file back with the format's reader and compares every quantity the
format carries with the SID (:mod:`flexsid.export_check`), printing the table; exit 1 where one
differs beyond the tolerance."""

from __future__ import annotations

import warnings
from pathlib import Path

from flexsid.console import wrote
from flexsid.errors import InputError, UsageError
from flexsid.sid import formats, read

LABELS = {"hdf5": "SID", "sid_fem": "SID_FEM text", "vtu": "VTU"}  # the 'wrote' line of each format
MODEL_SUFFIXES = (".toml",)


def writable() -> list[str]:
    """The names of the formats that can be written (``--format`` choices)."""
    return [name for name, f in formats().items() if f.writer is not None]


def add_arguments(p):
    p.add_argument("file", metavar="MODEL_OR_SID",
                   help="A SID file (.sid.h5, .SID_FEM, .fem or a format of the registry, by suffix), or a model "
                        "file (TOML) or shipped model name with --modeset.")
    p.add_argument("--format", required=True, choices=writable(),
                   help="The format: " + "; ".join(f"{n}: {f.description}" if f.description else n
                                                   for n, f in formats().items() if f.writer is not None) + ".")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="The file to write.")
    p.add_argument("--modeset", metavar="NAME_OR_FILE",
                   help="With a model: the mode set to reduce it with (a file, or a name in data/modesets).")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="With a model: override a model field (repeatable), as flexsid reduce does.")
    p.add_argument("--check", action="store_true",
                   help="Read the written file back and compare every quantity the format carries with the SID "
                        "(mass, centre of mass, inertia, modal mass and stiffness, frequencies, node shapes, ...).")
    p.add_argument("--tolerance", type=float, default=None, metavar="REL",
                   help="The relative tolerance of --check (default 1e-9).")


def is_model_input(name: str) -> bool:
    """Whether the input names a model (a .toml file or a shipped model) rather than a SID file."""
    from flexsid.paths import resolve_data_file

    if Path(name).suffix.lower() in MODEL_SUFFIXES:
        return True
    if Path(name).exists():
        return False
    try:
        resolve_data_file(name, "models")
    except (InputError, OSError, ValueError):
        return False
    return True


def _reduce(args):
    """The model and its SID (in memory) for a model input."""
    from flexsid.commands.reduce import _overrides
    from preprocess.model_file import load_model
    from reducer.basis import BasisWarning
    from reducer.modeset import check_against_model, load_modeset
    from reducer.reduce import reduce

    if not args.modeset:
        raise UsageError(f"{args.file}: is a model; export needs --modeset NAME_OR_FILE to reduce it "
                         "(or give a SID file)")
    overrides = _overrides(args.param)
    modeset = load_modeset(args.modeset)
    model = load_model(args.file, overrides or None)
    if overrides:
        model.meta["overrides"] = overrides
    check_against_model(modeset, model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BasisWarning)
        sid = reduce(model, modeset)
    return model, sid


def run(args) -> int:
    from flexsid.sid import format_for

    fmt = format_for(args.output, args.format, "writer")
    if args.check and fmt.reader is None:  # refused before anything is written
        raise UsageError(f"--check: the format {fmt.name} has no reader in flexsid; a {fmt.name} file cannot be "
                         "read back")
    if args.tolerance is not None and not (args.tolerance > 0 and args.tolerance < 1):
        raise UsageError(f"--tolerance: expected a relative tolerance in (0, 1), got {args.tolerance}")
    model = None
    if is_model_input(args.file):
        model, sid = _reduce(args)
    else:
        if args.modeset or args.param:
            raise UsageError(f"{args.file}: is a SID file; --modeset and --param apply to a model input only")
        sid = read(args.file)
    try:
        if model is not None and fmt.model_writer is not None:
            fmt.model_writer(sid, model, args.output)
        else:
            fmt.writer(sid, args.output)
    except InputError as exc:
        if exc.file is not None:
            raise
        raise InputError(exc.message, file=args.file, field=exc.field) from None  # name the body refused
    print(f"{args.output}: {args.format} of {args.file} ({sid.nq} modes, {len(sid.frames)} nodes)")
    wrote(args.output, LABELS.get(args.format, args.format))
    if not args.check:
        return 0
    return _check(sid, fmt, args)


def _check(sid, fmt, args) -> int:
    from flexsid.export_check import DEFAULT_TOLERANCE, compare, table

    tol = DEFAULT_TOLERANCE if args.tolerance is None else float(args.tolerance)
    back = fmt.reader(args.output)
    rows = compare(sid, back, fmt, tol)
    print(f"check: {args.output} read back as {fmt.name} and compared with the SID (relative to each quantity's "
          f"largest entry, tolerance {tol:.0e})")
    print(table(rows, tol))
    bad = [r.quantity for r in rows if r.ok is False]
    if bad:
        print(f"check FAILED: {', '.join(bad)}")
        return 1
    print(f"check passed: {sum(r.ok is True for r in rows)} quantities agree, "
          f"{sum(r.ok is None for r in rows)} not carried")
    return 0
