"""Closed-form frequencies of uniform beams, the independent values the FE results are checked against.

Euler-Bernoulli bending: f_n = (beta_n L)^2 / (2 pi L^2) sqrt(EI / (rho A)), with beta_n L the
roots of the support's frequency equation. Axial (bar): f_n = k_n c / (2 pi), c = sqrt(E / rho).
Timoshenko cantilever (shear and rotary inertia) for the stocky-beam check.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

# frequency equations in b = beta L
_EQUATIONS = {
    "cantilever": lambda b: np.cos(b) * np.cosh(b) + 1.0,
    "free": lambda b: np.cos(b) * np.cosh(b) - 1.0,
    "simply-supported": lambda b: np.sin(b),
    "pinned": lambda b: np.tan(b) - np.tanh(b),  # pinned-free, elastic roots
}


def bending_roots(support: str, n: int) -> np.ndarray:
    """The first n elastic roots beta_n L of the Euler-Bernoulli frequency equation."""
    if support == "simply-supported":
        return np.pi * np.arange(1, n + 1)
    if support == "pinned":
        # tan b = tanh b: one root in each (k pi, k pi + pi/2), k >= 1
        g = lambda b: np.sin(b) * np.cosh(b) - np.cos(b) * np.sinh(b)  # noqa: E731
        return np.array([brentq(g, k * np.pi + 1e-9, k * np.pi + np.pi / 2) for k in range(1, n + 1)])
    eq = _EQUATIONS[support]
    # one root in each (k pi, (k + 1) pi): from k = 0 (cantilever) or k = 1 (free: b = 0 is rigid)
    k0 = 0 if support == "cantilever" else 1
    roots = [brentq(eq, k * np.pi + 1e-9, (k + 1) * np.pi) for k in range(k0, k0 + n)]
    return np.array(roots)


def bending_frequencies(support: str, n: int, L: float, E: float, I: float, rho: float, A: float) -> np.ndarray:
    """First n Euler-Bernoulli bending frequencies [Hz] of a uniform beam under ``support``.

    Parameters
    ----------
    support : str
        "free", "cantilever", "simply-supported" or "pinned".
    n : int
        How many frequencies.
    L : float
        Length [m].
    E, I : float
        Young's modulus [Pa] and second moment of area [m^4].
    rho, A : float
        Density [kg/m^3] and section area [m^2].
    """
    b = bending_roots(support, n)
    return b**2 / (2 * np.pi * L**2) * np.sqrt(E * I / (rho * A))


def axial_frequencies(support: str, n: int, L: float, E: float, rho: float) -> np.ndarray:
    """First n axial frequencies [Hz]. Axially fixed at x = 0 and free at L for cantilever,
    simply supported and pinned (the chord frame holds u only at the root); free-free otherwise.

    Parameters
    ----------
    support : str
        "free", "cantilever", "simply-supported" or "pinned".
    n : int
        How many frequencies.
    L : float
        Length [m].
    E, rho : float
        Young's modulus [Pa] and density [kg/m^3].
    """
    c = np.sqrt(E / rho)
    k = np.arange(1, n + 1)
    if support == "free":
        return k * c / (2 * L)
    return (2 * k - 1) * c / (4 * L)


def timoshenko_cantilever_frequency(L: float, E: float, G: float, rho: float, A: float, I: float,
                                    kappa: float, n: int = 1) -> np.ndarray:
    """First n bending frequencies [Hz] of a clamped-free Timoshenko beam (shear + rotary inertia).

    Solves the clamped-free frequency equation of Timoshenko theory below the second spectrum
    (Han, Benaroya, Wei 1999): with r^2 = I/A, s^2 = EI/(kappa G A L^2) and b^4 = rho A w^2 L^4/(EI),
    a, bb = sqrt of (-(r^2+s^2) b^4/2 +- sqrt(((r^2-s^2) b^4/2)^2 + b^4)) (non-dimensional with L),
    2 + [b^4 (r^2 - s^2)^2 + 2] cosh(a) cos(bb) - b^2 (r^2 + s^2) / sqrt(1 - b^4 r^2 s^2) sinh(a) sin(bb) = 0.

    Parameters
    ----------
    L : float
        Length [m].
    E, G : float
        Young's and shear modulus [Pa].
    rho : float
        Density [kg/m^3].
    A, I : float
        Section area [m^2] and second moment of area [m^4].
    kappa : float
        Shear correction factor [-].
    n : int
        How many frequencies.
    """
    r2 = I / (A * L**2)
    s2 = E * I / (kappa * G * A * L**2)

    def eq(b):
        b4 = b**4
        root = np.sqrt(((r2 - s2) * b4 / 2) ** 2 + b4)
        alpha = np.sqrt(-(r2 + s2) * b4 / 2 + root)
        beta = np.sqrt((r2 + s2) * b4 / 2 + root)
        return (2 + (b4 * (r2 - s2) ** 2 + 2) * np.cosh(alpha) * np.cos(beta)
                - b**2 * (r2 + s2) / np.sqrt(1 - b4 * r2 * s2) * np.sinh(alpha) * np.sin(beta))

    roots = []
    grid = np.linspace(0.5, 4 * n + 6, 4000)
    vals = eq(grid)
    for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:])):
        roots.append(brentq(eq, grid[i], grid[i + 1]))
        if len(roots) == n:
            break
    b = np.array(roots)
    return b**2 / (2 * np.pi * L**2) * np.sqrt(E * I / (rho * A))


def cowper_kappa(nu: float) -> float:
    """Cowper's shear coefficient of a rectangular section."""
    return 10 * (1 + nu) / (12 + 11 * nu)
