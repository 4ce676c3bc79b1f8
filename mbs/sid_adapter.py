"""The one place where ``mbs`` reads SID data: flexsid.sid.SID -> BodyData.

``mbs`` knows a flexible body only through its SID file, read by :func:`flexsid.sid.read_sid_hdf5`
(the contract shared with the reducer). This adapter splits every Taylor object into M0 and M1
(zeros where the object is of order 0), reshapes the gyroscopic blocks and keeps the node frames.
It checks the conventions the equations rely on (M1 index order, AP columns convention, Oe column
order) and that AP.M1 = psi~ AP0 and origin.M1 = phi.M0 hold (``mbs.markers`` uses origin.M1 and
AP.M1 for the kinematics and phi(q), psi(q) for the forces). It is also the one place that reads
the SID's side groups (``flexsid.sid.GROUP_*``): the geometric parts of ``stiffening``, the
``section_forces``, the mesh and its fields become typed fields of BodyData.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import flexsid.sid as _sid
from flexsid.errors import InputError
from flexsid.sid import GROUP_SECTION_FORCES, GROUP_STIFFENING, M1_INDEX_ORDER, physics_problems, read, skew

from .body_flexible import BodyData, NodeData


def _m0(t) -> np.ndarray:
    return np.asarray(t.M0, dtype=float)


def _m1(t, nq: int) -> np.ndarray:
    if t is None:
        return None
    if t.order >= 1 and t.M1 is not None:
        return np.asarray(t.M1, dtype=float)
    return np.zeros((t.nrow, t.ncol, nq))


def body_data_from_sid(sid, name: str, source: str | None = None) -> BodyData:
    """A :class:`BodyData` from a ``flexsid.sid.SID`` object."""
    n = sid.nq
    conv = sid.conventions or {}
    if conv.get("m1_index_order", M1_INDEX_ORDER) != M1_INDEX_ORDER:
        raise InputError(f"stores M1 as {conv['m1_index_order']!r}; mbs needs {M1_INDEX_ORDER!r}", file=source)
    ap = conv.get("ap_convention", "columns")
    if not ap.startswith("columns"):
        raise InputError(f"has AP convention {ap!r}; mbs needs columns = node axes in body coordinates", file=source)
    nodes = {}
    for label, nd in sid.frames.items():
        origin1 = _m1(nd.origin, n)[:, 0, :]
        phi0 = _m0(nd.phi)
        psi0 = _m0(nd.psi)
        AP0 = _m0(nd.AP)
        AP1 = _m1(nd.AP, n)
        scale = max(1.0, float(np.abs(phi0).max(initial=0.0)))
        if np.abs(origin1 - phi0).max(initial=0.0) > 1e-8 * scale:
            raise InputError("origin.M1 differs from phi.M0", file=source, field=f"frame/{label}/origin")
        want = np.stack([skew(psi0[:, k]) @ AP0 for k in range(n)], axis=2) if n else AP1
        if np.abs(AP1 - want).max(initial=0.0) > 1e-8 * max(1.0, float(np.abs(psi0).max(initial=0.0))):
            raise InputError("AP.M1 differs from skew(psi.M0) AP0 (columns convention)", file=source,
                             field=f"frame/{label}/AP")
        sig0 = sig1 = None
        if nd.sigma is not None:
            sig0 = _m0(nd.sigma)[:, 0]
            sig1 = _m1(nd.sigma, n)[:, 0, :]
        nodes[str(label)] = NodeData(str(label), _m0(nd.origin)[:, 0], origin1, phi0, _m1(nd.phi, n), psi0, _m1(nd.psi, n),
                                     AP0, AP1, sig0, sig1)
    gr1 = None if sid.Gr.order < 1 else _m1(sid.Gr, n).reshape(3, n, 3, n)
    ge1 = None if sid.Ge.order < 1 else _m1(sid.Ge, n).reshape(n, n, 3, n)
    geo = {}
    stiff = sid.groups.get(GROUP_STIFFENING, {}) if getattr(sid, "groups", None) else {}
    for key in ("Cr", "Oe"):
        if key in stiff and not isinstance(stiff[key], str):
            geo[key] = np.asarray(stiff[key], dtype=float)
    return BodyData(
        name=name, kind="flexible", nq=n, mass=float(sid.mass),
        mdCM0=_m0(sid.mdCM)[:, 0], mdCM1=_m1(sid.mdCM, n)[:, 0, :],
        J0=_m0(sid.J), J1=_m1(sid.J, n),
        Ct0=_m0(sid.Ct), Ct1=_m1(sid.Ct, n), Cr0=_m0(sid.Cr), Cr1=_m1(sid.Cr, n),
        Me=_m0(sid.Me),
        Gr0=_m0(sid.Gr).reshape(3, n, 3), Gr1=gr1,
        Ge0=_m0(sid.Ge).reshape(n, n, 3), Ge1=ge1,
        Oe0=_m0(sid.Oe), Oe1=_m1(sid.Oe, n),
        ksigma0=_m0(sid.ksigma)[:, 0], ksigma1=_m1(sid.ksigma, n)[:, 0, :],
        Ke=_m0(sid.Ke), De=_m0(sid.De),
        nodes=nodes, geometric=geo, source=source,
        frequencies_hz=None if sid.frequencies_hz is None else np.asarray(sid.frequencies_hz, dtype=float),
        mode_names=list(sid.mode_names) if sid.mode_names else list(sid.refmod.ielastq),
        section_forces=(sid.groups or {}).get(GROUP_SECTION_FORCES),
        mesh_points=None if sid.mesh is None else sid.mesh.get("points"),
        mesh_cells=None if sid.mesh is None else sid.mesh.get("cells"),
        mode_fields=sid.fields, mesh_origin=mesh_origin(sid.conventions),
        sigma_rows=sigma_rows(sid.conventions),
        stress_points=(sid.groups or {}).get(GROUP_STRESS_POINTS),
        inertia2=_inertia2(sid, n),
        no_geometric_stiffness=str(conv.get("geometric_stiffening", "")).startswith("none"),
    )


def _inertia2(sid, n: int) -> np.ndarray | None:
    """A (3, 3, nq, nq) of the side group inertia, or None where the SID has none."""
    g = (getattr(sid, "groups", None) or {}).get(GROUP_INERTIA) or {}
    A = g.get("A")
    if A is None or isinstance(A, str) or np.shape(A) != (3, 3, n, n):
        return None
    return np.asarray(A, dtype=float)


# the side group of the second-order mass integrals (A[a, b, k, l] = int Phi_k,a Phi_l,b dm)
GROUP_INERTIA = getattr(_sid, "GROUP_INERTIA", "inertia")
# the side group of the stresses at the points a solid model names (labels, xyz, sigma (np, 6, nq))
GROUP_STRESS_POINTS = getattr(_sid, "GROUP_STRESS_POINTS", "stress_points")


def sigma_rows(conventions: dict | None) -> tuple[str, ...] | None:
    """The names of the six node sigma rows as the SID's ``sigma_convention`` states them
    ("node sigma rows (N, Qy, Qz, T, My, Mz) per unit q ..."): None when the file does not say."""
    text = (conventions or {}).get("sigma_convention", "")
    m = re.search(r"sigma rows\s*\(([^()]*)\)", str(text))
    if not m:
        return None
    names = tuple(n.strip() for n in m.group(1).split(","))
    ok = len(names) == 6 and all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,15}", n) for n in names)
    return names if ok and len(set(names)) == 6 else None


def mesh_origin(conventions: dict | None) -> np.ndarray:
    """The body frame origin in the coordinates of the SID's mesh points [m]: the reducer states
    it in the conventions (``body_origin = "(x, y, z) m in model coordinates ..."``); zero when
    the file does not say."""
    text = (conventions or {}).get("body_origin", "")
    m = re.match(r"\s*\(\s*([^,()]+),\s*([^,()]+),\s*([^,()]+)\)", str(text))
    if m:
        try:
            v = np.array([float(g) for g in m.groups()])
            if np.all(np.isfinite(v)):
                return v
        except ValueError:
            pass
    return np.zeros(3)


_CACHE: dict = {}


def load_sid_body(path, name: str) -> BodyData:
    """Read a SID file (flexsid.sid.read_sid_hdf5), refuse it where it is unfit to simulate
    (flexsid.sid.physics_problems: non-finite values, mass <= 0, Me not symmetric positive
    definite, Ke not symmetric positive semi-definite, side groups of wrong shape) and adapt it;
    files are read once per process (keyed by path, size and modification time)."""
    p = Path(path).resolve()
    if not p.is_file():
        raise InputError("SID file not found", file=str(path))
    st = p.stat()
    key = (str(p), st.st_mtime_ns, st.st_size)
    sid = _CACHE.get(key)
    if sid is None:
        sid = read(p)  # any readable format, by suffix (flexsid.sid.formats)
        problems = physics_problems(sid)
        if problems:
            where, message = problems[0]
            more = f" (and {len(problems) - 1} more problems; flexsid validate lists them)" if len(problems) > 1 else ""
            raise InputError(f"{message}; a body with this SID cannot be simulated{more}", file=str(path), field=where)
        _CACHE[key] = sid
    return body_data_from_sid(sid, name, source=str(path))

