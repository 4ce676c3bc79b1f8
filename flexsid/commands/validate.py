"""Check a SID file: its schema (read and validated), its checksum and the identities between its objects."""

from __future__ import annotations

import argparse
import math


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
    p.add_argument("file", help="A SID file (.sid.h5).")
    p.add_argument("--rtol", type=_tolerance, default=1e-8,
                   help="The relative tolerance of the identities, a finite number >= 0 (default 1e-8).")
    p.add_argument("-o", "--output", "--json", dest="output", metavar="OUT.json",
                   help="Also write every check (name, ok, detail) to this JSON file, also when the schema "
                        "refuses the file (--json is the same option).")


def _write(args, rec: dict) -> None:
    from flexsid.atomic import write_json
    from flexsid.console import wrote

    write_json(args.output, rec)
    wrote(args.output, "JSON")


def run(args) -> int:
    from flexsid.errors import InputError
    from flexsid.sid import check_identities, printable
    from flexsid.sid_hdf5 import read_sid_hdf5_checked

    rec = {"file": str(args.file), "rtol": args.rtol}
    # schema errors and hostile content raise InputError: exit 1, one line; a checksum that does
    # not match is reported as a failed check beside the identities
    try:
        sid, checksum_problem = read_sid_hdf5_checked(args.file)
    except InputError as exc:
        if args.output:
            rec.update(ok=False, schema={"ok": False, "detail": str(exc)}, checks=[], identities_hold=0,
                       identities=0)
            _write(args, rec)
        raise
    checks = [("checksum", checksum_problem is None, checksum_problem or "SHA-256 over all datasets and attributes")]
    checks += check_identities(sid, rtol=args.rtol)
    failed = [c for c in checks if not c[1]]
    for name, ok, detail in checks:
        if args.verbose or not ok:
            print(printable(f"{'ok  ' if ok else 'FAIL'}  {name}: {detail}", 2000))
    identities = checks[1:]
    bad = [c for c in identities if not c[1]]
    print(printable(f"{args.file}: schema ok; {'checksum FAILED; ' if checksum_problem else ''}"
                    f"{len(identities) - len(bad)} of {len(identities)} identities hold", 2000))
    if args.output:
        rec.update(ok=not failed, schema={"ok": True, "detail": "read and validated (docs/sid-hdf5.md)"},
                   checks=[{"name": n, "ok": bool(ok), "detail": d} for n, ok, d in checks],
                   identities_hold=len(identities) - len(bad), identities=len(identities),
                   nq=sid.nq, mass_kg=sid.mass)
        _write(args, rec)
    return 1 if failed else 0
