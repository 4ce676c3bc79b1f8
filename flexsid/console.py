"""What the command line tells its user besides the results: progress bars, notes, warnings, the paths
it wrote, at the verbosity the user chose (``-q`` quiet, default, ``-v`` verbose, ``-vv`` debug).

The library reports through :mod:`logging` (loggers named after their modules: ``preprocess.*``,
``reducer.*``, ``mbs.*``, ``flexsid.*``) and Python warnings; :func:`configure` routes both to one
line each on stderr and keeps third-party loggers (scikit-fem's "Transforming over 1000 elements")
quiet unless ``-vv``. Progress bars are tqdm bars on stderr, shown only on a terminal and never
with ``-q`` (or ``FLEXSID_PROGRESS=0``; ``FLEXSID_PROGRESS=1`` forces them, for tests).
"""

from __future__ import annotations

import logging
import os
import sys
import warnings

from tqdm import tqdm

from flexsid.atomic import fd_of

QUIET, NORMAL, VERBOSE, DEBUG = -1, 0, 1, 2
OWN_LOGGERS = ("flexsid", "preprocess", "reducer", "mbs")
THIRD_PARTY_LOGGERS = ("skfem", "meshio", "h5py", "matplotlib", "distributed", "numba", "PIL", "filelock")

_state = {"verbosity": NORMAL, "configured": False}


def verbosity() -> int:
    """The verbosity of this run: -1 quiet, 0 normal, 1 verbose, 2 debug."""
    return _state["verbosity"]


def quiet() -> bool:
    return _state["verbosity"] <= QUIET


class _OneLine(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage().strip().splitlines()
        text = msg[0] if msg else ""
        if record.levelno >= logging.WARNING:
            return f"flexsid: {record.levelname.lower()}: {text}"
        return f"flexsid: {text}" if record.levelno >= logging.INFO else f"flexsid: debug: {record.name}: {text}"


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Python warnings as one log line each (no source line, no file path of the library)."""
    name = getattr(category, "__name__", "Warning")
    text = str(message).strip().splitlines()[0] if str(message).strip() else name
    if issubclass(category, (DeprecationWarning, PendingDeprecationWarning)) and _state["verbosity"] < DEBUG:
        return
    if _state["verbosity"] >= VERBOSE:
        text = f"{text} [{name}]"
    logging.getLogger("flexsid").warning(text)


def _attach(name: str, handler: logging.Handler, level: int) -> None:
    """Logger ``name`` writes through ``handler`` (replacing an earlier flexsid handler) at ``level``."""
    lg = logging.getLogger(name)
    for h in list(lg.handlers):
        if getattr(h, "_flexsid", False):
            lg.removeHandler(h)
    lg.addHandler(handler)
    lg.setLevel(level)
    lg.propagate = False


def configure(level: int = NORMAL, stream=None) -> None:
    """Set this process's verbosity and route logging and warnings to one line each on ``stream``
    (stderr). Repeated calls replace the earlier setting."""
    _state["verbosity"] = max(QUIET, min(DEBUG, int(level)))
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(_OneLine())
    handler._flexsid = True  # type: ignore[attr-defined]
    own = {QUIET: logging.ERROR, NORMAL: logging.WARNING, VERBOSE: logging.INFO, DEBUG: logging.DEBUG}
    for name in OWN_LOGGERS:
        _attach(name, handler, own[_state["verbosity"]])
    for name in THIRD_PARTY_LOGGERS:  # their lines only with -vv
        _attach(name, handler, logging.DEBUG if _state["verbosity"] >= DEBUG else logging.ERROR)
    warnings.showwarning = _show_warning
    _state["configured"] = True


def progress_enabled() -> bool:
    """Progress bars: on a terminal, not quiet; ``FLEXSID_PROGRESS`` = 0/1 overrides."""
    env = os.environ.get("FLEXSID_PROGRESS", "").strip()
    if quiet():
        return False
    if env in ("0", "1"):
        return env == "1"
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def progress(iterable=None, total=None, desc: str | None = None, unit: str = "it", enabled: bool | None = None,
             leave: bool = False, **kw):
    """A tqdm progress bar on stderr (a disabled one when not :func:`progress_enabled`).

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over (None for a bar updated by hand).
    total : int, optional
        The number of steps (default: ``len(iterable)`` where it has one).
    desc : str, optional
        The label in front of the bar.
    unit : str
        The name of one step ("it", "step", "task").
    enabled : bool, optional
        Force the bar on or off; default :func:`progress_enabled` (a terminal, not ``-q``,
        ``FLEXSID_PROGRESS`` not 0).
    leave : bool
        Keep the finished bar on screen.
    **kw
        Passed to :class:`tqdm.tqdm`.
    """
    on = progress_enabled() if enabled is None else bool(enabled)
    return tqdm(iterable, total=total, desc=desc, unit=unit, disable=not on, leave=leave,
                dynamic_ncols=True, file=sys.stderr, **kw)


def say(line: str) -> None:
    """A report line on stdout that leaves a progress bar on stderr intact (flushed)."""
    tqdm.write(line, file=sys.stdout)
    sys.stdout.flush()


def note(message: str) -> None:
    """An informational line on stderr (not with ``-q``)."""
    if not quiet():
        print(message, file=sys.stderr, flush=True)


def wrote(path, what: str | None = None) -> None:
    """Tell the user a file was written: ``wrote <what>: <path>`` on stdout (not with ``-q``, and not
    when the file is standard output itself: the line would land inside the data)."""
    if quiet() or _is_stdout(path):
        return
    label = f"wrote {what}: " if what else "wrote "
    print(f"{label}{path}", flush=True)


def _is_stdout(path) -> bool:
    """Whether ``path`` is this process's standard output (/dev/stdout, a link to it, the same file)."""
    p = str(path)
    if p in ("-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"):
        return True
    try:  # the writer's own reading of descriptor links (flexsid.atomic writes them through)
        if fd_of(p) == 1:
            return True
    except (OSError, ValueError):
        pass
    try:
        st = os.stat(p)
    except (OSError, ValueError):
        return False
    fds = {1}
    try:
        fds.add(sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):
        pass
    for fd in fds:
        try:
            so = os.fstat(fd)
        except OSError:
            continue
        if (st.st_dev, st.st_ino) == (so.st_dev, so.st_ino):
            return True
    return False
