"""The content hash of a SID: SHA-256 over every number and name it holds, not over the file's bytes.

The file's own ``sha256`` attribute also seals the provenance (paths, versions); this digest covers
what a solver reads: refmod, the body objects, every node frame, modes, mesh, fields and side groups.
Used by the golden test (tests/test_golden.py) and its capture script (tests/golden/capture.py).
"""

from __future__ import annotations

import hashlib

import numpy as np

from flexsid.sid import BODY_OBJECTS, SID


def _feed(h, name: str, value) -> None:
    h.update(name.encode() + b"\0")
    if value is None:
        h.update(b"None")
    elif isinstance(value, (str, bytes)):
        h.update(value.encode() if isinstance(value, str) else value)
    else:
        a = np.ascontiguousarray(np.asarray(value))
        if a.dtype.kind in "US":
            h.update("\x1f".join(map(str, a.ravel())).encode())
        else:
            a = a.astype(np.float64) if a.dtype.kind == "f" else a.astype(np.int64)
            h.update(str(a.shape).encode() + a.tobytes())


def _taylor(h, where: str, t) -> None:
    _feed(h, where + ".head", np.array([t.order, t.nrow, t.ncol, t.nq, t.nqn, t.structure]))
    _feed(h, where + ".M0", t.M0)
    _feed(h, where + ".M1", t.M1)


def sid_content_hash(sid: SID) -> str:
    """Hex SHA-256 over the SID's numbers and names (provenance and conventions left out)."""
    h = hashlib.sha256()
    _feed(h, "refmod", np.array([sid.refmod.mass, sid.refmod.nelastq], dtype=float))
    _feed(h, "ielastq", "\x1f".join(sid.refmod.ielastq))
    for name in BODY_OBJECTS:
        _taylor(h, name, getattr(sid, name))
    for label in sorted(sid.frames):
        node = sid.frames[label]
        _feed(h, f"frame/{label}/rframe", node.rframe)
        for oname, t in sorted(node.objects().items()):
            _taylor(h, f"frame/{label}/{oname}", t)
    _feed(h, "frequencies_hz", sid.frequencies_hz)
    _feed(h, "mode_kinds", None if sid.mode_kinds is None else "\x1f".join(sid.mode_kinds))
    _feed(h, "mode_names", None if sid.mode_names is None else "\x1f".join(sid.mode_names))
    if sid.mesh is not None:
        _feed(h, "mesh/points", sid.mesh["points"])
        for ctype in sorted(sid.mesh["cells"]):
            _feed(h, f"mesh/cells/{ctype}", sid.mesh["cells"][ctype])
    for fname in sorted(sid.fields or {}):
        _feed(h, f"fields/{fname}", sid.fields[fname])
    for g in sorted(sid.groups):
        for d in sorted(sid.groups[g]):
            _feed(h, f"groups/{g}/{d}", sid.groups[g][d])
    return h.hexdigest()


def fingerprint() -> dict:
    """What the bits of a computed SID depend on beyond the code: numpy, scipy, the BLAS and its threads."""
    import os
    import platform

    import scipy

    cfg = np.show_config(mode="dicts") or {}
    blas = cfg.get("Build Dependencies", {}).get("blas", {})
    return {"numpy": np.__version__, "scipy": scipy.__version__, "blas": f"{blas.get('name')} {blas.get('version')}",
            "machine": platform.machine(), "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "")}
