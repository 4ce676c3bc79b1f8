"""Export a SID file: SIMPACK-style .SID_FEM text, or the mode shapes as VTU."""

from __future__ import annotations

FORMATS = ("sid_fem", "vtu")


def add_arguments(p):
    p.add_argument("file", help="A SID file (.sid.h5).")
    p.add_argument("--format", required=True, choices=FORMATS,
                   help="The format: sid_fem (SIMPACK-style text) or vtu (the mode shapes as point fields).")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="The file to write.")


def run(args) -> int:
    from flexsid.console import wrote
    from flexsid.sid import read_sid_hdf5

    sid = read_sid_hdf5(args.file)
    if args.format == "sid_fem":
        from reducer.sid_fem import write_sid_fem

        write_sid_fem(sid, args.output)
    else:
        from reducer.vtu import write_sid_vtu

        write_sid_vtu(sid, args.output, source=args.file)
    print(f"{args.output}: {args.format} of {args.file} ({sid.nq} modes, {len(sid.frames)} nodes)")
    wrote(args.output, "SID_FEM text" if args.format == "sid_fem" else "VTU")
    return 0
