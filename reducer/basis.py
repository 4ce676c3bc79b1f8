"""The mode basis of a mode set: eigenmodes and static modes, transformed, checked, normalised.

Every column is a full-length FE field (ndof,) [m, rad per unit q]. Normalisation: unit modal
mass (x^T M x = 1) per column; after orthonormalisation Me = I as well. Signs: eigenmodes as the
eigen solver gives them (largest translational entry positive), static modes as the unit load
deforms the body, Ritz modes largest translational entry positive.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import InputError
from preprocess import loads
from preprocess.eigen import Modes, check_direction, classify, solve_modes
from preprocess.fe_model import DOF_U, DOF_V, FEModel
from preprocess.supports import make_support
from preprocess.symmetry import projector

from .frames import SolverCache, check_frame_conditions, frame_support
from .modeset import EigenGroup, ModeSet, StaticGroup

DEPENDENT_RTOL = 1e-12  # squared energy norm of a column's new part, relative to its own
ILL_CONDITIONED = 1e12  # condition number of Me above which the user is told to orthonormalise


class BasisWarning(UserWarning):
    """A mode-set result the user should know of (dropped shapes)."""


@dataclass
class Basis:
    shapes: np.ndarray  # (ndof, n)
    names: list[str]
    kinds: list[str]  # axial | bending | other
    types: list[str]  # eigen | static | ritz
    groups: list[str]
    notes: list[str] = field(default_factory=list)

    @property
    def count(self) -> int:
        return self.shapes.shape[1]


def _unit_mass(model: FEModel, X: np.ndarray) -> np.ndarray:
    return X / np.sqrt(np.einsum("ij,ij->j", X, model.M @ X))


def _sign_largest_translation(model: FEModel, X: np.ndarray) -> np.ndarray:
    trans = (model.dof_kind == DOF_U) | (model.dof_kind == DOF_V)
    Xt = np.where(trans[:, None], X, 0.0)
    s = np.sign(Xt[np.argmax(np.abs(Xt), axis=0), np.arange(X.shape[1])])
    return X * np.where(s == 0, 1.0, s)


class _ModeCache:
    """Eigenmodes per support, solved once for the largest count any group needs."""

    def __init__(self, model: FEModel, cache: SolverCache):
        self.model, self.cache = model, cache
        self._modes: dict[str, Modes] = {}

    def get(self, support, direction: str, count: int, group: EigenGroup, file: str) -> tuple[Modes, np.ndarray]:
        """The eigen solution of ``support`` and the indices of ``count`` modes of ``direction`` in it.

        Parameters
        ----------
        support : Support
            The support of the eigenproblem.
        direction : str
            "axial", "bending", another kind, or "any".
        count : int
            How many modes.
        group : EigenGroup
            The mode-set entry that asks (for messages).
        file : str
            The mode-set file (for messages).
        """
        system = self.cache.system(support)
        nmax = system.K.shape[0] - system.n_rigid
        # axial or bending modes alone: solve in that subspace where the model splits (no need to
        # wade through dozens of bending modes of a thin strip to reach its axial ones)
        sub = direction if direction in ("axial", "bending") and projector(self.model, direction) is not None else None
        key = (support.describe(), sub)
        k = count if direction == "any" or sub is not None else min(nmax, 4 * count + 10)
        while True:
            modes = self._modes.get(key)
            if modes is None or (modes.count < k and modes.count < nmax):
                modes = solve_modes(self.model, support, count=min(k, max(nmax - 1, 1)), system=system,
                                    subspace=sub)
                self._modes[key] = modes
            idx = modes.select(None if direction == "any" else direction, count)
            if idx.size >= count or modes.count >= nmax - 1 or k >= nmax:
                break
            k = min(nmax, 2 * k)
        if idx.size < count:
            raise InputError(f"asks for {count} {direction} eigenmodes under {group.support}; the model has "
                             f"only {idx.size} among its {modes.count} lowest", file=file, field=group.field + ".count")
        return modes, idx

    def full(self, support) -> Modes | None:
        """The modes of the whole problem (no subspace) solved so far for ``support``."""
        return self._modes.get((support.describe(), None))


def mode_cache(model: FEModel, cache: SolverCache) -> _ModeCache:
    """The eigenmode cache that lives with a SolverCache: mode sets reduced with one cache share
    their eigen solves (one per support), as they share the factorisations."""
    mc = getattr(cache, "_mode_cache", None)
    if mc is None or mc.model is not model:
        mc = _ModeCache(model, cache)
        cache._mode_cache = mc
    return mc


def _eigen_columns(model, ms: ModeSet, g: EigenGroup, mc: _ModeCache):
    for key in ("root", "tip"):
        if getattr(g, key) is not None:
            model.node(getattr(g, key), file=ms.file, field=f"{g.field}.{key}")
    check_direction(model, g.direction, file=ms.file, field=f"{g.field}.direction")  # before any solve
    support = make_support(model, g.support, root=g.root, tip=g.tip)
    modes, idx = mc.get(support, g.direction, g.count, g, ms.file)
    X = modes.shapes[:, idx]
    f = modes.frequencies_hz[idx]
    names = [f"eigen {modes.kinds[i]} {j + 1} ({g.support}), {fj:.6g} Hz" for j, (i, fj) in enumerate(zip(idx, f))]
    return X, names, support


def _static_loads(model, ms: ModeSet, g: StaticGroup):
    """[(description, load vector, explicit)] for the entry's expansion over nodes and directions."""
    p = g.params
    if g.nodes is not None:
        wildcard = g.nodes == ["*"]
        labels = list(model.named_nodes) if wildcard else g.nodes
        out = []
        for label in labels:
            model.node(label, file=ms.file, field=f"{g.field}.node")
            if g.load == "node_force":
                for d in g.directions:
                    out.append((f"node force {d} at {label}", loads.node_force(model, label, d, p["value"]),
                                not wildcard and len(g.directions) == 1))
            else:
                out.append((f"node torque at {label}", loads.node_torque(model, label, p["value"]), not wildcard))
        return out
    if g.load == "line_load":
        q1 = "" if p["q1"] is None else f" to {p['q1']:g}"
        desc = f"line load {p['direction']} {p['q0']:g}{q1} N/m"
        return [(desc, loads.line_load(model, p["direction"], p["q0"], p["q1"], p["x0"], p["x1"]), True)]
    if g.load == "acceleration":
        return [(f"acceleration {p['a']}", loads.acceleration(model, p["a"]), True)]
    if g.load == "angular_acceleration":
        return [(f"angular acceleration {p['alpha']:g}", loads.angular_acceleration(model, p["alpha"]), True)]
    return [(f"centrifugal omega {p['omega']}", loads.centrifugal(model, p["omega"]), True)]


def _static_columns(model, ms: ModeSet, g: StaticGroup, cache: SolverCache, notes: list[str]):
    for key in ("root", "tip"):
        if getattr(g, key) is not None:
            model.node(getattr(g, key), file=ms.file, field=f"{g.field}.{key}")
    support = make_support(model, g.support, root=g.root, tip=g.tip)
    solver = cache.solver(support)
    cases = _static_loads(model, ms, g)
    F = np.column_stack([c[1] for c in cases])
    Fe = solver.system.reduction.reduce_vector(solver.balance(F))
    alive = np.abs(Fe).max(axis=0) > 1e-10 * np.abs(F).max(axis=0)
    keep = []
    for j, (desc, _, explicit) in enumerate(cases):
        if alive[j]:
            keep.append(j)
        elif explicit:
            raise InputError(f"{desc} under {g.support} is taken by the support (or balanced by inertia): "
                             "its static mode vanishes", file=ms.file, field=g.field)
        else:
            notes.append(f"{g.name}: {desc} is taken by the {g.support} support; no static mode")
    if not keep:
        raise InputError(f"every load of this entry is taken by the {g.support} support: no static mode",
                         file=ms.file, field=g.field)
    U = solver.solve(F[:, keep])
    names = [f"static {cases[j][0]} ({g.support})" for j in keep]
    return U, names


def _chord_correction(model: FEModel, X: np.ndarray, root: str, tip: str) -> np.ndarray:
    """X - (v_tip / x_tip) R: subtract the rigid rotation about the root that zeroes v at the tip."""
    r = model.named_nodes[root]
    t = model.named_nodes[tip]
    R = model.rigid_fields(tuple(r.position))[:, 2]
    vt = t.dofs[1]
    return X - np.outer(R, X[vt] / R[vt])


def _independent(G: np.ndarray) -> list[int]:
    """Columns, in order, whose part orthogonal (in the Gram matrix G's inner product) to the
    earlier kept ones is not negligible: squared norm above DEPENDENT_RTOL of their own."""
    keep: list[int] = []
    for j in range(G.shape[0]):
        if keep:
            Gk = G[np.ix_(keep, keep)]
            g = G[keep, j]
            r2 = G[j, j] - g @ np.linalg.solve(Gk, g)
        else:
            r2 = G[j, j]
        if r2 > DEPENDENT_RTOL * G[j, j]:
            keep.append(j)
    return keep


def _orthonormal(G: np.ndarray) -> np.ndarray:
    """C with C^T G C = I, C upper triangular (Gram-Schmidt in column order), Cholesky twice."""
    C = np.eye(G.shape[0])
    for _ in range(2):
        L = np.linalg.cholesky(0.5 * (G + G.T))
        Ci = np.linalg.inv(L).T
        C = C @ Ci
        G = Ci.T @ G @ Ci
    return C


def _ritz(Gm: np.ndarray, Gk: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """(lam, V): Gk v = lam Gm v, V^T Gm V = I, computed in the energy metric N = Gk + s Gm so
    that shapes nearly dependent in mass (a static mode next to many eigenmodes) stay accurate:
    with Z N-orthonormal, Z^T Gm Z v = mu v and lam = 1 / mu - s."""
    Z = _orthonormal(Gk + s * Gm)
    Mz = Z.T @ Gm @ Z
    mu, W = np.linalg.eigh(0.5 * (Mz + Mz.T))
    mu, W = mu[::-1], W[:, ::-1]  # largest mu = lowest frequency first
    return 1.0 / mu - s, Z @ W / np.sqrt(mu)


def _note(notes: list[str], msg: str) -> None:
    notes.append(msg)
    warnings.warn(msg, BasisWarning, stacklevel=3)


def _metric_shift(Gk: np.ndarray, Gm: np.ndarray, names: list[str], file: str) -> float:
    """s of the energy metric K + s M: the lowest Rayleigh quotient of the columns [1/s^2]."""
    rq = np.diag(Gk) / np.diag(Gm)
    bad = np.flatnonzero(rq <= 1e-12 * rq.max())
    if bad.size:
        raise InputError(f"shape {names[int(bad[0])]!r} has no strain energy (a rigid-body motion)", file=file,
                         field="frame")
    return float(rq.min())


def build_basis(model: FEModel, ms: ModeSet, cache: SolverCache | None = None) -> Basis:
    """Solve, transform, check and normalise the shape functions of ``ms`` on ``model``."""
    cache = cache or SolverCache(model)
    for key in ("root", "tip"):
        if getattr(ms, key) is not None:
            model.node(getattr(ms, key), file=ms.file, field=key)
    notes: list[str] = []
    mc = mode_cache(model, cache)
    cols, names, types, groups = [], [], [], []
    for g in ms.eigen:
        X, nm, _ = _eigen_columns(model, ms, g, mc)
        for tr in ms.transforms:
            if tr.apply_to is None or g.name in tr.apply_to:
                support = frame_support(model, ms.frame, ms.root, ms.tip)
                root = support.holds[0][0]
                tip = support.holds[-1][0]
                X = _chord_correction(model, X, root, tip)
                nm = [n + ", chord-corrected" for n in nm]
        cols.append(X)
        names += nm
        types += ["eigen"] * X.shape[1]
        groups += [g.name] * X.shape[1]
    for g in ms.static:
        U, nm = _static_columns(model, ms, g, cache, notes)
        for tr in ms.transforms:
            if tr.apply_to is not None and g.name in tr.apply_to:
                support = frame_support(model, ms.frame, ms.root, ms.tip)
                U = _chord_correction(model, U, support.holds[0][0], support.holds[-1][0])
        cols.append(U)
        names += nm
        types += ["static"] * U.shape[1]
        groups += [g.name] * U.shape[1]
    X = _unit_mass(model, np.column_stack(cols))
    fsup = frame_support(model, ms.frame, ms.root, ms.tip)
    check_frame_conditions(model, fsup, X, names, ms.frame, file=ms.file)

    Gm = X.T @ (model.M @ X)
    Gk = X.T @ (model.K @ X)
    Gm, Gk = 0.5 * (Gm + Gm.T), 0.5 * (Gk + Gk.T)
    s = _metric_shift(Gk, Gm, names, ms.file)
    keep = _independent(Gk + s * Gm)  # dependence judged by strain and kinetic energy together
    if len(keep) < X.shape[1]:
        dropped = [names[j] for j in range(X.shape[1]) if j not in keep]
        if ms.orthonormalise is None:
            raise InputError(f"its shapes are linearly dependent ({'; '.join(dropped)} lie in the span of the "
                             "others); set orthonormalise = true to drop them", file=ms.file, field="orthonormalise")
        _note(notes, f"dropped {len(dropped)} dependent shape(s): {'; '.join(dropped)}")
        X, Gm, Gk = X[:, keep], Gm[np.ix_(keep, keep)], Gk[np.ix_(keep, keep)]
        names = [names[j] for j in keep]
        types = [types[j] for j in keep]
        groups = [groups[j] for j in keep]
    if ms.orthonormalise == "ritz":
        _, V = _ritz(Gm, Gk, s)
        Y = X @ V
        # once more on the new, well-conditioned vectors themselves: Me = I and Ke diagonal to round-off
        Y = Y @ _orthonormal(Y.T @ (model.M @ Y))
        Kr = Y.T @ (model.K @ Y)
        lam, W = np.linalg.eigh(0.5 * (Kr + Kr.T))
        X = _sign_largest_translation(model, Y @ W)
        f = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
        kinds, _ = classify(model, X)
        names = [f"ritz {kinds[j]} {j + 1}, {f[j]:.6g} Hz" for j in range(X.shape[1])]
        types = ["ritz"] * X.shape[1]
        groups = ["ritz"] * X.shape[1]
    else:
        cond = np.linalg.cond(Gm)
        if ms.orthonormalise == "gram-schmidt":
            X = X @ _orthonormal(Gm)
            names = [n + ", orthonormalised" for n in names]
        if cond > ILL_CONDITIONED:
            _note(notes, f"the shapes are nearly dependent in mass (condition number of Me {cond:.2g}); "
                         "orthonormalise = true gives a well-conditioned Ritz basis of the same span")
    kinds, _ = classify(model, X)
    return Basis(X, names, kinds, types, groups, notes)
