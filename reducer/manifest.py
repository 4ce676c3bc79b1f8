"""Batch bookkeeping: one record per finished task, the lock of an output folder, the manifest.

Each task's record is written atomically to ``<output>/.flexsid/tasks/<task_id>.json`` after its
SID file is in place, so a run killed at any moment (kill -9 included) loses no finished task
and ``--resume`` redoes only the ones without a valid record. The manifest (``manifest.json``
and ``manifest.csv``: one row per task) is rebuilt from the records. An exclusive lock on
``<output>/.flexsid/lock`` (the ``filelock`` library: ``flock`` on POSIX, ``LockFileEx`` on
Windows) keeps two runs off the same folder; the operating system releases it when the process dies,
so a killed run never leaves a stale lock. The holder writes its pid and host to ``lock.holder``.
"""

from __future__ import annotations

import csv
import errno
import hashlib
import io
import json
import os
import stat
from pathlib import Path

import h5py
import numpy as np

from flexsid.atomic import write_json, write_text
from flexsid.errors import InputError
from flexsid.sid import read_sid_hdf5

MAX_RECORD = 2**20  # bytes; a record is under 1 KB
MANIFEST_COLUMNS = ["task_id", "name", "status", "model", "modeset", "parameters", "mesh", "output",
                    "content_sha256", "wall_s", "peak_rss_mb", "mass_kg", "nq", "frequencies_hz", "error", "attempts"]


class FolderLock:
    """Exclusive lock of a batch output folder (filelock; released on exit or when the process dies)."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".flexsid" / "lock"
        self.holder_path = self.path.with_name("lock.holder")
        self._lock = None

    def _check_place(self, folder: str) -> None:
        """The lock's folder is a real folder and the lock a regular file (or absent): never a link,
        FIFO or device, which the lock would follow, block on or truncate."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if not stat.S_ISDIR(os.lstat(self.path.parent).st_mode):  # a symlink would send records elsewhere
                raise InputError(f"{self.path.parent.name} is not a folder (a link?); remove it", file=folder,
                                 field="pipeline.output")
            flags = os.O_RDWR | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
            fd = os.open(self.path, flags, 0o644)
        except OSError as exc:
            why = "it is a link; remove it" if exc.errno == errno.ELOOP else exc.strerror
            raise InputError(f"cannot create the lock {self.path}: {why}", file=folder,
                             field="pipeline.output") from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise InputError(f"{self.path.name} in {self.path.parent.name} is not a regular file; remove it",
                                 file=folder, field="pipeline.output")
        finally:
            os.close(fd)

    def _holder(self) -> str:
        try:
            if stat.S_ISREG(os.lstat(self.holder_path).st_mode):
                with open(self.holder_path, encoding="utf-8", errors="replace") as fh:
                    return fh.read(200).strip() or "another process"
        except OSError:
            pass
        return "another process"

    def __enter__(self):
        from filelock import FileLock, Timeout

        folder = str(self.path.parent.parent)
        self._check_place(folder)
        lock = FileLock(str(self.path), timeout=0, thread_local=False)
        try:
            lock.acquire()
        except Timeout:
            raise InputError(f"is in use by another batch run ({self._holder()}); wait for it or choose another "
                             "output", file=folder, field="pipeline.output") from None
        except OSError as exc:
            raise InputError(f"cannot take the lock {self.path}: {exc.strerror or exc}", file=folder,
                             field="pipeline.output") from None
        self._lock = lock
        try:  # the holder's name is for the message of a second run; a full disk only loses it
            import platform

            _clear_special(self.holder_path)
            write_text(self.holder_path, f"pid {os.getpid()} on {platform.node()}\n")
        except (OSError, InputError):
            pass
        return self

    def __exit__(self, *exc):
        if self._lock is not None:
            try:
                os.unlink(self.holder_path)
            except OSError:
                pass
            self._lock.release()
            self._lock = None


def records_dir(folder: Path) -> Path:
    return Path(folder) / ".flexsid" / "tasks"


def _clear_special(path: str | Path) -> None:
    """Remove a FIFO, device, socket or link to one in our place: a write would block or go astray."""
    try:
        if os.path.lexists(path) and not stat.S_ISREG(os.stat(path).st_mode):
            os.unlink(path)
    except FileNotFoundError:  # a dangling link
        os.unlink(path)


def write_record(folder: Path, record: dict) -> None:
    d = records_dir(folder)
    d.mkdir(parents=True, exist_ok=True)
    target = d / f"{record['task_id']}.json"
    _clear_special(target)
    write_json(target, record)


def read_records(folder: Path) -> dict[str, dict]:
    """Valid records by task id; unreadable or foreign ones (never written by a run: records are
    atomic) are ignored."""
    out = {}
    d = records_dir(folder)
    if not d.is_dir():
        return out
    for f in sorted(d.glob("*.json")):
        if f.name.startswith("."):  # a record being written (its temporary file)
            continue
        try:  # not through a link, not a FIFO (it would block) nor a device (it would never end)
            with os.fdopen(os.open(f, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC), "rb") as fh:
                if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                    continue
                rec = json.loads(fh.read(MAX_RECORD + 1))
            if isinstance(rec, dict) and rec.get("task_id") == f.stem:  # a record under another name is not one
                out[f.stem] = rec
        except (OSError, ValueError, RecursionError):
            continue
    return out


def is_finished(record: dict | None, output: str | Path | None = None) -> bool:
    """A task is finished if it succeeded and its output (``output``, default the recorded path)
    still has the recorded content and reads as a SID file; a damaged one is redone."""
    if not record or record.get("status") != "done" or not record.get("content_sha256"):
        return False
    out = Path(output if output is not None else record.get("output", ""))
    if not out.is_file() or content_hash(out) != record.get("content_sha256"):
        return False
    try:
        read_sid_hdf5(out)
    except Exception:  # InputError for a damaged file; anything else is no better
        return False
    return True


def content_hash(path: Path) -> str:
    """SHA-256 over the datasets of an HDF5 file (names, dtypes, shapes, bytes), in name order.

    Attributes are left out, so provenance dates do not change it: same inputs, same hash.
    """
    h = hashlib.sha256()
    try:
        with h5py.File(path, "r") as f:
            names = []
            f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
            for n in sorted(names):
                a = f[n][()]
                a = np.asarray(a)
                h.update(n.encode())
                h.update(str(a.dtype).encode() + str(a.shape).encode())
                h.update(a.tobytes() if a.dtype.kind != "O" else repr(a.tolist()).encode())
    except Exception:  # not HDF5, truncated, damaged: no hash, so the task is redone
        return ""
    return h.hexdigest()


def read_manifest_owner(folder: Path) -> tuple[str, str | None] | None:
    """(pipeline name, pipeline file) of the manifest in ``folder``; None without one;
    ("?", None) for a manifest.json that is not a batch manifest."""
    f = Path(folder) / "manifest.json"
    if not os.path.lexists(f):
        return None
    try:
        with os.fdopen(os.open(f, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC), "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                return "?", None
            m = json.loads(fh.read())
        return str(m["pipeline"]), (None if m.get("file") is None else str(m["file"]))
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError):
        return "?", None


def manifest_rows(tasks, records: dict[str, dict]) -> list[dict]:
    rows = []
    for t in tasks:
        rec = records.get(t.task_id, {})
        rows.append({
            "task_id": t.task_id, "name": t.name, "status": rec.get("status", "pending"),
            "model": t.model, "modeset": Path(t.modeset).stem, "parameters": t.overrides, "mesh": t.mesh,
            "output": t.output, "content_sha256": rec.get("content_sha256"), "wall_s": rec.get("wall_s"),
            "peak_rss_mb": rec.get("peak_rss_mb"), "mass_kg": rec.get("mass_kg"), "nq": rec.get("nq"),
            "frequencies_hz": rec.get("frequencies_hz"), "error": rec.get("error"),
            "attempts": rec.get("attempts", 1 if rec else None),
        })
    return rows


def write_manifest(folder: Path, pipeline_name: str, tasks, records: dict[str, dict],
                   pipeline_file: str | None = None) -> list[dict]:
    """manifest.json (every number) and manifest.csv (one row per task), both atomically.

    Parameters
    ----------
    folder : Path
        The pipeline's output folder.
    pipeline_name : str
        The pipeline's name (written into the manifest's head).
    tasks : list of Task
        Every task of the pipeline, in order.
    records : dict
        task_id -> the task's record (tasks without one are listed as not run).
    pipeline_file : str, optional
        The pipeline file, written into the head when given.
    """
    rows = manifest_rows(tasks, records)
    head = {"pipeline": pipeline_name} if pipeline_file is None else {"pipeline": pipeline_name, "file": pipeline_file}
    for name in ("manifest.json", "manifest.csv"):
        _clear_special(Path(folder) / name)
    write_json(Path(folder) / "manifest.json", {**head, "tasks": rows})
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=MANIFEST_COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({k: json.dumps(v) if isinstance(v, (dict, list)) else ("" if v is None else v)
                    for k, v in r.items()})
    write_text(Path(folder) / "manifest.csv", buf.getvalue())
    return rows
