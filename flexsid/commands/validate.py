"""Check a SID file: its schema (read and validated) and the identities between its objects."""

from __future__ import annotations


def add_arguments(p):
    p.add_argument("file", help="a SID file (.sid.h5)")
    p.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance of the identities (default 1e-8)")
    p.add_argument("-v", "--verbose", action="store_true", help="list the checks that pass too")


def run(args) -> int:
    from flexsid.sid import check_identities, read_sid_hdf5

    sid = read_sid_hdf5(args.file)  # schema errors raise InputError: exit 1, one line
    checks = check_identities(sid, rtol=args.rtol)
    failed = [c for c in checks if not c[1]]
    for name, ok, detail in checks:
        if args.verbose or not ok:
            print(f"{'ok  ' if ok else 'FAIL'}  {name}: {detail}")
    print(f"{args.file}: schema ok; {len(checks) - len(failed)} of {len(checks)} identities hold")
    return 1 if failed else 0
