"""The 1D frame element against closed forms (Euler-Bernoulli, bars) and a second discretisation."""

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementLineHermite, ElementLineP1, MeshLine

from preprocess import loads
from preprocess.closed_form import axial_frequencies, bending_frequencies
from preprocess.eigen import solve_modes
from preprocess.frame1d import INTORDER, assemble_frame1d
from preprocess.statics import StaticSolver

L, E, A, I, RHO = 2.0, 7.0e10, 6.0e-4, 4.5e-10, 8400.0  # the paper's beam (section 2.1)


@pytest.mark.parametrize("bc", ["cantilever", "simply-supported", "free", "pinned"])
def test_bending_frequencies_match_euler_bernoulli(paper_beam, bc):
    modes = solve_modes(paper_beam, bc, count=8)
    ib = modes.select("bending", 4)
    assert ib.size == 4
    exact = bending_frequencies(bc, 4, L, E, I, RHO, A)
    rel = modes.frequencies_hz[ib] / exact - 1
    # acceptance bar: 0.1 %; 40 Hermite elements reach ~1e-5 (error ~ (beta h)^4)
    assert np.all(np.abs(rel) < 1e-3), rel
    assert np.all(np.abs(rel) < 2e-5), rel
    assert np.all(rel > -1e-9)  # consistent-mass Ritz bound: from above


@pytest.mark.parametrize("bc", ["cantilever", "simply-supported", "free", "pinned"])
def test_first_axial_frequency(paper_beam, bc):
    fa = axial_frequencies(bc, 1, L, E, RHO)[0]
    modes = solve_modes(paper_beam, bc, fmax=1.05 * fa)
    ia = modes.select("axial", 1)
    assert ia.size == 1
    assert abs(modes.frequencies_hz[ia[0]] / fa - 1) < 2e-3


def test_bending_error_converges_at_fourth_order():
    errs = []
    for n in (10, 20):
        m = assemble_frame1d(np.linspace(0, L, n + 1), E=E, rho=RHO, A=A, I=I, named={"1": 0.0, "3": L})
        f = solve_modes(m, "cantilever", count=3).frequencies_hz[2]
        errs.append(f / bending_frequencies("cantilever", 3, L, E, I, RHO, A)[2] - 1)
    assert 12 < errs[0] / errs[1] < 20  # h^4


def test_rigid_modes_removed_by_mass_orthogonality(paper_beam):
    for bc, nr in (("free", 3), ("pinned", 1), ("cantilever", 0), ("simply-supported", 0)):
        modes = solve_modes(paper_beam, bc, count=6)
        assert modes.rigid.shape[1] == nr
        X = modes.shapes
        assert np.allclose(X.T @ (paper_beam.M @ X), np.eye(X.shape[1]), atol=1e-10)
        if nr:
            assert np.abs(modes.rigid.T @ (paper_beam.M @ X)).max() < 1e-10
        assert np.all(modes.frequencies_hz > 0.3)  # no rigid mode slipped in


def test_lanczos_path_equals_dense_path(paper_beam, monkeypatch):
    import preprocess.eigen as eig

    dense = solve_modes(paper_beam, "free", count=6)
    monkeypatch.setattr(eig, "DENSE_LIMIT", 10)
    lanczos = solve_modes(paper_beam, "free", count=6)
    assert lanczos.info["method"] != dense.info["method"]
    assert np.allclose(lanczos.frequencies_hz, dense.frequencies_hz, rtol=1e-9)
    mac = (dense.shapes.T @ paper_beam.M @ lanczos.shapes) ** 2
    assert np.allclose(np.diag(mac), 1.0, atol=1e-8)


def test_modes_below_fmax(paper_beam):
    modes = solve_modes(paper_beam, "cantilever", fmax=13.0)
    assert modes.count == 4 and modes.frequencies_hz[-1] < 13.0


@pytest.fixture(scope="module")
def cantilever(paper_beam):
    return StaticSolver(paper_beam, "cantilever")


def test_tip_force_and_torque_exact(paper_beam, cantilever):
    tip = paper_beam.node("3").dofs
    F = np.column_stack([loads.node_force(paper_beam, "3", "y"), loads.node_torque(paper_beam, "3"),
                         loads.node_force(paper_beam, "3", "x")])
    U = cantilever.solve(F)
    EI = E * I
    checks = [
        (U[tip[1], 0], L**3 / (3 * EI)),  # deflection under P
        (U[tip[2], 0], L**2 / (2 * EI)),  # rotation under P
        (U[tip[1], 1], L**2 / (2 * EI)),  # deflection under M
        (U[tip[2], 1], L / EI),  # rotation under M
        (U[tip[0], 2], L / (E * A)),  # elongation under axial force
    ]
    for got, want in checks:
        assert abs(got / want - 1) < 1e-10


def test_section_forces_sign_convention(paper_beam, cantilever):
    u = cantilever.solve(loads.node_force(paper_beam, "3", "y", 1.0))
    sf = paper_beam.section_forces(u, [0.0, 0.5, 1.5])
    assert np.allclose(sf["M"], 1.0 * (L - np.array([0.0, 0.5, 1.5])), rtol=1e-9)  # M = EI v'' = P (L - x)
    assert np.allclose(sf["Q"], 1.0, rtol=1e-9)  # shear on the x^- part from the x^+ part
    u = cantilever.solve(loads.node_force(paper_beam, "3", "x", 5.0))
    assert np.allclose(paper_beam.section_forces(u)["N"], 5.0, rtol=1e-10)


def test_distributed_loads(paper_beam, cantilever):
    tip = paper_beam.node("3").dofs
    q = 3.0
    u = cantilever.solve(loads.line_load(paper_beam, "y", q))
    assert abs(u[tip[1]] / (q * L**4 / (8 * E * I)) - 1) < 1e-9  # Hermite: exact at nodes
    u = cantilever.solve(loads.line_load(paper_beam, "x", 0.0, q))  # q0 x / L
    assert abs(u[tip[0]] / (q * L**2 / (3 * E * A)) - 1) < 1e-12
    u = cantilever.solve(loads.line_load(paper_beam, "x", q))
    assert abs(u[tip[0]] / (q * L**2 / (2 * E * A)) - 1) < 1e-12


def test_inertia_loads(paper_beam, cantilever):
    # 1D linear elements are nodally exact, so the constant N of an element is the mean of the
    # exact normal force over it (here the first element, [0, h]).
    h = 0.05
    N0 = lambda u: paper_beam.section_forces(u, [0.0])["N"][0]  # noqa: E731
    u = cantilever.solve(loads.gravity(paper_beam, (-9.81, 0.0)))  # gravity along -x: compression
    assert abs(N0(u) / (-RHO * A * 9.81 * (L - h / 2)) - 1) < 1e-12
    u = cantilever.solve(loads.acceleration(paper_beam, (0.0, 1.0)))  # a_y = 1: load -rho A per m
    assert abs(paper_beam.section_forces(u, [0.0])["Q"][0] / (-RHO * A * (L - h / 2)) - 1) < 1e-9
    w = 2.0
    for omega in ((0.0, w, 0.0), (0.0, 0.0, w)):  # spin about y or z: centrifugal tension
        u = cantilever.solve(loads.centrifugal(paper_beam, omega))
        assert abs(N0(u) / (RHO * A * w**2 * (L**2 - h**2 / 3) / 2) - 1) < 1e-12
    u = cantilever.solve(loads.angular_acceleration(paper_beam, 1.0))  # root moment -rho A L^3 / 3
    assert abs(paper_beam.section_forces(u, [0.0])["M"][0] / (-RHO * A * L**3 / 3) - 1) < 1e-4


def test_inertia_relief_of_free_beam(paper_beam):
    s = StaticSolver(paper_beam, "free")
    u = s.solve(loads.node_force(paper_beam, "3", "x", 1.0))
    x = np.array([0.025, 0.525, 1.975])  # element midpoints: N linear, P1 elements give the mean
    assert np.allclose(paper_beam.section_forces(u, x)["N"], x / L, rtol=1e-9)
    assert np.abs(s.rigid.T @ (paper_beam.M @ u)).max() < 1e-14  # mean-axis (Buckens) condition


def test_geometric_stiffness_buckling_and_tension(paper_beam):
    from preprocess.supports import constrain, make_support
    import scipy.linalg as sla

    # cantilever Euler buckling load pi^2 EI / (4 L^2)
    sys = constrain(paper_beam, make_support(paper_beam, "cantilever"))
    Kg = sys.reduction.reduce_matrix(paper_beam.geometric_stiffness(normal_force=lambda x: -1.0 + 0 * x))
    vals = sla.eigvals(sys.K.toarray(), -Kg.toarray())
    vals = np.sort(vals.real[np.isfinite(vals.real) & (vals.real > 0)])
    assert abs(vals[0] / (np.pi**2 * E * I / (4 * L**2)) - 1) < 1e-5
    # simply supported under constant tension T: f1 = f0 sqrt(1 + T L^2 / (pi^2 EI)), exact mode sin
    T = 20.0
    sys = constrain(paper_beam, make_support(paper_beam, "simply-supported"))
    KgT = sys.reduction.reduce_matrix(paper_beam.geometric_stiffness(normal_force=lambda x: T + 0 * x))
    w2 = sla.eigh((sys.K + KgT).toarray(), sys.M.toarray(), eigvals_only=True)
    bend = np.sqrt(w2[w2 > 0]) / (2 * np.pi)
    f0 = bending_frequencies("simply-supported", 1, L, E, I, RHO, A)[0]
    assert abs(bend[0] / (f0 * np.sqrt(1 + T * L**2 / (np.pi**2 * E * I))) - 1) < 1e-5
    # K_G from a displacement field equals K_G from its normal force
    u = StaticSolver(paper_beam, "cantilever").solve(loads.node_force(paper_beam, "3", "x", T))
    diff = paper_beam.geometric_stiffness(u) - paper_beam.geometric_stiffness(normal_force=lambda x: T + 0 * x)
    assert abs(diff).max() < 1e-9 * abs(paper_beam.geometric_stiffness(u)).max()


# the frame element's forms as scikit-fem writes them, the reference of the closed-form matrices
@BilinearForm
def _axial_stiffness(u, v, w):
    return w.EA * u.grad[0] * v.grad[0]


@BilinearForm
def _axial_mass(u, v, w):
    return w.rhoA * u * v


@BilinearForm
def _bending_stiffness(u, v, w):
    return w.EI * u.hess[0, 0] * v.hess[0, 0]


@BilinearForm
def _bending_mass(u, v, w):
    return w.rhoA * u * v + w.rhoI * u.grad[0] * v.grad[0]


@BilinearForm
def _geometric(u, v, w):
    return w.N * u.grad[0] * v.grad[0]


def _bases(x):
    mesh = MeshLine(x)
    ab = Basis(mesh, ElementLineP1(), intorder=INTORDER)
    hb = Basis(mesh, ElementLineHermite(), intorder=INTORDER)
    perm = np.column_stack([ab.nodal_dofs[0], ab.N + hb.nodal_dofs[0], ab.N + hb.nodal_dofs[1]]).ravel()
    return ab, hb, perm


def test_geometric_stiffness_of_a_normal_force_equals_scikit_fem_form(paper_beam):
    """K_G of a linear N(x) by the element's Gauss quadrature against scikit-fem's form int N w' dw' dx."""
    ab, hb, perm = _bases(paper_beam.fe.stations())
    nf = lambda x: 30.0 - 12.0 * x  # noqa: E731  [N]
    N = nf(hb.global_coordinates().value[0]) * np.ones_like(hb.dx)
    ref = sp.block_diag([sp.csr_matrix((ab.N, ab.N)), _geometric.assemble(hb, N=N)], format="csr")[perm][:, perm]
    Kg = paper_beam.geometric_stiffness(normal_force=nf)
    assert abs(Kg - ref).max() < 1e-9 * abs(ref).max()


def test_closed_form_element_matrices_equal_scikit_fem_forms(paper_beam):
    x = paper_beam.fe.stations()
    ab, hb, perm = _bases(x)
    K2 = sp.block_diag([_axial_stiffness.assemble(ab, EA=E * A), _bending_stiffness.assemble(hb, EI=E * I)]).tocsr()
    M2 = sp.block_diag([_axial_mass.assemble(ab, rhoA=RHO * A), _bending_mass.assemble(hb, rhoA=RHO * A, rhoI=0.0)])
    K2, M2 = K2[perm][:, perm], M2.tocsr()[perm][:, perm]
    assert abs(K2 - paper_beam.K).max() < 1e-9 * abs(paper_beam.K).max()
    assert abs(M2 - paper_beam.M).max() < 1e-9 * abs(paper_beam.M).max()


def test_mass_and_rigid_fields(paper_beam):
    assert abs(paper_beam.mass - 10.08) < 1e-12
    R = paper_beam.rigid_fields()
    assert np.abs(paper_beam.K @ R).max() < 1e-6 * abs(paper_beam.K).max()
    J = R[:, 2] @ paper_beam.M @ R[:, 2]
    assert abs(J / (10.08 * L**2 / 3) - 1) < 1e-12
