"""Mode shapes of a SID file to VTU (ParaView), by the one VTU writer :func:`flexsid.vtu.write_vtu`.

Point data per mode j (1-based): ``mode_j`` the displacement (u, v, 0) [m per unit q],
``mode_j_theta`` the rotation [rad] where the model has rotation DOFs (frame elements), and
``mode_j_stress`` (sxx, syy, sxy) [Pa] for 2D models. meshio's VTU writer drops field data, so
the frequencies are not in the file (``flexsid info`` lists them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexsid.errors import InputError
from flexsid.sid import SID
from flexsid.vtu import write_vtu


def sid_point_data(sid: SID) -> dict[str, np.ndarray]:
    """{name: array (npoints, ...)} of every mode's full-field shapes."""
    f = sid.fields or {}
    out = {}
    for j in range(sid.nq):
        out[f"mode_{j + 1}"] = np.asarray(f["displacement"][j])
        if "rotation" in f:
            out[f"mode_{j + 1}_theta"] = np.asarray(f["rotation"][j])
        if "stress" in f:
            out[f"mode_{j + 1}_stress"] = np.asarray(f["stress"][j])
    return out


def write_sid_vtu(sid: SID, path, source: str | None = None) -> Path:
    """Write the SID's mesh with one point field per mode to ``path`` (.vtu)."""
    if sid.mesh is None or not sid.fields or "displacement" not in sid.fields:
        raise InputError("holds no mesh and full-field shapes (reduce with fields, or from an FE model)",
                         file=source, field="mesh")
    return write_vtu(path, sid.mesh["points"], sid.mesh["cells"], sid_point_data(sid))
