"""Mode-set comparison: the paper's section 2.4 statements pinned with numbers, closed forms of a
tensioned beam, and equilibrium of the FE reference."""

import json

import numpy as np
import pytest

from flexsid.cli import main
from preprocess.model_file import load_model
from reducer.compare import compare
from reducer.loadcase import read_loadcase

ALL = ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "T2", "T7", "B2", "B7", "B8"]


@pytest.fixture(scope="module")
def config2():
    m = load_model("paper_beam")
    return compare(m, ALL, read_loadcase("paper_config2"))


def by(comp, name):
    return next(s for s in comp.sets if s.name == name).static


def test_eigenfunction_sets_force_boundary_values_to_zero(config2):
    # simply supported eigenfunctions: w1'(l) = 0 (axially free at l), w2'' = 0 at both ends
    for name in ("C1", "C2", "C3"):
        st = by(config2, name)
        assert abs(st["Fn"][-1]) < 0.3  # -> 0 as h -> 0; the FE eigenmodes carry O(h^2)
        assert abs(st["Lb"][0]) < 0.01 and abs(st["Lb"][-1]) < 0.05
        assert abs(st["boundary"]["Lb_l"] + 11.44) < 1e-9 and abs(st["boundary"]["Fn_l"] - 58.7237) < 1e-3


def test_c3_oscillates_near_the_free_moment_end(config2):
    x = config2.x
    st = by(config2, "C3")
    near = (x > 1.5) & (x < 2.0)
    err = st["Lb"][near] - st["fe_Lb"][near]
    # Gibbs-like: the error changes sign several times and peaks near x = l
    assert np.sum(np.diff(np.sign(err[np.abs(err) > 0.05])) != 0) >= 2
    far = x < 1.0
    assert np.max(np.abs(err)) > 5 * np.max(np.abs(st["Lb"][far] - st["fe_Lb"][far]))


def test_static_modes_alone_are_poor_and_quasi_comparison_sets_converge(config2):
    e = {s.name: s.static["errors_vs_fe"] for s in config2.sets}
    assert e["C5"]["Fn"]["l2"] > 20 and e["C5"]["Lb"]["l2"] > 1.0  # C5 alone is poor
    assert e["C6"]["Lb"]["l2"] < 0.25 * e["C2"]["Lb"]["l2"]
    assert e["C7"]["Lb"]["l2"] < 0.03 and e["C7"]["Fn"]["l2"] < 2.0
    assert e["B8"]["Fn"]["l2"] < 1e-6  # B8 spans the normal force exactly
    c7 = by(config2, "C7")
    assert abs(c7["Lb"][-1] / -11.44 - 1) < 0.02  # C7's L_b(l) within 2 % of the bracket torque
    assert abs(by(config2, "C2")["Lb"][-1]) < 1e-2  # C2's equal to 0


def test_b7_only_equal_normal_forces_at_both_ends(config2):
    b7, b8 = by(config2, "B7"), by(config2, "B8")
    assert abs(b7["Fn"][0] - b7["Fn"][-1]) < 0.5 and abs(b7["Fn"][0] - 157.38) > 40
    assert abs(b8["Fn"][0] - 157.38) < 0.5 and abs(b8["Fn"][-1] - 58.72) < 0.5
    b2 = by(config2, "B2")
    assert abs(b2["Fn"][0]) < 0.5 and abs(b2["Fn"][-1]) < 0.5  # free-free modes: F_n = 0 at both ends


def test_tangent_models_err_more_at_x0(config2):
    for t, c in (("T2", "C2"), ("T7", "C7")):
        assert abs(by(config2, t)["Lb"][0]) > 10 * max(abs(by(config2, c)["Lb"][0]), 1e-3)
        assert by(config2, t)["errors_vs_fe"]["Lb"]["l2"] > by(config2, c)["errors_vs_fe"]["Lb"]["l2"]


def test_config2_internal_forces_against_eq11(config2):
    """The FE reference of the shipped configuration-II load case against the paper's eq. (11)."""
    ref = config2.reference[next(s.support for s in config2.sets if s.name == "C7")]
    xn, Fn, Lb = ref["nodal_x"], ref["nodal_Fn"], ref["nodal_Lb"]
    at = lambda a, x: float(np.interp(x, xn, a))  # noqa: E731
    # the paper's ref uses 10 linear axial elements: its F_n are element means (0.2 m elements)
    mean_first = np.mean([at(Fn, x) for x in np.linspace(0, 0.2, 41)])
    mean_last = np.mean([at(Fn, x) for x in np.linspace(1.8, 2.0, 41)])
    assert abs(mean_first - 152.8) < 1.0 and abs(mean_last - 63.8) < 1.0
    assert abs(at(Fn, 1.0) - 108.3) < 1.0
    assert abs(at(Lb, 0.0)) < 1e-6
    assert abs(at(Lb, 1.0) - (-2.47)) < 0.1  # stress stiffening: -7.40 N m without the tension
    assert abs(at(Lb, 2.0) - (-11.44)) < 1e-6


def test_tensioned_simply_supported_beam_end_torque_closed_form():
    """SS beam, constant tension T, torque M0 at x = l: L_b(x) = M0 sinh(kx) / sinh(kl), k^2 = T/EI."""
    import tempfile
    from pathlib import Path

    m = load_model("paper_beam")
    EI = 7e10 * 4.5e-10
    T, M0 = 100.0, -5.0
    d = Path(tempfile.mkdtemp())
    (d / "lc.toml").write_text(f"""
[[node_torque]]
node = "3"
mz = {M0}
[prestress]
normal_force = [{T}, 0.0]
""")
    comp = compare(m, ["C7"], read_loadcase(d / "lc.toml"))
    ref = comp.reference[comp.sets[0].support]
    k = np.sqrt(T / EI)
    xn = ref["nodal_x"]
    exact = M0 * np.sinh(k * xn) / np.sinh(k * 2.0)
    assert np.max(np.abs(ref["nodal_Lb"] - exact)) < 2e-4 * abs(M0)  # FE, 40 elements
    # the FE solution reproduces the applied boundary loads (eq. 7) to round-off
    ee = ref["element_ends"]
    assert abs(ee["Lb_l"] - M0) < 1e-9 * abs(M0) and abs(ee["Lb_0"]) < 1e-9 * abs(M0)
    # without tension the moment would be linear: the closed form is far from it
    assert np.max(np.abs(exact - M0 * xn / 2.0)) > 0.3 * abs(M0)
    # the Ritz solution of C7 (one static torque mode computed without tension) gets close
    st = comp.sets[0].static
    assert np.max(np.abs(st["Lb"] - M0 * np.sinh(k * comp.x) / np.sinh(k * 2.0))) < 0.1 * abs(M0)


def test_fe_reference_balances_config2_loads(config2):
    for ref in config2.reference.values():
        ee, bv = ref["element_ends"], ref["boundary"]
        for key in ("Fn_0", "Fn_l", "Lb_0", "Lb_l"):
            assert abs(ee[key] - bv[key]) < 1e-6 * 160


def test_frequencies_and_mac(config2):
    c2 = next(s for s in config2.sets if s.name == "C2")
    assert np.allclose(c2.frequencies_hz, c2.fe_frequencies_hz, rtol=1e-9)  # eigenmodes are exact Ritz vectors
    assert np.all(c2.mac > 1 - 1e-9)
    c5 = next(s for s in config2.sets if s.name == "C5")
    assert c5.frequencies_hz[0] > c5.fe_frequencies_hz[0]  # Ritz bound from above
    M = config2.mac_between("C2", "C7")
    assert M.shape == (6, 8) and np.all(M <= 1 + 1e-12)


def test_compare_cli_outputs(tmp_path, capsys):
    js, png, csv = tmp_path / "c.json", tmp_path / "c.png", tmp_path / "c.csv"
    rc = main(["compare", "paper_beam", "--modesets", "C1,C7,B8", "--load", "paper_config2",
               "--json", str(js), "--plot", str(png), "--csv", str(csv)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "C7" in out and "boundary values implied by the loads" in out
    data = json.loads(js.read_text())
    assert [s["name"] for s in data["sets"]] == ["C1", "C7", "B8"]
    assert "C1|C7" in data["mac_between_sets"]
    assert png.read_bytes()[:4] == b"\x89PNG"
    header = csv.read_text().splitlines()[0]
    assert header.startswith("x_m,fe_Fn_N,fe_Lb_Nm,C1_Fn_N")


def test_compare_2d_model_section_cuts():
    m = load_model("paper_beam_2d")
    comp = compare(m, ["C7"], read_loadcase("paper_config2"))
    st = comp.sets[0].static
    # the 2D chord-frame Ritz internal forces agree with the 1D ones
    m1 = load_model("paper_beam")
    c1 = compare(m1, ["C7"], read_loadcase("paper_config2")).sets[0].static
    x2, x1 = comp.x, compare(m1, ["C7"], read_loadcase("paper_config2")).x
    assert abs(np.interp(1.0, x2, st["Lb"]) - np.interp(1.0, x1, c1["Lb"])) < 0.05
    assert abs(np.interp(2.0, x2, st["fe_Lb"]) + 11.44) < 0.05
