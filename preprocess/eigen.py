"""Eigenmodes of a supported model: K x = omega^2 M x, mass-normalised, rigid modes removed.

Method: block shift-invert Lanczos with thick restarts (preprocess/block_eigen.py; ARPACK's eigsh
on request) on the constrained matrices with one factorisation of K - sigma M, reused for every
iteration and shared with the static load cases under the same support. Rigid modes left by the support (3 for free, 1 for pinned) are never taken
from the sort order: the operator is deflated with the M-orthogonal projector onto the
complement of the rigid fields, so every returned mode is M-orthogonal to them to round-off.
Small models (n <= ``DENSE_LIMIT``) use a dense solve on the same complement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from flexsid.errors import InputError, NumericalError

from .block_eigen import block_shift_invert
from .fe_model import DOF_U, DOF_V, DOF_W, FEModel
from .mode_kernels import first_largest_rows
from .strain_energy import stiffness_gram
from .supports import ConstrainedSystem, Support, constrain, make_support
from .symmetry import projector

DENSE_LIMIT = 800
DEFAULT_METHOD = "block"  # or "arpack"; benchmarks switch it to compare the two


@dataclass
class Modes:
    """Eigenmodes of a model under a support.

    shapes : (ndof, n) full-length, mass-normalised (phi^T M phi = I), sign: the largest
             translational entry positive. frequencies_hz ascending; omega2 [rad^2/s^2].
    kinds  : per mode, from the share of kinetic energy in x: "axial", "bending" or "other" on a
             beam along x, "x-dominant", "y-dominant" or "mixed" on any other body (see
             :func:`classify`); ``kind_scheme`` says which ("beam" or "neutral").
    rigid  : (ndof, nr) the rigid modes removed (M-orthonormal), with their names.
    """

    support: Support
    omega2: np.ndarray
    shapes: np.ndarray
    kinds: list[str]
    energy_share_x: np.ndarray
    rigid: np.ndarray
    rigid_names: list[str]
    info: dict = field(default_factory=dict)
    kind_scheme: str = "beam"
    # spatial models: the strain energy shares of each mode (``preprocess.mode_kinds.SHARE_KEYS``)
    strain_energy_shares: dict | None = None

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.omega2, 0.0)) / (2 * np.pi)

    @property
    def count(self) -> int:
        return self.omega2.size

    def select(self, kind: str | None = None, count: int | None = None) -> np.ndarray:
        """Indices of the modes of ``kind`` (lowest first), at most ``count``."""
        idx = np.array([i for i, k in enumerate(self.kinds) if kind is None or k == kind], dtype=int)
        return idx if count is None else idx[:count]

    def to_dict(self) -> dict:
        return {
            "support": self.support.to_dict(),
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "kinds": list(self.kinds),
            "kind_scheme": self.kind_scheme,
            "energy_share_x": [float(s) for s in self.energy_share_x],
            "rigid_modes_removed": list(self.rigid_names),
            **({"strain_energy_shares": {k: [float(v) for v in a] for k, a in self.strain_energy_shares.items()}}
               if self.strain_energy_shares is not None else {}),
        }


def estimate_first_omega2(model: FEModel) -> float:
    """A rough first flexible omega^2 [rad^2/s^2] (simply supported Euler-Bernoulli beam), for shifts."""
    s, L = model.section, model.length
    if s is None or L is None:
        # no beam to estimate by (spatial models): 2e-5 times the median diagonal ratio K_ii / M_ii,
        # an element-level omega^2, so that the shift scales with the model (a fixed number is
        # negligible against a small stiff part's K and leaves K - sigma M near-singular)
        k, m = model.K.diagonal(), model.M.diagonal()
        ok = (k > 0) & (m > 0)
        return 2e-5 * float(np.median(k[ok] / m[ok])) if ok.any() else 1.0
    return (np.pi / L) ** 4 * model.material.youngs_modulus * s.izz / (model.material.density * s.area)


BEAM_KINDS = ("axial", "bending", "other")
NEUTRAL_KINDS = ("x-dominant", "y-dominant", "mixed")
BEAM_MIN_ASPECT = 2.0  # a 2D strip is a beam when its length (x) is at least this times its height (y)


def beam_check(model: FEModel) -> tuple[bool, str]:
    """Whether ``model`` is a beam along x, so that its modes may be called axial and bending, and why.

    A beam: 1D frame elements (along x), or a 2D plane-stress part whose mesh fills its bounding
    box (a straight strip: the area from the mass, m / (rho t), equals the box's to 1e-6) and is
    at least ``BEAM_MIN_ASPECT`` times as long in x as high in y. Anything else (an L-shaped
    bracket, a plate with a hole, a square, a strip along y) is not.
    """
    cached = model.meta.get("_beam_check")
    if cached is not None:
        return cached
    out = _beam_check(model)
    model.meta["_beam_check"] = out
    return out


def _beam_check(model: FEModel) -> tuple[bool, str]:
    if model.dim == 3:
        return False, "a spatial model (its mode kinds come from the strain energy)"
    if model.fe.line_elements:
        return True, "1D frame elements along x"
    pts = model.mesh_points
    t = model.meta.get("thickness")
    if pts is None or len(pts) < 3 or not t:
        return False, "no 2D mesh to judge its shape by"
    lx, ly = (float(np.ptp(pts[:, k])) for k in (0, 1))
    if not (lx > 0 and ly > 0):
        return False, "its mesh has no extent in x or y"
    area = model.mass / (model.material.density * float(t))
    fill = area / (lx * ly)
    if abs(fill - 1.0) > 1e-6:
        return False, (f"its mesh fills {100 * fill:.4g} % of its {lx:.4g} m x {ly:.4g} m bounding box "
                       "(not a straight strip)")
    if lx < BEAM_MIN_ASPECT * ly:
        return False, f"a {lx:.4g} m x {ly:.4g} m rectangle, length/height {lx / ly:.3g} < {BEAM_MIN_ASPECT:g}"
    return True, f"a straight strip {lx:.4g} m long (x), {ly:.4g} m high (y)"


def kind_scheme(model: FEModel) -> str:
    """``"beam"`` (kinds axial, bending, other), ``"neutral"`` (x-dominant, y-dominant, mixed), or for
    spatial models ``"strain-energy"`` (axial, torsion, bending, other: :mod:`preprocess.mode_kinds`)."""
    if model.dim == 3:
        return "strain-energy"
    return "beam" if beam_check(model)[0] else "neutral"


def kind_rule(scheme: str) -> str:
    """The rule of the mode kinds of ``scheme``, as one sentence (for files and printouts)."""
    if scheme == "strain-energy":
        from .mode_kinds import kind_rule_spatial

        return kind_rule_spatial()
    if scheme == "beam":
        return ("beam along x: axial if over 80 % of a mode's kinetic energy is in x, bending if under 40 %, "
                "else other")
    return ("not a beam: x-dominant if over 80 % of a mode's kinetic energy is in x, y-dominant if under 20 %, "
            "else mixed")


def classify(model: FEModel, X: np.ndarray, MX: np.ndarray | None = None) -> tuple[list[str], np.ndarray]:
    """Mode kinds from the share of kinetic energy in x against y and theta, and that share
    (``MX``: M X where the caller has it).

    On a beam along x (:func:`beam_check`): axial (share > 0.8), bending (< 0.4), else other.
    Elsewhere the beam words would claim what the body is not: x-dominant (> 0.8), y-dominant
    (< 0.2), else mixed.
    """
    MX = model.M @ X if MX is None else MX
    e = X * MX
    ex = e[model.dof_kind == DOF_U].sum(axis=0)
    ey = e[model.dof_kind != DOF_U].sum(axis=0)  # planar: v and theta; spatial: every other DOF
    share = ex / np.maximum(ex + ey, 1e-300)
    if kind_scheme(model) == "beam":
        # thresholds leave room for the section rotation of stocky 2D beams (x share up to ~0.3 in bending)
        kinds = ["axial" if s > 0.8 else "bending" if s < 0.4 else "other" for s in share]
    else:
        kinds = ["x-dominant" if s > 0.8 else "y-dominant" if s < 0.2 else "mixed" for s in share]
    return kinds, share


def check_direction(model: FEModel, direction: str, *, file: str | None = None, field: str = "direction") -> None:
    """Refuse ``direction`` = "axial" or "bending" on a body that is not a beam along x (its modes
    are never called so): one InputError saying why, and that ``"any"`` selects its modes."""
    if direction not in ("axial", "bending"):
        return
    ok, why = beam_check(model)
    if not ok:
        raise InputError(f"is {direction!r}, a beam mode kind, but {model.name} is not a beam along x ({why}); "
                         'use direction = "any" (its modes are x-dominant, y-dominant or mixed)',
                         file=file, field=field)


SIGN_TIE = 1e-6  # translations within this share of a column's largest count as tied for its sign


def translation_signs(model: FEModel, X: np.ndarray) -> np.ndarray:
    """(k,) +-1: the sign that makes each column's largest translation positive; where several
    translations tie within SIGN_TIE (the two ends of an antisymmetric mode), the first DOF of them
    decides, so that round-off does not flip the sign."""
    trans = (model.dof_kind == DOF_U) | (model.dof_kind == DOF_V) | (model.dof_kind == DOF_W)
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] == 0:
        return np.ones(X.shape[1] if X.ndim == 2 else 0)
    first = first_largest_rows(X, trans, SIGN_TIE)  # one compiled pass, no (n, k) temporaries
    sgn = np.sign(X[first, np.arange(X.shape[1])])
    return np.where(sgn == 0, 1.0, sgn)


def sign_largest_translation(model: FEModel, X: np.ndarray) -> np.ndarray:
    """X with each column's sign by :func:`translation_signs`."""
    return X * translation_signs(model, X)


def _normalise_with_mass(model: FEModel, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(X, M X) with X's columns of unit modal mass and signed by :func:`translation_signs`."""
    MX = model.M @ X
    d = np.sqrt(np.einsum("ij,ij->j", X, MX))
    X = X / d
    sg = translation_signs(model, X)
    return X * sg, MX * (sg / d)


def solve_modes(model: FEModel, support: Support | str, count: int | None = None, fmax: float | None = None,
                sigma: float | None = None, backend: str = "auto", system: ConstrainedSystem | None = None,
                subspace: str | None = None, method: str | None = None) -> Modes:
    """The lowest ``count`` elastic modes, or all below ``fmax`` [Hz] (at least one of them).

    ``subspace`` = "axial" or "bending" restricts the search to that kind of motion where the
    model splits (``preprocess.symmetry``: frame elements, mirror-symmetric 2D meshes, with a
    support that keeps the symmetry); elsewhere it is ignored (``info["subspace"]`` says which).
    ``method``: "block" (block shift-invert Lanczos, preprocess/block_eigen.py, the default) or
    "arpack" (scipy's eigsh on the same factorisation); docs/solvers.md compares them.

    Parameters
    ----------
    model : FEModel
        The model.
    support : Support or str
        The support (or a support kind at the end nodes).
    count : int, optional
        How many elastic modes.
    fmax : float, optional
        All modes below this frequency [Hz].
    sigma : float, optional
        The shift of the shift-invert solve [rad^2/s^2].
    backend : str
        The sparse factorisation backend (:mod:`preprocess.linalg`).
    system : ConstrainedSystem, optional
        The constrained system of ``support``, if made already.
    subspace : {"axial", "bending"}, optional
        Search that kind of motion only, where the model splits.
    method : {"block", "arpack"}, optional
        The eigen solver.
    """
    if isinstance(support, str):
        support = make_support(model, support)
    if count is None and fmax is None:
        raise InputError("give count or fmax", field="modes")
    if count is not None and count < 1:
        raise InputError(f"must be >= 1, got {count}", field="count")
    sys = system or constrain(model, support)
    n = sys.K.shape[0]
    nr = sys.n_rigid
    Rr = sys.rigid_reduced()  # (n, nr), M_r-orthonormal since T^T M T restricted matches
    nmax = n - nr
    if nmax < 1:
        raise NumericalError("the support leaves no elastic degree of freedom")
    if sigma is None:
        sigma = -0.05 * estimate_first_omega2(model) if nr else 0.0

    method = method or DEFAULT_METHOD
    info = {"n_reduced": int(n), "n_rigid": int(nr), "sigma": float(sigma)}
    Pr = _reduced_projector(model, sys, subspace) if subspace is not None else None
    info["subspace"] = subspace if Pr is not None else None
    if n <= DENSE_LIMIT:
        nsub = min(count, nmax) if count is not None and fmax is None and Pr is None else None
        lam, Y = _dense_modes(sys, Rr, nsub, Pr)
        info["method"] = "dense"
        if fmax is not None:
            keep = lam <= (2 * np.pi * fmax) ** 2
            if count is not None:
                keep[count:] = False
            lam, Y = lam[keep], Y[:, keep]
        else:
            lam, Y = lam[:count], Y[:, :count]
    else:
        lam, Y, fac = _lanczos_modes(sys, Rr, count, fmax, sigma, backend, Pr, method)
        info.update(method=("block " if method == "block" else "") + "shift-invert Lanczos", backend=fac.backend,
                    solves=fac.nsolves - fac.solves0)
    X = sys.reduction.expand(Y)
    X, MX = _normalise_with_mass(model, X)
    lam = stiffness_gram(model, X, diagonal=True)  # Rayleigh quotients (mass-normalised), from the strains
    order = np.argsort(lam)
    if np.any(order != np.arange(order.size)):  # (a copy of X only where the order changes)
        lam, X, MX = lam[order], X[:, order], MX[:, order]
    kinds, share = classify(model, X, MX)
    shares = None
    if model.dim == 3:
        from .mode_kinds import classify_spatial

        kinds, shares, how = classify_spatial(model, X)
        info["kinds_from"] = how
    return Modes(support, lam, X, kinds, share, sys.rigid, sys.rigid_names, info, kind_scheme(model), shares)


def _complement_basis(Mr, Rr):
    """Dense orthonormal basis Z of {y : R^T M y = 0}."""
    C = (Mr @ Rr).T if Rr.shape[1] else np.zeros((0, Mr.shape[0]))
    if C.shape[0] == 0:
        return None
    return sla.null_space(np.asarray(C))


def _reduced_projector(model: FEModel, sys: ConstrainedSystem, subspace: str):
    """y -> P y on the reduced coordinates, or None if the model or its support breaks the split."""
    P = projector(model, subspace)
    if P is None:
        return None
    red = sys.reduction

    def Pr(y):
        return red.restrict(P(red.expand(y)))

    # the support must keep the symmetry: P maps admissible fields to admissible ones
    rng = np.random.default_rng(0)
    y = rng.standard_normal(sys.K.shape[0])
    x = P(red.expand(y))
    if np.linalg.norm(red.expand(red.restrict(x)) - x) > 1e-9 * max(np.linalg.norm(x), 1e-300):
        return None
    return Pr


def _dense_modes(sys: ConstrainedSystem, Rr, nsub: int | None = None, Pr=None):
    K = sys.K.toarray()
    M = sys.M.toarray()
    Z = _complement_basis(sys.M, Rr)
    if Pr is not None:
        B = Pr(np.eye(K.shape[0]) if Z is None else Z)
        if Z is not None:
            B = B - Rr @ ((sys.M @ Rr).T @ B)
        Z = sla.orth(B)
    if Z is not None:
        K, M = Z.T @ K @ Z, Z.T @ M @ Z
    try:
        sub = None if nsub is None else [0, nsub - 1]
        lam, Y = sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), subset_by_index=sub)
    except np.linalg.LinAlgError as exc:
        raise NumericalError(f"dense eigensolve failed: {exc}") from None
    if Z is not None:
        Y = Z @ Y
    return lam, Y


def _lanczos_modes(sys: ConstrainedSystem, Rr, count, fmax, sigma, backend, Pr=None, method="block"):
    Kr, Mr = sys.K, sys.M
    n = Kr.shape[0]
    nr = Rr.shape[1]
    fac = sys.factorization(sigma, backend)  # shared with static solves and later eigen solves
    solves0 = fac.nsolves
    MR = Mr @ Rr if nr else None

    def op(b):
        x = fac.solve(b)
        if Pr is not None:  # stay in the axial or bending subspace (M-orthogonal projector)
            x = Pr(x)
        if nr:
            # M-orthogonal projection away from the rigid fields (Rr is M-orthonormal)
            x = x - Rr @ (MR.T @ x)
            if Pr is not None:
                x = Pr(x)
        return x

    OP = spla.LinearOperator((n, n), matvec=op, matmat=op, dtype=float)
    kmax = n - nr - 1
    k = count if count is not None else 12
    while True:
        k = int(min(k, kmax))
        if method == "block":
            vals, vecs = block_shift_invert(Kr, Mr, k, sigma, factorization=fac, deflate=Rr if nr else None,
                                            projector=Pr)
        else:
            try:
                vals, vecs = spla.eigsh(Kr, k=k, M=Mr, sigma=sigma, which="LM", OPinv=OP, mode="normal")
            except spla.ArpackNoConvergence as exc:
                raise NumericalError(f"Lanczos did not converge for {k} modes: {exc}") from None
            order = np.argsort(vals)
            vals, vecs = vals[order], vecs[:, order]
        if fmax is None:
            break
        lim = (2 * np.pi * fmax) ** 2
        if vals[-1] > lim or k >= kmax:
            keep = vals <= lim
            if count is not None:
                keep[count:] = False
            vals, vecs = vals[keep], vecs[:, keep]
            break
        k = 2 * k
    fac.solves0 = solves0
    return vals, vecs, fac
