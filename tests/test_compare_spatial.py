"""`flexsid compare` on spatial models: the blade (frame3d) against closed forms of beam theory and
statics, the Ritz properties of its mode set, a deck-imported solid through the command line, and
a batch pipeline whose model is a deck."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main
from preprocess.model_file import load_model
from reducer.compare import compare
from reducer.loadcase import read_loadcase

DATA = Path(__file__).parent / "data" / "compare3d"

# data/models/blade3d.toml: E, rho, L, A, I_y (flap), I_z (lag), J, G = E / (2 (1 + nu)), I_p = I_y + I_z
E, RHO, L, A = 2.1e11, 7850.0, 1.0, 4.0e-4
IY, IZ, J = 3.3333333333e-9, 5.3333333333e-8, 1.124e-8
G, IP = E / 2.6, 3.3333333333e-9 + 5.3333333333e-8
# clamped-free Euler-Bernoulli beam: lambda_n L (Blevins, Formulas for Natural Frequency and Mode
# Shape, Table 8-1, case "clamped-free")
LAMBDA = np.array([1.87510407, 4.69409113, 7.85475744])


@pytest.fixture(scope="module")
def blade():
    m = load_model("blade3d")
    return compare(m, ["blade3d_tangent"], read_loadcase(DATA / "blade_tip.toml"))


def _bending(lam, EI):
    return lam**2 / (2 * np.pi * L**2) * np.sqrt(EI / (RHO * A))


def test_blade_fe_frequencies_against_beam_theory(blade):
    """The FE modes of the cantilever (the comparison's reference) against closed forms."""
    s = blade.sets[0]
    fe = np.asarray(s.spatial["fe_capture"]["fe_frequencies_hz"])
    flap, lag = _bending(LAMBDA, E * IY), _bending(LAMBDA[:2], E * IZ)
    torsion = np.sqrt(G * J / (RHO * IP)) / (4 * L)  # clamped-free shaft, first mode (a quarter wave)
    axial = np.sqrt(E / RHO) / (4 * L)  # clamped-free bar, first mode
    # cubic Hermite members (20 elements, consistent mass) converge as (lambda h)^4 from above:
    # the third flap mode (lambda h = 0.39) within 5e-5, the first within 1e-6
    for f in (flap[0], lag[0]):
        assert np.min(np.abs(fe / f - 1)) < 1e-6
    for f in (flap[1], flap[2], lag[1]):
        k = np.argmin(np.abs(fe - f))
        assert 0 <= fe[k] / f - 1 < 5e-5
    # linear torsion and axial elements with consistent mass: f_h / f - 1 = (k h)^2 / 24 + O(h^4),
    # k h = (pi / 2) / 20 (the quarter wave over 20 elements): 2.57e-4
    kh2 = (np.pi / 2 / 20) ** 2 / 24
    for f in (torsion, axial):
        k = np.argmin(np.abs(fe - f))
        assert abs((fe[k] / f - 1) / kh2 - 1) < 0.02


def test_blade_tangent_set_ritz_properties(blade):
    s = blade.sets[0]
    eig = np.array([t == "eigen" for t in s.mode_types])
    assert eig.sum() == 7  # 3 flap + 2 lag + 1 torsion + 1 axial eigenmodes
    # eigenmodes of the frame's support are exact Ritz vectors: errors at round-off, MAC 1
    rel = s.frequencies_hz[eig] / s.fe_frequencies_hz[eig] - 1
    assert np.all(np.abs(rel) < 1e-9)
    assert np.all(s.mac[eig] > 1 - 1e-9)
    # Poincare separation: the k-th Ritz frequency is at least the k-th FE one, for every k; the
    # static modes' Ritz values lie strictly above (the 6th: 331 Hz against the 6th FE mode, 287 Hz)
    fe = np.sort(s.spatial["fe_capture"]["fe_frequencies_hz"])
    fr = np.sort(s.frequencies_hz)
    assert np.all(fr >= fe[: fr.size] * (1 - 1e-9))
    assert s.spatial["ritz_bound"]["holds"] and s.spatial["ritz_bound"]["compared"] == fr.size
    assert fr[5] / fe[5] - 1 > 0.1
    # the captured FE modes are the partners of the eigenmodes: flap 1-3, lag 1-2, torsion, axial
    assert sorted(s.spatial["fe_capture"]["captured"]) == sorted(int(k) for k in s.fe_mode_index[eig])


def test_blade_fe_section_forces_against_statics(blade):
    """The exact FE section forces (element loads included) against the statics of the cantilever:
    beyond a cut at s, the tip force F = (100, 5, -2) N, the tip torque 3 N m about x and the
    weight rho A g (L - s) along -z at its middle."""
    ref = blade.reference[blade.sets[0].support]["section_forces_exact"]
    s = np.asarray(blade.x)
    w = RHO * A * 9.81  # N/m
    want = {"N": 100.0 + 0 * s, "Qy": 5.0 + 0 * s, "Qz": -2.0 - w * (L - s), "T": 3.0 + 0 * s,
            "My": 2.0 * (L - s) + w * (L - s) ** 2 / 2, "Mz": 5.0 * (L - s)}
    for k, v in want.items():
        assert np.max(np.abs(np.asarray(ref[k]) - v)) < 1e-8 * 100, k


def test_blade_tip_static_modes_make_the_tip_displacement_exact(blade):
    """Betti: with the static modes of unit tip forces and torques in the basis, the Ritz
    displacement and rotation at the tip are the FE ones for any load (here with the weight)."""
    st = blade.sets[0].static
    tip = st["nodes"]["tip"]
    for k in ("u", "v", "w", "theta_x", "theta_y", "theta_z"):
        assert abs(tip[k] - tip[f"fe_{k}"]) <= 1e-9 * max(abs(tip[f"fe_{k}"]), 1e-12)
    # while the distributed weight is only approximated: the shear at the root is off by a few N
    assert 0.5 < st["errors_vs_fe"]["Qz"]["max"] < 10
    assert st["errors_vs_fe"]["N"]["max"] < 1e-6 and st["errors_vs_fe"]["T"]["max"] < 1e-6


def test_spatial_compare_cli_on_a_deck_imported_solid(tmp_path, capsys):
    js, csv = tmp_path / "c.json", tmp_path / "c.csv"
    rc = main(["compare", str(DATA / "bar_deck.toml"), "--modesets", str(DATA / "bar_tangent.toml"),
               "--load", str(DATA / "bar_tip.toml"), "-o", str(js), "--csv", str(csv)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "bar_deck: solid3d" in out and "Ritz bound holds" in out
    data = json.loads(js.read_text())
    planar_keys = {"model", "model_file", "loadcase", "timing_s", "x", "reference", "reference_label", "sets",
                   "mac_between_sets"}
    assert planar_keys <= set(data)
    s = data["sets"][0]
    for k in ("name", "frame", "support", "nq", "shapes", "frequencies_hz", "fe_frequencies_hz", "fe_mode_index",
              "mac", "mode_types", "frequency_summary", "static", "fe_capture", "ritz_bound", "mac_kind",
              "mac_matrix"):
        assert k in s, k
    eq = data["loadcase"]["equilibrium"]
    assert eq["force_n"] == pytest.approx([0, 0, -1000]) and len(eq["moment_nm"]) == 3
    # the square bar's bending pairs are degenerate: the eigenspace MAC reads 1 for its exact modes
    eig = [i for i, t in enumerate(s["mode_types"]) if t == "eigen"]
    assert min(s["mac"][i] for i in eig) > 1 - 1e-8 and s["ritz_bound"]["holds"]
    st = s["static"]
    assert set(st["stress_points"]) == {"near_root", "middle"}
    # the FE tip deflection against beam theory: P L^3 / (3 E I) + P L / (k G A), k = 10 (1 + nu) /
    # (12 + 11 nu) (Cowper's shear coefficient of a square); within 2 % (the clamped face's
    # Poisson restraint and the averaging tie's load spreading, neither in beam theory)
    b, P, Lb, nu = 0.05, 1000.0, 0.5, 0.3
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    beam = P * Lb**3 / (3 * E * b**4 / 12) + P * Lb / (kappa * E / (2 * (1 + nu)) * b * b)
    assert abs(-st["nodes"]["tip"]["fe_w"] / beam - 1) < 0.02
    # loads only at the tip and the tip's static modes in the set: the Ritz solution is the FE one
    assert st["errors_vs_fe"]["sigma"]["max_rel"] < 1e-8
    assert (tmp_path / "c_stress_points.csv").read_text().startswith("point,component,fe_Pa,bar_tangent_Pa")
    assert csv.read_text().splitlines()[0] == "node,dof,fe,bar_tangent"


def test_spatial_plot_needs_no_load_case_but_csv_does(tmp_path):
    png = tmp_path / "f.png"
    assert main(["compare", "blade3d", "--modesets", "blade3d_tangent", "--plot", str(png), "-q"]) == 0
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    assert (img < 0.9).any(axis=2).mean() > 0.02  # ink: axes, markers, the MAC matrix
    assert (np.ptp(img, axis=2) > 0.25).mean() > 0.05  # colour: the MAC image (viridis) and the markers
    assert main(["compare", "blade3d", "--modesets", "blade3d_tangent", "--csv", str(tmp_path / "a.csv")]) == 2


def test_frame3d_csv_and_section_force_figure(tmp_path):
    csv, png = tmp_path / "b.csv", tmp_path / "b.png"
    assert main(["compare", "blade3d", "--modesets", "blade3d_tangent,blade3d_rotating", "--load",
                 str(DATA / "blade_tip.toml"), "--csv", str(csv), "--plot", str(png), "-q"]) == 0
    head = csv.read_text().splitlines()[0].split(",")
    assert head[:9] == ["x_m", "member", "s_m", "fe_N_N", "fe_Qy_N", "fe_Qz_N", "fe_T_Nm", "fe_My_Nm", "fe_Mz_Nm"]
    assert "blade3d_rotating_Mz_Nm" in head
    import matplotlib.image as mpimg

    ink = (mpimg.imread(tmp_path / "b_section_forces.png")[..., :3] < 0.9).any(axis=2)
    assert ink.mean() > 0.02


def test_spatial_load_case_refuses_planar_only_loads(tmp_path):
    from flexsid.errors import InputError

    p = tmp_path / "ll.toml"
    p.write_text('[[line_load]]\ndirection = "y"\nq0 = 1.0\n')
    with pytest.raises(InputError, match="line_load"):
        compare(load_model("blade3d"), ["blade3d_tangent"], read_loadcase(p))
    q = tmp_path / "fz.toml"
    q.write_text('[[node_force]]\nnode = "3"\nfz = 1.0\n')
    with pytest.raises(InputError, match="spatial"):
        read_loadcase(q).vector(load_model("paper_beam"))


@pytest.mark.slow
def test_batch_pipeline_with_a_deck_imported_model(tmp_path):
    from reducer.batch import run

    res = run(DATA / "deck_pipeline.toml", workers=1, output=tmp_path / "out")
    assert [r["status"] for r in res.rows] == ["done"] and res.failed == 0
    assert (tmp_path / "out" / "bar_deck_bar_tangent.sid.h5").is_file()
    # the SID's frequencies: the clamped bar's first bending pair (ccx 2.20: 166.9585 Hz, tests/data/ccx)
    f = json.loads((tmp_path / "out" / "manifest.json").read_text())["tasks"][0]["frequencies_hz"]
    assert abs(f[0] / 166.9585 - 1) < 1e-6
