"""What running the analyses of a system file gives (``mbs.runner.run_analyses``).

Each analysis gives an :class:`AnalysisResult`: its ``record`` (the numbers ``flexsid run`` writes
to JSON: type, status, Newton or integrator statistics, final outputs, time series), the
:class:`mbs.system_file.BuiltSystem` it ran on, the samples of a dynamic run
(``mbs.dynamics.DynamicResult``) and the state it ended in (:class:`FinalState`). A
:class:`RunResult` holds them in the order they ran.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dynamics import DynamicResult
from .system_file import BuiltSystem


@dataclass
class FinalState:
    """The state an analysis ended in: time t [s], positions x (nx,), velocities u (nv,) and the
    multipliers lam (m,) of the joint equations (N or N m)."""

    t: float
    x: np.ndarray
    u: np.ndarray
    lam: np.ndarray

    def as_dict(self) -> dict:
        """The state for JSON: x, u and the multipliers as lists."""
        return {"x": np.asarray(self.x).tolist(), "u": np.asarray(self.u).tolist(),
                "multipliers": np.asarray(self.lam).tolist()}


@dataclass
class AnalysisResult:
    """One analysis as run: ``record`` (the JSON numbers; its ``status`` is one of
    ``mbs.runner.STATUSES``), the system it ran on, the samples of a dynamic run (also of a
    stopped one) and its final state (None where it did not finish)."""

    name: str
    record: dict
    built: BuiltSystem | None = None
    dynamic: DynamicResult | None = None
    state: FinalState | None = None

    def public(self) -> dict:
        """The record with the final state (``state``) where there is one, for JSON."""
        if self.state is None:  # a failed dynamic run has its samples only
            return dict(self.record)
        return {**self.record, "state": self.state.as_dict()}


@dataclass
class RunResult:
    """The analyses that ran, in order: name -> :class:`AnalysisResult`."""

    analyses: dict[str, AnalysisResult] = field(default_factory=dict)

    def records(self) -> dict[str, dict]:
        """Name -> the analysis's public record (with its final state), for JSON."""
        return {name: a.public() for name, a in self.analyses.items()}
