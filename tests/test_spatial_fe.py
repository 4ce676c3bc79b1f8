"""Spatial supports, loads, interfaces and mode kinds (preprocess/supports.py, loads.py,
interface3d.py, mode_kinds.py) on an oblique frame3d member and on solid bars, against beam
closed forms and rigid-body identities.

Closed forms: Blevins, "Formulas for natural frequency and mode shape" (1979), table 8-1
(Euler-Bernoulli beams: cantilever beta_1 L = 1.875104, beta_2 L = 4.694091; pinned-pinned
n pi; free-free 4.730041) and table 8-19 (torsion / axial of a fixed-free bar, (2n - 1) pi / 2).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main
from flexsid.errors import InputError
from preprocess import loads
from preprocess.eigen import solve_modes
from preprocess.interface import describe_ties
from preprocess.interface3d import Tie3D, check_tie_3d, tie_rows_3d
from preprocess.model_file import load_model
from preprocess.statics import StaticSolver
from preprocess.supports import constrain, make_support

DATA = Path(__file__).parent / "data"
E, NU, RHO = 2.1e11, 0.3, 7850.0
G = E / (2 * (1 + NU))
A, IY, IZ, J = 1.5e-3, 3.125e-7, 1.125e-7, 2.5e-7
IP = IY + IZ
L = 1.5
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
LOCAL_Y = np.array([-2.0, -4.0, 5.0]) / np.sqrt(45.0)  # the part of (0, 0, 1) normal to the axis
LOCAL_Z = np.cross(AXIS, LOCAL_Y)


def bending(beta_l, I):
    return beta_l**2 / (2 * np.pi * L**2) * np.sqrt(E * I / (RHO * A))


def quarter_wave(n, c):
    return (2 * n - 1) / (4 * L) * c


@pytest.fixture(scope="module")
def member():
    return load_model(DATA / "spatial_oblique_member.toml")


def by_kind(modes, kind):
    return modes.frequencies_hz[[i for i, k in enumerate(modes.kinds) if k == kind]]


def test_free_member_has_six_named_rigid_modes(member):
    sys_ = constrain(member, make_support(member, "free"))
    assert sys_.n_rigid == 6
    assert sys_.rigid_names[:3] == ["translation x", "translation y", "translation z"]
    assert all(n.startswith("rotation") for n in sys_.rigid_names[3:])
    R = sys_.rigid
    np.testing.assert_allclose(R.T @ (member.M @ R), np.eye(6), atol=1e-10)
    np.testing.assert_allclose(member.K @ R, 0.0, atol=1e-6 * abs(member.K).max())


def test_pinned_leaves_the_rotations_about_the_root(member):
    sys_ = constrain(member, make_support(member, "pinned"))
    assert sys_.rigid_names == ["rotation x about (0, 0, 0)", "rotation y about (0, 0, 0)",
                                "rotation z about (0, 0, 0)"]


def test_cantilever_frequencies_and_kinds_match_closed_forms(member):
    modes = solve_modes(member, "cantilever", count=12)
    assert modes.rigid.shape[1] == 0
    # bending: two planes; the lower bending stiffness (iz, deflection along local y) first
    bend = by_kind(modes, "bending")
    want = np.sort([bending(1.875104068711961, IZ), bending(1.875104068711961, IY),
                    bending(4.694091132974175, IZ), bending(4.694091132974175, IY)])
    # 24 cubic Hermite elements: the second mode's error is ~(4.7 / 24)^4 / 720 ~ 2e-6
    np.testing.assert_allclose(bend[:4], want, rtol=1e-5)
    # torsion and axial on linear elements with a consistent mass: error ~ (k h)^2 / 24 ~ 2e-4
    tors = by_kind(modes, "torsion")
    np.testing.assert_allclose(tors[0], quarter_wave(1, np.sqrt(G * J / (RHO * IP))), rtol=5e-4)
    ax = by_kind(modes, "axial")
    if ax.size:
        np.testing.assert_allclose(ax[0], quarter_wave(1, np.sqrt(E / RHO)), rtol=5e-4)
    for key in ("axial", "torsion", "bending_y", "bending_z"):
        assert len(modes.strain_energy_shares[key]) == modes.count
    total = sum(np.asarray(modes.strain_energy_shares[k]) for k in modes.strain_energy_shares)
    np.testing.assert_allclose(total, 1.0, rtol=1e-12)


def test_simply_supported_oblique_member_is_the_spatial_chord_frame(member):
    sup = make_support(member, "simply-supported")
    # the root-tip axis is no coordinate axis: the tip is held normal to it, the root about it
    assert sup.directed and [d[1] for d in sup.directed] == ["translation", "translation", "rotation"]
    np.testing.assert_allclose(sup.directed[2][2], AXIS, atol=1e-15)
    modes = solve_modes(member, sup, count=10)
    assert modes.rigid.shape[1] == 0  # statically determinate: nothing left free
    bend = by_kind(modes, "bending")
    want = np.sort([bending(np.pi, IZ), bending(np.pi, IY), bending(2 * np.pi, IZ), bending(2 * np.pi, IY)])
    np.testing.assert_allclose(bend[:4], want, rtol=1e-5)
    # the tip's twist is free: torsion fixed-free
    np.testing.assert_allclose(by_kind(modes, "torsion")[0], quarter_wave(1, np.sqrt(G * J / (RHO * IP))), rtol=5e-4)


def test_free_free_bending_against_closed_form(member):
    modes = solve_modes(member, "free", count=4)
    np.testing.assert_allclose(modes.frequencies_hz[:2], [bending(4.730040744862704, IZ),
                                                          bending(4.730040744862704, IY)], rtol=1e-5)
    # every elastic mode M-orthogonal to the 6 rigid modes
    np.testing.assert_allclose(modes.rigid.T @ (member.M @ modes.shapes), 0.0, atol=1e-9)


def test_gravity_on_a_cantilever_gives_the_uniform_load_tip_deflection(member):
    g = np.array([0.0, 0.0, -9.81])
    F = loads.gravity(member, g)
    # the weight's resultant
    m = RHO * A * L
    tdofs = [member.dofs_of_kind(k) for k in (0, 1, 3)]
    np.testing.assert_allclose([F[d].sum() for d in tdofs], m * g, rtol=1e-12, atol=1e-9)
    U = StaticSolver(member, "cantilever").solve(F)
    q = RHO * A * g  # N/m
    # Hermite cubics with a consistent load are exact at the nodes for a uniform load
    tip = (q @ LOCAL_Y) * L**4 / (8 * E * IZ) * LOCAL_Y + (q @ LOCAL_Z) * L**4 / (8 * E * IY) * LOCAL_Z \
        + (q @ AXIS) * L**2 / (2 * E * A) * AXIS
    np.testing.assert_allclose(U[member.node("B").dofs[:3]], tip, rtol=1e-8)


def test_centrifugal_and_angular_acceleration_resultants(member):
    m = RHO * A * L
    c = np.array([0.25, 0.5, 0.5])  # centre of mass of the uniform member
    w = np.array([0.0, 0.0, 3.0])
    F = loads.centrifugal(member, w)
    tdofs = [member.dofs_of_kind(k) for k in (0, 1, 3)]
    # -m omega x (omega x c): the translation part of a linear field is exact for the consistent load
    np.testing.assert_allclose([F[d].sum() for d in tdofs], -m * np.cross(w, np.cross(w, c)), rtol=1e-12,
                               atol=1e-12 * m * (w @ w))
    al = np.array([1.0, -2.0, 0.5])
    F = loads.angular_acceleration(member, al)
    np.testing.assert_allclose([F[d].sum() for d in tdofs], -m * np.cross(al, c), rtol=1e-12, atol=1e-12)


def test_inertia_relief_of_a_free_member_balances_the_load(member):
    F = loads.node_force(member, "B", [1.0, -2.0, 3.0], 10.0) + loads.node_torque(member, "A", 5.0, axis="y")
    solver = StaticSolver(member, "free")
    U = solver.solve(F)
    R = solver.rigid
    np.testing.assert_allclose(R.T @ solver.balance(F), 0.0, atol=1e-9)
    np.testing.assert_allclose(R.T @ (member.M @ U), 0.0, atol=1e-12)
    np.testing.assert_allclose(solver.reactions(U, F), 0.0, atol=1e-6)


def test_planar_direction_names_refuse_z(member):
    with pytest.raises(InputError, match="'x', 'y' or 'z'"):
        loads.node_force(member, "B", "w")


# -- interfaces of 3D meshes ------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["rigid", "averaging"])
def test_ties_admit_every_rigid_motion(kind):
    rng = np.random.default_rng(1)
    xyz = rng.random((9, 3))
    X = np.array([0.2, -0.1, 0.4])
    w = rng.random(9)
    tie = Tie3D("n", X, kind, np.arange(9), xyz, w / w.sum())
    check_tie_3d(tie, file=None, field="nodes.n")
    G = tie_rows_3d(tie, np.arange(27, 33), np.arange(27).reshape(9, 3), 33)
    for _ in range(3):
        U, T = rng.normal(size=3), rng.normal(size=3)
        x = np.zeros(33)
        x[:27] = (U + np.cross(T, xyz - X)).ravel()
        x[27:] = np.r_[U, T]
        np.testing.assert_allclose(G @ x, 0.0, atol=1e-13)


def test_averaging_master_is_the_weighted_least_squares_rigid_fit():
    rng = np.random.default_rng(2)
    xyz = rng.random((7, 3))
    X = xyz.mean(axis=0)
    w = rng.random(7)
    w /= w.sum()
    tie = Tie3D("n", X, "averaging", np.arange(7), xyz, w)
    G = tie_rows_3d(tie, np.arange(21, 27), np.arange(21).reshape(7, 3), 27)
    u = rng.normal(size=(7, 3))
    master = -(G[:, :21] @ u.ravel())  # the rows read master - C u = 0
    # independent: minimise sum w_i |U + T x r_i - u_i|^2 by least squares
    r = xyz - X
    rows = []
    for ri in r:
        rows.append(np.hstack([np.eye(3), -np.array([[0, -ri[2], ri[1]], [ri[2], 0, -ri[0]], [-ri[1], ri[0], 0]])]))
    Amat = np.vstack([np.sqrt(wi) * Ti for wi, Ti in zip(w, rows)])
    b = np.concatenate([np.sqrt(wi) * ui for wi, ui in zip(w, u)])
    np.testing.assert_allclose(master, np.linalg.lstsq(Amat, b, rcond=None)[0], rtol=1e-10)


def test_ties_on_a_line_are_refused():
    xyz = np.column_stack([np.linspace(0, 1, 5), np.zeros(5), np.zeros(5)])
    tie = Tie3D("n", np.zeros(3), "rigid", np.arange(5), xyz, np.full(5, 0.2))
    with pytest.raises(InputError, match="on one line"):
        check_tie_3d(tie, file="m.toml", field="nodes.n")
    tie2 = Tie3D("n", np.zeros(3), "rigid", np.arange(2), xyz[:2], np.full(2, 0.5))
    with pytest.raises(InputError, match="at least 3"):
        check_tie_3d(tie2, file="m.toml", field="nodes.n")


def test_modes_cli_on_a_frame3d_model(tmp_path, member, capsys):
    out = tmp_path / "m.json"
    assert main(["modes", str(DATA / "spatial_oblique_member.toml"), "--bc", "cantilever", "--count", "6",
                 "--json", str(out)]) == 0
    p = capsys.readouterr()
    d = json.loads(out.read_text())
    f = np.asarray(d["frequencies_hz"])
    assert f.size == 6 and np.all(np.diff(f) >= 0)
    np.testing.assert_allclose(f, solve_modes(member, "cantilever", count=6).frequencies_hz, rtol=1e-10)
    assert set(d["kinds"]) <= {"axial", "torsion", "bending", "other"}
    assert d["kinds"][:2] == ["bending", "bending"]
    assert "strain energy" in p.out


# -- solids: kinds by the mirror symmetry of a bar ----------------------------------------------------
SOLID_MODEL = """[model]
name = "bar"
family = "mesh"
[mesh]
file = "bar.vtu"
[material]
youngs_modulus = 2.1e11
density = 7850.0
poisson_ratio = 0.3
[nodes]
root = {{ plane = {{ point = [0.0, 0, 0], normal = [1, 0, 0] }} }}
{extra}
"""


def solid_bar(tmp_path, extra="", jitter=0.0):
    from solid_meshes import box_bar

    box_bar("hexahedron20", 1.0, 0.05, 0.05, 20, 2, 2, jitter=jitter).write(tmp_path / "bar.vtu")
    (tmp_path / "bar.toml").write_text(SOLID_MODEL.format(extra=extra))
    return load_model(tmp_path / "bar.toml")


def test_solid_bar_modes_are_classified_by_symmetry(tmp_path):
    model = solid_bar(tmp_path)
    modes = solve_modes(model, "cantilever", count=10)
    assert "mirror symmetry of the bar" in modes.info["kinds_from"]
    a = 0.05
    # Saint-Venant torsion of a square, J = 0.1406 a^4 (Timoshenko & Goodier, table of k1 = 0.141),
    # Ip = a^4 / 6; the clamped root restrains warping and 2 x 2 hex20 cells are coarse: 2 %
    f_t = np.sqrt(G * 0.1406 * a**4 / (RHO * a**4 / 6)) / (4 * 1.0)  # fixed-free, L = 1 m
    np.testing.assert_allclose(by_kind(modes, "torsion")[0], f_t, rtol=0.02)
    # axial, fixed-free: c / (4 L); the lateral contraction at the clamped face stiffens it slightly
    np.testing.assert_allclose(by_kind(modes, "axial")[0], np.sqrt(E / RHO) / 4.0, rtol=0.005)
    assert modes.kinds[:2] == ["bending", "bending"]


def test_solid_without_mirror_symmetry_says_so(tmp_path):
    model = solid_bar(tmp_path, jitter=0.2)
    modes = solve_modes(model, "cantilever", count=3)
    assert modes.kinds == ["other"] * 3 and modes.strain_energy_shares is None
    assert "not mirror symmetric" in modes.info["kinds_from"]


def test_solid_free_free_without_named_nodes(tmp_path):
    from solid_meshes import box_bar

    box_bar("hexahedron20", 1.0, 0.05, 0.05, 20, 2, 2).write(tmp_path / "bar.vtu")
    text = SOLID_MODEL.format(extra="").split("[nodes]")[0]
    (tmp_path / "bar.toml").write_text(text)
    model = load_model(tmp_path / "bar.toml")
    assert not model.named_nodes
    modes = solve_modes(model, "free", count=2)
    assert modes.rigid.shape[1] == 6
    # free-free bending, Euler-Bernoulli 4.730041 with the shear and rotary inertia of a 1 m x 5 cm bar
    # (slenderness 69: Timoshenko lowers the first mode by ~0.2 %) on 20 x 2 x 2 hex20 cells: 1 %
    f_eb = 4.730040744862704**2 / (2 * np.pi) * np.sqrt(E * a4_12(0.05) / (RHO * 0.05**2))
    np.testing.assert_allclose(modes.frequencies_hz, [f_eb, f_eb], rtol=0.01)
    with pytest.raises(InputError, match="no named nodes"):
        make_support(model, "cantilever")


def a4_12(a):
    return a**4 / 12.0


def test_face_loads_by_set_name_and_by_node(tmp_path):
    model = solid_bar(tmp_path, extra='tip = { plane = { point = [1.0, 0, 0], normal = [1, 0, 0] } }')
    # a traction on the tip face: resultant = t x area; by the node's label and by point ids alike
    t = np.array([0.0, 2.0e5, -1.0e5])
    F = loads.face_load(model, "tip", traction=t)
    tdofs = [model.dofs_of_kind(k) for k in (0, 1, 3)]
    np.testing.assert_allclose([F[d].sum() for d in tdofs], t * 0.05**2, rtol=1e-12, atol=1e-9)
    F2 = loads.face_load(model, model.fe.ties["tip"].nodes, traction=t)
    np.testing.assert_array_equal(F, F2)
    # a pressure pushes into the body: along -x on the tip face, resultant p A
    Fp = loads.face_load(model, "tip", pressure=1.0e6)
    np.testing.assert_allclose(Fp[tdofs[0]].sum(), -1.0e6 * 0.05**2, rtol=1e-12)
    # the static tip deflection of the traction's y part: Timoshenko beam to 2 % (coarse 2 x 2 section)
    U = StaticSolver(model, "cantilever").solve(loads.face_load(model, "tip", traction=[0.0, 1.0e5, 0.0]))
    P, I = 1.0e5 * 0.05**2, 0.05**4 / 12
    want = P / (3 * E * I) + P / (5 / 6 * G * 0.05**2)
    np.testing.assert_allclose(U[model.node("tip").dofs[1]], want, rtol=0.02)
    with pytest.raises(InputError, match="neither a set"):
        loads.face_load(model, "nowhere", pressure=1.0)


def test_modes_cli_on_a_solid_writes_json_png_vtu_and_sidecar(tmp_path, capsys):
    solid_bar(tmp_path)
    out, png, vtu = tmp_path / "m.json", tmp_path / "m.png", tmp_path / "m.vtu"
    assert main(["modes", str(tmp_path / "bar.toml"), "--bc", "cantilever", "--count", "2", "--json", str(out),
                 "--plot", str(png), "--vtu", str(vtu)]) == 0
    p = capsys.readouterr()
    d = json.loads(out.read_text())
    assert d["kinds"][:2] == ["bending", "bending"] and d["model"]["dim"] == 3
    assert d["interfaces"][0]["tie"] == "rigid" and d["interfaces"][0]["mesh_nodes"] == 21
    side = json.loads((tmp_path / "m.vtu.json").read_text())
    np.testing.assert_allclose(side["frequencies_hz"], d["frequencies_hz"], rtol=0)
    assert f"wrote VTU sidecar (field names, frequencies): {tmp_path / 'm.vtu.json'}" in p.out
    import meshio

    m = meshio.read(vtu)
    assert m.points.shape[1] == 3 and "mode_1" in m.point_data and m.point_data["mode_1"].shape[1] == 3
    assert png.stat().st_size > 10_000


def test_compare_takes_a_spatial_model(tmp_path, capsys, monkeypatch):
    # compare once refused spatial models; tests/test_compare_spatial.py checks its numbers
    monkeypatch.chdir(tmp_path)
    assert main(["compare", "space_frame", "--modesets", "C1,C2"]) == 0
    out = capsys.readouterr().out
    assert "space_frame: frame3d" in out and "Ritz bound holds" in out


@pytest.mark.parametrize("size", [0.01, 100.0])
def test_free_solid_modes_do_not_depend_on_the_unit_scale(size):
    """A 1 cm and a 100 m bar of one shape: f L is the same (elasticity has no length scale), and the
    shift of the eigen solve scales with the model (a fixed shift left the 1 cm bar's solve unconverged)."""
    from solid_meshes import box_bar

    from preprocess.mesh3d import solid_model_from_mesh

    ref = solid_model_from_mesh(box_bar("hexahedron20", 1.0, 0.05, 0.05, 20, 2, 2), E, NU, RHO)
    m = solid_model_from_mesh(box_bar("hexahedron20", size, size / 20, size / 20, 20, 2, 2), E, NU, RHO)
    f_ref = solve_modes(ref, "free", count=4).frequencies_hz
    np.testing.assert_allclose(solve_modes(m, "free", count=4).frequencies_hz * size, f_ref, rtol=1e-9)


@pytest.mark.parametrize("node, field, words", [
    ("a = { x = 0.5 }", "nodes.a.x", "2D mesh"),
    ("a = { plane = { point = [0, 0, 0], normal = [1, 0, 0] }, y = 0.3 }", "nodes.a.y", "2D mesh"),
    ("a = { set = 'root', box = { min = [0, 0, 0], max = [1, 1, 1] } }", "nodes.a", "exactly one of"),
    ("a = { box = { min = [1, 0, 0], max = [0, 1, 1] } }", "nodes.a.box.max", ">= min"),
    ("a = { plane = { point = [0, 0, 0], normal = [0, 0, 0] } }", "nodes.a.plane.normal", "non-zero"),
    ("a = { box = { min = [0.5, 0.025, 0.05], max = [0.5, 0.025, 0.05] } }", "nodes.a", "at least 3 points"),
    ("a = { box = { min = [0.0, 0.0, 0.05], max = [1.0, 0.0, 0.05] } }", "nodes.a", "on one line"),
    ("a = { box = { min = [2, 2, 2], max = [3, 3, 3] } }", "nodes.a.box", "selects no mesh point"),
])
def test_bad_nodes_of_a_3d_mesh_are_one_line_errors(tmp_path, node, field, words):
    with pytest.raises(InputError) as err:
        solid_bar(tmp_path, extra=node.replace("'", '"'))
    msg = str(err.value)
    assert f"{field} " in msg and words in msg and "\n" not in msg


@pytest.mark.parametrize("node, field, words", [
    ('"A" = 0.0', "nodes.A", "{ xyz = [x, y, z] }"),
    ('"A" = { xyz = [0.0, 0.0, 0.0], x = 0.3 }', "nodes.A.x", "planar beam axis"),
])
def test_bad_frame3d_nodes_are_one_line_errors(tmp_path, node, field, words):
    text = (DATA / "spatial_oblique_member.toml").read_text().replace('"A" = { xyz = [0.0, 0.0, 0.0] }', node)
    (tmp_path / "m.toml").write_text(text)
    with pytest.raises(InputError) as err:
        load_model(tmp_path / "m.toml")
    msg = str(err.value)
    assert f"{field} " in msg and words in msg and "\n" not in msg


def test_shipped_3d_bracket_in_plane_modes_match_the_plane_stress_bracket():
    """The shipped bracket3d (hexahedron20, 0.02 m thick) against the shipped plane-stress
    l_bracket (same in-plane geometry and material, quad9 fields): plane stress is the thin-plate
    limit of in-plane motion, and in-plane frequencies do not depend on the thickness. The solid
    is twice as coarse in-plane (12.5 mm bricks against 6.25 mm quads) and 0.4 legs' width thick:
    its in-plane modes lie 0.15-0.8 % above (measured), within 1 %. Modes are in-plane when their
    kinetic energy in z is below 1e-3."""
    m3, m2 = load_model("bracket3d"), load_model("l_bracket")
    md3, md2 = solve_modes(m3, "cantilever", count=10), solve_modes(m2, "cantilever", count=4)
    X = md3.shapes
    ez = (X * (m3.M @ X))[m3.dof_kind == 3].sum(axis=0)
    in_plane = md3.frequencies_hz[ez < 1e-3]
    assert in_plane.size == 4
    np.testing.assert_allclose(in_plane, md2.frequencies_hz, rtol=0.01)
    assert np.all(in_plane >= md2.frequencies_hz)  # the coarser solid is the stiffer one
    assert [t["tie"] for t in describe_ties(m3)] == ["rigid", "averaging"]


def test_modes_cli_custom_support_clamps_every_column_base(tmp_path, capsys):
    """--bc custom --hold: the space frame on its four clamped column bases (no rigid mode left), equal
    to the library's custom support; a hold of translations only leaves the rotations about the node."""
    from preprocess.supports import Support

    out = tmp_path / "m.json"
    argv = ["modes", "space_frame", "--bc", "custom", "--count", "4", "--json", str(out)]
    assert main(argv + [a for n in ("A1", "A2", "A3", "A4") for a in ("--hold", n)]) == 0
    d = json.loads(out.read_text())
    assert d["rigid_modes_removed"] == [] and d["support"]["kind"] == "custom"
    model = load_model("space_frame")
    sup = Support("custom", [(n, ("ux", "uy", "uz", "rx", "ry", "rz")) for n in ("A1", "A2", "A3", "A4")])
    np.testing.assert_allclose(d["frequencies_hz"], solve_modes(model, sup, count=4).frequencies_hz, rtol=1e-10)
    assert main(argv + ["--hold", "A1:ux,uy,uz"]) == 0
    assert len(json.loads(out.read_text())["rigid_modes_removed"]) == 3
    capsys.readouterr()
    assert main(argv + ["--hold", "A1:u"]) == 2
    assert "'u' is no DOF of a 3D model" in capsys.readouterr().err
