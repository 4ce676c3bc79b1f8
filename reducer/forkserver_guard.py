"""Preloaded by the batch pool's forkserver: end the forkserver soon after the main process ends.

A forkserver ends by itself only when every holder of its "alive" pipe is gone, and the workers
hold it too; a worker stuck in a long C call (which keeps Python's lock, so no thread or signal
handler of its own can run) would keep it, and itself, alive for ever. So the forkserver asks
Linux for a signal when its parent (the main process) ends, and then ends itself ``GRACE_S``
later; its workers, which asked for SIGKILL when their parent ends, go with it. The grace lets a
worker that can still run Python stop its task cleanly first (see :mod:`reducer.workpool`).
Importing this module anywhere but in a forkserver does nothing.
"""

from __future__ import annotations

import os
import signal
import sys

GRACE_S = 1.5
PR_SET_PDEATHSIG = 1


def set_pdeathsig(sig: int) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent ends (False elsewhere)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _in_forkserver() -> bool:
    fs = sys.modules.get("multiprocessing.forkserver")
    f = sys._getframe()
    while fs is not None and f is not None:
        if f.f_code is fs.main.__code__:
            return True
        f = f.f_back
    return False


def _install() -> None:
    if not sys.platform.startswith("linux") or not _in_forkserver():
        return
    ppid = os.getppid()

    def parent_gone(signum, frame):
        if os.getppid() != ppid:  # not only the thread that started us: the process
            signal.setitimer(signal.ITIMER_REAL, GRACE_S)  # then SIGALRM, whose default ends us

    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.signal(signal.SIGUSR2, parent_gone)
    set_pdeathsig(signal.SIGUSR2)
    if os.getppid() != ppid:
        parent_gone(signal.SIGUSR2, None)


_install()
