"""3D solid elements (preprocess.solid3d) and 3D mesh models (preprocess.mesh3d): node orders,
patch tests, rigid modes, mass and inertia, loads, a slender bar against beam theory, stresses,
geometric stiffness, model files and bad input."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from flexsid.errors import InputError
from preprocess.mesh3d import solid_model_from_mesh
from preprocess.model_file import load_model
from preprocess.solid3d import CELL_TYPES, FACE_TYPES, cell_geometry, lame, von_mises

sys.path.insert(0, str(Path(__file__).parent))
from solid_meshes import CELLS, box_bar  # noqa: E402

DATA = Path(__file__).parent / "data"
E, NU, RHO = 2.1e11, 0.3, 7850.0
G = E / (2 * (1 + NU))
COWPER = 10 * (1 + NU) / (12 + 11 * NU)  # Cowper (1966), rectangular section


def model_of(cell, L=1.0, b=0.05, h=0.05, nx=20, ny=2, nz=2, jitter=0.0, mass_rule="exact"):
    return solid_model_from_mesh(box_bar(cell, L, b, h, nx, ny, nz, jitter=jitter, seed=3), E, NU, RHO,
                                 mass_rule=mass_rule)


def at(points, where):
    return np.flatnonzero(np.linalg.norm(points - np.asarray(where), axis=1) < 1e-9)


def on_x(points, x0):
    return np.flatnonzero(np.abs(points[:, 0] - x0) < 1e-9)


# -- node orders and shape functions --------------------------------------------------------------
def test_gmsh_node_order_lands_on_the_reference_nodes():
    """One tetra10, hexahedron20 and hexahedron27 written by hand in Gmsh's order (Gmsh manual,
    "Node ordering"): after meshio's Gmsh -> VTK permutation every cell's node k sits on
    flexsid's reference node k (so meshio order = flexsid order, and a Gmsh file is read right)."""
    m = meshio.read(DATA / "solid_cells_gmsh22.msh")
    for blk, dx in zip(m.cells, (0.0, 10.0, 20.0)):
        X = m.points[blk.data[0]] - [dx, 0, 0]
        np.testing.assert_allclose(X, CELL_TYPES[blk.type].poly.nodes, atol=1e-15)


@pytest.mark.parametrize("name", list(CELL_TYPES) + list(FACE_TYPES))
def test_shape_functions_interpolate_and_differentiate(name):
    ref = CELL_TYPES.get(name) or FACE_TYPES[name]
    poly = ref.poly
    np.testing.assert_allclose(poly.values(poly.nodes), np.eye(len(poly.nodes)), atol=1e-12)  # N_i(x_j) = delta_ij
    rng = np.random.default_rng(0)
    x = rng.uniform(0.05, 0.3, (5, poly.nodes.shape[1]))  # inside every reference domain
    assert np.allclose(poly.values(x).sum(axis=1), 1.0, atol=1e-13)
    h = 1e-6
    fd = np.stack([(poly.values(x + h * e) - poly.values(x - h * e)) / (2 * h) for e in np.eye(x.shape[1])], axis=-1)
    np.testing.assert_allclose(poly.grads(x), fd, atol=1e-8)  # central differences: error ~h^2 * N''' ~ 1e-12


# -- patch tests, rigid modes, mass --------------------------------------------------------------
@pytest.mark.parametrize("jitter", [0.0, 0.25])
@pytest.mark.parametrize("cell", CELLS)
def test_patch_test_constant_strain(cell, jitter):
    """u = A x (constant strain): the interior residual of K u vanishes, K u equals the consistent
    load of the boundary traction sigma n, and the stresses are sigma at nodes and Gauss points,
    also on distorted (trilinear, non-affine) hexahedra."""
    model = model_of(cell, 1.0, 0.2, 0.3, 3, 2, 2, jitter=jitter)
    mesh = model.fe.mesh
    A = np.array([[1e-3, 2e-4, -3e-4], [5e-4, -2e-3, 1e-4], [0.0, 7e-4, 3e-3]])
    u = np.concatenate([(mesh.points @ A.T).ravel(), np.zeros(model.ndof - mesh.ndof)])
    lam, mu = lame(E, NU)
    eps = 0.5 * (A + A.T)
    sig = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    r = (model.K @ u)[: mesh.ndof]
    scale = np.abs(sig).max() * 0.2 * 0.3  # a force of the boundary tractions [N]
    # the boundary traction's consistent load, integrated on the faces independently of K
    fb = np.zeros((mesh.npoints, 3))
    for ft, f in mesh.boundary_faces.items():
        N, nA, _ = mesh._face_geometry(ft, f)
        fe = np.einsum("qk,ab,fqb->fka", N, sig, nA)
        np.add.at(fb, f, fe)
    assert np.abs(r - fb.ravel()).max() < 1e-12 * scale
    inner = np.setdiff1d(np.arange(mesh.npoints), mesh.boundary_nodes)
    assert inner.size > 0 and np.abs(r.reshape(-1, 3)[inner]).max() < 1e-12 * scale
    want = np.array([sig[0, 0], sig[1, 1], sig[2, 2], sig[1, 2], sig[0, 2], sig[0, 1]])
    np.testing.assert_allclose(model.fe.point_stress(u)[0], np.broadcast_to(want, (mesh.npoints, 6)),
                               atol=1e-9 * np.abs(sig).max())
    for s in model.fe.gauss_stress(u):
        np.testing.assert_allclose(s[0], np.broadcast_to(want, s[0].shape), atol=1e-9 * np.abs(sig).max())


@pytest.mark.parametrize("cell", CELLS)
def test_rigid_motions_have_no_strain_energy(cell):
    """K R = 0 for the 6 rigid fields, and the free K has exactly 6 zero eigenvalues."""
    model = model_of(cell, 1.0, 0.2, 0.3, 2, 1, 1, jitter=0.2)
    K = model.K.toarray()
    R = model.rigid_fields(origin=(0.3, -0.2, 0.5))
    assert np.abs(K @ R).max() < 1e-9 * np.abs(K).max()
    w = np.linalg.eigvalsh(K)
    assert np.sum(w < 1e-10 * w.max()) == 6


@pytest.mark.parametrize("mass_rule", ["exact", "ccx"])
@pytest.mark.parametrize("cell", CELLS)
def test_mass_and_inertia_tensor_of_the_box(cell, mass_rule):
    """R^T M R of the 6 rigid fields about the centroid is diag(m, m, m) and the box's inertia
    tensor m/12 diag(b^2 + h^2, L^2 + h^2, L^2 + b^2): the mass integrates quadratic fields
    exactly (both rules: the rigid fields are linear)."""
    L, b, h = 0.6, 0.2, 0.3
    model = model_of(cell, L, b, h, 3, 2, 2, mass_rule=mass_rule)
    m = RHO * L * b * h
    assert model.mass == pytest.approx(m, rel=1e-13)
    R = model.rigid_fields(origin=(L / 2, b / 2, h / 2))
    want = np.diag([m, m, m, m * (b**2 + h**2) / 12, m * (L**2 + h**2) / 12, m * (L**2 + b**2) / 12])
    np.testing.assert_allclose(R.T @ model.M @ R, want, atol=1e-12 * m * L**2)


def test_ccx_mass_rule_differs_from_the_exact_one_only_in_elastic_modes():
    """tet10: CalculiX integrates the mass at the 4 stiffness points (e_c3d.f), flexsid by default
    with the 14-point degree-5 rule (exact: N_i N_j is of degree 4). Same rigid-body inertia
    (test above), different matrices; on this coarse bar (10 x 1 x 1 hexes' worth of tets) the
    first four elastic frequencies (two bending pairs) are apart by 2e-5 to 2.2e-4 (CalculiX's
    4-point C3D10 mass is expected to differ by up to 2e-4), higher modes by up to 2e-3 (the 4-point mass is the softer-inertia one: ccx higher)."""
    mex = model_of("tetra10", 1.0, 0.05, 0.05, 10, 1, 1, mass_rule="exact")
    mcx = model_of("tetra10", 1.0, 0.05, 0.05, 10, 1, 1, mass_rule="ccx")
    assert mex.meta["mass_rule"] == "exact" and mcx.meta["mass_rule"] == "ccx"
    d = abs(mex.M - mcx.M).max() / abs(mex.M).max()
    assert d > 1e-3  # the matrices differ visibly
    fe = np.sqrt(np.abs(sla.eigsh(mex.K, 16, mex.M, sigma=-1e3, return_eigenvectors=False)))
    fc = np.sqrt(np.abs(sla.eigsh(mcx.K, 16, mcx.M, sigma=-1e3, return_eigenvectors=False)))
    rel = np.sort(fc)[6:10] / np.sort(fe)[6:10] - 1
    assert np.all(rel > 1e-6) and rel.max() < 5e-4


@pytest.mark.parametrize("cell", CELLS)
def test_body_load_of_a_linear_field_is_M_times_its_nodal_values(cell):
    model = model_of(cell, 1.0, 0.2, 0.3, 3, 2, 1, jitter=0.2)
    mesh = model.fe.mesh
    a0, o = np.array([1.0, -2.0, 9.81]), np.array([0.1, 0.2, -0.3])
    B = np.array([[0.0, -3.0, 1.0], [3.0, -4.0, 0.5], [-1.0, 2.0, -1.0]])
    f = model.fe.body_load(model, a0, B, o)
    a_nodes = np.zeros(model.ndof)
    a_nodes[: mesh.ndof] = (a0 + (mesh.points - o) @ B.T).ravel()
    np.testing.assert_allclose(f, model.M @ a_nodes, atol=1e-12 * np.abs(f).max())
    assert np.allclose(f[mesh.ndof:], 0.0)


# -- faces ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("cell", CELLS)
def test_face_integrals_and_pressure_loads(cell):
    """Face areas from int N_i dA; a uniform pressure on the closed boundary is in equilibrium
    (zero force and moment); on the tip face it is -p A e_x, a traction t gives t A."""
    L, b, h = 1.0, 0.2, 0.3
    model = model_of(cell, L, b, h, 3, 2, 2, jitter=0.2)
    mesh, fe = model.fe.mesh, model.fe
    area = 2 * (L * b + L * h + b * h)
    assert mesh.face_integrals().sum() == pytest.approx(area, rel=1e-12)
    assert mesh.face_integrals(lumped=True).sum() == pytest.approx(area, rel=1e-12)
    assert (mesh.face_integrals(lumped=True)[mesh.boundary_nodes] > 0).all()
    f = fe.face_load(np.arange(mesh.npoints), pressure=1e5)
    R = model.rigid_fields(origin=(0.2, 0.1, 0.0))
    assert np.abs(R.T @ f).max() < 1e-9 * 1e5 * area
    tip = on_x(mesh.points, L)
    F = R[:, :3].T @ fe.face_load(tip, pressure=2e5)
    np.testing.assert_allclose(F, [-2e5 * b * h, 0, 0], atol=1e-9 * 2e5 * b * h)
    F = R[:, :3].T @ fe.face_load(tip, traction=[1.0, 2.0, 3.0])
    np.testing.assert_allclose(F, np.array([1.0, 2.0, 3.0]) * b * h, rtol=1e-12)
    with pytest.raises(InputError, match="covers no boundary face"):
        fe.face_load(tip[:2], pressure=1.0, file="m.toml", field="loads.p")


# -- the slender bar against beam theory --------------------------------------------------------
@functools.lru_cache(maxsize=None)
def timoshenko_free_free(L, A, I, k, n=800, count=3):
    """Free-free bending frequencies [Hz] of a Timoshenko beam (shear kGA, rotary inertia rho I),
    an independent reference: n two-node elements, bending EI int theta'^2, shear kGA int
    (w' - theta)^2 at one point (no locking), consistent linear mass. Convergence O(h^2): at
    n = 800 the third frequency is within 3e-5 of the n = infinity extrapolation."""
    h = L / n
    Bb = np.array([0, -1 / h, 0, 1 / h])
    Bs = np.array([-1 / h, -0.5, 1 / h, -0.5])
    Ke = E * I * h * np.outer(Bb, Bb) + k * G * A * h * np.outer(Bs, Bs)
    Me = np.zeros((4, 4))
    lin = np.array([[2, 1], [1, 2]]) * h / 6
    Me[np.ix_([0, 2], [0, 2])] = RHO * A * lin
    Me[np.ix_([1, 3], [1, 3])] = RHO * I * lin
    dofs = 2 * np.arange(n)[:, None] + np.arange(4)
    r, c = np.repeat(dofs, 4, axis=1).ravel(), np.tile(dofs, (1, 4)).ravel()
    K = sp.csc_matrix((np.tile(Ke.ravel(), n), (r, c)), shape=(2 * n + 2,) * 2)
    M = sp.csc_matrix((np.tile(Me.ravel(), n), (r, c)), shape=(2 * n + 2,) * 2)
    w2 = np.sort(sla.eigsh(K, count + 2, M, sigma=-1.0, return_eigenvectors=False))[2:]
    return np.sqrt(w2) / (2 * np.pi)


def free_frequencies(model, count=22):
    w2 = sla.eigsh(model.K, count, model.M, sigma=-1e3, return_eigenvectors=False)
    return np.sort(np.sqrt(np.abs(w2)) / (2 * np.pi))


def nearest(f, ref):
    return f[np.argmin(np.abs(f - ref))]


@pytest.mark.parametrize("cell, tol", [("tetra10", 5e-3), ("hexahedron20", 2.5e-3), ("hexahedron27", 2.5e-3)])
def test_slender_bar_free_free_bending_and_axial(cell, tol):
    """1.0 x 0.05 x 0.05 m steel bar, 20 x 2 x 2 cells (tets: 6 per hex). Bending (three modes,
    each a pair y/z) against Timoshenko with Cowper's k; Euler-Bernoulli is 0.9 %, 2.5 %, 4.9 %
    higher, beyond the tolerance. Tolerance from the mesh: hex20 at 40 x 4 x 4 moves the third
    frequency by 1e-3, tet10 (stiffer: 4e-3 there); axial: Love's lateral-inertia correction
    f = f0 (1 - (n pi nu r_p / L)^2 / 2), r_p^2 = a^2 / 6 (Rayleigh, Theory of Sound 157; -1.85e-4)."""
    L, a = 1.0, 0.05
    A, I = a * a, a**4 / 12
    f = free_frequencies(model_of(cell, L, a, a, 20, 2, 2))
    assert np.all(f[:6] < 1e-3 * f[6])  # six rigid modes
    ft = timoshenko_free_free(L, A, I, COWPER)
    feb = np.array([4.73004074, 7.85320462, 10.99560784]) ** 2 / L**2 * np.sqrt(E * I / (RHO * A)) / (2 * np.pi)
    for k in range(3):
        pair = f[np.argsort(np.abs(f - ft[k]))[:2]]
        assert np.all(np.abs(pair / ft[k] - 1) < tol), (k, pair, ft[k])
        if k > 0:  # Euler-Bernoulli is 2.5 % and 4.9 % off there: the solid is a Timoshenko beam
            assert np.all(np.abs(pair / feb[k] - 1) > 2 * tol)
    f_ax = np.sqrt(E / RHO) / (2 * L) * (1 - (np.pi * NU * a / np.sqrt(6) / L) ** 2 / 2)
    assert nearest(f, f_ax) == pytest.approx(f_ax, rel=2e-4)


@pytest.mark.parametrize("cell, n, tol", [("hexahedron20", 3, 3e-3),
                                          pytest.param("tetra10", 4, 6e-3, marks=pytest.mark.slow),
                                          pytest.param("hexahedron27", 3, 3e-3, marks=pytest.mark.slow)])
def test_slender_bar_torsion(cell, n, tol):
    """First free-free torsion frequency f = 1/(2L) sqrt(G J / (rho I_p)), J = 0.1406 a^4 (Saint-Venant,
    square; Timoshenko & Goodier 0.1406), I_p = a^4/6; warping inertia is negligible
    (E Gamma pi^2 / (G J L^2) < 1e-5). n x n cells across the section (2 x 2 hex20: +0.7 %, 3 x 3:
    +0.17 %, 4 x 4: +0.06 %, the section's warping field resolved; tet10, 6 per hex, stiffer:
    +0.43 % at 4 x 4)."""
    L, a = 1.0, 0.05
    f = free_frequencies(model_of(cell, L, a, a, 10, n, n))
    ft = np.sqrt(G * 0.1406 * a**4 / (RHO * a**4 / 6)) / (2 * L)
    assert nearest(f, ft) == pytest.approx(ft, rel=tol)


def root_clamp(mesh, L0=0.0):
    """Constraint rows of a beam clamp at x = L0: ux = 0 at every root point (plane section,
    theta = 0), and the face-area means of uy, uz and of the rotation about x zero (w = 0 of the
    beam without pinning single points, whose 3D point singularity grows with mesh refinement)."""
    P, n = mesh.points, mesh.ndof
    root = on_x(P, L0)
    w = mesh.face_integrals(mesh.faces_within(root))[root]
    c = w @ P[root] / w.sum()
    rows = [sp.csr_matrix((np.ones(root.size), (np.arange(root.size), 3 * root)), shape=(root.size, n))]
    for ax in (1, 2):
        rows.append(sp.csr_matrix((w, (np.zeros(root.size), 3 * root + ax)), shape=(1, n)))
    rot = np.concatenate([-(P[root, 2] - c[2]) * w, (P[root, 1] - c[1]) * w])
    rows.append(sp.csr_matrix((rot, (np.zeros(2 * root.size), np.concatenate([3 * root + 1, 3 * root + 2]))),
                              shape=(1, n)))
    return sp.vstack(rows).tocsr()


def solve_clamped(model, f):
    mesh = model.fe.mesh
    n = mesh.ndof
    C = root_clamp(mesh)
    S = sp.bmat([[model.K[:n, :n], C.T], [C, None]]).tocsc()
    return sla.spsolve(S, np.concatenate([f[:n], np.zeros(C.shape[0])]))[:n]


@pytest.mark.parametrize("cell, tol_s", [("hexahedron20", 1e-3), ("tetra10", 1.5e-2)])
def test_cantilever_tip_deflection_and_bending_stress(cell, tol_s):
    """1.0 x 0.1 x 0.1 m cantilever (20 x 2 x 2 cells), tip load F as a uniform shear traction.
    Tip deflection (face-area mean) against F L^3/(3EI) + F L/(k G A) with Cowper's k: measured
    -3e-4 (hex20, tet10), converging to -2e-4 at 40 x 4 x 4 (the root face's warping is held);
    tolerance 1e-3, while Euler-Bernoulli alone is 7.3e-3 off. Bending stress at mid-span on the
    top face: sigma_xx = -M c / I, M = F L / 2 (hogging); hex20 within 1e-3, tet10 nodal
    averages of piecewise-linear stresses within 1.5 %."""
    L, a, F = 1.0, 0.1, 1e4
    A, I = a * a, a**4 / 12
    model = model_of(cell, L, a, a, 20, 2, 2)
    mesh = model.fe.mesh
    tip = on_x(mesh.points, L)
    u = solve_clamped(model, model.fe.face_load(tip, traction=[0.0, 0.0, F / A]))
    w = mesh.face_integrals(mesh.faces_within(tip))[tip]
    d = w @ u.reshape(-1, 3)[tip, 2] / w.sum()
    d_eb = F * L**3 / (3 * E * I)
    d_t = d_eb + F * L / (COWPER * G * A)
    assert d == pytest.approx(d_t, rel=1e-3)
    assert abs(d / d_eb - 1) > 5e-3
    s = model.fe.point_stress(np.concatenate([u, np.zeros(model.ndof - mesh.ndof)]))[0]
    top = np.flatnonzero((np.abs(mesh.points[:, 0] - L / 2) < 1e-9) & (np.abs(mesh.points[:, 2] - a) < 1e-9))
    np.testing.assert_allclose(s[top, 0], -F * L / 2 * (a / 2) / I, rtol=tol_s)


# -- stresses ------------------------------------------------------------------------------------
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_von_mises_of_uniaxial_tension_and_pure_shear(sign):
    model = model_of("hexahedron20", 1.0, 0.2, 0.2, 2, 1, 1, jitter=0.2)
    P = model.fe.mesh.points
    e = sign * 1e-3
    u = np.column_stack([e * P[:, 0], -NU * e * P[:, 1], -NU * e * P[:, 2]]).ravel()  # sigma_xx = E e only
    np.testing.assert_allclose(model.fe.von_mises(u)[0], abs(E * e), rtol=1e-10)
    for vm in model.fe.von_mises(u, at="gauss"):
        np.testing.assert_allclose(vm, abs(E * e), rtol=1e-10)
    s = model.fe.point_stress(u)[0]
    np.testing.assert_allclose(s[:, 1:], 0.0, atol=1e-10 * E * abs(e))
    g = sign * 1e-3  # simple shear u_x = g y: tau_xy = G g, von Mises sqrt(3) |tau|
    u = np.column_stack([g * P[:, 1], 0 * P[:, 0], 0 * P[:, 0]]).ravel()
    np.testing.assert_allclose(model.fe.von_mises(u)[0], np.sqrt(3) * G * abs(g), rtol=1e-10)
    assert von_mises(np.array([1.0, 2.0, 3.0, 0, 0, 0])) == pytest.approx(np.sqrt(3.0))  # (1,2,3): sqrt(((1)+(1)+(4))/2)


# -- geometric stiffness -------------------------------------------------------------------------
def test_euler_buckling_of_a_clamped_column():
    """1.0 x 0.05 x 0.05 m column (hex20, 20 x 2 x 2), root face clamped: the critical load of
    K phi = lambda (-K_G) phi for a unit compressive stress, and for the stress of a static
    solution under tip pressure, against Euler's pi^2 E I / (4 L^2) with Engesser's shear
    correction P / (1 + P / (k G A)): measured +0.46 % (the clamped face restrains the root's
    Poisson contraction; 10 x 1 x 1: +1.2 %), tolerance 1 %; both stress inputs agree to 1e-4."""
    L, a = 1.0, 0.05
    A, I = a * a, a**4 / 12
    model = model_of("hexahedron20", L, a, a, 20, 2, 2)
    mesh, n = model.fe.mesh, model.fe.mesh.ndof
    root = on_x(mesh.points, 0.0)
    free = np.setdiff1d(np.arange(n), (3 * root[:, None] + np.arange(3)).ravel())
    K = model.K[:n, :n].tocsr()[free][:, free].tocsc()
    stress = [np.broadcast_to([-1.0, 0, 0, 0, 0, 0], (len(b.conn), len(b.cell.stiffness_rule[1]), 6))
              for b in mesh.blocks]
    KG = model.fe.geometric_stiffness(stress=stress)
    assert abs(KG - KG.T).max() < 1e-12 * abs(KG).max()
    mu = sla.eigsh(-KG[:n, :n].tocsr()[free][:, free].tocsc(), 2, K, which="LA", return_eigenvectors=False)
    p_stress = A / mu.max()
    u = np.zeros(model.ndof)
    u[free] = sla.spsolve(K, model.fe.face_load(on_x(mesh.points, L), pressure=1.0)[free])  # 1 Pa compression
    KGu = model.fe.geometric_stiffness(u=u)
    mu = sla.eigsh(-KGu[:n, :n].tocsr()[free][:, free].tocsc(), 2, K, which="LA", return_eigenvectors=False)
    p_u = A / mu.max()
    pe = np.pi**2 * E * I / (4 * L**2)
    pt = pe / (1 + pe / (COWPER * G * A))
    assert p_stress == pytest.approx(pt, rel=1e-2)
    assert p_u == pytest.approx(p_stress, rel=1e-4)


# -- model files ---------------------------------------------------------------------------------
def test_model_file_with_tied_nodes():
    """solid_bar_tet10.toml: 'root' a Gmsh physical group (rigid by default, placed at xyz),
    'tip' a plane (averaging, at the weighted centroid). Rigid motions satisfy every tie, the
    constrained free-free model has 6 rigid modes and its first bending pair near Timoshenko."""
    model = load_model(DATA / "solid_bar_tet10.toml")
    assert model.family == "solid3d" and model.dim == 3 and model.meta["cell_type"] == "tetra10"
    assert model.meta["mesh_sets"] == ["body", "root", "tip"]
    root, tip = model.named_nodes["root"], model.named_nodes["tip"]
    assert root.interface == "rigid" and tip.interface == "averaging"
    np.testing.assert_allclose(root.position, [0.0, 0.025, 0.025])
    np.testing.assert_allclose(tip.position, [1.0, 0.025, 0.025], atol=1e-12)
    n_root = model.fe.ties["root"].nodes.size
    assert model.constraints.shape == (3 * n_root + 6, model.ndof)
    assert np.isclose(model.fe.ties["tip"].weights.sum(), 1.0)
    R = model.rigid_fields(origin=(0.3, 0.1, -0.2))
    assert np.abs(model.constraints @ R).max() < 1e-12
    assert np.abs(model.K @ R).max() < 1e-6 * abs(model.K).max()
    pts, cells, pdofs = model.fe.geometry()
    assert pdofs.shape == (len(pts), 6) and (pdofs[:, 3:] == -1).all() and list(cells) == ["tetra10"]
    # the tie's null space: x = T y
    Tn = sl.null_space(model.constraints.toarray())
    Kr, Mr = Tn.T @ model.K @ Tn, Tn.T @ model.M @ Tn
    w = np.sort(np.sqrt(np.abs(sl.eigh(Kr, Mr, eigvals_only=True, subset_by_index=[0, 7]))) / (2 * np.pi))
    assert np.all(w[:6] < 1e-3 * w[6])
    ft = timoshenko_free_free(1.0, 0.05**2, 0.05**4 / 12, COWPER, count=1)[0]
    assert w[6] == pytest.approx(ft, rel=1e-2)  # 2 cells across, 10 along; the rigid root stiffens a little


def test_mass_rule_key_and_bad_value(tmp_path):
    m = load_model(DATA / "solid_bar_tet10.toml", overrides={"mesh.mass_rule": "ccx"})
    assert m.meta["mass_rule"] == "ccx"
    with pytest.raises(InputError, match="mass_rule"):
        load_model(DATA / "solid_bar_tet10.toml", overrides={"mesh.mass_rule": "lumped"})
    with pytest.raises(InputError, match="mesh.thickness|thickness"):
        load_model(DATA / "solid_bar_tet10.toml", overrides={"mesh.thickness": 0.1})


def test_family_interface_of_solids():
    model = model_of("hexahedron", 1.0, 0.2, 0.2, 2, 1, 1)
    fe = model.fe
    assert fe.name == "solid3d" and fe.dim == 3 and fe.energy_kinds(np.zeros(model.ndof)) is None
    faces = fe.surface()
    assert faces.shape == (2 * (2 + 2 + 1), 4)  # 2 x 1 x 1 hexes: 10 quads
    for call in (fe.stations, lambda: fe.force_stations(5), lambda: fe.section_forces(np.zeros(model.ndof)),
                 lambda: fe.mass_cross(model, None)):
        with pytest.raises(NotImplementedError):
            call()
    assert (fe.point_stress(np.zeros((model.ndof, 3))).shape == (3, model.fe.mesh.npoints, 6))


def test_affine_fast_path_matches_the_general_path():
    m = box_bar("tetra10", 1.0, 0.2, 0.2, 2, 1, 1, jitter=0.2)
    X = m.points[m.cells[0].data]
    cell = CELL_TYPES["tetra10"]
    _, Ga, dVa = cell_geometry(cell, X, cell.stiffness_rule)
    Xc = X.copy()
    Xc[0, 4] += 1e-3  # curve one cell: the general path for all
    _, Gg, dVg = cell_geometry(cell, Xc, cell.stiffness_rule)
    np.testing.assert_allclose(Ga[1:], Gg[1:], rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(dVa[1:], dVg[1:], rtol=1e-12)


# -- bad meshes ----------------------------------------------------------------------------------
def _bad(tmp_path, mesh, match, name="bad.vtu"):
    p = tmp_path / name
    meshio.write(p, mesh)
    (tmp_path / "m.toml").write_text(f'[model]\nfamily = "mesh"\n[mesh]\nfile = "{name}"\n'
                                     "[material]\nyoungs_modulus = 2.1e11\ndensity = 7850.0\n")
    with pytest.raises(InputError, match=match) as exc:
        load_model(tmp_path / "m.toml")
    assert "\n" not in str(exc.value) and "bad" in str(exc.value)


def test_error_inverted_and_zero_volume_cells(tmp_path):
    m = box_bar("hexahedron", 1.0, 0.1, 0.1, 3, 1, 1)
    c = m.cells[0].data.copy()
    c[1] = c[1][[4, 5, 6, 7, 0, 1, 2, 3]]  # one cell upside down
    _bad(tmp_path, meshio.Mesh(m.points, [("hexahedron", c)]), "hexahedron cell 1 .*inverted.*1 of 3")
    c = m.cells[0].data.copy()
    c[:] = c[:, [4, 5, 6, 7, 0, 1, 2, 3]]
    _bad(tmp_path, meshio.Mesh(m.points, [("hexahedron", c)]), "all 3 cells: mirrored")
    t = box_bar("tetra", 1.0, 0.1, 0.1, 1, 1, 1)
    pt = t.points.copy()
    tc = t.cells[0].data[:1].copy()
    pt[tc[0, 3]] = pt[tc[0, 0]] + 0.5 * (pt[tc[0, 1]] - pt[tc[0, 0]])  # 4th corner on edge 0-1: flat
    _bad(tmp_path, meshio.Mesh(pt, [("tetra", tc)]), "zero volume")


def test_error_points_cells_and_types(tmp_path):
    m = box_bar("tetra", 1.0, 0.1, 0.1, 2, 1, 1)
    p = m.points.copy()
    p[3, 1] = np.nan
    _bad(tmp_path, meshio.Mesh(p, m.cells), "point 3 .*not finite")
    p = m.points.copy()
    p[2, 0] = 2e6
    _bad(tmp_path, meshio.Mesh(p, m.cells), "beyond")
    c = m.cells[0].data.copy()
    c[5, 2] = len(m.points) + 7
    _bad(tmp_path, meshio.Mesh(m.points, [("tetra", c)]), "tetra cell 5 .*refers to point")
    pyr = meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1.0]]), [("pyramid", [[0, 1, 2, 3, 4]])])
    _bad(tmp_path, pyr, "unsupported 3D cell type.*pyramid")


def test_unused_points_dropped_and_vtk_wedges_converted(tmp_path):
    m = box_bar("wedge", 1.0, 0.1, 0.1, 2, 1, 1)
    extra = np.vstack([m.points, [[5.0, 5.0, 5.0]]])
    flipped = m.cells[0].data[:, [0, 2, 1, 3, 5, 4]]  # VTK's orientation
    model = solid_model_from_mesh(meshio.Mesh(extra, [("wedge", flipped)]), E, NU, RHO)
    assert model.fe.mesh.npoints == len(m.points)
    assert model.meta.get("wedge_order") == "converted from VTK's orientation"
    assert model.mass == pytest.approx(RHO * 0.01, rel=1e-12)


@pytest.mark.parametrize("cell", CELLS)
def test_geometric_projections_equal_the_assembled_product(cell):
    """SolidFamily.geometric_projections (compiled, no K_G assembled) = Se^T K_G(u) Se of
    geometric_stiffness(u), to round-off (1e-12 of |Se|^T |K_G| |Se|: sums in another order)."""
    model = model_of(cell, nx=4, jitter=0.15)
    rng = np.random.default_rng(9)
    U, Se = rng.standard_normal((model.ndof, 2)), rng.standard_normal((model.ndof, 4))
    got = model.fe.geometric_projections(U, Se)
    for j in range(2):
        KG = model.geometric_stiffness(u=U[:, j])
        bound = 1e-12 * (abs(Se).T @ (abs(KG) @ abs(Se)))
        assert np.all(np.abs(got[j] - Se.T @ (KG @ Se)) <= bound)


def test_point_stress_at_some_points_equals_the_full_fields_rows(monkeypatch):
    """The reduction's tie stresses come from the cells at the tie points only: the same numbers,
    bit for bit, as those rows of the full point field, across chunk boundaries too."""
    import preprocess.solid3d as s3

    model = load_model("bracket3d")
    rng = np.random.default_rng(4)
    u = rng.standard_normal((model.ndof, 5))
    npts = model.fe.mesh.npoints
    at = np.unique(rng.integers(0, npts, 40))
    for chunk in (s3.CHUNK, 7):
        monkeypatch.setattr(s3, "CHUNK", chunk)
        full = model.fe.point_stress(u)
        part = model.fe.point_stress(u, points=at)
        assert part.shape == (5, at.size, 6)
        assert np.array_equal(part, full[:, at])
