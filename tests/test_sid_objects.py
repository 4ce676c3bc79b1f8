"""SID objects of the paper beam against closed forms of the uniform beam, and the SID identities.

Beam: L = 2 m, rho A = 5.04 kg/m, m = 10.08 kg, EI = 31.5 N m^2, EA = 4.2e7 N. Simply supported
(chord frame) modes with unit modal mass: axial U_j = c sin((2j-1) pi x / 2L), bending
W_j = c sin(j pi x / L), c = sqrt(2 / m).
"""

import numpy as np
import pytest

from flexsid.sid import check_identities
from preprocess.closed_form import axial_frequencies, bending_frequencies
from reducer.reduce import reduce

L, E, RHO, A, I = 2.0, 7e10, 8400.0, 6e-4, 4.5e-10
RHOA, EI, EA = RHO * A, E * I, E * A
MASS = RHOA * L
C = np.sqrt(2 / MASS)
SHIPPED = ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "T2", "T7", "B2", "B7", "B8",
           "C7_orthonormal", "tangent_n_plus_interface", "chord_n_plus_interface", "buckens_n_plus_interface"]


@pytest.fixture(scope="module")
def c2(paper_beam):
    return reduce(paper_beam, "C2")


def _x(model):
    return model.fe.stations()


def _align(model, sid, exact):
    """Signs s_j making FE mode j point like the closed form exact[j] (values at the FE nodes)."""
    x = _x(model)
    out = []
    for j, (comp, f) in enumerate(exact):
        fe = sid.fields["displacement"][j, :, comp]
        out.append(np.sign(fe @ f(x)))
    return np.array(out)


def _c2_exact():
    ax = [(0, (lambda k: lambda x: C * np.sin((2 * k - 1) * np.pi * x / (2 * L)))(k)) for k in (1, 2, 3)]
    be = [(1, (lambda k: lambda x: C * np.sin(k * np.pi * x / L))(k)) for k in (1, 2, 3)]
    return ax + be


def test_mass_centre_and_inertia(c2):
    assert c2.mass == pytest.approx(10.08, rel=1e-12)
    assert np.allclose(c2.mdCM.M0[:, 0], [MASS * L / 2, 0, 0], rtol=1e-12, atol=1e-12)
    J = c2.J.M0
    assert J[2, 2] == pytest.approx(MASS * L**2 / 3, rel=1e-12)  # 13.44 kg m^2 about node 1
    assert J[1, 1] == pytest.approx(MASS * L**2 / 3, rel=1e-12)  # int x^2 dm (no out-of-plane extent)
    assert abs(J[0, 0]) < 1e-12 and np.allclose(J - np.diag(np.diag(J)), 0, atol=1e-12)


def test_Ct0_Cr0_against_closed_form(paper_beam, c2):
    s = _align(paper_beam, c2, _c2_exact())
    Ct, Cr = c2.Ct.M0 * s[:, None], c2.Cr.M0 * s[:, None]
    j = np.arange(1, 4)
    ct_ax = 2 * np.sqrt(2 * MASS) / ((2 * j - 1) * np.pi)  # int rho A U_j dx
    ct_be = np.sqrt(2 * MASS) * (1 - (-1.0) ** j) / (j * np.pi)  # int rho A W_j dx
    cr_be = np.sqrt(2 * MASS) * L * (-1.0) ** (j + 1) / (j * np.pi)  # int rho A x W_j dx
    assert np.allclose(Ct[:3, 0], ct_ax, rtol=1e-4)
    assert np.allclose(Ct[3:, 1], ct_be, rtol=1e-4, atol=1e-4 * abs(ct_be).max())
    assert np.allclose(Cr[3:, 2], cr_be, rtol=1e-4)
    assert np.allclose(Ct[:3, 1:], 0, atol=1e-12) and np.allclose(Ct[3:, [0, 2]], 0, atol=1e-12)
    assert np.allclose(Cr[:, :2], 0, atol=1e-12) and np.allclose(Cr[:3, 2], 0, atol=1e-10)


def test_Me_unit_and_Ke_against_frequencies(c2):
    assert np.allclose(c2.Me.M0, np.eye(6), atol=1e-12)
    fa = axial_frequencies("simply-supported", 3, L, E, RHO)
    fb = bending_frequencies("simply-supported", 3, L, E, I, RHO, A)
    w2 = (2 * np.pi * np.concatenate([fa, fb])) ** 2
    K = c2.Ke.M0
    assert np.allclose(K - np.diag(np.diag(K)), 0, atol=1e-9 * K.max())
    assert np.allclose(np.diag(K)[3:], w2[3:], rtol=1e-5)  # bending: 40 Hermite elements
    assert np.allclose(np.diag(K)[:3], w2[:3], rtol=4e-3)  # axial, linear elements: ~ (k h)^2 / 12
    assert np.allclose(c2.frequencies_hz[3:], fb, rtol=5e-6)


def test_first_order_mass_terms_against_closed_form(paper_beam):
    sid = reduce(paper_beam, "C1")  # mode 0: U_1, mode 1: W_1
    s = _align(paper_beam, sid, _c2_exact()[0:1] + _c2_exact()[3:4])
    S = np.outer(s, s)
    # Cr.M1[k, z, l] = int (Phi_l x Phi_k)_z dm: k axial, l bending -> -int U W dm = -8 / (3 pi)
    cr1 = sid.Cr.M1[:, 2, :] * S
    assert cr1[0, 1] == pytest.approx(-8 / (3 * np.pi), rel=1e-4)
    assert cr1[1, 0] == pytest.approx(8 / (3 * np.pi), rel=1e-4)
    # J.M1_zz[k] = 2 int x U dm = 8 sqrt(2m) L / pi^2 for the axial mode; Oe.M0[:, yy] = -int x U dm
    assert sid.J.M1[2, 2, 0] * s[0] == pytest.approx(8 * np.sqrt(2 * MASS) * L / np.pi**2, rel=1e-5)
    assert sid.Oe.M0[0, 1] * s[0] == pytest.approx(-4 * np.sqrt(2 * MASS) * L / np.pi**2, rel=1e-5)
    # Oe.M1 yy: axial mode -int U^2 dm = -1 (softening); bending mode: the centrifugal tension
    # N = rho A (L^2 - x^2) / 2 gives int N W'^2 dx = pi^2 / 3 - 1 / 4 (stiffening)
    oe = sid.Oe.M1
    assert oe[0, 1, 0] == pytest.approx(-1.0, rel=1e-12)
    assert oe[1, 1, 1] == pytest.approx(np.pi**2 / 3 - 0.25, rel=5e-4)
    assert oe[1, 2, 1] == pytest.approx(np.pi**2 / 3 - 0.25 - 1.0, rel=5e-4)  # spin about z: minus softening


def test_node_frames(paper_beam, c2):
    for label, x in (("1", 0.0), ("2", 1.0), ("3", 2.0)):
        nd = c2.frames[label]
        assert np.allclose(nd.origin.M0[:, 0], [x, 0, 0])
        assert np.array_equal(nd.AP.M0, np.eye(3)) and nd.AP.structure == 4
        assert np.allclose(nd.phi.M0[2], 0) and np.allclose(nd.psi.M0[:2], 0)
    # chord frame: node 1 held in x and y, node 3 in y
    assert np.allclose(c2.frames["1"].phi.M0[:2], 0, atol=1e-14)
    assert np.allclose(c2.frames["3"].phi.M0[1], 0, atol=1e-14)


def test_modal_stress_at_nodes(paper_beam, c2):
    s = _align(paper_beam, c2, _c2_exact())
    sig = {lb: c2.frames[lb].sigma.M1[:, 0, :] * s for lb in "123"}
    # N of the first axial mode at the root: EA U_1'(0) = EA c pi / 2L (linear elements: mid-element value)
    assert sig["1"][0, 0] == pytest.approx(EA * C * np.pi / (2 * L), rel=2e-3)
    # M at midspan of W_1: EI W_1''(L/2) = -EI c (pi/L)^2
    assert sig["2"][5, 3] == pytest.approx(-EI * C * (np.pi / L) ** 2, rel=1e-3)
    # at the pinned root M vanishes only as h -> 0 for eigenmodes (FE value = consistent inertia load)
    assert np.all(np.abs(sig["1"][5, 3:]) < 5e-3 * EI * C * (np.pi / L) ** 2 * np.arange(1, 4) ** 2)
    assert np.allclose([sig[lb][2:5] for lb in "123"], 0)


def test_static_mode_section_forces(paper_beam):
    sid = reduce(paper_beam, "C5")  # mode 0: force x at node 3, mode 1: torque at node 3
    N = [sid.frames[lb].sigma.M1[0, 0, 0] for lb in "123"]
    assert np.allclose(N, N[0], rtol=1e-10) and N[0] > 0  # uniform tension
    M = [sid.frames[lb].sigma.M1[5, 0, 1] for lb in "123"]
    assert abs(M[0]) < 1e-9 * abs(M[2]) and M[1] == pytest.approx(M[2] / 2, rel=1e-10)  # M(x) = M3 x / L
    sf = sid.groups["section_forces"]
    assert sf["N_left"].shape == (41, 2)
    assert np.allclose(sf["N_left"][1:, 0], sf["N_right"][1:, 0], rtol=1e-10)  # no jump without loads


@pytest.mark.parametrize("name", SHIPPED)
def test_identities_hold_for_every_shipped_modeset(paper_beam, name):
    sid = reduce(paper_beam, name, fields=False)
    failed = [c for c in check_identities(sid, rtol=1e-10) if not c[1]]
    assert not failed, failed
    # sid.md 3.3, beam on the x axis: Oe.M0[:, xy] = Cr.M0[:, z] = int x phi_y dm
    assert np.allclose(sid.Oe.M0[:, 3], sid.Cr.M0[:, 2], atol=1e-12 * np.sqrt(MASS) * L)
    # in-plane bending-only modes: Oe.M1 yy - zz = Me
    bend = [i for i, k in enumerate(sid.mode_kinds) if k == "bending"]
    d = sid.Oe.M1[:, 1, :] - sid.Oe.M1[:, 2, :]
    assert np.allclose(d[np.ix_(bend, bend)], sid.Me.M0[np.ix_(bend, bend)], atol=1e-6)


def test_buckens_modes_leave_centre_and_axes(paper_beam):
    sid = reduce(paper_beam, "B2")
    scale = np.sqrt(MASS)
    assert np.allclose(sid.Ct.M0, 0, atol=1e-10 * scale) and np.allclose(sid.Cr.M0, 0, atol=1e-10 * scale)
    assert np.allclose(sid.mdCM.M1, 0, atol=1e-10 * scale)


def _paper_beam_2d():
    from flexsid.paths import data_dir

    if not (data_dir() / "models" / "paper_beam_2d.toml").is_file():
        pytest.skip("data/models/paper_beam_2d.toml not present")
    from preprocess.model_file import load_model

    return load_model("paper_beam_2d")


def _node_signs(s1, s2):
    v1 = np.concatenate([np.concatenate([n.phi.M0, n.psi.M0]) for n in s1.frames.values()])
    v2 = np.concatenate([np.concatenate([n.phi.M0, n.psi.M0]) for n in s2.frames.values()])
    return np.sign(np.einsum("ij,ij->j", v1, v2))


@pytest.mark.parametrize("name", ["C7", "B8"])
def test_2d_model_agrees_with_1d(paper_beam, name):
    m2 = _paper_beam_2d()
    s1, s2 = reduce(paper_beam, name, fields=False), reduce(m2, name)
    sg = _node_signs(s1, s2)
    assert s2.mass == pytest.approx(s1.mass, rel=5e-3)
    assert np.allclose(s2.frequencies_hz, s1.frequencies_hz, rtol=5e-3)

    def rel(a, b):
        return np.abs(a - b).max() / np.abs(a).max()

    assert rel(s1.mdCM.M0, s2.mdCM.M0) < 5e-3 and abs(s2.J.M0[2, 2] / s1.J.M0[2, 2] - 1) < 5e-3
    for obj in ("Ct", "Cr", "Oe"):
        assert rel(getattr(s1, obj).M0, getattr(s2, obj).M0 * sg[:, None]) < 5e-3, obj
    assert rel(s1.Me.M0, s2.Me.M0 * np.outer(sg, sg)) < 5e-3
    assert rel(s1.J.M1, s2.J.M1 * sg) < 5e-3
    assert not [c for c in check_identities(s2, rtol=1e-9) if not c[1]]
    st = s2.fields["stress"]
    assert st.shape == (s2.nq, m2.mesh_points.shape[0], 3)
    # the static axial mode (force x at node 3): sigma_xx = N / A across the strip, N from the node sigma
    j = s2.mode_names.index("static node force x at 3 (simply-supported)")
    N = s2.frames["2"].sigma.M1[0, 0, j]
    mid = np.abs(m2.mesh_points[:, 0] - 1.0) < 0.3
    assert np.allclose(st[j, mid, 0], N / A, rtol=1e-3)


def test_buckens_origin_at_the_mass_centre(paper_beam, tmp_path):
    from flexsid.paths import data_dir

    text = (data_dir() / "modesets" / "B2.toml").read_text()
    text = text.replace('frame = "buckens"', 'frame = "buckens"\norigin = "cm"')
    (tmp_path / "b2cm.toml").write_text(text)
    sid = reduce(paper_beam, tmp_path / "b2cm.toml", fields=False)
    assert np.allclose(sid.mdCM.M0, 0, atol=1e-12)
    assert sid.J.M0[2, 2] == pytest.approx(MASS * L**2 / 12, rel=1e-12)  # 3.36 kg m^2 about the centre
    assert np.allclose([sid.frames[lb].origin.M0[0, 0] for lb in "123"], [-1.0, 0.0, 1.0])
    base = reduce(paper_beam, "B2", fields=False)
    # inertia relief: the stiffening does not depend on the origin
    assert np.allclose(sid.groups["stiffening"]["Oe"], base.groups["stiffening"]["Oe"], atol=1e-8)
    assert np.allclose(sid.frames["3"].phi.M1, base.frames["3"].phi.M1, atol=1e-8)
