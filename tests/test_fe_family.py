"""Adding an FE family is adding a class: a one-element bar family, registered in the test, builds
from a model file and answers the questions of the statics, the section forces and the plots."""

import numpy as np
import pytest
import scipy.sparse as sp

from flexsid.errors import InputError
from preprocess import loads
from preprocess.family import ElementFamily, family_names, register_family, unregister_family
from preprocess.fe_model import DOF_THETA, DOF_U, DOF_V, FEModel, NamedNode
from preprocess.model_file import load_model
from preprocess.statics import StaticSolver

MODEL = """
[model]
name = "one_bar"
family = "bar1d"

[geometry]
length = 2.0

[section]
area = 1.0e-4
izz = 1.0e-8

[material]
youngs_modulus = 2.0e11
density = 7850.0

[nodes]
a = 0.0
b = 2.0
"""


class BarFamily(ElementFamily):
    """One Euler-Bernoulli frame element from x = 0 to L with lumped mass: DOFs (u, v, theta) per node."""

    name = "bar1d"
    line_elements = True
    curve_recovery = "element"

    def __init__(self, L, EA, EI):
        self.L, self.EA, self.EI = L, EA, EI

    @classmethod
    def build(cls, spec):
        L, E = spec.length, spec.material.youngs_modulus
        A, I = spec.section.area, spec.section.izz
        fe = cls(L, E * A, E * I)
        a, b = E * A / L, E * I / L**3
        k = np.zeros((6, 6))
        k[np.ix_([0, 3], [0, 3])] = a * np.array([[1, -1], [-1, 1]])
        k[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = b * np.array(
            [[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2],
             [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]])
        m = spec.material.density * A * L
        M = sp.diags([m / 2, m / 2, 1e-6 * m * L**2] * 2).tocsr()
        named = {n.label: NamedNode(n.label, np.array([n.x, 0.0]), np.arange(3) + (3 if n.x > 0 else 0))
                 for n in spec.nodes}
        points, cells, point_dofs = fe.geometry()
        return FEModel(name=spec.name, source=spec.file, family=cls.name, K=sp.csr_matrix(k), M=M,
                       dof_kind=np.tile([DOF_U, DOF_V, DOF_THETA], 2),
                       dof_xy=np.repeat([[0.0, 0.0], [L, 0.0]], 3, axis=0), named_nodes=named,
                       material=spec.material, section=spec.section, length=L, mesh_points=points,
                       mesh_cells=cells, point_dofs=point_dofs, fe=fe)

    def geometry(self):
        return np.array([[0.0, 0.0], [self.L, 0.0]]), {"line": np.array([[0, 1]])}, np.arange(6).reshape(2, 3)

    def stations(self):
        return np.array([0.0, self.L])

    def force_stations(self, n):
        return np.linspace(0.0, self.L, n)

    def fields_at(self, u, x):
        s = np.asarray(x, dtype=float) / self.L
        return {"u": (1 - s) * u[0] + s * u[3], "du": np.full(s.shape, (u[3] - u[0]) / self.L)}

    def section_forces(self, u, xq=None, side="right", recovery=None):
        xq = self.stations() if xq is None else np.atleast_1d(np.asarray(xq, dtype=float))
        f = self.fields_at(u, xq)
        return {"x": xq, "N": self.EA * f["du"], "Q": np.zeros(xq.size), "M": np.zeros(xq.size)}

    def mass_cross(self, model, Mxx):
        pd = model.point_dofs
        return sp.csr_matrix((Mxx.diagonal()[pd[:, 0]], (pd[:, 0], pd[:, 1])), shape=model.M.shape)


@pytest.fixture
def bar_family():
    register_family(BarFamily)
    try:
        yield BarFamily
    finally:
        unregister_family("bar1d")


@pytest.fixture
def bar_file(tmp_path):
    p = tmp_path / "one_bar.toml"
    p.write_text(MODEL)
    return p


def test_shipped_families_are_registered_in_order():
    assert family_names()[:3] == ("frame1d", "plane2d", "mesh")


def test_a_registered_family_builds_a_model_file_and_solves(bar_family, bar_file):
    assert "bar1d" in family_names()
    model = load_model(bar_file)
    assert model.family == "bar1d" and isinstance(model.fe, BarFamily)
    assert model.meta["file_sha256"]  # the registry path keeps load_model's bookkeeping
    assert model.mass == pytest.approx(7850.0 * 1.0e-4 * 2.0, rel=1e-12)
    F = 1000.0
    u = StaticSolver(model, "cantilever").solve(loads.node_force(model, "b", "x", F))
    assert u[3] == pytest.approx(F * 2.0 / (2.0e11 * 1.0e-4), rel=1e-12)
    assert np.allclose(model.section_forces(u)["N"], F, rtol=1e-12)
    # a family without line loads says so in the loads' words
    with pytest.raises(InputError, match="line loads are not available for the bar1d family"):
        loads.line_load(model, "y", 1.0)
    assert model.fe.point_stress(u[:, None]) is None  # no stress field: the SID gets none


def test_an_unregistered_family_is_refused_by_name(bar_file):
    with pytest.raises(InputError, match="must be one of frame1d, plane2d, mesh"):
        load_model(bar_file)


def test_the_family_schema_decides_the_required_tables(bar_family, bar_file, tmp_path):
    no_geometry = tmp_path / "no_geometry.toml"
    no_geometry.write_text(MODEL.replace("[geometry]\nlength = 2.0\n", ""))
    with pytest.raises(InputError, match="geometry is required"):
        load_model(no_geometry)
