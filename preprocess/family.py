"""The interface of an FE element family, and the registry that maps a model file's family to it.

An element family (``frame1d``, ``plane2d``, an imported mesh) is a subclass of
:class:`ElementFamily` in its own module: it builds the FE model of a model file and answers
what the reducer, the comparison and the plots ask of that model's fields. A module registers
its family with :func:`register_family`; :func:`preprocess.model_file.load_model` looks the
file's ``[model] family`` up in the registry (the shipped families' modules are imported on
their first look-up, so that reading a frame model never loads meshio). docs/fe-families.md states the interface, its
units and frames. Frame: the model (body) frame, x along the beam axis, y lateral. Units SI.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Callable, ClassVar

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:  # annotations only
    from .fe_model import FEModel
    from .model_file import ModelSpec


class ElementFamily(ABC):
    """One FE family: its model-file schema, its builder and the questions its fields answer.

    Class attributes (the model-file schema of the family, read by :mod:`preprocess.model_file`):
    ``name`` the family of the models it builds (``FEModel.family``, written to SID files),
    ``file_family`` the ``[model] family`` of the files it reads (default ``name``),
    ``needs_section``, ``needs_geometry``, ``needs_mesh`` whether ``[section]``, ``[geometry]``,
    ``[mesh]`` are required, ``layer_section`` (the section is a layer of height h and thickness
    t: height required, thickness defaults to area / height), ``nodes_by_set`` (a named node is
    a node set of the mesh or a cut x, not only x).

    Spatial families: ``own_section`` (the family reads ``[section]`` itself; the planar keys
    area/izz/height do not apply), ``spatial_nodes`` (every named node is ``{ xyz = [x, y, z] }``),
    ``nodes_optional`` (``[nodes]`` may be left out: a free-free modal analysis needs none; the
    family refuses a model without nodes where it needs them), ``extra_tables`` (top-level tables
    the family reads itself, e.g. ``members``).

    ``line_elements``: the model is a line of beam elements along x: :meth:`fields_at` reads its
    fields at any x, its u DOFs are its axial and its (v, theta) DOFs its bending motion, and it
    is a beam by construction. ``curve_recovery``: the :meth:`section_forces` recovery that the
    comparison reads internal-force curves along the body with.
    """

    name: ClassVar[str] = ""
    file_family: ClassVar[str | None] = None
    needs_section: ClassVar[bool] = True
    needs_geometry: ClassVar[bool] = True
    needs_mesh: ClassVar[bool] = False
    layer_section: ClassVar[bool] = False
    nodes_by_set: ClassVar[bool] = False
    line_elements: ClassVar[bool] = False
    curve_recovery: ClassVar[str | None] = None
    dim: ClassVar[int] = 2  # 3: a spatial family (points (n, 3), named nodes with 6 DOFs)
    own_section: ClassVar[bool] = False
    spatial_nodes: ClassVar[bool] = False
    nodes_optional: ClassVar[bool] = False
    extra_tables: ClassVar[tuple[str, ...]] = ()

    # -- building ----------------------------------------------------------------------------
    @classmethod
    @abstractmethod
    def build(cls, spec: ModelSpec) -> FEModel:
        """The assembled FE model of a validated model file of this family."""

    @classmethod
    def key(cls) -> str:
        """The ``[model] family`` of the model files this family reads."""
        return cls.file_family or cls.name

    # -- geometry ----------------------------------------------------------------------------
    @abstractmethod
    def geometry(self) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """(points (npoints, 2) [m], cells {meshio cell type: (ncells, k) point indices},
        point_dofs (npoints, 3) DOF index of u, v, theta per point, -1 where none): the mesh of
        plots and VTU files."""

    @abstractmethod
    def stations(self) -> np.ndarray:
        """x [m] of the element ends along the body (sorted, unique)."""

    @abstractmethod
    def force_stations(self, n: int) -> np.ndarray:
        """About ``n`` stations x [m] along the body where internal-force curves are read."""

    @property
    def ties(self) -> dict:
        """label -> :class:`preprocess.interface.Tie` of the named nodes tied to the mesh (none here)."""
        return {}

    # -- fields --------------------------------------------------------------------------------
    def fields_at(self, u: np.ndarray, x) -> dict[str, np.ndarray]:
        """Beam fields at stations x [m] for u (ndof,) or (ndof, k): u, du, v, dv, d2v, d3v
        (m, 1, m, 1, 1/m, 1/m^2); only where ``line_elements``."""
        raise NotImplementedError(f"the {self.name} family has no fields along a beam axis")

    @abstractmethod
    def section_forces(self, u: np.ndarray, xq=None, side: str = "right", recovery: str | None = None) -> dict:
        """Section forces at stations xq [m] for u (ndof,) or (ndof, k): dict x, N [N], Q [N], M [N m],
        on the part x^- of a cut from the part x^+ (tension +, M = EI v'', dM/dx = -Q); at an element
        end the element on ``side`` ("right" or "left"); ``recovery`` None: the family's default."""

    def exact_end_forces(self, u: np.ndarray, qx: Callable | None = None, qy: Callable | None = None,
                         normal_force: Callable | None = None, prestress: np.ndarray | None = None) -> dict | None:
        """Section forces at every element end in exact equilibrium with the loads, or None where
        the family has no such recovery: dict x (stations,) [m], N, Q [N], M [N m].

        Parameters
        ----------
        u : (ndof,) array
            The static solution [m, rad].
        qx, qy : callable, optional
            Line loads q(x) [N/m] along x and y.
        normal_force : callable, optional
            N(x) [N] of the K_G the solution was found with.
        prestress : (ndof,) array, optional
            Or the displacement whose normal force that K_G is.
        """
        return None

    def point_stress(self, u: np.ndarray, points: np.ndarray | None = None) -> np.ndarray | None:
        """(k, npoints, 3) stress (sxx, syy, sxy) [Pa] at the mesh points for u (ndof, k) (solids:
        (k, npoints, 6) Voigt), or None where the family has no stress field; ``points`` (m,): at
        those point indices only, (k, m, .)."""
        return None

    @abstractmethod
    def mass_cross(self, model: FEModel, Mxx: sp.csr_matrix) -> sp.csr_matrix:
        """Mxy (ndof, ndof) with a^T Mxy b = int a_x b_y dm for FE fields a, b [kg]; ``Mxx`` (the
        blocks of M on the u DOFs, a^T Mxx b = int a_x b_x dm) for families that build Mxy from it."""

    # -- loads and stiffening ------------------------------------------------------------------
    def line_load(self, direction: int, q: Callable) -> np.ndarray:
        """Consistent load vector (ndof,) [N, N m] of a line load q(x) [N/m] along x (0) or y (1)."""
        raise NotImplementedError(f"the {self.name} family has no line loads")

    def geometric_stiffness(self, u: np.ndarray | None = None, normal_force: Callable | None = None) -> sp.csr_matrix:
        """K_G (ndof, ndof) [N/m] for the stress of displacement u (ndof,) or the normal force N(x) [N]."""
        raise NotImplementedError(f"the {self.name} family has no geometric stiffness")

    # -- spatial families (dim = 3); docs/fe-families.md, "Spatial families" ----------------------
    def body_load(self, model: FEModel, a0, B, origin) -> np.ndarray:
        """Consistent load (ndof,) [N, N m] of the body force density rho a(c) [N/m^3] of the
        acceleration field a(c) = a0 + B (c - origin) [m/s^2] of the model frame (a0 (3,), B (3, 3),
        origin (3,) [m]); the inertia (d'Alembert) load of that acceleration is its negative."""
        raise NotImplementedError(f"the {self.name} family has no spatial body loads")

    def energy_kinds(self, u: np.ndarray) -> dict[str, np.ndarray] | None:
        """Strain energy [J] of each column of u (ndof, k) split by kind: dict of (k,) arrays under
        "axial", "torsion", "bending_y" (deflection along local y), "bending_z", "shear" (Timoshenko
        shear, counted with bending) and "other"; their sum is u^T K u / 2. None where the family
        cannot split it (solids: the mode classification falls back to the symmetry split)."""
        return None

    #: the K (ndof, ndof) that the family assembled for its model (set by the builder); the strain
    #: route of :meth:`strain_energy_gram` answers for that matrix only (preprocess.strain_energy)
    assembled_stiffness: sp.spmatrix | None = None

    def strain_energy_gram(self, U: np.ndarray, V: np.ndarray | None = None,
                           diagonal: bool = False) -> np.ndarray | None:
        """U^T K V [N m per unit amplitudes] from the strains at the quadrature points: (kU, kV), or
        the (kU,) diagonal of U^T K U with ``diagonal``; U (ndof, kU), V (ndof, kV) [m per unit
        amplitude], model DOF order. Equal to the assembled product in exact arithmetic, but its
        round-off is that of the strains, not of K's large entries, whose sum cancels to the
        small strain energy of a slender body's bending (relative error about eps (L / h)^2
        (L / h_e)^2 by the assembled K, eps (L / h) (L / h_e) here). None where the family has no
        strain route (the caller then takes the assembled product)."""
        return None

    def surface(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(point ids (nf, 3|4) of the boundary faces' corners (triangles and quads, quads padded
        with -1 where mixed), for drawing a solid's deformed surface; None where the family has no
        surface (frames draw their lines)."""
        return None


_REGISTRY: dict[str, type[ElementFamily]] = {}
# the shipped families: model-file family -> the module that registers it (imported when first asked for)
SHIPPED = {"frame1d": "preprocess.frame1d", "plane2d": "preprocess.plane2d", "mesh": "preprocess.mesh_import",
           "frame3d": "preprocess.frame3d", "matrices": "preprocess.matrices"}


def register_family(cls: type[ElementFamily]) -> type[ElementFamily]:
    """Register ``cls`` under the model-file family it reads (usable as a class decorator)."""
    _REGISTRY[cls.key()] = cls
    return cls


def unregister_family(key: str) -> None:
    """Remove the family registered under ``key`` (tests)."""
    _REGISTRY.pop(key, None)


def family_names() -> tuple[str, ...]:
    """The model-file families: the shipped ones, then the others in the order they were registered."""
    return tuple(SHIPPED) + tuple(k for k in _REGISTRY if k not in SHIPPED)


def family_class(key: str) -> type[ElementFamily]:
    """The family registered under model-file family ``key`` (a shipped one's module imported first)."""
    if key not in _REGISTRY and key in SHIPPED:
        importlib.import_module(SHIPPED[key])
    return _REGISTRY[key]
