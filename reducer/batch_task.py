"""The work of one batch task, run in a worker process (local pool or Dask worker).

``run_task`` never raises for a failing reduction: it returns a record with status "failed" and
the message, so one bad input does not stop the others. Peak memory is the worker's resident
set size sampled every 5 ms while the task runs (covers C allocations of SuperLU and BLAS).
The solver stack is imported inside ``run_task``, after this module has set OPENBLAS_NUM_THREADS,
so that a fresh worker loads numpy with one BLAS thread per task.
"""

from __future__ import annotations

import errno
import os
import sys
import threading
import time
import traceback


class PeakRSS:
    """Sample this process's resident memory [MB] in a background thread."""

    def __init__(self, interval: float = 0.005):
        self.interval = interval
        self.peak = 0.0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    @staticmethod
    def rss_mb() -> float:
        """Resident memory [MiB]: /proc on Linux; elsewhere the peak from getrusage (kilobytes on
        BSDs, bytes on macOS); NaN where neither exists (Windows)."""
        try:
            with open("/proc/self/statm") as fh:
                return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
        except (OSError, ValueError, AttributeError):
            try:
                import resource  # POSIX only
            except ImportError:
                return float("nan")
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            return peak / 2**20 if sys.platform == "darwin" else peak / 1024

    def _run(self):
        while not self._stop.is_set():
            rss = self.rss_mb()
            if rss == rss:  # not NaN
                self.peak = max(self.peak, rss)
            self._stop.wait(self.interval)

    def __enter__(self):
        self.peak = self.rss_mb()
        self._t.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._t.join()
        self.peak = max(self.peak, self.rss_mb())


os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads in a worker: one BLAS thread per task


def run_task(task: dict) -> dict:
    """Reduce one model with one mode set to its SID file; return the task's record."""
    from flexsid.errors import FlexsidError

    from .manifest import _clear_special, content_hash

    rec = {"task_id": task["task_id"], "name": task["name"], "output": task["output"], "status": "failed"}
    t0 = time.perf_counter()
    with PeakRSS() as mem:
        try:
            from preprocess.model_file import load_model

            from .reduce import reduce_to_file

            _clear_special(task["output"])  # a FIFO or device planted at our name would block or swallow the SID
            model = load_model(task["model"], task["overrides"] or None)
            sid = reduce_to_file(model, task["modeset"], task["output"])
            rec["status"] = "done"
            rec["content_sha256"] = content_hash(task["output"])
            if task.get("collect", {}).get("sid_summary", True):
                rec["mass_kg"] = sid.mass
                rec["nq"] = sid.nq
            if task.get("collect", {}).get("frequencies", True) and getattr(sid, "frequencies_hz", None) is not None:
                rec["frequencies_hz"] = [float(f) for f in sid.frequencies_hz]
        except FlexsidError as exc:
            rec["error"] = str(exc)
        except OSError as exc:  # full disk, read-only folder, ...: this task fails, the others go on
            if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG) or not exc.filename:
                rec["error"] = f"cannot write {os.path.basename(task['output'])}: {exc.strerror or exc}"
            else:
                rec["error"] = f"{os.path.basename(str(exc.filename))}: {exc.strerror or exc}"
        except MemoryError:
            rec["error"] = "out of memory"
        except Exception as exc:  # an unexpected failure is recorded, not raised: the batch goes on
            tb = traceback.extract_tb(exc.__traceback__)[-1]
            rec["error"] = f"internal error {type(exc).__name__}: {exc} (at {os.path.basename(tb.filename)}:{tb.lineno})"
    rec["wall_s"] = time.perf_counter() - t0
    rec["peak_rss_mb"] = round(mem.peak, 1)
    return rec
