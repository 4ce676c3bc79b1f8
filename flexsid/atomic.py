"""File output that loses nothing: every writer of flexsid goes through this module.

A file is written to a temporary file beside it, fsynced and renamed over the target, so an
interruption leaves the previous file whole; devices, FIFOs and ``/dev/stdout`` are written through;
an ``OSError`` becomes one InputError line naming the target. Details: docs/robustness.md#atomic-files.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import re
import shutil
import socket
import stat
import tempfile
import time
from pathlib import Path

from .errors import FlexsidError, InputError

STALE_AGE_S = 24 * 3600
_HOST = hashlib.sha1(socket.gethostname().encode(), usedforsecurity=False).hexdigest()[:6]  # a tag, not security
_TMP_RE = re.compile(r"^\..+\.(?P<pid>\d+)-(?P<host>[0-9a-f]{6})\.[A-Za-z0-9_]{6,}\.part(\..*)?$")
# a link into a process's file descriptors: /dev/fd/N, /proc/self/fd/N, /proc/<pid>/fd/N, /dev/stdout
_FD_LINK = re.compile(r"^/(?:dev|proc/(?:self|thread-self|\d+(?:/task/\d+)?))/fd/(?P<fd>\d+)$")
_STD_LINK = {"/dev/stdin": 0, "/dev/stdout": 1, "/dev/stderr": 2}


def _fail(target, reason: str) -> InputError:
    return InputError(f"cannot write: {reason}", file=str(target))


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def fd_of(path: str) -> int | None:
    """The descriptor number when ``path`` (or a link on its way) names one of this process's descriptors."""
    p = os.path.abspath(path)
    for _ in range(40):
        head, tail = os.path.split(p)
        p = os.path.join(os.path.realpath(head), tail)
        if p in _STD_LINK:
            return _STD_LINK[p]
        m = _FD_LINK.match(p)
        if m:
            own = p.startswith(("/dev/fd/", "/proc/self/", "/proc/thread-self/", f"/proc/{os.getpid()}/"))
            return int(m.group("fd")) if own else -1  # -1: another process's descriptor, opened by name
        try:
            if not os.path.islink(p):
                return None
            p = os.path.join(head, os.readlink(p))
        except OSError:  # unreadable link: not a descriptor; the write itself will say what is wrong
            return None
    return None


def _classify(target: Path):
    """``("file", real_path)`` for a regular or new file, ``("through", None)`` for a sink to stream into."""
    if "\0" in str(target):
        raise _fail(target.name.replace("\0", "\\0"), "the name holds a NUL character")
    if fd_of(str(target)) is not None:
        return "through", None
    real = Path(os.path.realpath(target))
    try:
        st = os.stat(real)
    except (FileNotFoundError, NotADirectoryError):  # a new file (or a file where a folder should be)
        return "file", real
    except OSError as exc:
        raise _fail(target, _reason(exc)) from None
    if stat.S_ISREG(st.st_mode):
        return "file", real
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return "through", None
    kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a block device" if stat.S_ISBLK(st.st_mode)
            else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
    raise _fail(target, f"it is {kind}")


def _open_through(target: Path) -> int:
    """A descriptor open for writing onto a device, FIFO or descriptor link (no create, no truncate)."""
    import sys

    for f in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            f.flush()
    fd = fd_of(str(target))
    if fd is not None and fd >= 0:
        return os.dup(fd)
    return os.open(target, os.O_WRONLY | getattr(os, "O_CLOEXEC", 0))


def _prepare_folder(target: Path, folder: Path) -> list[Path]:
    """Make ``folder`` (and missing parents); returns the folders made, deepest first."""
    made = []
    for up in (folder, *folder.parents):
        if os.path.lexists(up):
            break
        made.append(up)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return made
    except (FileExistsError, NotADirectoryError):
        for up in (folder, *folder.parents):
            if up.exists() and not up.is_dir():
                raise _fail(target, f"{up} is not a folder") from None
        raise _fail(target, f"{folder} is not a folder") from None


def _umask() -> int:
    with contextlib.suppress(OSError, ValueError):  # Linux: read it without changing it (threads)
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_path(path, flags=os.O_RDONLY) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # some file systems cannot fsync a folder
        _fsync_path(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))


def _alive(pid: int) -> bool:
    """Whether process ``pid`` of this host runs (POSIX signal 0; elsewhere assumed alive, so that
    only age removes a temporary file: on Windows ``os.kill(pid, 0)`` would send Ctrl-C)."""
    if os.name != "posix":
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process
        return True
    return True


def sweep_stale(folder: str | os.PathLike) -> list[Path]:
    """Remove flexsid temporary files in ``folder`` whose process is gone or that are over a day old.

    Files of other hosts (a shared folder) are removed only by age. Returns the removed paths;
    never raises.
    """
    removed: list[Path] = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    now = time.time()
    for name in names:
        m = _TMP_RE.match(name)
        if not m:
            continue
        p = Path(folder) / name
        pid = int(m.group("pid"))
        try:
            st = os.lstat(p)
            if not stat.S_ISREG(st.st_mode):
                continue
            gone = m.group("host") == _HOST and pid != os.getpid() and not _alive(pid)
            if gone or now - st.st_mtime > STALE_AGE_S:
                os.unlink(p)
                removed.append(p)
        except OSError:
            continue
    return removed


_last_sweep: dict[str, float] = {}


def _sweep_now(folder: Path) -> None:
    """Sweep ``folder`` on a write, at most once a minute per folder and process (a folder may hold many files)."""
    key, now = str(folder), time.monotonic()
    if now - _last_sweep.get(key, -1e9) >= 60.0:
        _last_sweep[key] = now
        sweep_stale(folder)


def _temp_in(folder: Path, name: str, sfx: str) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{name[:100]}.{os.getpid()}-{_HOST}.", suffix=".part" + sfx, dir=folder)
    os.close(fd)
    return Path(tmp)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, suffix: str | None = None):
    """Yield a temporary path for ``target``; on success its content becomes ``target``.

    Use for writers that need a file name (h5py, meshio, matplotlib). On any exception the
    temporary file is removed and ``target`` is left as it was; an ``OSError`` (of the writer or
    of the rename) is raised as one InputError line naming ``target``.
    """
    target = Path(target)
    sfx = suffix if suffix is not None else "".join(target.suffixes) or ".tmp"
    kind, real = _classify(target)
    tmp, made = None, []
    try:
        if kind == "through":  # build the data aside, then stream it into the sink
            tmp = _temp_in(Path(tempfile.gettempdir()), target.name or "out", sfx)
            yield tmp
            sink = _open_through(target)
            with os.fdopen(sink, "wb") as out, open(tmp, "rb") as src:
                shutil.copyfileobj(src, out, 1 << 20)
            return
        folder = real.parent
        made = _prepare_folder(target, folder)
        _sweep_now(folder)
        try:
            st = os.stat(real)
            mode, owner = stat.S_IMODE(st.st_mode) & 0o777, (st.st_uid, st.st_gid)
        except FileNotFoundError:
            mode, owner = 0o666 & ~_umask(), None
        tmp = _temp_in(folder, real.name, sfx)
        yield tmp
        _fsync_path(tmp)
        os.chmod(tmp, mode)
        if owner is not None and hasattr(os, "geteuid") and os.geteuid() == 0 and owner != (os.geteuid(), os.getegid()):
            with contextlib.suppress(OSError):
                os.chown(tmp, *owner)
        os.replace(tmp, real)
        tmp, made = None, []
        _fsync_dir(folder)
    except (FlexsidError, BrokenPipeError):  # a closed pipe stays a BrokenPipeError: the reader left, quietly
        raise
    except OSError as exc:
        raise _fail(target, _reason(exc)) from exc
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        for d in made:  # folders made for a write that failed (only while empty)
            with contextlib.suppress(OSError):
                os.rmdir(d)


@contextlib.contextmanager
def atomic_open(target: str | os.PathLike, mode: str = "w", **open_kw):
    """Yield an open file (``"w"`` text, UTF-8 by default, or ``"wb"``) whose content becomes ``target``.

    A device, FIFO or descriptor link is written into directly; otherwise as :func:`atomic_path`.
    """
    if "b" not in mode:
        open_kw.setdefault("encoding", "utf-8")
    target = Path(target)
    if _classify(target)[0] == "through":
        try:
            with os.fdopen(_open_through(target), mode, **open_kw) as fh:
                yield fh
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _fail(target, _reason(exc)) from exc
        return
    with atomic_path(target) as tmp:
        with open(tmp, mode, **open_kw) as fh:
            yield fh


def write_text(target: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``target`` atomically (UTF-8)."""
    with atomic_open(target, "w") as fh:
        fh.write(text)
    return Path(target)


def write_bytes(target: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically."""
    with atomic_open(target, "wb") as fh:
        fh.write(data)
    return Path(target)


def json_safe(obj):
    """``obj`` with numpy scalars and arrays as Python values and every NaN or infinity as ``None``."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {_json_key(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # numpy array or scalar
        return json_safe(obj.tolist())
    return obj  # anything else: json.dumps decides (and refuses what it cannot write)


def _json_key(k):
    if hasattr(k, "dtype") and hasattr(k, "item"):
        k = k.item()
    if isinstance(k, float) and not math.isfinite(k):
        return str(k)
    return k


def write_json(target: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented JSON to ``target`` atomically; NaN and infinities become ``null``."""
    return write_text(target, json.dumps(json_safe(obj), indent=2, sort_keys=False, allow_nan=False) + "\n")


def _csv_cell(v, float_format):
    if isinstance(v, (bool, str)) or v is None:
        return "" if v is None else v
    if hasattr(v, "dtype") and hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float):
        return repr(float(v)) if float_format is None else format(v, float_format)
    return v


def _write_rows(fh, header, rows, float_format) -> None:
    w = csv.writer(fh, lineterminator="\n")
    if header is not None:
        w.writerow(header)
    for row in rows:
        w.writerow([_csv_cell(v, float_format) for v in row])


def csv_string(header, rows, float_format: str | None = None) -> str:
    """CSV text (csv module, quoting as needed) of ``header`` and ``rows``; see :func:`write_csv`."""
    buf = io.StringIO()
    _write_rows(buf, header, rows, float_format)
    return buf.getvalue()


def write_csv(target: str | os.PathLike, header, rows, float_format: str | None = None) -> Path:
    """Write a CSV file atomically with the csv module: names with commas, quotes or newlines are quoted.

    ``rows`` is any iterable of sequences (streamed); floats are written with ``repr`` (shortest
    exact form) or ``format(v, float_format)``, e.g. ``".10g"``; ``None`` is an empty cell.
    """
    with atomic_open(target, "w", newline="") as fh:
        _write_rows(fh, header, rows, float_format)
    return Path(target)
