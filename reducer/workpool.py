"""A local process pool for batch tasks that survives dead workers and dies with its parent.

Each worker is a forkserver process with one task pipe and one "alive" pipe from the main
process. A worker that dies (kill -9, out-of-memory killer, crash in C) fails only the task it
was running: the task is retried once on a fresh worker, and recorded failed ("worker died
(signal 9) twice") if that worker dies too. The other tasks go on.

If the main process dies, its end of every alive pipe closes: each worker's watchdog thread sees
that and stops the task (SIGTERM, so a temporary file is removed). On Linux the forkserver ends
1.5 s after the main process (:mod:`reducer.forkserver_guard`) and each worker has asked the
kernel (``PR_SET_PDEATHSIG``) for SIGKILL when the forkserver ends, so a worker stuck in a long C
call ends too. The resource tracker ends when the last process holding its pipe is gone.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from multiprocessing.connection import wait

from .batch_task import run_task
from .forkserver_guard import set_pdeathsig

PRELOAD = ["reducer.forkserver_guard", "reducer.batch_task", "preprocess.model_file", "reducer.reduce",
           "flexsid.sid", "h5py", "scipy.sparse.linalg", "skfem"]
GRACE_S = 1.0  # after the main process is gone: time for a clean stop before a hard exit


def _stop(signum, frame):
    raise SystemExit(128 + signum)


def stop_again(unraisable) -> None:
    """A worker's ``sys.unraisablehook``: a SIGTERM stop (the SystemExit of :func:`_stop`) that landed
    in a finalizer, where Python swallows exceptions and prints "Exception ignored", is sent again
    from a helper thread, so that it lands in the task's code and unwinds it (temporary files
    removed); any other unraisable exception goes to Python's default hook."""
    if isinstance(unraisable.exc_value, SystemExit):
        threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGTERM)).start()
        return
    sys.__unraisablehook__(unraisable)


def _watchdog(alive) -> None:
    """Block on the alive pipe; when the main process is gone, stop this worker."""
    with contextlib.suppress(Exception):  # EOFError: the main process is gone
        alive.recv()
    os.kill(os.getpid(), signal.SIGTERM)  # a clean stop between two bytecodes ...
    time.sleep(GRACE_S)
    os._exit(1)  # ... or a hard one if the task is inside a long C call


def worker_main(conn, alive, target) -> None:
    """A worker: run ``target(payload)`` for each payload received until None or EOF."""
    ppid = os.getppid()
    set_pdeathsig(getattr(signal, "SIGKILL", signal.SIGTERM))  # when the forkserver ends (soon after the main process), so do we
    if hasattr(signal, "SIGUSR2"):
        signal.signal(signal.SIGUSR2, signal.SIG_DFL)  # the forkserver's own handler, inherited
    signal.signal(signal.SIGTERM, _stop)
    sys.unraisablehook = stop_again
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    if os.getppid() != ppid:  # the parent ended before the kernel was asked
        os._exit(1)
    threading.Thread(target=_watchdog, args=(alive,), daemon=True).start()
    while True:
        try:
            payload = conn.recv()
        except (EOFError, OSError):
            return
        if payload is None:
            return
        conn.send(target(payload))


class _Worker:
    def __init__(self, ctx, target):
        import multiprocessing as mp

        self.conn, child = mp.Pipe(duplex=True)
        alive_r, self.alive = mp.Pipe(duplex=False)
        self.proc = ctx.Process(target=worker_main, args=(child, alive_r, target), daemon=True)
        self.proc.start()
        child.close()
        alive_r.close()
        self.payload = None

    def give(self, payload):
        self.payload = payload
        self.conn.send(payload)

    def death(self) -> str:
        code = self.proc.exitcode
        if code is None:
            return "worker died"
        if code < 0:
            return f"worker died (signal {-code})"
        return f"worker died (exit code {code})"

    def close(self, how: str = "stop"):
        """Stop this worker: "stop" asks it to end, "term" stops its task, "kill" ends it now."""
        try:
            if how == "stop":
                self.conn.send(None)
            elif self.proc.is_alive():
                self.proc.terminate() if how == "term" else self.proc.kill()
        except (OSError, ValueError):
            pass

    def join(self, timeout: float) -> None:
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(5)
        for c in (self.conn, self.alive):
            c.close()


def _failed(payload: dict, error: str, attempts: int) -> dict:
    return {"task_id": payload["task_id"], "name": payload["name"], "output": payload["output"],
            "status": "failed", "error": error, "attempts": attempts}


def run_pool(payloads, workers: int, finished, target=None, retries: int = 1) -> None:
    """Run ``target`` on each payload in worker processes; a task whose worker dies is retried on a
    fresh worker; Ctrl-C stops the running tasks (their temporary files are removed) and re-raises.

    Parameters
    ----------
    payloads : list of dict
        The tasks (:meth:`reducer.pipeline.Task.to_dict`).
    workers : int
        How many worker processes run at once.
    finished : callable
        ``finished(record)``, called in this process as each task ends.
    target : callable, optional
        The work of one task (default :func:`reducer.batch_task.run_task`).
    retries : int
        How often a task whose worker died is tried again.
    """
    if target is None:
        target = run_task

    # forkserver: workers fork from a clean server that imported the solver stack once, so they
    # start in milliseconds without inheriting this process's threads, BLAS or HDF5 state
    # (spawn where there is no forkserver: Windows)
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
    else:
        ctx = mp.get_context("spawn")
    queue = deque(payloads)
    attempts: dict[str, int] = {}
    pool: list[_Worker] = []
    clean = False
    try:
        while queue or any(w.payload is not None for w in pool):
            for w in [w for w in pool if w.payload is None and not w.proc.is_alive()]:
                pool.remove(w)  # died between two tasks: no task to blame
                w.join(0)
            while queue and len(pool) < workers:
                pool.append(_Worker(ctx, target))
            for w in pool:
                if w.payload is None and queue:
                    p = queue.popleft()
                    attempts[p["task_id"]] = attempts.get(p["task_id"], 0) + 1
                    try:
                        w.give(p)
                    except OSError:  # it died before it got the task: the death is seen below
                        pass
            busy = [w for w in pool if w.payload is not None]
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
            for w in busy:
                rec = None
                if w.conn in ready:
                    try:
                        rec = w.conn.recv()
                    except Exception:  # EOF or a half-sent result: the worker died
                        rec = None
                if rec is not None:
                    p, w.payload = w.payload, None
                    if attempts[p["task_id"]] > 1:
                        rec["attempts"] = attempts[p["task_id"]]
                    finished(rec)
                elif w.conn in ready or w.proc.sentinel in ready:
                    w.proc.join(5)
                    p, w.payload = w.payload, None
                    pool.remove(w)
                    w.join(0)
                    n = attempts[p["task_id"]]
                    if n > retries:
                        finished(_failed(p, f"{w.death()} {'twice' if n == 2 else f'{n} times'}", n))
                    else:  # once more, on a fresh worker
                        attempts[p["task_id"]] = n + 1
                        fresh = _Worker(ctx, target)
                        pool.append(fresh)
                        try:
                            fresh.give(p)
                        except OSError:
                            pass
            idle = [w for w in pool if w.payload is None]
            for w in idle[:max(0, len(idle) - len(queue))]:  # nothing left for them
                w.close("stop")
                w.join(5)
                pool.remove(w)
        clean = True
    except BaseException:  # Ctrl-C, SIGTERM: first record the results already sent
        for w in pool:
            with contextlib.suppress(Exception):  # a dead worker's pipe: nothing to record
                if w.payload is not None and w.conn.poll(0):
                    finished(w.conn.recv())
        raise
    finally:
        how = "stop" if clean else "term"
        for w in pool:
            w.close(how)
        for w in pool:
            w.join(2.0)
