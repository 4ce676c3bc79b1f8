"""Progress over the named stages of a command (assembly, eigen solve, ..., write).

A tqdm bar on stderr (:func:`flexsid.console.progress`: on a terminal, never with ``-q``; shown
only once a run has taken over half a second, so small models stay silent) and, with ``-v``, one
line per finished stage with its wall time [s]."""

from __future__ import annotations

import logging
import time

from flexsid.console import progress


class Stages:
    """Call with a stage's name as it begins; ``close`` (or leaving the ``with`` block) ends the last."""

    def __init__(self, names, desc: str, logger: str = "flexsid.commands"):
        self.names = list(names)
        self.desc = desc
        self.log = logging.getLogger(logger)
        self.bar = progress(total=len(self.names), desc=desc, unit="stage", delay=0.5)
        self.current: str | None = None
        self.t0 = 0.0
        self.times: dict[str, float] = {}

    def __call__(self, name: str) -> None:
        self._finish()
        self.current, self.t0 = name, time.perf_counter()
        self.bar.set_description_str(f"{self.desc}: {name}")

    def _finish(self) -> None:
        if self.current is None:
            return
        dt = time.perf_counter() - self.t0
        self.times[self.current] = self.times.get(self.current, 0.0) + dt
        self.bar.update(1)
        self.log.info(f"{self.desc}: {self.current} took {dt:.3g} s")
        self.current = None

    def close(self) -> None:
        self._finish()
        self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self.close()
        else:  # an error: no 'took' line for the stage that failed
            self.current = None
            self.bar.close()
