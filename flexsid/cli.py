"""The ``flexsid`` command line: a thin layer that parses, calls the library, prints and writes.

Each sub-command lives in its own module ``flexsid.commands.<name>`` with two functions,
``add_arguments(parser)`` and ``run(args) -> int``, registered in ``COMMANDS`` below.

Exit codes: 0 ok, 1 invalid input or failed check, 2 usage, 3 numerical failure.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import __version__
from .errors import FlexsidError

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("flexsid.commands.demo", "run the main job: FE frequencies vs closed form, the paper's example 1 vs its tables"),
    "modes": ("flexsid.commands.modes", "eigenmodes of a model under a support (JSON, plot, VTU)"),
    "reduce": ("flexsid.commands.reduce", "reduce a model with a mode set to a SID HDF5 file"),
    "info": ("flexsid.commands.info", "readable summary of a SID file"),
    "validate": ("flexsid.commands.validate", "check a SID file's schema and identities"),
    "export": ("flexsid.commands.export", "export a SID file (sid_fem text, vtu)"),
    "run": ("flexsid.commands.run", "run the analyses of a multibody system file"),
    "compare": ("flexsid.commands.compare", "compare mode sets of a model (frequencies, MAC, stresses)"),
    "paper": ("flexsid.commands.paper", "reproduce the paper's examples"),
    "batch": ("flexsid.commands.batch", "run a batch reduction pipeline (local pool or Dask)"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors exit with 2 and one line
        self.print_usage(sys.stderr)
        self.exit(2, f"flexsid: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="flexsid", description="Flexible bodies from FE models: modes, SID files, multibody runs.")
    p.add_argument("--version", action="version", version=f"flexsid {__version__}")
    p.add_argument("--traceback", action="store_true", help="show Python tracebacks of errors (for debugging)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (modname, help_) in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue  # command not built (yet)
            raise
        sp = sub.add_parser(name, help=help_, description=(mod.__doc__ or help_).strip().splitlines()[0])
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except FlexsidError as exc:
        if args.traceback:
            raise
        print(f"flexsid {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"flexsid {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
