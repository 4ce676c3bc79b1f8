"""The mode basis of a mode set: eigenmodes and static modes, transformed, checked, normalised.

Every column is a full-length FE field (ndof,) [m, rad per unit q]. Normalisation: unit modal
mass (x^T M x = 1) per column; after orthonormalisation Me = I as well. Signs: eigenmodes as the
eigen solver gives them (largest translational entry positive), static modes as the unit load
deforms the body, Ritz modes largest translational entry positive.

Spatial models (``model.dim == 3``): mode kinds by strain energy (:mod:`preprocess.mode_kinds`),
refined for members: a bending mode with over 80 % of its strain energy in one plane is
``bending_y`` (deflection along the local y) or ``bending_z``; modes of one frequency (a square
section's bending pair, which the eigen solver returns in any rotation) are turned within their
eigenspace so that each bends in one plane. Node forces along x, y, z and torques about x, y, z;
inertia loads of 3D accelerations, angular accelerations and spins (the family's ``body_load``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import InputError
from preprocess import loads
from preprocess.eigen import Modes, check_direction, classify, sign_largest_translation, solve_modes, translation_signs
from preprocess.fe_model import DOF_V, FEModel
from preprocess.mode_kinds import KIND_SHARE, classify_spatial
from preprocess.strain_energy import stiffness_gram
from preprocess.supports import make_support
from preprocess.symmetry import projector

from .frames import SolverCache, check_frame_conditions, frame_support
from .modeset import AXES, EigenGroup, ModeSet, StaticGroup, axes_of, check_model_fit

DEPENDENT_RTOL = 1e-12  # squared energy norm of a column's new part, relative to its own
MU_FLOOR = 1e-13  # kinetic energy of an N-normalised Ritz direction, relative to the largest, below which it is round-off
ILL_CONDITIONED = 1e12  # condition number of Me above which the user is told to orthonormalise
DEGENERATE_RTOL = 1e-8  # eigenvalues omega^2 this close (relative) form one eigenspace (spatial models)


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
    stiffness: np.ndarray | None = None  # shapes^T K shapes (n, n) [N m per unit q^2], from the strains

    @property
    def count(self) -> int:
        return self.shapes.shape[1]


def spatial_kinds(model: FEModel, X: np.ndarray, shares: dict | None = None) -> list[str]:
    """Kinds of the modes X of a spatial model: axial, torsion, bending_y, bending_z, bending (both
    planes), other (module docstring); ``shares`` as :func:`preprocess.mode_kinds.classify_spatial`
    gives them, computed if not given."""
    kinds, shares, _ = classify_spatial(model, X) if shares is None else (_coarse(shares), shares, "")
    if shares is None:
        return kinds
    out = []
    for j, k in enumerate(kinds):
        if k == "bending":
            by, bz = shares["bending_y"][j], shares["bending_z"][j]
            k = "bending_y" if by > KIND_SHARE else "bending_z" if bz > KIND_SHARE else "bending"
        out.append(k)
    return out


def _coarse(shares: dict) -> list[str]:
    groups = {"axial": shares["axial"], "torsion": shares["torsion"],
              "bending": shares["bending_y"] + shares["bending_z"]}
    n = len(shares["axial"])
    return [max(groups, key=lambda k: groups[k][j]) if max(g[j] for g in groups.values()) > KIND_SHARE else "other"
            for j in range(n)]


def _align_degenerate(model: FEModel, modes: Modes) -> Modes:
    """Modes of a spatial member model with each eigenspace of one frequency (rtol
    ``DEGENERATE_RTOL``) turned so that its modes are the extremes of the bending_y strain energy
    (M-orthonormality kept: an orthogonal rotation of M-orthonormal modes of one omega^2)."""
    X = modes.shapes
    w2 = modes.omega2
    if X.shape[1] < 2 or model.fe.energy_kinds(X[:, :1]) is None:
        return modes
    changed = False
    for j, k in _degenerate_runs(w2):
        C = X[:, j:k]
        n = k - j
        e = model.fe.energy_kinds(C)["bending_y"]
        B = np.diag(e)
        for a in range(n):
            for b in range(a + 1, n):
                B[a, b] = B[b, a] = 0.5 * (model.fe.energy_kinds(C[:, a] + C[:, b])["bending_y"] - e[a] - e[b])
        _, W = np.linalg.eigh(B)
        X[:, j:k] = sign_largest_translation(model, C @ W[:, ::-1])  # most bending_y first
        changed = True
    if changed:
        modes.omega2 = stiffness_gram(model, X, diagonal=True)
        modes.kinds, modes.strain_energy_shares, _ = classify_spatial(model, X)
    return modes


def _canonical_degenerate(model: FEModel, Y: np.ndarray, lam: np.ndarray, W: np.ndarray) -> np.ndarray:
    """W with the columns of each eigenspace of one Ritz value (rtol ``DEGENERATE_RTOL``: a
    symmetric body's pairs) turned to a basis that does not depend on round-off: the extremes of
    the y translations' squared sum over the points, most first (the y and z bending of a square
    tube). An orthogonal rotation within the space, so W stays orthonormal and W^T Kr W diagonal."""
    W = np.array(W, dtype=float)
    y = (model.dof_kind == DOF_V).astype(float)
    for j, k in _degenerate_runs(lam):
        C = Y @ W[:, j:k]
        B = C.T @ (y[:, None] * C)
        _, R = np.linalg.eigh(0.5 * (B + B.T))
        W[:, j:k] = W[:, j:k] @ R[:, ::-1]
    return W


def _degenerate_runs(values: np.ndarray) -> list[tuple[int, int]]:
    """(j, k) of each run values[j:k] (ascending values, k - j >= 2) within DEGENERATE_RTOL of its first."""
    runs = []
    j = 0
    while j < values.size:
        k = j + 1
        while k < values.size and abs(values[k] - values[j]) <= DEGENERATE_RTOL * max(abs(values[j]), 1e-300):
            k += 1
        if k - j >= 2:
            runs.append((j, k))
        j = k
    return runs


def _select(model: FEModel, modes: Modes, direction: str, count: int) -> np.ndarray:
    """Indices of the lowest ``count`` modes of ``direction`` ("any", a planar kind, or a spatial
    direction of :data:`reducer.modeset.DIRECTIONS_3D`)."""
    if model.dim != 3:
        return modes.select(None if direction == "any" else direction, count)
    if direction == "any":
        return np.arange(min(count, modes.count))
    kinds = spatial_kinds(model, modes.shapes, modes.strain_energy_shares)
    if direction == "bending":
        ok = [i for i, k in enumerate(kinds) if k.startswith("bending")]
    else:
        ok = [i for i, k in enumerate(kinds) if k == direction]
    return np.array(ok[:count], dtype=int)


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
        # wade through dozens of bending modes of a thin strip to reach its axial ones; planar only)
        planar = self.model.dim != 3
        sub = (direction if planar and direction in ("axial", "bending")
               and projector(self.model, direction) is not None else None)
        key = (support.describe(), sub)
        k = count if direction == "any" or sub is not None else min(nmax, 4 * count + 10)
        while True:
            modes = self._modes.get(key)
            if modes is None or (modes.count < k and modes.count < nmax):
                modes = solve_modes(self.model, support, count=min(k, max(nmax - 1, 1)), system=system,
                                    subspace=sub)
                if not planar:
                    modes = _align_degenerate(self.model, modes)
                self._modes[key] = modes
            idx = _select(self.model, modes, direction, count)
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
    if model.dim != 3:
        check_direction(model, g.direction, file=ms.file, field=f"{g.field}.direction")  # before any solve
    support = make_support(model, g.support, root=g.root, tip=g.tip)
    modes, idx = mc.get(support, g.direction, g.count, g, ms.file)
    X = modes.shapes[:, idx]
    f = modes.frequencies_hz[idx]
    kinds = modes.kinds if model.dim != 3 else spatial_kinds(model, modes.shapes, modes.strain_energy_shares)
    names = [f"eigen {kinds[i]} {j + 1} ({g.support}), {fj:.6g} Hz" for j, (i, fj) in enumerate(zip(idx, f))]
    return X, names, support


def _static_loads(model, ms: ModeSet, g: StaticGroup):
    """[(description, load vector, explicit)] for the entry's expansion over nodes and directions."""
    p = g.params
    spatial = model.dim == 3
    if g.nodes is not None:
        wildcard = g.nodes == ["*"]
        labels = list(model.named_nodes) if wildcard else g.nodes
        axes = axes_of(g, model)
        one = not wildcard and len(axes) == 1  # an explicit single load: its vanishing is an error
        out = []
        for label in labels:
            model.node(label, file=ms.file, field=f"{g.field}.node")
            if g.load == "node_force":
                for d in axes:
                    out.append((f"node force {d} at {label}", loads.node_force(model, label, d, p["value"]), one))
            elif not spatial:
                out.append((f"node torque at {label}", loads.node_torque(model, label, p["value"]), not wildcard))
            else:
                for a in axes:
                    out.append((f"node torque {a} at {label}", loads.node_torque(model, label, p["value"], a), one))
        return out
    if g.load == "line_load":
        q1 = "" if p["q1"] is None else f" to {p['q1']:g}"
        desc = f"line load {p['direction']} {p['q0']:g}{q1} N/m"
        return [(desc, loads.line_load(model, p["direction"], p["q0"], p["q1"], p["x0"], p["x1"]), True)]
    if g.load == "acceleration":
        if p["a"] is None:  # one unit case per axis
            axes = list(AXES[:model.dim]) if p["axes"] == ["*"] else p["axes"]
            one = len(axes) == 1
            return [(f"acceleration {d} {p['value']:g} m/s^2",
                     loads.acceleration(model, p["value"] * np.eye(model.dim)[AXES.index(d)]), one) for d in axes]
        a = p["a"]
        if spatial and len(a) == 2:  # left out: along x
            a = [*a, 0.0]
        elif not spatial and len(a) == 3:
            a = a[:2]
        return [(f"acceleration {a}", loads.acceleration(model, a), True)]
    if g.load == "angular_acceleration":
        al = p["alpha"]
        if np.ndim(al) == 1 and not spatial:
            al = al[2]
        desc = f"angular acceleration {al:g}" if np.ndim(al) == 0 else f"angular acceleration {al}"
        return [(desc, loads.angular_acceleration(model, al), True)]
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


def _chord_correction(model: FEModel, X: np.ndarray, root: str, tip: str, support=None) -> np.ndarray:
    """X - (v_tip / x_tip) R: subtract the rigid rotation about the root that zeroes v at the tip.

    Spatial models: subtract the rigid motion R c (R the six rigid fields about the root) that
    makes X meet the chord frame's conditions G (X - R c) = 0 (``support``, the spatial
    simply-supported one: 6 independent conditions, so G R is square and c unique)."""
    if model.dim == 3:
        from preprocess.supports import support_constraints

        R = model.rigid_fields(tuple(model.named_nodes[root].position))
        G = support_constraints(model, support)
        c = np.linalg.lstsq(np.asarray(G @ R), np.asarray(G @ X), rcond=None)[0]
        return X - R @ c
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


def _orthonormal(G: np.ndarray, file: str | None = None) -> np.ndarray:
    """C with C^T G C = I, C upper triangular (Gram-Schmidt in column order), Cholesky twice; a Gram
    matrix that round-off leaves indefinite (shapes dependent to the last digits) is one InputError
    line naming the mode set's ``orthonormalise``."""
    C = np.eye(G.shape[0])
    for _ in range(2):
        try:
            L = np.linalg.cholesky(0.5 * (G + G.T))
        except np.linalg.LinAlgError:
            raise InputError("its shapes are linearly dependent to round-off (their Gram matrix is not positive "
                             "definite in double precision); orthonormalise = \"ritz\" drops such directions",
                             file=file, field="orthonormalise") from None
        Ci = np.linalg.inv(L).T
        C = C @ Ci
        G = Ci.T @ G @ Ci
    return C


def _ritz(X: np.ndarray, model: FEModel, Gk: np.ndarray, Gm: np.ndarray,
          s: float) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """(lam, V, dropped, KV): Gk v = lam Gm v, V^T Gm V = I, computed in the energy metric N = Gk + s Gm
    so that shapes nearly dependent in mass (a static mode next to many eigenmodes) stay accurate:
    with Z N-orthonormal and Y = X Z, Y^T M Y w = mu Y^T (K + s M) Y w and lam = 1 / mu - s.

    The mass and energy matrices of the N-orthonormal vectors are formed from the vectors Y
    themselves, not as Z^T Gm Z and I: a direction of tiny kinetic energy (the part of a static mode that the eigenmodes
    leave, of high frequency) then keeps its own relative accuracy, where Z^T Gm Z would carry the
    round-off of Gm's large entries into it (mu wrong by orders of magnitude, even negative: NaN
    shapes). Directions whose mu is still not above round-off (numerically in the span of the
    others) are dropped; ``dropped`` counts them.

    KV = (X V)^T K (X V) comes from the strain Gram of the vectors Y and the
    transformation W / sqrt(mu), which mixes no nearly dependent columns (W is orthonormal in Nz,
    which is I to round-off): each entry keeps the relative accuracy of Y's Gram."""
    from scipy.linalg import eigh

    Z = _orthonormal(Gk + s * Gm)
    Y = X @ Z
    Mz = Y.T @ (model.M @ Y)
    Kz = stiffness_gram(model, Y)
    Nz = Kz + s * Mz  # = I but for the round-off of forming Y; solved with it, not assumed
    mu, W = eigh(0.5 * (Mz + Mz.T), 0.5 * (Nz + Nz.T))
    mu, W = mu[::-1], W[:, ::-1]  # largest mu = lowest frequency first
    ok = mu > MU_FLOOR * mu[0]
    Wk = W[:, ok] / np.sqrt(mu[ok])
    KV = Wk.T @ (0.5 * (Kz + Kz.T)) @ Wk
    return 1.0 / mu[ok] - s, Z @ Wk, int((~ok).sum()), 0.5 * (KV + KV.T)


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
    check_model_fit(ms, model)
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
                X = _chord_correction(model, X, root, tip, support)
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
                U = _chord_correction(model, U, support.holds[0][0], support.holds[-1][0], support)
        cols.append(U)
        names += nm
        types += ["static"] * U.shape[1]
        groups += [g.name] * U.shape[1]
    X = np.column_stack(cols)
    MX = np.asarray(model.M @ X)
    scale = 1.0 / np.sqrt(np.einsum("ij,ij->j", X, MX))  # unit modal mass
    X *= scale  # in place: both are this function's own arrays
    MX *= scale
    fsup = frame_support(model, ms.frame, ms.root, ms.tip)
    check_frame_conditions(model, fsup, X, names, ms.frame, file=ms.file)

    Gm = X.T @ MX
    Gk = stiffness_gram(model, X)  # from the strains where the family can (preprocess.strain_energy)
    Gm = 0.5 * (Gm + Gm.T)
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
        _, V, lost, KV = _ritz(X, model, Gk, Gm, s)
        if lost:
            _note(notes, f"dropped {lost} Ritz direction(s) of no kinetic energy above round-off (the shapes "
                         "span them only numerically)")
        Y = X @ V
        # once more on the new, well-conditioned vectors themselves: Me = I and Ke diagonal to round-off
        MY = np.asarray(model.M @ Y)
        C = _orthonormal(Y.T @ MY)
        Y = Y @ C
        Kr = C.T @ KV @ C  # C = I + O(eps): Y's stiffness without another strain Gram
        Kr = 0.5 * (Kr + Kr.T)
        lam, W = np.linalg.eigh(Kr)
        W = _canonical_degenerate(model, Y, lam, W)
        X = Y @ W
        sg = translation_signs(model, X)
        X *= sg
        W = W * sg
        stiffness = W.T @ Kr @ W  # = diag(lam) to round-off
        f = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
        kinds = _kinds(model, X, MY @ (C @ W))  # M X from M Y: no product with M
        names = [f"ritz {kinds[j]} {j + 1}, {f[j]:.6g} Hz" for j in range(X.shape[1])]
        types = ["ritz"] * X.shape[1]
        groups = ["ritz"] * X.shape[1]
    else:
        kinds = None
        cond = np.linalg.cond(Gm)
        stiffness = Gk
        if ms.orthonormalise == "gram-schmidt":
            C = _orthonormal(Gm, ms.file)
            X, stiffness = X @ C, C.T @ Gk @ C
            names = [n + ", orthonormalised" for n in names]
        if cond > ILL_CONDITIONED:
            _note(notes, f"the shapes are nearly dependent in mass (condition number of Me {cond:.2g}); "
                         "orthonormalise = true gives a well-conditioned Ritz basis of the same span")
    kinds = _kinds(model, X) if kinds is None else kinds
    return Basis(X, names, kinds, types, groups, notes, 0.5 * (stiffness + stiffness.T))


def _kinds(model: FEModel, X: np.ndarray, MX: np.ndarray | None = None) -> list[str]:
    """Mode kinds of the basis columns: planar by kinetic energy share (``MX``: M X where the
    caller has it), spatial by strain energy."""
    return spatial_kinds(model, X) if model.dim == 3 else classify(model, X, MX)[0]
