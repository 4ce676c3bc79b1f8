"""Comparing mode sets (the paper's section 2.4 as a tool): frequencies, MAC, static Ritz solutions
and their internal forces against the full FE model and against the boundary values of eq. (7).

Each set under the support of its frame (chord, tangent, Buckens); reduced modes split into those
of the set's eigenmodes and of its static modes; the load case's out-of-balance measured by
:func:`equilibrium` (warned above :data:`EQUILIBRIUM_RTOL`); one SolverCache and one eigen solve
per support for all sets. docs/compare.md states the method and what it prints.
"""

from __future__ import annotations

import dataclasses
import logging
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from flexsid.console import progress
from flexsid.errors import InputError
from flexsid.limits import check_count
from preprocess import loads
from preprocess.eigen import classify, solve_modes
from preprocess.fe_model import DOF_NAMES, DOF_U, DOF_V, FEModel
from preprocess.statics import StaticSolver
from preprocess.strain_energy import stiffness_gram
from preprocess.supports import make_support, support_constraints
from preprocess.symmetry import projector

from .basis import build_basis, mode_cache
from .frames import SolverCache, frame_support
from .loadcase import LoadCase
from .modeset import ModeSet, check_against_model, load_modeset

MAX_FE_MODES = 60  # larger models: the lowest nq + 10 FE modes per support (at most this many)
SMALL_MODEL = 2000  # up to this many DOFs: all FE modes up to 1.5 x the highest reduced frequency
EQUILIBRIUM_RTOL = 1e-6  # out-of-balance force (moment) above this share of the loads' sum |f| (x extent): warned
REFERENCE_LABEL = "boundary values implied by the loads"

log = logging.getLogger(__name__)


@dataclass
class SetResult:
    name: str
    frame: str
    support: str
    nq: int
    shape_names: list[str]
    frequencies_hz: np.ndarray
    fe_frequencies_hz: np.ndarray  # the matched FE modes' frequencies
    fe_mode_index: np.ndarray  # which FE mode (0-based, of the frame's support) each reduced mode
    # matches by the MAC (small models: among all FE modes up to 1.5 x its highest frequency;
    # larger ones: among the lowest nq + 10); -1 where the reduced mode lies above 1.5x the
    # highest of them (then fe_frequencies_hz and mac are NaN)
    mac: np.ndarray  # MAC of each reduced mode with its matched FE mode
    modes: np.ndarray = field(repr=False, default=None)  # (ndof, n) reduced modes, expanded, M-normalised
    static: dict | None = None
    # per reduced mode: "eigen" (in the span of the set's eigenmodes) or "static" (from its static modes)
    mode_types: list[str] = field(default_factory=list)
    eigen_share: np.ndarray | None = None  # M-norm share of each reduced mode in the eigenmodes' span
    # spatial models only (reducer.compare3d): mac_kind, fe_capture, ritz_bound, mac_matrix
    spatial: dict | None = None

    def _mask(self, kind: str) -> np.ndarray:
        types = self.mode_types or ["eigen"] * self.frequencies_hz.size  # not attributed: all compared
        return np.array([t == kind for t in types], dtype=bool)

    def frequency_summary(self) -> dict:
        """The eigenmodes compared with the FE modes, the static modes by their Rayleigh quotient.

        ``eigen``: count, first frequency [Hz] and its FE partner [Hz], max |f/f_FE - 1| and min MAC
        over the reduced modes in the span of the set's eigenmodes that have an FE partner;
        ``static``: count and the Rayleigh quotient frequencies [Hz] of the other reduced modes
        (no FE eigenfrequency to compare with).
        """
        e = self._mask("eigen")
        ok = e & (self.fe_mode_index >= 0)
        rel = np.abs(self.frequencies_hz[ok] / self.fe_frequencies_hz[ok] - 1)
        first = int(np.flatnonzero(e)[0]) if e.any() else None
        return {
            "eigen": {"count": int(e.sum()),
                      "f1_hz": None if first is None else float(self.frequencies_hz[first]),
                      "fe_f1_hz": None if first is None else float(self.fe_frequencies_hz[first]),
                      "max_rel_error": float(rel.max()) if rel.size else None,
                      "min_mac": float(self.mac[ok].min()) if ok.any() else None,
                      "unmatched": int(np.sum(e & (self.fe_mode_index < 0)))},
            "static": {"count": int((~e).sum()), "rayleigh_hz": self.frequencies_hz[~e].tolist()},
        }


@dataclass
class Comparison:
    model: FEModel
    loadcase: LoadCase | None
    sets: list[SetResult]
    x: np.ndarray | None = None  # stations of the internal forces [m]
    reference: dict = field(default_factory=dict)  # FE results per support
    equilibrium: dict | None = None  # the load case's out-of-balance (see :func:`equilibrium`)
    timing_s: float = 0.0
    stations: dict | None = None  # frame3d: member, s [m], xyz [m] of every station of ``x``

    def mac_between(self, a: str, b: str) -> np.ndarray:
        A = next(s for s in self.sets if s.name == a).modes
        B = next(s for s in self.sets if s.name == b).modes
        return mac_matrix(self.model, A, B)


def mac_matrix(model: FEModel, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion MAC_ij = (a_i^T M b_j)^2 / (a_i^T M a_i)(b_j^T M b_j)."""
    MB = model.M @ B
    num = (A.T @ MB) ** 2
    da = np.einsum("ij,ij->j", A, model.M @ A)
    db = np.einsum("ij,ij->j", B, MB)
    return num / np.outer(da, db)


def _ritz_modes(model: FEModel, X: np.ndarray, R: np.ndarray):
    """Ritz frequencies and M-normalised modes of span(X) with the rigid fields R (M-orthonormal) removed."""
    if R.shape[1]:
        X = X - R @ (R.T @ (model.M @ X))
    G = X.T @ (model.M @ X)
    G = 0.5 * (G + G.T)
    w, V = np.linalg.eigh(G)
    keep = w > 1e-12 * w.max()
    B = X @ (V[:, keep] / np.sqrt(w[keep]))  # M-orthonormal basis of the span
    lam, W = np.linalg.eigh(stiffness_gram(model, B))
    return lam, B @ W


def stations(model: FEModel, n: int = 201) -> np.ndarray:
    """Stations along the beam for internal forces (the family's ``force_stations``): uniform and
    every node for frame elements, mesh node columns (about n of them, where the nodal section
    cuts are exact) for 2D models."""
    return model.fe.force_stations(n)


def _distributed(model: FEModel, lc: LoadCase):
    """Line-load densities qx(x), qy(x) [N/m] of a load case on a 1D model (line loads + weight)."""
    rhoA = model.material.density * model.section.area
    gx, gy = lc.gravity[:2] if lc.gravity is not None else (0.0, 0.0)

    def q(direction, g):
        def f(x):
            out = rhoA * g * np.ones_like(x)
            for ll in lc.line_loads:
                if ll["direction"] != direction:
                    continue
                x0 = ll["x0"]
                x1 = model.length if ll["x1"] is None else ll["x1"]
                inside = (x >= x0 - 1e-12) & (x <= x1 + 1e-12)
                out = out + np.where(inside, ll["q0"] + (ll["q1"] - ll["q0"]) * (x - x0) / max(x1 - x0, 1e-300), 0)
            return out
        return f

    return q("x", gx), q("y", gy)


def support_reactions(model: FEModel, support, solver: StaticSolver, u: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The reactions [N, N m] at the DOFs that ``support`` holds (full length, zero elsewhere) of the
    static solution ``u`` under the loads ``f``.

    From the out-of-balance of the whole body, R^T (K u - f) with R its rigid fields (K with K_G
    where the solver's model has it: equilibrium on the deformed body, to second order), resolved
    on the held DOFs; for the statically determinate frame supports (chord, tangent) these are the
    reactions, for a free body none. Unlike ``solver.reactions`` this leaves out the internal forces
    of interface ties (the master nodes of a 2D model carry no stiffness of their own).

    Parameters
    ----------
    model : FEModel
        The model.
    support : Support
        The support whose held DOFs get the reactions.
    solver : StaticSolver
        The solver of the static solution.
    u, f : (ndof,) array
        The static solution [m, rad] and its loads [N, N m].
    """
    out = np.zeros(model.ndof)
    held = [model.node(lab).dofs[DOF_NAMES.index(d)] for lab, ds in support.holds for d in ds]
    if not held:
        return out
    r = solver.reactions(u, f)
    R = model.rigid_fields(tuple(np.asarray(model.node(support.holds[0][0]).position, dtype=float)[:2]))
    A = R[held].T  # (3, number held): the resultant of unit reactions at the held DOFs
    if len(held) > 3 or np.linalg.matrix_rank(A) < len(held):  # statically indeterminate: the solver's own
        out[held] = r[held]
        return out
    out[held] = np.linalg.lstsq(A, R.T @ r, rcond=None)[0]
    return out


class _Reference:
    """FE solutions of the load case, one per support, with the load case's prestress.

    The load components are given in the chord frame. Without prestress (linear theory) every
    frame sees the same components. With prestress (second-order theory) each frame sees the same
    physical loads: the frame is the chord frame moved by the rigid motion that its conditions take
    out of the chord solution, and the loads are resolved in it (``LoadCase.rotated``);
    ``balance_lateral`` first corrects two lateral node forces so that the chord supports carry
    nothing (the loads in equilibrium on the deformed body).
    """

    def __init__(self, model: FEModel, lc: LoadCase, cache: SolverCache):
        self.model, self.cache = model, cache
        self._by_support: dict[str, dict] = {}
        self.normal_force = None
        self.prestress = None  # the displacement whose normal force prestresses ("self")
        self.Kg = None
        self.chord = frame_support(model, "chord")
        if lc.prestress == "self":
            # the load case's own normal force, from its linear solution under the chord support
            u0 = cache.solver(self.chord).solve(lc.vector(model))
            self.Kg = model.geometric_stiffness(u0)
            self.prestress = u0
        elif lc.prestress is not None:
            n0, n1 = lc.prestress
            self.normal_force = lambda x: n0 + n1 * np.asarray(x)
            self.Kg = model.geometric_stiffness(normal_force=self.normal_force)
        self.model_g = model if self.Kg is None else dataclasses.replace(model, K=(model.K + self.Kg).tocsr())
        self._chord_solver = StaticSolver(self.model_g, self.chord) if self.Kg is not None else cache.solver(self.chord)
        self.lc = self._balanced(lc) if lc.balance_lateral else lc
        self.f = self.lc.vector(model)
        self.u_chord = self._chord_solver.solve(self.f)
        self.added_lateral = [(n, fy) for n, _, fy in self.lc.node_forces[len(lc.node_forces):]]

    def _balanced(self, lc: LoadCase) -> LoadCase:
        """Correct the lateral forces at the two balance nodes so that the chord reactions vanish."""
        a, b = lc.balance_lateral
        held = [self.model.node(lab).dofs[1] for lab, _ in self.chord.holds]
        def lateral_reactions(f):
            u = self._chord_solver.solve(f)
            return support_reactions(self.model, self.chord, self._chord_solver, u, f)[held]
        r0 = lateral_reactions(lc.vector(self.model))
        A = np.column_stack([lateral_reactions(loads.node_force(self.model, n, "y", 1.0)) for n in (a, b)])
        d = np.linalg.lstsq(A, -r0, rcond=None)[0]
        forces = list(lc.node_forces) + [(a, 0.0, float(d[0])), (b, 0.0, float(d[1]))]
        return dataclasses.replace(lc, node_forces=forces, balance_lateral=[])

    def frame_rotation(self, support) -> float:
        """Angle [rad] of the frame of ``support`` relative to the chord frame, from the chord solution."""
        model = self.model
        system = self.cache.system(support)
        R = model.rigid_fields(tuple(model.node(self.chord.holds[0][0]).position))
        G = support_constraints(model, support)
        rows = [np.asarray(G @ R), ] if G.shape[0] else []
        rhs = [np.asarray(G @ self.u_chord)] if G.shape[0] else []
        if system.n_rigid:
            MR = model.M @ system.rigid
            rows.append(MR.T @ R)
            rhs.append(MR.T @ self.u_chord)
        c = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
        return float(c[2])

    def loads_for(self, support) -> tuple[LoadCase, np.ndarray]:
        if self.Kg is None or support.describe() == self.chord.describe():
            return self.lc, self.f
        lc = self.lc.rotated(self.frame_rotation(support))
        return lc, lc.vector(self.model)

    def solve(self, support) -> dict:
        key = support.describe()
        if key in self._by_support:
            return self._by_support[key]
        lc, f = self.loads_for(support)
        if self.Kg is None:
            solver = self.cache.solver(support)
        elif key == self.chord.describe():
            solver = self._chord_solver
        else:
            solver = StaticSolver(self.model_g, support)
        u = solver.solve(f)
        out = {"u": u, "reaction": support_reactions(self.model, support, solver, u, f), "solver": solver, "f": f,
               "lc": lc}
        self._by_support[key] = out
        return out

    def exact_end_forces(self, u, lc: LoadCase, f=None, solver=None):
        """Exact section forces at the element ends of the FE solution (with element loads, K_G, and
        the rigid-body inertia of an inertia-relief solution), or None where the family has none."""
        qx0, qy0 = _distributed(self.model, lc)
        qx, qy = qx0, qy0
        if solver is not None and solver.inertia_relief:
            model = self.model
            x0 = tuple(model.node(self.chord.holds[0][0]).position)
            Ru = model.rigid_fields(x0)
            a = np.linalg.solve(Ru.T @ (model.M @ Ru), Ru.T @ f)  # ax, ay, alpha of the balancing motion
            rhoA = model.material.density * model.section.area
            qx = lambda x: qx0(x) - rhoA * a[0]
            qy = lambda x: qy0(x) - rhoA * (a[1] + a[2] * (x - x0[0]))
        return self.model.fe.exact_end_forces(u, qx=qx, qy=qy, normal_force=self.normal_force,
                                              prestress=self.prestress)



def checked_modesets(model: FEModel, modesets: list, nstations: int) -> list[ModeSet]:
    """The mode sets (ModeSet objects, files or shipped names) loaded and checked against ``model``,
    after a check of the station count (planar and spatial comparisons alike)."""
    check_count(nstations, "stations", field="--stations")
    if not nstations >= 1:
        raise InputError(f"must be a positive integer, got {nstations}", field="--stations")
    sets = [m if isinstance(m, ModeSet) else load_modeset(m) for m in modesets]
    for ms in sets:
        check_against_model(ms, model)
    return sets

def compare(model: FEModel, modesets: list, loadcase: LoadCase | None = None, nstations: int = 201,
            cache: SolverCache | None = None) -> Comparison:
    """Compare mode sets on ``model``; see the module docstring.

    Parameters
    ----------
    model : FEModel
        The model.
    modesets : list
        Mode-set names, files or ModeSet objects.
    loadcase : LoadCase, optional
        The static load case of the internal-force comparison.
    nstations : int
        About how many stations the internal forces are read at.
    cache : SolverCache, optional
        Factorisations and eigen solves shared with other work on ``model``.
    """
    if model.dim == 3:
        from .compare3d import compare_spatial

        return compare_spatial(model, modesets, loadcase, nstations=nstations, cache=cache)
    t0 = time.perf_counter()
    cache = cache or SolverCache(model)
    sets = checked_modesets(model, modesets, nstations)
    ref = _Reference(model, loadcase, cache) if loadcase is not None else None
    xs = stations(model, nstations) if loadcase is not None else None
    eq = None
    if ref is not None:
        eq = equilibrium(model, ref)
        if not eq["balanced"]:
            log.warning(equilibrium_message(loadcase, eq))
    bar = progress(total=len(sets) * (2 if ref is not None else 1), desc="compare: mode sets", unit="step")
    results = []
    for res, basis, sup in ritz_results(model, sets, cache, bar):
        if ref is not None:
            bar.set_postfix_str(f"{res.name}: load case", refresh=False)
            res.static = _static(model, ref, sup, basis.shapes, xs)
            bar.update()
        results.append(res)
    bar.close()
    comp = Comparison(model, loadcase, results, xs, equilibrium=eq, timing_s=time.perf_counter() - t0)
    if ref is not None:
        comp.reference = {k: _reference_summary(model, ref, v, xs) for k, v in ref._by_support.items()}
    comp.timing_s = time.perf_counter() - t0
    return comp


def ritz_results(model: FEModel, sets: list[ModeSet], cache: SolverCache, bar=None, fe_out: dict | None = None):
    """The frequency part of a comparison: per set (SetResult, Basis, Support) with its Ritz modes
    matched by the MAC to the FE modes of its frame's support; ``fe_out`` (if given) receives the
    FE modes per support (``Support.describe()``). ``bar`` counts one step per set."""
    fe_modes = mode_cache(model, cache)._modes  # shared with the basis builder: one eigen solve per support
    # 1) every basis and its Ritz modes (eigen solves shared through the cache, each solved once
    #    for the largest count any set asks of it)
    _prewarm(model, sets, cache)
    built = []
    for ms in sets:
        if bar is not None:
            bar.set_postfix_str(f"{ms.name}: basis", refresh=False)
        basis = build_basis(model, ms, cache)
        sup = frame_support(model, ms.frame, ms.root, ms.tip)
        system = cache.system(sup)
        lam, Y = _ritz_modes(model, basis.shapes, system.rigid)
        types, share = _eigen_attribution(model, ms, basis, cache, system.rigid, Y)
        built.append((ms, basis, sup, system, lam, Y, types, share))
        if bar is not None:
            bar.update()
    # 2) FE modes per support, once, for what the most demanding sets of that support need
    needs: dict[str, dict] = {}
    for ms, basis, sup, system, lam, Y, _, _ in built:
        kinds, _ = classify(model, Y)
        n = needs.setdefault(sup.describe(), {"sup": sup, "system": system, "axial": 0, "bending": 0, "total": 0,
                                              "f_top": 0.0})
        n["axial"] = max(n["axial"], sum(k == "axial" for k in kinds))
        n["bending"] = max(n["bending"], sum(k == "bending" for k in kinds))
        n["total"] = max(n["total"], lam.size)
        n["f_top"] = max(n["f_top"], 1.5 * np.sqrt(max(lam.max(), 0.0)) / (2 * np.pi))
    fe = {key: _fe_modes(model, n, fe_modes) for key, n in needs.items()}
    if fe_out is not None:
        fe_out.update(fe)
    # 3) matching
    out = []
    for ms, basis, sup, system, lam, Y, types, share in built:
        fm = fe[sup.describe()]
        mac = mac_matrix(model, Y, fm.shapes)
        match = np.argmax(mac, axis=1)
        # a reduced mode far above the FE modes computed has no partner among them
        f_red = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
        unmatched = f_red > 1.5 * fm.frequencies_hz[-1]
        fe_f = np.where(unmatched, np.nan, fm.frequencies_hz[match])
        mac_d = np.where(unmatched, np.nan, mac[np.arange(match.size), match])
        match = np.where(unmatched, -1, match)
        res = SetResult(
            name=ms.name, frame=ms.frame, support=sup.describe(), nq=basis.count, shape_names=basis.names,
            frequencies_hz=f_red, fe_frequencies_hz=fe_f, fe_mode_index=match, mac=mac_d, modes=Y,
            mode_types=types, eigen_share=share,
        )
        out.append((res, basis, sup))
    return out


def equilibrium(model: FEModel, ref: _Reference, rtol: float = EQUILIBRIUM_RTOL) -> dict:
    """The out-of-balance of the load case as the comparison applies it (``balance_lateral``
    included): the resultant force (fx, fy) [N] and moment mz [N m] about the chord support's root
    node (the frame origin of the chord and tangent frames), in the model's axes, which are the
    body frame the load components are given in. It is what the statically determinate chord
    support carries (with prestress: on the deformed body, to second order), so zero for loads in
    equilibrium on the free body. ``balanced``: |(fx, fy)| <= ``rtol`` sum |f| and |mz| <= ``rtol``
    sum |f| x the model's extent."""
    root = ref.chord.holds[0][0]
    origin = np.asarray(model.node(root).position, dtype=float)[:2]
    R = model.rigid_fields(tuple(origin))
    r = ref._chord_solver.reactions(ref.u_chord, ref.f)
    fx, fy, mz = (0.0 - float(v) for v in R.T @ r)  # the loads' resultant: minus what the supports carry (no -0)
    trans = (model.dof_kind == DOF_U) | (model.dof_kind == DOF_V)
    scale = float(np.abs(ref.f[trans]).sum())
    extent = float(np.ptp(model.dof_xy, axis=0).max())
    tol_f, tol_m = rtol * scale, rtol * scale * extent
    return {"force_n": [fx, fy], "moment_nm": mz, "about_node": root, "about_point_m": origin.tolist(),
            "axes": "model (body frame of the load components)", "load_scale_n": scale,
            "balanced": bool(np.hypot(fx, fy) <= tol_f and abs(mz) <= tol_m), "rtol": rtol,
            "balance_lateral_added_n": {n: fy for n, fy in ref.added_lateral}}


def equilibrium_message(lc: LoadCase, eq: dict) -> str:
    """One line: the load case is not self-equilibrated, with its resultant and where it goes."""
    fx, fy = eq["force_n"]
    x0, y0 = eq["about_point_m"]
    return (f"load case {lc.name!r} is not self-equilibrated on the free body: resultant (fx, fy) = "
            f"({fx:.6g}, {fy:.6g}) N, mz = {eq['moment_nm']:.6g} N m about node {eq['about_node']!r} at "
            f"({x0:.6g}, {y0:.6g}) m (model axes, the body frame of the loads); the frame's supports take it "
            "as reactions (a Buckens frame: inertia relief)")


def _eigen_attribution(model: FEModel, ms: ModeSet, basis, cache: SolverCache, R: np.ndarray, Y: np.ndarray):
    """(mode_types, share): which reduced modes (M-orthonormal columns of ``Y``) lie in the span of
    the set's eigenmodes (rigid fields ``R`` removed), by their M-norm share in it; as many as that
    span has dimensions are "eigen", the rest "static"."""
    types = list(basis.types)
    if "ritz" in types:
        # a Ritz basis mixes its shapes: the eigenmodes' span from the same set, Gram-Schmidt in
        # order (eigenmodes first), which keeps the span of the leading columns
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gs = build_basis(model, dataclasses.replace(ms, orthonormalise="gram-schmidt"), cache)
        E, types = gs.shapes, list(gs.types)
    else:
        E = basis.shapes
    E = E[:, [t == "eigen" for t in types]]
    n = Y.shape[1]
    if E.shape[1] == 0:
        return ["static"] * n, np.zeros(n)
    if R.shape[1]:
        E = E - R @ (R.T @ (model.M @ E))
    G = E.T @ (model.M @ E)
    w, V = np.linalg.eigh(0.5 * (G + G.T))
    keep = w > 1e-12 * w.max()
    Q = E @ (V[:, keep] / np.sqrt(w[keep]))  # M-orthonormal basis of the eigenmodes' span
    share = np.sum((Q.T @ (model.M @ Y)) ** 2, axis=0)
    top = np.argsort(-share, kind="stable")[: min(int(keep.sum()), n)]
    out = ["static"] * n
    for j in top:
        out[int(j)] = "eigen"
    return out, share


def _prewarm(model: FEModel, sets: list, cache: SolverCache) -> None:
    mc = mode_cache(model, cache)
    largest: dict = {}
    for ms in sets:
        for g in ms.eigen:
            key = (g.support, g.root, g.tip, g.direction)
            if key not in largest or g.count > largest[key][1].count:
                largest[key] = (ms, g)
    for (support, root, tip, direction), (ms, g) in largest.items():
        mc.get(make_support(model, support, root=root, tip=tip), direction, g.count, g, ms.file)


def _fe_modes(model: FEModel, need: dict, store: dict):
    """FE modes of a support to match reduced modes against, cached in ``store``.

    Small models: every FE mode up to ``f_top`` (1.5 x the highest reduced frequency). Larger ones:
    where the model splits into axial and bending motion, as many of each kind as the reduced sets
    have plus a margin (so the axial modes of a thin strip are found without its dozens of bending
    modes below them); otherwise the lowest ``total`` + 10.
    """
    sup, system = need["sup"], need["system"]
    nmax = system.K.shape[0] - system.n_rigid - 1
    key = (sup.describe(), None)
    fm = store.get(key)
    if nmax <= SMALL_MODEL:
        if fm is None or (fm.frequencies_hz[-1] < need["f_top"] and fm.count < nmax):
            fm = solve_modes(model, sup, fmax=need["f_top"], system=system)
            store[key] = fm
        return fm
    if projector(model, "axial") is not None:
        parts = []
        for kind, margin in (("axial", 3), ("bending", 6)):
            n = min(need[kind] + margin, MAX_FE_MODES, nmax)
            sk = (sup.describe(), kind)
            m = store.get(sk)
            if m is None or m.count < n:
                m = solve_modes(model, sup, count=n, system=system, subspace=kind)
                store[sk] = m
            parts.append(m)
        return _merge(parts)
    n = min(need["total"] + 10, MAX_FE_MODES, nmax)
    if fm is None or fm.count < n:
        fm = solve_modes(model, sup, count=n, system=system)
        store[key] = fm
    return fm


def _merge(parts):
    om = np.concatenate([p.omega2 for p in parts])
    order = np.argsort(om)
    X = np.column_stack([p.shapes for p in parts])[:, order]
    kinds = [k for p in parts for k in p.kinds]
    share = np.concatenate([p.energy_share_x for p in parts])
    return dataclasses.replace(parts[0], omega2=om[order], shapes=X, kinds=[kinds[i] for i in order],
                               energy_share_x=share[order])


def _forces(model: FEModel, U: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F_n and L_b at the stations, by the family's recovery for curves along the body (frame
    elements read N at their superconvergent midpoints)."""
    sf = model.section_forces(U, xs, recovery=model.fe.curve_recovery)
    return np.asarray(sf["N"]), np.asarray(sf["M"])


def _end_nodes(model: FEModel):
    labels = list(model.named_nodes)
    xs = np.array([model.named_nodes[k].position[0] for k in labels])
    return labels[int(np.argmin(xs))], labels[int(np.argmax(xs))]


def boundary_values(model: FEModel, lc: LoadCase, reaction: np.ndarray) -> dict:
    """The internal forces at x = 0 and x = l that the loads imply (eq. 7), reactions included."""
    a, b = _end_nodes(model)
    out = {}
    for label, sgn, tag in ((a, -1.0, "0"), (b, 1.0, "l")):
        fx, _, mz = lc.node_load(label)
        d = model.node(label).dofs
        out[f"Fn_{tag}"] = sgn * (fx + reaction[d[0]])
        out[f"Lb_{tag}"] = sgn * (mz + reaction[d[2]])
    return out


def _reference_summary(model, ref: _Reference, sol: dict, xs) -> dict:
    u = sol["u"]
    Fn, Lb = _forces(model, u, xs)
    bv = boundary_values(model, sol["lc"], sol["reaction"])
    out = {"Fn": Fn, "Lb": Lb, "boundary": bv}
    ends = ref.exact_end_forces(u, sol["lc"], sol["f"], sol["solver"])
    if ends is not None:
        out["element_ends"] = {"Fn_0": ends["N"][0], "Lb_0": ends["M"][0], "Fn_l": ends["N"][-1], "Lb_l": ends["M"][-1]}
        # exact nodal values: right ends of elements (and the left end of the first)
        out["nodal_x"] = ends["x"]
        out["nodal_Fn"] = ends["N"]
        out["nodal_Lb"] = ends["M"]
    else:
        sf = model.section_forces(u, [float(np.min(xs)), float(np.max(xs))])
        out["element_ends"] = {"Fn_0": float(sf["N"][0]), "Lb_0": float(sf["M"][0]),
                               "Fn_l": float(sf["N"][-1]), "Lb_l": float(sf["M"][-1])}
    return out


def _errors(got: np.ndarray, want: np.ndarray) -> dict:
    d = got - want
    return {"max": float(np.max(np.abs(d))), "l2": float(np.sqrt(np.mean(d**2))),
            "at_0": float(d[0]), "at_l": float(d[-1])}


def _static(model: FEModel, ref: _Reference, sup, X: np.ndarray, xs: np.ndarray) -> dict:
    sol = ref.solve(sup)
    solver = sol["solver"]
    fb = solver.balance(sol["f"][:, None])[:, 0]
    R = solver.system.rigid
    if R.shape[1]:
        # deformation relative to a frame with rigid modes (Buckens): the M-orthogonal part of the
        # shapes, as the FE reference (inertia relief) is; internal forces do not see the rigid part
        X = X - R @ (R.T @ (model.M @ X))
    Kr = stiffness_gram(model, X) + (X.T @ (ref.Kg @ X) if ref.Kg is not None else 0.0)
    q = sla.solve(0.5 * (Kr + Kr.T), X.T @ fb, assume_a="sym")
    u = X @ q
    Fn, Lb = _forces(model, u, xs)
    Fn_fe, Lb_fe = _forces(model, sol["u"], xs)
    bv = boundary_values(model, sol["lc"], sol["reaction"])
    nodes = {}
    for label, nd in model.named_nodes.items():
        nodes[label] = {"u": float(u[nd.dofs[0]]), "v": float(u[nd.dofs[1]]), "theta": float(u[nd.dofs[2]]),
                        "fe_u": float(sol["u"][nd.dofs[0]]), "fe_v": float(sol["u"][nd.dofs[1]]),
                        "fe_theta": float(sol["u"][nd.dofs[2]])}
    return {
        "q": q, "Fn": Fn, "Lb": Lb, "fe_Fn": Fn_fe, "fe_Lb": Lb_fe, "nodes": nodes, "boundary": bv,
        "errors_vs_fe": {"Fn": _errors(Fn, Fn_fe), "Lb": _errors(Lb, Lb_fe)},
        "errors_vs_boundary": {"Fn_0": float(Fn[0] - bv["Fn_0"]), "Fn_l": float(Fn[-1] - bv["Fn_l"]),
                               "Lb_0": float(Lb[0] - bv["Lb_0"]), "Lb_l": float(Lb[-1] - bv["Lb_l"])},
    }
