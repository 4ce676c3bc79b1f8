"""Export a SID file of any readable format to SID_FEM text, VTU (the mode shapes) or HDF5.

The formats are those of the registry :func:`flexsid.sid.formats` that can be written."""

from __future__ import annotations

from flexsid.console import wrote
from flexsid.errors import InputError
from flexsid.sid import formats, read, write

LABELS = {"hdf5": "SID", "sid_fem": "SID_FEM text", "vtu": "VTU"}  # the 'wrote' line of each format


def writable() -> list[str]:
    """The names of the formats that can be written (``--format`` choices)."""
    return [name for name, f in formats().items() if f.writer is not None]


def add_arguments(p):
    p.add_argument("file", help="A SID file (.sid.h5, .SID_FEM or a format of the registry, by suffix).")
    p.add_argument("--format", required=True, choices=writable(),
                   help="The format: sid_fem (SIMPACK-style text), vtu (the mode shapes as point fields) or "
                        "hdf5 (the SID file of flexsid).")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="The file to write.")


def run(args) -> int:
    sid = read(args.file)
    try:
        write(sid, args.output, args.format)
    except InputError as exc:
        if exc.file is not None:
            raise
        raise InputError(exc.message, file=args.file, field=exc.field) from None  # name the SID refused
    print(f"{args.output}: {args.format} of {args.file} ({sid.nq} modes, {len(sid.frames)} nodes)")
    wrote(args.output, LABELS.get(args.format, args.format))
    return 0
