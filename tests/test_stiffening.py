"""Geometric stiffening in the first-order SID terms, against physics and independent K_G.

Signs (docs/sid.md#geometric-stiffening-first-order-terms): tip phi.M1[x] = -K_G(unit tension); Ct.M1 for a_x = +1
compresses the beam; spin about y stiffens. The independent K_G is the model's
geometric_stiffness(normal_force=N(x)) with the closed-form normal force (quadrature path),
not the static solutions the reducer uses.
"""

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq

from preprocess.model_file import load_model
from reducer.reduce import reduce

L, E, RHO, A, I = 2.0, 7e10, 8400.0, 6e-4, 4.5e-10
RHOA, EI = RHO * A, E * I
W_REF = np.sqrt(EI / (RHOA * L**4))  # rad/s, the non-dimensional frequency unit


def _modeset(tmp_path, text, name="ms.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _tangent(nb, static=True, na=0):
    t = f'frame = "tangent"\n[[eigenmodes]]\nsupport = "cantilever"\ndirection = "bending"\ncount = {nb}\n'
    if na:
        t += f'[[eigenmodes]]\nsupport = "cantilever"\ndirection = "axial"\ncount = {na}\n'
    if static:
        t += ('[[static]]\nsupport = "cantilever"\nload = "node_force"\nnode = "3"\ndirection = "y"\n'
              '[[static]]\nsupport = "cantilever"\nload = "node_torque"\nnode = "3"\n')
    return t


def _proj(model, sid, N):
    """Se^T K_G(N(x)) Se through the model's quadrature path; Se from the SID's full fields."""
    Se = np.zeros((model.ndof, sid.nq))
    pd = model.point_dofs
    Se[pd[:, 0]] = sid.fields["displacement"][:, :, 0].T
    Se[pd[:, 1]] = sid.fields["displacement"][:, :, 1].T
    Se[pd[:, 2]] = sid.fields["rotation"].T
    KG = model.geometric_stiffness(normal_force=N)
    return Se.T @ (KG @ Se)


def _lowest_hz(K, M):
    return np.sqrt(eigh(0.5 * (K + K.T), M, eigvals_only=True)[0]) / (2 * np.pi)


def test_signs_and_values_tangent_frame(paper_beam):
    sid = reduce(paper_beam, "T7")
    g = _proj(paper_beam, sid, lambda x: np.ones_like(x))
    s = np.abs(g).max()
    assert np.allclose(sid.frames["3"].phi.M1[0], -g, atol=1e-9 * s)  # tip tension: -K_G(1)
    assert np.allclose(sid.frames["2"].phi.M1[0], -_proj(paper_beam, sid, lambda x: (x < 1.0) * 1.0), atol=1e-9 * s)
    assert not np.any(sid.frames["1"].phi.M1)  # loads at the clamped root cause no stress
    # a_x = +1: inertia toward the root, N = -rho A (L - x), compression
    ct = sid.Ct.M1[:, 0, :]
    want = -_proj(paper_beam, sid, lambda x: RHOA * (L - x))
    assert np.abs(ct - want).max() < 2e-3 * np.abs(want).max()
    bend = [i for i, k in enumerate(sid.mode_kinds) if k == "bending"]
    assert np.all(np.linalg.eigvalsh(ct[np.ix_(bend, bend)]) < 0)  # softening under a_x > 0
    # spin about y: N = rho A (L^2 - x^2) / 2, stiffening only (no softening of bending modes)
    oe_geo = sid.groups["stiffening"]["Oe"][:, 1, :]
    want = _proj(paper_beam, sid, lambda x: RHOA * (L**2 - x**2) / 2)
    assert np.abs(oe_geo - want).max() < 2e-3 * np.abs(want).max()


def test_terms_that_vanish_for_frame_elements(paper_beam):
    """Euler-Bernoulli frame elements: a torque, a lateral force or acceleration and an angular
    acceleration bend the straight beam without stretching it: no normal force, no K_G."""
    sid = reduce(paper_beam, "T7")
    for nd in sid.frames.values():
        assert not np.any(nd.psi.M1) and not np.any(nd.phi.M1[1:])
    assert not np.any(sid.Ct.M1[:, 1:, :])
    assert not np.any(sid.groups["stiffening"]["Cr"])


def test_chord_frame_support_points_take_loads(paper_beam):
    sid = reduce(paper_beam, "C7")
    assert not np.any(sid.frames["1"].phi.M1)  # the joint force at A causes no stress
    assert not np.any(sid.frames["3"].phi.M1[1])  # lateral force at B: taken by the support
    g = _proj(paper_beam, sid, lambda x: np.ones_like(x))
    assert np.allclose(sid.frames["3"].phi.M1[0], -g, atol=1e-9 * np.abs(g).max())  # axial part: tension


def test_buckens_frame_inertia_relief(paper_beam):
    sid = reduce(paper_beam, "B2")
    scale = np.abs(sid.frames["3"].phi.M1).max()
    assert np.abs(sid.Ct.M1).max() < 1e-9 * scale  # a uniform acceleration stresses a free body nowhere
    g = _proj(paper_beam, sid, lambda x: x / L)  # tip force F on a free beam: N = F x / l
    assert np.abs(sid.frames["3"].phi.M1[0] + g).max() < 2e-3 * np.abs(g).max()


def _tensioned_cantilever_hz(T):
    """First bending frequency of a cantilever under a dead tip tension T (Euler-Bernoulli)."""
    def det(w):
        s = np.sqrt(T**2 + 4 * EI * RHOA * w**2)
        a, b = np.sqrt((T + s) / (2 * EI)), np.sqrt((s - T) / (2 * EI))
        ch, sh, c, sn = np.cosh(a * L), np.sinh(a * L), np.cos(b * L), np.sin(b * L)
        # w = C1 (cosh a x - cos b x) + C2 (sinh a x - (a/b) sin b x): w(0) = w'(0) = 0
        m = [a**2 * ch + b**2 * c, a**2 * sh + a * b * sn]  # w''(L) = 0
        v = [EI * (a**3 * sh - b**3 * sn) - T * (a * sh + b * sn),  # EI w'''(L) = T w'(L)
             EI * (a**3 * ch + a * b**2 * c) - T * (a * ch - a * c)]
        return m[0] * v[1] - m[1] * v[0]

    ws = np.linspace(0.5, 30.0, 3000) * W_REF
    d = np.array([det(w) for w in ws])
    i = int(np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0])
    return brentq(det, ws[i], ws[i + 1], xtol=1e-14) / (2 * np.pi)


@pytest.mark.parametrize("T", [10.0, 78.75, 300.0])
def test_tensioned_cantilever_frequency(paper_beam, tmp_path, T):
    exact = _tensioned_cantilever_hz(T)
    assert _tensioned_cantilever_hz(0.0) == pytest.approx(3.5160 / (2 * np.pi) * W_REF, rel=1e-4)
    sid = reduce(paper_beam, _modeset(tmp_path, _tangent(10)), fields=False)
    f = _lowest_hz(sid.Ke.M0 - T * sid.frames["3"].phi.M1[0], sid.Me.M0)
    assert f == pytest.approx(exact, rel=2e-5)
    eig_only = reduce(paper_beam, _modeset(tmp_path, _tangent(10, static=False), "e.toml"), fields=False)
    f_e = _lowest_hz(eig_only.Ke.M0 - T * eig_only.frames["3"].phi.M1[0], eig_only.Me.M0)
    assert abs(f - exact) <= abs(f_e - exact)  # the static modes meet the tip condition EI w''' = T w'


def test_rotating_cantilever_flapwise(tmp_path):
    """Spin about y (perpendicular to the beam, in its bending plane): Oe yy with Me, Ke.
    Reference (Wright et al. 1982): non-dimensional speed 2..10 -> 4.1373 ... 11.2023."""
    model = load_model("paper_beam", {"discretisation.elements": 160})
    sid = reduce(model, _modeset(tmp_path, _tangent(12, static=False)), fields=False)
    table = {0: 3.5160, 2: 4.1373, 4: 5.5850, 6: 7.3603, 8: 9.2568, 10: 11.2023}
    for lam, ref in table.items():
        K = sid.Ke.M0 + (lam * W_REF) ** 2 * sid.Oe.M1[:, 1, :]
        w = _lowest_hz(K, sid.Me.M0) * 2 * np.pi / W_REF
        assert w == pytest.approx(ref, abs=1.5e-4), lam


def test_hanging_beam_under_self_weight(paper_beam, tmp_path):
    """A cantilever hanging in gravity along +x (body frame): Ct(q)(a - g) with a = 0, g = +9.81 e_x.
    Reference: the full FE model under the clamp with K + K_G(N = rho A g (L - x)), 160 elements."""
    g = 9.81
    sid = reduce(paper_beam, _modeset(tmp_path, _tangent(10)), fields=False)
    K = sid.Ke.M0 + (0.0 - g) * sid.Ct.M1[:, 0, :]
    lam = eigh(0.5 * (K + K.T), sid.Me.M0, eigvals_only=True)[:3]
    f_sid = np.sqrt(lam) / (2 * np.pi)

    from preprocess.supports import constrain, make_support

    ref = load_model("paper_beam", {"discretisation.elements": 160})
    sys = constrain(ref, make_support(ref, "cantilever"))
    KG = sys.reduction.reduce_matrix(ref.geometric_stiffness(normal_force=lambda x: RHOA * g * (L - x)))
    Kr, Mr = (sys.K + KG).toarray(), sys.M.toarray()
    lam_ref = eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T), eigvals_only=True, subset_by_index=[0, 2])
    f_ref = np.sqrt(lam_ref) / (2 * np.pi)
    f0 = np.sort(sid.frequencies_hz)[:3]  # 0.350, 2.19, 6.14 Hz without gravity
    assert f_sid[0] > 1.5 * f0[0] and np.all(f_sid > f0)  # gravity stiffens the hanging beam
    assert np.allclose(f_sid, f_ref, rtol=2e-4)  # measured 7e-5, 5e-5, 2e-5


def _responses(s):
    """Static responses at node 2 to unit loads at node 3 (force x, force y, torque) and to gravity -y."""
    out = []
    for F, Lz in ((np.array([1.0, 0, 0]), 0.0), (np.array([0, 1.0, 0]), 0.0), (np.zeros(3), 1.0)):
        Q = s.frames["3"].phi.M0.T @ F + s.frames["3"].psi.M0.T @ np.array([0, 0, Lz])
        out.append(s.frames["2"].phi.M0 @ np.linalg.solve(s.Ke.M0, Q))
    q = np.linalg.solve(s.Ke.M0, -s.Ct.M0 @ np.array([0.0, 9.81, 0.0]))
    out.append(s.frames["2"].phi.M0 @ q)
    return out


@pytest.mark.parametrize("how", ["true", '"gram-schmidt"'])
def test_orthonormalising_changes_no_physical_result(paper_beam, tmp_path, how):
    from flexsid.paths import data_dir

    text = (data_dir() / "modesets" / "C7.toml").read_text()
    base = reduce(paper_beam, "C7", fields=False)
    text = text.replace('frame = "chord"', f'frame = "chord"\northonormalise = {how}')
    o = reduce(paper_beam, _modeset(tmp_path, text), fields=False)
    assert np.array_equal(o.Me.M0, np.eye(8))
    # round-off here is eps times the spread of the basis (lambda_max / lambda_min ~ 1.5e7): ~3e-10
    lam_b = eigh(base.Ke.M0, base.Me.M0, eigvals_only=True)
    lam_o = eigh(o.Ke.M0, o.Me.M0, eigvals_only=True)
    assert np.allclose(lam_o, lam_b, rtol=1e-8)
    for rb, ro in zip(_responses(base), _responses(o)):
        assert np.allclose(ro, rb, rtol=1e-8, atol=1e-8 * np.abs(rb).max())
    for T in (50.0, -5.0):  # stiffened by a tip tension, softened by a compression
        fb = _lowest_hz(base.Ke.M0 - T * base.frames["3"].phi.M1[0], base.Me.M0)
        fo = _lowest_hz(o.Ke.M0 - T * o.frames["3"].phi.M1[0], o.Me.M0)
        assert fo == pytest.approx(fb, rel=1e-8)
    w = 3 * W_REF  # spinning about y
    fb = _lowest_hz(base.Ke.M0 + w**2 * base.Oe.M1[:, 1, :], base.Me.M0)
    fo = _lowest_hz(o.Ke.M0 + w**2 * o.Oe.M1[:, 1, :], o.Me.M0)
    assert fo == pytest.approx(fb, rel=1e-8)


def test_2d_stiffening_agrees_with_1d(paper_beam, tmp_path):
    from flexsid.paths import data_dir

    if not (data_dir() / "models" / "paper_beam_2d.toml").is_file():
        pytest.skip("data/models/paper_beam_2d.toml not present")
    m2 = load_model("paper_beam_2d")
    ms = _modeset(tmp_path, _tangent(6))
    s1, s2 = reduce(paper_beam, ms, fields=False), reduce(m2, ms, fields=False)
    for T in (20.0, 100.0):
        f1 = _lowest_hz(s1.Ke.M0 - T * s1.frames["3"].phi.M1[0], s1.Me.M0)
        f2 = _lowest_hz(s2.Ke.M0 - T * s2.frames["3"].phi.M1[0], s2.Me.M0)
        assert f2 == pytest.approx(f1, rel=5e-3)
    w1 = _lowest_hz(s1.Ke.M0 + (6 * W_REF) ** 2 * s1.Oe.M1[:, 1, :], s1.Me.M0)
    w2 = _lowest_hz(s2.Ke.M0 + (6 * W_REF) ** 2 * s2.Oe.M1[:, 1, :], s2.Me.M0)
    assert w2 == pytest.approx(w1, rel=5e-3)


@pytest.mark.parametrize("name", ["C7", "T7", "B8"])
def test_hanging_configuration_normal_force_every_frame(paper_beam, name):
    """Configuration II of the paper's example 1 (design.md): the beam hangs along gravity (body x
    down), body 2 (6 kg) pulls at node 3, the joint at node 1 holds both. Summed over the actual
    loads, the first-order terms must imply N(x) = 58.86 + rho A g (L - x) in every frame: chord
    and tangent through their supports, Buckens through inertia relief of the node forces."""
    g, m2 = 9.81, 6.0
    sid = reduce(paper_beam, name)
    F3 = m2 * g
    F1 = -(sid.mass * g + F3)  # joint reaction: the loads are in equilibrium, a = 0
    K = ((0.0 - g) * sid.Ct.M1[:, 0, :] - F1 * sid.frames["1"].phi.M1[0] - F3 * sid.frames["3"].phi.M1[0])
    want = _proj(paper_beam, sid, lambda x: F3 + RHOA * g * (L - x))
    assert np.abs(K - want).max() < 2e-3 * np.abs(want).max()
