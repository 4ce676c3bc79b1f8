"""Check a SID file of any readable format: its schema (read and validated), its checksum (where the
format has one: SID_FEM text has none) and the identities between its objects."""

from __future__ import annotations

import argparse
import math

from flexsid.atomic import write_json
from flexsid.console import wrote
from flexsid.errors import InputError
from flexsid.sid import check_identities, format_for, printable, read_checked


def _tolerance(text: str) -> float:
    """A relative tolerance: a finite number >= 0 (argparse type; anything else is a usage error)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def add_arguments(p):
    p.add_argument("file", help="A SID file (.sid.h5, .SID_FEM or a format of the registry, by suffix).")
    p.add_argument("--rtol", type=_tolerance, default=1e-8,
                   help="The relative tolerance of the identities, a finite number >= 0 (default 1e-8).")
    p.add_argument("-o", "--output", "--json", dest="output", metavar="OUT.json",
                   help="Also write every check (name, ok, detail) to this JSON file, also when the schema "
                        "refuses the file (--json is the same option).")


def _write(args, rec: dict) -> None:
    write_json(args.output, rec)
    wrote(args.output, "JSON")


def run(args) -> int:
    rec = {"file": str(args.file), "format": None, "rtol": args.rtol}
    # schema errors and hostile content raise InputError: exit 1, one line; a checksum that does
    # not match is reported as a failed check beside the identities
    try:
        rec["format"] = format_for(args.file).name
        sid, checksum_problem, fmt = read_checked(args.file)
    except InputError as exc:
        if args.output:
            rec.update(ok=False, schema={"ok": False, "detail": str(exc)}, checks=[], identities_hold=0,
                       identities=0)
            _write(args, rec)
        raise
    identities = check_identities(sid, rtol=args.rtol)
    checks = list(identities)
    if fmt.checksum is not None:  # a format without a checksum has no check to pass or fail
        checks.insert(0, ("checksum", checksum_problem is None, checksum_problem or fmt.checksum))
    failed = [c for c in checks if not c[1]]
    for name, ok, detail in checks:
        if args.verbose or not ok:
            print(printable(f"{'ok  ' if ok else 'FAIL'}  {name}: {detail}", 2000))
    bad = [c for c in identities if not c[1]]
    seal = f"no checksum ({fmt.name}); " if fmt.checksum is None else "checksum FAILED; " if checksum_problem else ""
    print(printable(f"{args.file}: schema ok; {seal}"
                    f"{len(identities) - len(bad)} of {len(identities)} identities hold", 2000))
    if args.output:
        doc = "docs/sid-hdf5.md" if fmt.name == "hdf5" else "docs/sid-formats.md"
        rec.update(ok=not failed, schema={"ok": True, "detail": f"read and validated ({doc})"},
                   checks=[{"name": n, "ok": bool(ok), "detail": d} for n, ok, d in checks],
                   identities_hold=len(identities) - len(bad), identities=len(identities),
                   nq=sid.nq, mass_kg=sid.mass)
        _write(args, rec)
    return 1 if failed else 0
