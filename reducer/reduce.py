"""reduce(model, modeset) -> SID: the complete Standard Input Data of a body for a mode set.

Chain: mode set -> basis (eigen + static modes, transformed, checked, normalised, optionally
orthonormalised) -> frame support and origin -> stiffening statics (one factorisation, every
unit load) -> mass-type objects, geometric first-order terms, node frames, modal stresses,
damping -> SID with conventions, provenance, mesh and full-field shapes.

Planar models (frame1d, plane2d) and spatial ones (frame3d, solids; ``model.dim == 3``) take the
same chain; a spatial body's SID has every object with its out-of-plane entries (docs/reducer.md,
"Spatial bodies").
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from flexsid import __version__
from flexsid.errors import InputError
from flexsid.sid import CONVENTIONS, GROUP_INERTIA, GROUP_MODES, GROUP_SECTION_FORCES, GROUP_STIFFENING, SID, Refmod, format_for
from flexsid.sid import write as write_sid
from preprocess.eigen import check_direction, kind_rule, kind_scheme
from preprocess.fe_model import FEModel
from preprocess.interface import describe_ties
from preprocess.supports import end_nodes

from . import stress
from .basis import Basis, build_basis
from .fields import component_masses
from .frames import (
    SolverCache,
    frame_origin,
    frame_support,
    stiffening_loads,
    stiffening_projections,
)
from .modeset import Damping, ModeSet, check_model_fit, load_modeset
from .sid_objects import body_objects, geometric_terms, mass_objects, node_objects

STIFFENING_RULE = ("M1 of phi, psi (minus: right-hand side), Ct, Cr, Oe (plus: left-hand side) = "
                   "Se^T K_G(u) Se, u the static solution of the unit load under the frame's support "
                   "(Buckens: inertia relief); Cr and Oe add their mass parts")
SIGMA_CONVENTION = ("node sigma rows (Fx, Fy, Fz, Mx, My, Mz) = (N, Q, 0, 0, 0, M) per unit q: section force "
                    "and moment on the part x- of a cut from the part x+ (tension +, M = EI v''), from the "
                    "element right of the node (left at the last node); M0 = 0 (no pre-stress)")
STIFFENING_RULE_3D = ("M1 of phi, psi (minus: right-hand side), Ct, Cr, Oe (plus: left-hand side) = "
                      "Se^T K_G(u) Se, u the static solution of the unit load under the frame's support "
                      "(Buckens: inertia relief): node forces x, y, z and torques x, y, z at every node, "
                      "accelerations x, y, z (-M St), angular accelerations x, y, z (-M Sr), spin products "
                      "xx, yy, zz, xy, yz, zx (the body load of -rho E_i c); Cr and Oe add their mass parts")
NO_STIFFENING_RULE = ("none: the model (assembled matrices) carries no geometric stiffness, so the first-order "
                      "terms M1 of phi, psi, Ct, Cr, Oe hold their mass parts only (no stiffening)")
# the node sigma rows of spatial families where reducer.stress does not state them
SIGMA_CONVENTION_3D = {
    "frame3d": ("node sigma rows (N, Qy, Qz, T, My, Mz) per unit q [N, N m] in the member's local axes: force and "
                "moment on the part before a cut from the part after it; M0 = 0 (no pre-stress)"),
    "solid": ("node sigma rows (xx, yy, zz, yz, xz, xy) per unit q [Pa] in model axes (Voigt), averaged over the "
              "points tied to the node; M0 = 0 (no pre-stress)"),
}


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K v = lam M v for symmetric K and positive definite M: (lam ascending, V with V^T M V = I)."""
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    lam, W = np.linalg.eigh(Li @ K @ Li.T)
    return lam, Li.T @ W


def damping_matrix(d: Damping, Me: np.ndarray, Ke: np.ndarray, file: str | None = None) -> np.ndarray:
    """De [per unit q]: zero, alpha Me + beta Ke (rayleigh), or Me V diag(2 zeta_i omega_i) V^T Me
    (modal, V the Me-normalised eigenvectors of (Ke, Me), zeta_i for the i-th lowest)."""
    nq = Me.shape[0]
    if d.kind == "none":
        return np.zeros((nq, nq))
    if d.kind == "rayleigh":
        return d.alpha * Me + d.beta * Ke
    z = np.asarray(d.ratios, dtype=float)
    if z.size == 1:
        z = np.full(nq, z[0])
    if z.size != nq:
        raise InputError(f"has {z.size} ratios for {nq} modes: give one, or one per mode", file=file,
                         field="damping.ratios")
    lam, V = generalized_eigh(Ke, Me)
    MV = Me @ V
    De = (MV * (2 * z * np.sqrt(np.maximum(lam, 0.0)))) @ MV.T
    return 0.5 * (De + De.T)


def _mesh_and_fields(model: FEModel, Se: np.ndarray) -> tuple[dict | None, dict | None]:
    if model.mesh_points is None or model.point_dofs is None:
        return None, None
    if model.dim == 3:
        return _mesh_and_fields_3d(model, Se)
    pts = np.zeros((model.mesh_points.shape[0], 3))
    pts[:, :2] = model.mesh_points
    pd = model.point_dofs
    nq = Se.shape[1]
    disp = np.zeros((nq, pts.shape[0], 3))
    for c in (0, 1):
        ok = pd[:, c] >= 0
        disp[:, ok, c] = Se[pd[ok, c]].T
    fields = {"displacement": disp}
    if np.any(pd[:, 2] >= 0):
        rot = np.zeros((nq, pts.shape[0]))
        ok = pd[:, 2] >= 0
        rot[:, ok] = Se[pd[ok, 2]].T
        fields["rotation"] = rot
    sig = stress.point_stresses(model, Se)
    if sig is not None:
        fields["stress"] = sig
    return {"points": pts, "cells": {k: np.asarray(v) for k, v in model.mesh_cells.items()}}, fields


def _mesh_and_fields_3d(model: FEModel, Se: np.ndarray) -> tuple[dict, dict]:
    """Mesh points (npoints, 3) [m]; displacement (nq, npoints, 3) [m], rotation (nq, npoints, 3)
    [rad] where the points have rotation DOFs (frame3d), stress (nq, npoints, 6) [Pa] where the
    family has a stress field (solids, Voigt xx, yy, zz, yz, xz, xy)."""
    pts = np.asarray(model.mesh_points, dtype=float)
    pd = np.asarray(model.point_dofs)
    nq = Se.shape[1]
    fields = {}
    for key, cols in (("displacement", (0, 1, 2)), ("rotation", (3, 4, 5))):
        have = pd[:, list(cols)] >= 0
        if key == "rotation" and not have.any():
            continue
        out = np.zeros((nq, pts.shape[0], 3))
        for a, c in enumerate(cols):
            ok = have[:, a]
            out[:, ok, a] = Se[pd[ok, c]].T
        fields[key] = out
    sig = stress.point_stresses(model, Se)
    if sig is not None:
        fields["stress"] = np.asarray(sig)
    return {"points": pts, "cells": {k: np.asarray(v) for k, v in model.mesh_cells.items()}}, fields


PLANAR_CONVENTIONS = {
    "planar": ("planar model: z components zero, all mass at z = 0 (J_xx = int y^2 dm, J_yy = int x^2 dm); "
               "out-of-plane loads (a_z, omega_x/y-dot, spin products yz, zx) give no stiffening"),
    "fields": "displacement (mode, point, xyz) [m]; rotation (mode, point) [rad]; "
              "stress (mode, point, [sxx, syy, sxy]) [Pa], averaged over the cells at a point",
}


def _spatial_conventions(model: FEModel) -> dict[str, str]:
    return {
        "spatial": (f"spatial {model.family} model: every object with its x, y, z entries, body frame = model axes; "
                    "mode kinds axial, torsion, bending_y (deflection along local y), bending_z (along local z), "
                    "bending (both planes), other"),
        "fields": ("displacement (mode, point, xyz) [m]; rotation (mode, point, xyz) [rad] where the points have "
                   "rotation DOFs; stress (mode, point, [xx, yy, zz, yz, xz, xy]) [Pa], averaged over the cells at "
                   "a point, where the family has a stress field"),
    }


def _sigma_convention(model: FEModel) -> str:
    fn = getattr(stress, "sigma_convention", None)
    if fn is not None:
        return fn(model)
    if model.dim != 3:
        return SIGMA_CONVENTION
    return SIGMA_CONVENTION_3D["frame3d" if model.family == "frame3d" else "solid"]


def _side_groups_3d(model: FEModel, Se: np.ndarray) -> dict:
    """The stress side groups of a spatial body: ``section_forces`` along frame3d members and
    ``stress_points`` at the points a solid names (reducer.stress), where the model has them."""
    out = {}
    for name, fn in ((GROUP_SECTION_FORCES, "section_force_group"), ("stress_points", "stress_point_group")):
        f = getattr(stress, fn, None)
        g = f(model, Se) if f is not None else None
        if g is not None:
            out[name] = g
    return out


STAGES = ("eigen", "static modes", "stiffening", "stresses", "write")


def _no_stage(name: str) -> None:
    return None


def _prewarm_eigen(model: FEModel, ms: ModeSet, cache: SolverCache) -> None:
    """Solve the eigenproblems of the mode set's eigen groups (one per support and direction, for
    the largest count asked), so that build_basis finds them in the cache."""
    from preprocess.supports import make_support

    from .basis import mode_cache

    for key in ("root", "tip"):
        if getattr(ms, key) is not None:
            model.node(getattr(ms, key), file=ms.file, field=key)
    mc = mode_cache(model, cache)
    largest: dict = {}
    for g in ms.eigen:
        for key in ("root", "tip"):
            if getattr(g, key) is not None:
                model.node(getattr(g, key), file=ms.file, field=f"{g.field}.{key}")
        k = (g.support, g.root, g.tip, g.direction)
        if k not in largest or g.count > largest[k].count:
            largest[k] = g
    for (support, root, tip, direction), g in largest.items():
        mc.get(make_support(model, support, root=root, tip=tip), direction, g.count, g, ms.file)


def mesh_provenance(model: FEModel) -> dict[str, str]:
    """``mesh_file`` (the mesh file's name) and ``mesh_sha256`` (SHA-256 of its bytes) of a model
    read from a mesh file; both empty strings for a model that builds its own mesh."""
    path = model.meta.get("mesh_file")
    if not path:
        return {"mesh_file": "", "mesh_sha256": ""}
    digest = model.meta.get("mesh_sha256")
    if not digest:
        h = hashlib.sha256()
        try:
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
            digest = h.hexdigest()
        except OSError as exc:
            raise InputError(f"cannot be read again for its digest: {exc.strerror or exc}", file=str(path)) from None
    return {"mesh_file": os.path.abspath(str(path)), "mesh_sha256": str(digest)}


def reduce(model: FEModel, modeset: ModeSet | str | Path, *, fields: bool = True, stage=None) -> SID:
    """The SID of ``model`` for the mode set (a ModeSet, a file or a name in data/modesets).

    ``stage``: called with the name of each stage as it begins (:data:`STAGES` but "write"), for
    progress reports.
    """
    stage = stage or _no_stage
    ms = modeset if isinstance(modeset, ModeSet) else load_modeset(modeset)
    spatial = model.dim == 3
    check_model_fit(ms, model)
    if not spatial:
        for g in ms.eigen:
            check_direction(model, g.direction, file=ms.file, field=g.field + ".direction")
    cache = SolverCache(model)
    stage("eigen")
    _prewarm_eigen(model, ms, cache)
    stage("static modes")
    basis: Basis = build_basis(model, ms, cache)
    Se = basis.shapes
    nq = Se.shape[1]
    fsup = frame_support(model, ms.frame, ms.root, ms.tip)
    root = ms.root if ms.root is not None else end_nodes(model)[0]
    origin = frame_origin(model, ms.origin, root=root, file=ms.file)

    stage("stiffening")
    loads = stiffening_loads(model, origin)
    G, _ = stiffening_projections(model, cache.solver(fsup), Se, loads)
    labels = list(model.named_nodes)
    geo = geometric_terms(loads, G, nq, labels)
    mo = mass_objects(model, Se, origin, component_masses(model), Ke=basis.stiffness)
    orth = ms.orthonormalise is not None
    ritz = ms.orthonormalise == "ritz"
    if orth and _near(mo["Me"], np.eye(nq)):  # orthonormalised: set round-off away (Me = I exactly)
        mo["Me"] = np.eye(nq)
    if ritz and _near(mo["Ke"], np.diag(np.diag(mo["Ke"]))):
        mo["Ke"] = np.diag(np.diag(mo["Ke"]))
    Me, Ke = mo["Me"], mo["Ke"]
    De = damping_matrix(ms.damping, Me, Ke, ms.file)
    body = body_objects(mo, geo, De)
    stage("stresses")
    frames = node_objects(model, Se, origin, geo, stress.node_sigma(model, Se))

    freq = np.sqrt(np.maximum(np.diag(Ke), 0.0) / np.diag(Me)) / (2 * np.pi)
    ritz_hz = np.sqrt(np.maximum(generalized_eigh(Ke, Me)[0], 0.0)) / (2 * np.pi)
    o3 = [float(v) for v in origin] + [0.0] * (3 - len(origin))
    conventions = {
        **CONVENTIONS,
        "frame_type": ms.frame,
        "frame_support": fsup.describe(),
        "body_origin": f"({o3[0]!r}, {o3[1]!r}, {o3[2]!r}) m in model coordinates ({ms.origin})",
        "mode_normalisation": ("unit modal mass per column (Phi_j^T M Phi_j = 1)"
                               + ("; mass-orthonormal, Me = I" if orth else "")
                               + ("; Ritz modes, Ke diagonal" if ritz else "")),
        "damping": ms.damping.describe(),
        "geometric_stiffening": (NO_STIFFENING_RULE if model.meta.get("geometric_stiffness", True) is False
                                 else STIFFENING_RULE_3D if spatial else STIFFENING_RULE),
        "sigma_convention": _sigma_convention(model),
        **(_spatial_conventions(model) if spatial else PLANAR_CONVENTIONS),
        "mode_kinds": kind_rule(kind_scheme(model)),
    }
    provenance = {
        "flexsid_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "model_name": model.name,
        "model_file": str(model.source),
        "model_sha256": str(model.meta.get("file_sha256", "")),
        "model_family": model.family,
        "model_ndof": str(model.ndof),
        "modeset_name": ms.name,
        "modeset_file": ms.file,
        "modeset_sha256": ms.sha256,
        "modeset_text": ms.text,
        "notes": json.dumps(basis.notes),
        **mesh_provenance(model),
        "interface_ties": json.dumps(describe_ties(model)),
    }
    if "overrides" in model.meta:
        provenance["model_overrides"] = json.dumps(model.meta["overrides"], default=str)
    groups = {
        GROUP_MODES: {"types": basis.types, "groups": basis.groups, "ritz_frequencies_hz": ritz_hz},
        GROUP_STIFFENING: {"Cr": geo["Cr"], "Oe": geo["Oe"], "loads": [ld.name for ld in loads],
                       "description": "geometric parts of Cr.M1 and Oe.M1 (the rest is their mass part); "
                                      "phi, psi, Ct M1 are geometric only"},
    }
    groups[GROUP_INERTIA] = {"A": mo["A"], "index_order": "a, b, k, l",
                             "description": "A[a, b, k, l] = int Phi_k,a Phi_l,b dm [kg] in body axes: the "
                                            "second-order mass integrals (Me = sum_a A[a, a])"}
    if spatial:
        groups.update(_side_groups_3d(model, Se))
    else:
        groups[GROUP_SECTION_FORCES] = {**stress.element_end_forces(model, Se), "index_order": "station, mode",
                                        "description": "section forces N, Q [N], M [N m] per unit q at the element "
                                                       "ends, on each side; " + SIGMA_CONVENTION.split(": ", 1)[1]}
    mesh = flds = None
    if fields:
        mesh, flds = _mesh_and_fields(model, Se)
    return SID(
        refmod=Refmod(mass=mo["mass"], nelastq=nq, ielastq=list(basis.names)),
        frames=frames, **body,
        frequencies_hz=freq, mode_kinds=list(basis.kinds), mode_names=list(basis.names),
        conventions=conventions, provenance=provenance, mesh=mesh, fields=flds, groups=groups,
    )


def _near(A: np.ndarray, B: np.ndarray, rtol: float = 1e-8) -> bool:
    """A equals B up to round-off (relative to the largest entry of B)."""
    return bool(np.abs(A - B).max(initial=0.0) <= rtol * max(np.abs(B).max(initial=0.0), 1e-300))


def reduce_to_file(model: FEModel, modeset: ModeSet | str | Path, output: str | Path, *, fields: bool = True,
                   stage=None) -> SID:
    """reduce() and write the SID to ``output`` atomically; returns the SID.

    Parameters
    ----------
    model : FEModel
        The FE model of the body.
    modeset : ModeSet, str or Path
        The mode set (an object, a shipped name or a file).
    output : str or Path
        The SID file, in the format its suffix names (:func:`flexsid.sid.format_for`: ``.sid_fem``
        SID_FEM, ``.vtu`` VTU); any other name is HDF5 (``.sid.h5`` by convention).
    fields : bool
        Keep the mesh and the full-field mode shapes in the file.
    stage : callable, optional
        As in :func:`reduce`, called with "write" before the file is written.
    """
    sid = reduce(model, modeset, fields=fields, stage=stage)
    (stage or _no_stage)("write")
    try:
        fmt = format_for(output, None, "writer").name
    except InputError:  # a name that no format claims: HDF5, as flexsid always wrote
        fmt = "hdf5"
    write_sid(sid, output, fmt)
    return sid
