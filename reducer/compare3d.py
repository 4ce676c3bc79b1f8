"""Comparing mode sets of a spatial model (frame3d, solids, imported decks, assembled matrices).

The frequency part is the planar one (:func:`reducer.compare.ritz_results`: Ritz modes of each set's
span under its frame's support, matched by the mass-weighted MAC to the FE modes of that support),
with what a spatial body adds:

- ``mac``: the MAC of a Ritz mode with the **eigenspace** of its matched FE mode (the FE modes
  within :data:`CLUSTER_RTOL` of its frequency): the bending pair of a square section, which the
  eigen solver returns in any rotation, reads 1 for an exact mode; it is the plain MAC where the
  frequency is simple.
- ``fe_capture``: for every FE mode of the support computed, its M-norm share in the set's span
  (sum over the Ritz modes of their MAC with it); shares >= :data:`CAPTURE_SHARE` are captured.
- ``ritz_bound``: the k-th lowest Ritz frequency against the k-th lowest FE one (the Poincare
  separation theorem: f_k(Ritz) >= f_k(FE) for every k).

A static load case (node forces fx, fy, fz [N], torques mx, my, mz [N m], gravity [gx, gy, gz]
[m/s^2], model axes) is solved with every set, q = (X^T K X)^-1 X^T f, u = X q (inertia relief
for a free frame), and with the full FE model under the same support: the displacements and
rotations at the named nodes; for frame3d the six section forces N, Qy, Qz [N], T, My, Mz [N m]
along the members (member local axes) from the element end forces of u, as a SID's modal section
forces give them; for solids the Cauchy stress (Voigt xx, yy, zz, yz, xz, xy) [Pa, model axes] at
the model's ``[stress_points]``. docs/compare.md, "Spatial models".
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.linalg as sla

from flexsid.console import progress
from flexsid.errors import InputError
from flexsid.sid import skew
from preprocess.fe_model import FEModel
from preprocess.strain_energy import stiffness_gram
from preprocess.supports import end_nodes

from .compare import Comparison, SetResult, _errors, checked_modesets, mac_matrix, ritz_results
from .frames import SolverCache
from .loadcase import LoadCase
from .stress import FRAME3D_FORCES, VOIGT

CLUSTER_RTOL = 1e-6  # FE frequencies this close (relative) form one eigenspace for the MAC
CAPTURE_SHARE = 0.99  # an FE mode with at least this M-norm share in a set's span is captured by it
EQUILIBRIUM_RTOL = 1e-6  # as the planar comparison's
NODE_DOFS = ("u", "v", "w", "theta_x", "theta_y", "theta_z")

log = logging.getLogger("reducer.compare")


def check_loadcase(model: FEModel, lc: LoadCase) -> None:
    """Refuse what a spatial comparison cannot apply: line loads (planar beams) and prestress."""
    if lc.line_loads:
        raise InputError("line_load is a planar beam load; a spatial model takes node_force (fx, fy, fz), "
                         "node_torque (mx, my, mz) and gravity ([gx, gy, gz])", file=lc.file, field="line_load")
    if lc.prestress is not None:
        raise InputError("prestress (K_G of a normal force) is for planar beams in this version; remove "
                         "[prestress] for a spatial model", file=lc.file, field="prestress")


def equilibrium_3d(model: FEModel, f: np.ndarray, rtol: float = EQUILIBRIUM_RTOL) -> dict:
    """The loads' resultant force (fx, fy, fz) [N] and moment (mx, my, mz) [N m] about the root
    node (the first named node), model axes; ``balanced`` where |force| <= ``rtol`` sum |f| and
    |moment| <= ``rtol`` sum |f| x the model's extent (sums over the translation DOFs)."""
    root = end_nodes(model)[0]
    origin = np.asarray(model.node(root).position, dtype=float)
    R = model.rigid_fields(tuple(origin))
    r = R.T @ f
    trans = np.abs(R[:, :3]).sum(axis=1) > 0.5  # the DOFs a rigid translation moves
    scale = float(np.abs(f[trans]).sum())
    extent = float(np.ptp(model.dof_xyz, axis=0).max())
    tol_f, tol_m = rtol * scale, rtol * scale * extent
    return {"force_n": (r[:3] + 0.0).tolist(), "moment_nm": (r[3:] + 0.0).tolist(), "about_node": root,
            "about_point_m": origin.tolist(), "axes": "model (body frame of the load components)",
            "load_scale_n": scale, "rtol": rtol,
            "balanced": bool(np.linalg.norm(r[:3]) <= tol_f and np.linalg.norm(r[3:]) <= tol_m),
            "balance_lateral_added_n": {}}


def equilibrium_message(lc: LoadCase, eq: dict) -> str:
    """One line: the spatial load case is not self-equilibrated, with its resultant."""
    f, m = eq["force_n"], eq["moment_nm"]
    return (f"load case {lc.name!r} is not self-equilibrated on the free body: resultant force "
            f"({f[0]:.6g}, {f[1]:.6g}, {f[2]:.6g}) N, moment ({m[0]:.6g}, {m[1]:.6g}, {m[2]:.6g}) N m about node "
            f"{eq['about_node']!r} (model axes); the frame's supports take it as reactions (a Buckens frame: "
            "inertia relief)")


def eigenspace_mac(mac: np.ndarray, match: np.ndarray, fe_hz: np.ndarray, rtol: float = CLUSTER_RTOL) -> np.ndarray:
    """Per reduced mode i: sum of ``mac[i, k]`` over the FE modes k whose frequency is within
    ``rtol`` of that of its match (NaN where ``match`` is -1)."""
    out = np.full(match.size, np.nan)
    for i, k in enumerate(match):
        if k >= 0:
            same = np.abs(fe_hz - fe_hz[k]) <= rtol * fe_hz[k]
            out[i] = float(mac[i, same].sum())
    return out


def fe_capture(mac: np.ndarray, fe_hz: np.ndarray, share: float = CAPTURE_SHARE) -> dict:
    """Which FE modes a set's span holds: each FE mode's M-norm share in it (the column sums of
    the MAC of M-orthonormal Ritz modes with M-normalised FE modes), and those >= ``share``."""
    s = np.minimum(mac.sum(axis=0), 1.0)
    return {"fe_frequencies_hz": fe_hz.tolist(), "share": s.tolist(), "captured": np.flatnonzero(s >= share).tolist(),
            "threshold": share}


def ritz_bound(f_ritz: np.ndarray, fe_hz: np.ndarray, rtol: float = 1e-9) -> dict:
    """The k-th lowest Ritz frequency against the k-th lowest FE frequency of the same support:
    ``min_rel`` = min_k (f_k / f_FE,k - 1) over the k that have an FE mode computed, ``holds``
    where it is >= -``rtol`` (round-off)."""
    fr = np.sort(f_ritz)
    n = min(fr.size, fe_hz.size)
    rel = fr[:n] / fe_hz[:n] - 1.0
    return {"min_rel": float(rel.min()) if n else None, "holds": bool(n == 0 or rel.min() >= -rtol), "compared": n}


class _Reference3D:
    """FE solutions of the load case, one per support (inertia relief on a free one)."""

    def __init__(self, model: FEModel, lc: LoadCase, cache: SolverCache):
        check_loadcase(model, lc)
        self.model, self.lc, self.cache = model, lc, cache
        self.f = lc.vector(model)
        self._by_support: dict[str, dict] = {}

    def solve(self, support) -> dict:
        key = support.describe()
        if key not in self._by_support:
            solver = self.cache.solver(support)
            self._by_support[key] = {"u": solver.solve(self.f), "solver": solver, "f": self.f}
        return self._by_support[key]

    def line_loads(self, solver):
        """frame3d: the distributed loads of the FE solution (gravity and, on a free body, the
        d'Alembert loads of the rigid acceleration that balances the loads), or None."""
        fe = self.model.fe
        g = self.lc.gravity
        out = None
        if g is not None:
            g3 = np.zeros(3)
            g3[: len(g)] = g
            out = fe.body_line_loads(g3, np.zeros((3, 3)), np.zeros(3))
        if solver.inertia_relief:
            R = solver.system.rigid
            o = np.asarray(self.model.node(end_nodes(self.model)[0]).position, dtype=float)
            a = np.linalg.lstsq(self.model.rigid_fields(tuple(o)), R @ (R.T @ self.f), rcond=None)[0]
            relief = fe.body_line_loads(-a[:3], -skew(a[3:]), o)
            out = relief if out is None else out + relief
        return out


def _node_results(model: FEModel, u: np.ndarray, u_fe: np.ndarray) -> dict:
    out = {}
    for label, nd in model.named_nodes.items():
        d = list(nd.dofs)
        names = NODE_DOFS[: len(d)]
        row = {k: float(u[i]) for k, i in zip(names, d)}
        row.update({f"fe_{k}": float(u_fe[i]) for k, i in zip(names, d)})
        out[label] = row
    return out


def _node_errors(model: FEModel, u: np.ndarray, u_fe: np.ndarray) -> dict:
    """Per named node: |translation error| [m], |rotation error| [rad], the first relative to |FE translation|."""
    out = {}
    for label, nd in model.named_nodes.items():
        d = np.asarray(nd.dofs)
        dt, t = u[d[:3]] - u_fe[d[:3]], u_fe[d[:3]]
        row = {"translation_m": float(np.linalg.norm(dt)),
               "translation_rel": float(np.linalg.norm(dt) / max(np.linalg.norm(t), 1e-300))}
        if d.size >= 6:
            row["rotation_rad"] = float(np.linalg.norm(u[d[3:6]] - u_fe[d[3:6]]))
        out[label] = row
    return out


def _stress_points(model: FEModel, U: np.ndarray) -> np.ndarray | None:
    """(k, np, 6) [Pa] Voigt stresses of the fields U (ndof, k) at the model's stress points, or None."""
    sp = (model.meta or {}).get("stress_points")
    if model.family != "solid3d" or not sp:
        return None
    from .stress import cell_point_stress

    return cell_point_stress(model, U, sp["block"], sp["cell"], sp["xi"])


def _von_mises(s: np.ndarray) -> np.ndarray:
    xx, yy, zz, yz, xz, xy = np.moveaxis(s, -1, 0)
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3 * (yz**2 + xz**2 + xy**2))


def _static_3d(model: FEModel, ref: _Reference3D, sup, X: np.ndarray, xs) -> dict:
    """The Ritz solution of one set against the FE solution of its support (module docstring)."""
    sol = ref.solve(sup)
    solver, u_fe = sol["solver"], sol["u"]
    fb = solver.balance(sol["f"][:, None])[:, 0]
    R = solver.system.rigid
    if R.shape[1]:  # deformation relative to a frame with rigid modes (Buckens), as the FE reference
        X = X - R @ (R.T @ (model.M @ X))
    Kr = stiffness_gram(model, X)
    q = sla.solve(0.5 * (Kr + Kr.T), X.T @ fb, assume_a="sym")
    u = X @ q
    out = {"q": q, "nodes": _node_results(model, u, u_fe), "boundary": None,
           "errors_vs_fe": {"nodes": _node_errors(model, u, u_fe)}, "errors_vs_boundary": None}
    if model.family == "frame3d":
        both = model.fe.section_forces(np.column_stack([u, u_fe]), xs)
        for k in FRAME3D_FORCES:
            out[k], out[f"fe_{k}"] = both[k][:, 0], both[k][:, 1]
            out["errors_vs_fe"][k] = _errors(out[k], out[f"fe_{k}"])
    sig = _stress_points(model, np.column_stack([u, u_fe]))
    if sig is not None:
        labels = list(model.meta["stress_points"]["labels"])
        vm = _von_mises(sig)
        out["stress_points"] = {lab: {"sigma_pa": sig[0, i], "fe_sigma_pa": sig[1, i], "von_mises_pa": vm[0, i],
                                      "fe_von_mises_pa": vm[1, i]} for i, lab in enumerate(labels)}
        d = sig[0] - sig[1]
        out["errors_vs_fe"]["sigma"] = {"max_pa": float(np.abs(d).max()),
                                        "max_rel": float(np.abs(d).max() / max(vm[1].max(), 1e-300)),
                                        "components": list(VOIGT)}
    return out


def _reference_summary(model: FEModel, ref: _Reference3D, sol: dict, xs) -> dict:
    """The FE solution of one support: named-node displacements; frame3d: the exact section
    forces (element end forces with the distributed loads) at the stations; solids: the stress
    at the stress points."""
    u = sol["u"]
    out = {"nodes": {k: {n: v for n, v in r.items() if not n.startswith("fe_")}
                     for k, r in _node_results(model, u, u).items()}}
    if model.family == "frame3d":
        sf = model.fe.section_forces(u, xs, loads=ref.line_loads(sol["solver"]))
        out["section_forces_exact"] = {k: sf[k] for k in FRAME3D_FORCES}
    sig = _stress_points(model, u[:, None])
    if sig is not None:
        out["stress_points_sigma_pa"] = sig[0]
    return out


def compare_spatial(model: FEModel, modesets: list, loadcase: LoadCase | None = None, nstations: int = 201,
                    cache: SolverCache | None = None) -> Comparison:
    """Compare mode sets on the spatial ``model`` (module docstring); arguments as
    :func:`reducer.compare.compare` (``nstations``: stations along the members of a frame3d)."""
    t0 = time.perf_counter()
    cache = cache or SolverCache(model)
    sets = checked_modesets(model, modesets, nstations)
    ref = _Reference3D(model, loadcase, cache) if loadcase is not None else None
    xs = model.fe.force_stations(nstations) if ref is not None and model.family == "frame3d" else None
    eq = None
    if ref is not None:
        eq = equilibrium_3d(model, ref.f)
        if not eq["balanced"]:
            log.warning(equilibrium_message(loadcase, eq))
    bar = progress(total=len(sets) * (2 if ref is not None else 1), desc="compare: mode sets", unit="step")
    fe: dict = {}
    results: list[SetResult] = []
    for res, basis, sup in ritz_results(model, sets, cache, bar, fe_out=fe):
        fm = fe[res.support]
        mac = mac_matrix(model, res.modes, fm.shapes)
        res.mac = eigenspace_mac(mac, res.fe_mode_index, fm.frequencies_hz)
        res.spatial = {"mac_kind": f"eigenspace (FE modes within {CLUSTER_RTOL:g} of the matched frequency)",
                       "fe_capture": fe_capture(mac, fm.frequencies_hz),
                       "ritz_bound": ritz_bound(res.frequencies_hz, fm.frequencies_hz),
                       "mac_matrix": mac}
        if ref is not None:
            bar.set_postfix_str(f"{res.name}: load case", refresh=False)
            res.static = _static_3d(model, ref, sup, basis.shapes, xs)
            bar.update()
        results.append(res)
    bar.close()
    comp = Comparison(model, loadcase, results, xs, equilibrium=eq)
    if ref is not None:
        comp.reference = {k: _reference_summary(model, ref, v, xs) for k, v in ref._by_support.items()}
        if xs is not None:
            sf = model.fe.section_forces(np.zeros(model.ndof), xs)
            comp.stations = {"member": sf["member"], "s": sf["s"], "xyz": sf["xyz"]}
    comp.timing_s = time.perf_counter() - t0
    return comp
