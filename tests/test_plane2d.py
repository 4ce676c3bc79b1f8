"""2D plane-stress beam family: assembly, frequencies against 1D and Timoshenko theory, interfaces,
geometric stiffness, loads and section forces (preprocess/plane2d.py, preprocess/interface.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from scipy.optimize import brentq
from skfem import Basis, BilinearForm, MeshQuad

from flexsid.errors import InputError
from preprocess.eigen import solve_modes
from preprocess.model_file import load_model
from preprocess.plane2d import assemble_plane_stress, beam_mesh, is_affine, plane_stress_form
from preprocess.supports import constrain, make_support

SUPPORTS = ("cantilever", "simply-supported", "free")
E, NU, RHO = 7.0e10, 0.3, 8400.0


@pytest.fixture(scope="module")
def paper():
    return load_model("paper_beam"), load_model("paper_beam_2d")


@pytest.fixture(scope="module")
def stocky():
    return load_model("stocky_beam_2d")


def static_solution(model, support, f):
    """u (ndof,) of K u = f under the support and the interface ties: K_r y = T^T f, u = T y."""
    cs = constrain(model, make_support(model, support))
    y = spla.spsolve(cs.K.tocsc(), cs.reduction.reduce_vector(f))
    return cs.reduction.expand(y)


def timoshenko_cantilever_hz(L, h, b, E, nu, rho):
    """First clamped-free frequency [Hz] of a Timoshenko beam (rotary inertia and shear, Cowper's
    kappa), from the closed-form frequency equation det = 0 solved with brentq.

    w = C1 cosh(a x) + C2 sinh(a x) + C3 cos(b x) + C4 sin(b x), psi = alpha (C1 sinh + C2 cosh)
    + beta (C3 sin - C4 cos); clamped w = psi = 0 at x = 0, M = EI psi' = 0 and
    Q = kGA (w' - psi) = 0 at x = L leave a 2 x 2 determinant in (C1, C2).
    """
    A, I = b * h, b * h**3 / 12.0
    G = E / (2 * (1 + nu))
    kGA = 10 * (1 + nu) / (12 + 11 * nu) * G * A

    def det(om):
        w2 = om**2
        # lambda^2 = s solves (kGA s + rho A w2)(EI s - kGA + rho I w2) + kGA^2 s = 0
        c2, c1 = kGA * E * I, kGA * (rho * I * w2 - kGA) + rho * A * w2 * E * I + kGA**2
        c0 = rho * A * w2 * (rho * I * w2 - kGA)
        disc = np.sqrt(c1**2 - 4 * c2 * c0)
        s1, s2 = (-c1 + disc) / (2 * c2), (-c1 - disc) / (2 * c2)
        a, bb = np.sqrt(s1), np.sqrt(-s2)
        al = (kGA * a * a + rho * A * w2) / (kGA * a)
        be = (rho * A * w2 - kGA * bb * bb) / (kGA * bb)
        ch, sh, c, s = np.cosh(a * L), np.sinh(a * L), np.cos(bb * L), np.sin(bb * L)
        d = ((al * a * ch - be * bb * c) * ((a - al) * ch + (bb + be) * al / be * c)
             - (al * a * sh + al * bb * s) * ((a - al) * sh + (bb + be) * s))
        return d / ch**2

    w_eb = 1.8751040687**2 / L**2 * np.sqrt(E * I / (rho * A))
    ws = np.linspace(0.5 * w_eb, 1.01 * w_eb, 200)
    vals = np.array([det(w) for w in ws])
    i = int(np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0])
    return brentq(det, ws[i], ws[i + 1], xtol=1e-12 * w_eb) / (2 * np.pi), w_eb / (2 * np.pi)


# -- assembly ------------------------------------------------------------------------------------

@pytest.mark.parametrize("element", ["quad9", "quad8", "tri6"])
def test_fast_assembly_equals_skfem_forms(element):
    mesh = beam_mesh(2.0, 0.1, 7, 4, element)
    K, M, vb = assemble_plane_stress(mesh, element, E, NU, RHO, 0.2)
    Kref = plane_stress_form(E, NU, 0.2).assemble(vb)
    Mref = BilinearForm(lambda u, v, w: RHO * 0.2 * (u.value[0] * v.value[0] + u.value[1] * v.value[1])).assemble(vb)
    assert abs(K - Kref).max() <= 1e-12 * abs(Kref).max()
    assert abs(M - Mref).max() <= 1e-12 * abs(Mref).max()
    # intorder 4 is exact on these straight-sided meshes: the default 2*maxdeg rule agrees
    Kdef = plane_stress_form(E, NU, 0.2).assemble(Basis(mesh, vb.elem))
    assert abs(K - Kdef).max() <= 1e-12 * abs(Kref).max()


def test_fast_assembly_distorted_quads_uses_default_quadrature():
    m0 = beam_mesh(2.0, 0.1, 6, 4, "quad9")
    p = m0.p.copy()
    p[0] += 0.3 * p[0] * p[1] + 0.01 * np.cos(3 * p[0])
    mesh = MeshQuad(p, m0.t)
    assert not is_affine(mesh)
    K, M, vb = assemble_plane_stress(mesh, "quad9", E, NU, RHO, 0.2)
    assert vb.X.shape[1] == 25
    Kref = plane_stress_form(E, NU, 0.2).assemble(vb)
    assert abs(K - Kref).max() <= 1e-12 * abs(Kref).max()


def test_mass_is_rho_A_L(paper, stocky):
    one, two = paper
    assert two.mass == pytest.approx(RHO * 6e-4 * 2.0, rel=1e-12)
    assert one.mass == pytest.approx(two.mass, rel=1e-12)
    assert stocky.mass == pytest.approx(RHO * 0.08 * 2.0, rel=1e-12)


def test_model_layout(paper):
    _, m = paper
    N = m.mesh_points.shape[0]
    assert m.ndof == 2 * N + 9 and m.K.shape == m.M.shape == (m.ndof, m.ndof)
    assert np.all(m.dof_kind[-9:] == np.tile([0, 1, 2], 3))
    for label, x in (("1", 0.0), ("2", 1.0), ("3", 2.0)):
        node = m.named_nodes[label]
        assert np.allclose(node.position, [x, 0.0])
        assert np.allclose(m.dof_xy[node.dofs], [x, 0.0])
        assert m.K[node.dofs].nnz == 0 and m.M[node.dofs].nnz == 0
    assert [m.named_nodes[k].interface for k in "123"] == ["rigid", "averaging", "rigid"]
    pd = m.point_dofs
    assert np.all(pd[:, 2] == -1)
    assert np.allclose(m.dof_xy[pd[:, 0]], m.mesh_points) and np.all(m.dof_kind[pd[:, 1]] == 1)
    conn = m.mesh_cells["quad9"]
    P = m.mesh_points[conn]  # (nel, 9, 2), meshio order: corners ccw, edge midpoints, centre
    a, b = P[:, 1] - P[:, 0], P[:, 3] - P[:, 0]
    assert np.all(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] > 0)
    for mid, (i, j) in zip(range(4, 8), ((0, 1), (1, 2), (2, 3), (3, 0))):
        assert np.allclose(P[:, mid], 0.5 * (P[:, i] + P[:, j]))
    assert np.allclose(P[:, 8], P[:, :4].mean(axis=1))


@pytest.mark.parametrize("y0", [0.0, 0.0012])
def test_rigid_motions_satisfy_every_tie(y0):
    m = load_model("paper_beam_2d", {"nodes.2": {"x": 1.0, "y": y0}, "nodes.3": {"x": 2.0, "y": -y0}})
    R = m.rigid_fields(origin=(0.3, -0.1))
    assert np.abs(m.constraints @ R).max() < 1e-12
    modes = solve_modes(m, "free", count=2)
    assert modes.info["n_rigid"] == 3


# -- frequencies -----------------------------------------------------------------------------------

@pytest.mark.parametrize("support", SUPPORTS)
def test_paper_beam_2d_matches_1d(paper, support):
    """Lowest 4 bending frequencies (Rayleigh quotients of the eigenvectors) within 0.5 % of 1D."""
    one, two = paper
    m1 = solve_modes(one, support, count=6)
    m2 = solve_modes(two, support, count=6)
    f1 = m1.frequencies_hz[m1.select("bending", 4)]
    f2 = m2.frequencies_hz[m2.select("bending", 4)]
    assert f1.size == f2.size == 4
    rel = f2 / f1 - 1
    assert np.all(np.abs(rel) < 5e-3), rel
    assert np.all(np.abs(rel) < 5e-4), rel  # what the 200 x 2 quad9 strip actually gives


def test_stocky_beam_follows_timoshenko(stocky):
    s = stocky.section
    f_t, f_eb = timoshenko_cantilever_hz(stocky.length, s.height, s.thickness, E, NU, RHO)
    modes = solve_modes(stocky, "cantilever", count=3)
    f2d = modes.frequencies_hz[modes.select("bending", 1)][0]
    assert abs(f2d / f_t - 1) < 1e-2
    assert f2d < (1 - 1e-2) * f_eb
    assert f_t < (1 - 2e-2) * f_eb  # shear + rotary inertia: about 3 % for L / h = 5


def test_timoshenko_equation_reduces_to_euler_bernoulli():
    f_t, f_eb = timoshenko_cantilever_hz(2.0, 0.003, 0.2, E, NU, RHO)
    assert abs(f_t / f_eb - 1) < 1e-5


# -- statics: interfaces, loads, section forces ---------------------------------------------------

@pytest.mark.parametrize("name, tol", [("paper_beam_2d", 2e-3), ("stocky_beam_2d", 1e-2)])
@pytest.mark.parametrize("interface", ["rigid", "averaging"])
def test_tip_deflection_under_unit_force(name, tol, interface):
    m = load_model(name, {"nodes.3": {"x": 2.0, "interface": interface}})
    assert m.named_nodes["3"].interface == interface
    f = np.zeros(m.ndof)
    f[m.named_nodes["3"].dofs[1]] = 1.0
    u = static_solution(m, "cantilever", f)
    L, s, G = m.length, m.section, m.material.shear_modulus
    kappa = 10 * (1 + NU) / (12 + 11 * NU)
    v_ref = L**3 / (3 * E * s.izz) + L / (kappa * G * s.area)
    assert u[m.named_nodes["3"].dofs[1]] == pytest.approx(v_ref, rel=tol)


def test_line_load_resultants(stocky):
    fy = stocky.line_load(1, lambda x: 3.0 + 0 * x)
    fx = stocky.line_load(0, lambda x: x)
    assert fy[1::2].sum() == pytest.approx(3.0 * 2.0) and abs(fy[0::2]).max() == 0
    assert fx.sum() == pytest.approx(2.0**2 / 2)
    assert abs(fy[-9:]).max() == 0  # nothing on the master DOFs


def test_section_forces_sign_convention_and_equilibrium(stocky):
    m = stocky
    P, T, q = 1.0, 100.0, 0.5
    f = np.zeros(m.ndof)
    f[m.named_nodes["3"].dofs[:2]] = [T, P]
    f += m.line_load(1, lambda x: q + 0 * x)
    u = static_solution(m, "cantilever", f)
    x = np.array([0.0, 0.5, 1.0, 1.5])
    Mex, Qex = P * (2 - x) + q * (2 - x) ** 2 / 2, P + q * (2 - x)
    sf = m.section_forces(np.column_stack([u, 2 * u]), x, recovery="nodal")
    assert sf["N"].shape == (4, 2) and np.allclose(sf["N"][:, 1], 2 * sf["N"][:, 0])
    # the cut nodes' share of the line load (side "right": on x^-) is the only difference
    assert np.allclose(sf["N"][:, 0], T, rtol=1e-9)
    assert np.allclose(sf["M"][:, 0], Mex, rtol=2e-4)
    assert np.allclose(sf["Q"][:, 0], Qex, rtol=5e-3)
    auto = m.section_forces(u)  # default stations: the named nodes; default recovery: nodal there
    assert np.allclose(auto["x"], [0, 1, 2])
    assert np.allclose(auto["N"], T, rtol=1e-9) and np.allclose(auto["M"][:2], Mex[[0, 2]], rtol=2e-4)
    # stress cuts inside elements agree with the beam values to the FE stress accuracy
    xs = np.array([0.6, 1.03, 1.4])
    st = m.section_forces(u, xs, recovery="stress")
    assert np.allclose(st["N"], T, rtol=1e-3)
    assert np.allclose(st["M"], P * (2 - xs) + q * (2 - xs) ** 2 / 2, rtol=2e-3)
    assert np.allclose(st["Q"], P + q * (2 - xs), rtol=2e-2)


def test_section_forces_paper_beam_nodal_against_stress(paper):
    """Thin strip: nodal cuts stay in equilibrium; the edge stresses carry the parasitic shear."""
    _, m = paper
    f = np.zeros(m.ndof)
    f[m.named_nodes["3"].dofs[1]] = 1.0
    u = static_solution(m, "cantilever", f)
    sf = m.section_forces(u, [0.0, 0.5, 1.0, 2.0])
    assert np.allclose(sf["Q"], 1.0, rtol=2e-3)
    assert np.allclose(sf["M"], [2.0, 1.5, 1.0, 0.0], atol=2e-3)
    with pytest.raises(InputError, match="element boundary"):
        m.section_forces(u, [0.505], recovery="nodal")
    le = 2.0 / 200
    barlow = 0.5 + le / 2 + np.array([-1, 1]) * le / (2 * np.sqrt(3))
    st = m.section_forces(u, barlow, recovery="stress")
    assert np.allclose(st["Q"], 1.0, rtol=5e-3) and np.allclose(st["M"], 2 - barlow, rtol=5e-3)


def test_geometric_stiffness_tip_tension_matches_1d(paper):
    one, two = paper
    T = 100.0  # N, tip tension: raises the first cantilever frequency from 0.350 to 0.774 Hz
    f1 = {}
    for key, m in (("1d", one), ("2d", two)):
        Kg = m.geometric_stiffness(normal_force=lambda x: T + 0 * x)
        assert Kg.shape == m.K.shape and abs(Kg - Kg.T).max() <= 1e-12 * abs(Kg).max()
        md = solve_modes(dataclasses.replace(m, K=(m.K + Kg).tocsr()), "cantilever", count=2)
        f1[key] = md.frequencies_hz[md.select("bending", 1)][0]
    assert f1["1d"] > 2 * 0.3497
    assert f1["2d"] == pytest.approx(f1["1d"], rel=1e-2)
    # the same from the stress of the static tip-tension solution
    f = np.zeros(two.ndof)
    f[two.named_nodes["3"].dofs[0]] = T
    u = static_solution(two, "cantilever", f)
    Kgu = two.geometric_stiffness(u=u)
    md = solve_modes(dataclasses.replace(two, K=(two.K + Kgu).tocsr()), "cantilever", count=2)
    assert md.frequencies_hz[md.select("bending", 1)][0] == pytest.approx(f1["1d"], rel=1e-2)


# -- input checks ----------------------------------------------------------------------------------

@pytest.mark.parametrize("override, field", [
    ({"discretisation.elements_y": 3}, "discretisation.elements_y"),
    ({"discretisation.elemnts_x": 10}, "discretisation.elemnts_x"),
    ({"discretisation.element": "quad4"}, "discretisation.element"),
    ({"section.area": 7e-4}, "section.area"),
    ({"nodes.2": {"set": "left"}}, "nodes.2"),
])
def test_plane2d_input_errors(override, field):
    with pytest.raises(InputError) as exc:
        load_model("paper_beam_2d", override)
    assert field in str(exc.value) and "paper_beam_2d.toml" in str(exc.value)


@pytest.mark.parametrize("element", ["quad8", "tri6"])
def test_other_elements_match_1d(paper, element):
    one, _ = paper
    m = load_model("paper_beam_2d", {"discretisation.element": element})
    assert element.replace("tri6", "triangle6") in m.mesh_cells
    f1 = solve_modes(one, "simply-supported", count=4).frequencies_hz
    md = solve_modes(m, "simply-supported", count=6)
    f2 = md.frequencies_hz[md.select("bending", 4)]
    assert np.all(np.abs(f2 / f1 - 1) < 5e-3)
