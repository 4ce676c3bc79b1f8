"""The ``flexsid`` command line: a thin layer that parses, calls the library, prints and writes.

Each sub-command lives in its own module ``flexsid.commands.<name>`` with two functions,
``add_arguments(parser)`` and ``run(args) -> int``, registered in ``COMMANDS`` below.

Exit codes: 0 ok, 1 invalid input or failed check, 2 usage, 3 numerical failure, 130 Ctrl-C,
143 SIGTERM, 129 SIGHUP. Every error ends in one line on stderr, never a traceback (unless
``--traceback``): flexsid errors, and also out of memory, too deep recursion, overflow and any
``OSError``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading

from . import __version__
from .console import configure
from .errors import FlexsidError

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("flexsid.commands.demo", "Run the main job: FE frequencies against closed forms, the paper's example 1 against its tables."),
    "modes": ("flexsid.commands.modes", "Compute the eigenmodes of a model under a support (JSON, plot, VTU)."),
    "reduce": ("flexsid.commands.reduce", "Reduce a model with a mode set to a SID file (HDF5)."),
    "info": ("flexsid.commands.info", "Print a readable summary of a SID file, with units and frames."),
    "validate": ("flexsid.commands.validate", "Check a SID file's schema, checksum and identities."),
    "export": ("flexsid.commands.export", "Export a SID or a reduced model to another format (SID_FEM, HDF5, VTU, other multibody codes), --check reads it back."),
    "run": ("flexsid.commands.run", "Run the analyses of a multibody system file."),
    "import": ("flexsid.commands.import_deck", "Write a model file for another FE code's deck (its node sets as named nodes)."),
    "campbell": ("flexsid.commands.campbell", "Campbell diagram: a modal analysis over a parameter sweep (PNG, CSV)."),
    "compare": ("flexsid.commands.compare", "Compare mode sets of a model (frequencies, MAC, internal forces)."),
    "paper": ("flexsid.commands.paper", "Reproduce the paper's examples (example1, example2)."),
    "batch": ("flexsid.commands.batch", "Run a batch reduction pipeline (local process pool or Dask)."),
}


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that cleanup (temporary files, finished work) runs."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


_handled: dict = {"pid": None, "signum": None}


def _on_signal(signum, frame):
    if os.getpid() != _handled["pid"]:  # a forked child: behave as without the handler
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    signal.signal(signum, signal.SIG_DFL)  # a second signal ends the process at once
    _handled["signum"] = signum
    raise Terminated(signum)


def install_signal_handlers() -> dict:
    """Make SIGTERM and SIGHUP raise :class:`Terminated` in this process (main thread only).

    Returns the previous handlers, for :func:`restore_signal_handlers`.
    """
    previous = {}
    if threading.current_thread() is not threading.main_thread():
        return previous
    _handled.update(pid=os.getpid(), signum=None)
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:  # nohup stays nohup
            previous[sig] = signal.signal(sig, _on_signal)
    return previous


def restore_signal_handlers(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, MemoryError):
        from .limits import ENV_MEMORY

        return (f"out of memory; the input asks for more than this machine has (set {ENV_MEMORY}, "
                f"e.g. {ENV_MEMORY}=2G, to have such inputs refused before they allocate)")
    if isinstance(exc, RecursionError):
        return "input nested too deeply (recursion limit reached)"
    if isinstance(exc, OverflowError):
        return f"number out of range: {exc}"
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc) or type(exc).__name__
        name = exc.filename if exc.filename is not None else ""
        return f"{name}: {reason}" if name else reason
    return f"{type(exc).__name__}: {exc}"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors exit with 2 and one line
        self.print_usage(sys.stderr)
        self.exit(2, f"flexsid: error: {message}\n")


def global_flags(parser: argparse.ArgumentParser, suppress: bool) -> None:
    """The flags every command takes, before or after the command's name (``-q``, ``-v``,
    ``--traceback``). On sub-commands their defaults are suppressed, so that a flag given before the
    command's name is not reset by the sub-command's parser."""
    d = {"default": argparse.SUPPRESS} if suppress else {}
    g = parser.add_argument_group("output (any position on the line)")
    g.add_argument("-q", "--quiet", action="store_true",
                   help="Print only results and errors: no progress bars, notes, warnings or 'wrote' lines.", **d)
    g.add_argument("-v", "--verbose", action="count",
                   help="Say more (notes of the library, passing checks); -vv adds debug lines.", **d)
    g.add_argument("--traceback", action="store_true",
                   help="Show Python tracebacks of errors (for debugging).", **d)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="flexsid", description="Flexible bodies from FE models: modes, SID files, multibody runs.",
                epilog="Run 'flexsid COMMAND --help' for the options of one command. Exit codes: 0 ok, "
                       "1 invalid input or failed check, 2 usage, 3 numerical failure.")
    p.add_argument("-V", "--version", action="version", version=f"flexsid {__version__}",
                   help="Print flexsid's version and exit.")
    global_flags(p, suppress=False)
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
        if not any("--quiet" in a.option_strings for a in sp._actions):
            global_flags(sp, suppress=True)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    args.quiet = bool(getattr(args, "quiet", False))
    args.verbose = int(getattr(args, "verbose", 0) or 0)
    args.traceback = bool(getattr(args, "traceback", False))
    if args.quiet and args.verbose:
        parser.error("-q/--quiet and -v/--verbose exclude each other")
    configure(-1 if args.quiet else args.verbose)
    previous = install_signal_handlers()
    try:
        return _run(args)
    finally:
        restore_signal_handlers(previous)


OUTPUT_ARGS = ("output", "json", "csv", "plot", "vtu", "doc")  # argument names that name files the command writes


def _data_to_stdout(args) -> bool:
    """Whether a file the command writes is standard output itself (``-o /dev/stdout``): then the
    command's report goes to stderr, so that stdout carries the data alone."""
    from .console import _is_stdout

    return any(isinstance(getattr(args, k, None), str) and _is_stdout(getattr(args, k)) for k in OUTPUT_ARGS)


def _run(args) -> int:
    import contextlib

    try:
        with contextlib.redirect_stdout(sys.stderr) if _data_to_stdout(args) else contextlib.nullcontext():
            rc = int(args._run(args) or 0)
        if _handled.get("signum"):  # the command caught the signal and kept its finished work
            return _report_signal(args)
        return rc
    except FlexsidError as exc:
        if args.traceback:
            raise
        print(f"flexsid {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Terminated:
        return _report_signal(args)
    except KeyboardInterrupt:
        print(f"flexsid {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except (MemoryError, RecursionError, OverflowError, OSError) as exc:
        if args.traceback:
            raise
        print(f"flexsid {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1


def _report_signal(args) -> int:
    signum = _handled.get("signum") or signal.SIGTERM
    print(f"flexsid {args.command}: terminated by {signal.Signals(signum).name}; finished work kept, "
          "no partial files", file=sys.stderr)
    return 128 + int(signum)


if __name__ == "__main__":
    sys.exit(main())
