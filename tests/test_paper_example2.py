"""The paper's second example, the slider crank (flexsid paper example2): Table 3, configuration I.

Acceptance tolerances of this test: 5 mm, 10 mrad, 0.5 N m. Models A, B, C and D reproduce every entry of Table 3
within 0.5 mm / 0.6 mrad / 0.06 N m, ref within 2 mm / 4 mrad / 0.2 N m, with two entries tested against
what their explanation in docs/example2.md predicts instead of the printed number (not tuned): C's
alpha3 at node 4,2 has the wrong sign in Table 3 (a print slip: the magnitude matches), and ref's theta3
at node 2,1 is the crank tip's rotation relative to crank2's root node frame (the tangent at the bracket),
not relative to crank2's chord frame.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flexsid.paper import example2 as ex

PV = ex.paper_values()
T3 = PV["table3_configuration_I"]
TOL = {"m": 5e-3, "rad": 10e-3, "N m": 0.5}
# entries whose explanation predicts another value than the printed one: (model, key) -> predicted value
PREDICTED = {("C", "alpha3_node4_2"): lambda c: -c.values["alpha3_node4_2"],  # sign slip of the table
             ("ref", "theta3_node2_1"): lambda c: c.extra["theta3_node2_1_vs_crank_bracket"]}

_cache: dict = {}


def case(model, config="I", node_rotation=None, **params):
    key = (model, config, node_rotation, repr(sorted(params.items())))
    if key not in _cache:
        _cache[key] = ex.run_case(model, config, params, node_rotation=node_rotation)
    return _cache[key]


def _check(model):
    c = case(model)
    bad = []
    for r in ex.comparison(c, PV):
        tol = TOL[r["unit"]]
        got = PREDICTED.get((model, r["key"]), lambda c: r["computed"])(c)
        if not abs(got - r["paper"]) <= tol:
            bad.append(f"{r['key']}: computed {got:.4f}, paper {r['paper']}, tolerance {tol}")
    assert not bad, f"model {model}: " + "; ".join(bad)


def test_model_A_configuration_I_table3():
    _check("A")
    assert not [k for k in PREDICTED if k[0] in "ABD"]


@pytest.mark.parametrize("model", ["B", "C", "D", "ref"])
def test_models_B_C_D_ref_configuration_I_table3(model):
    _check(model)


def test_A_linear_node_angles_and_drive_torque():
    c = case("A")
    v, e = c.values, c.extra
    # tangent frame of the crank held at beta = 0 by the drive: alpha3 = theta3 at the crank tip
    assert abs(e["body_alpha3"]["crank"]) < 1e-9
    assert v["alpha3_node2_1"] == pytest.approx(v["theta3_node2_1"], abs=1e-9)
    # simply-supported mode: antisymmetric end rotations, no rotation at the midpoint
    assert v["theta3_node5_2"] == pytest.approx(-v["theta3_node3_2"], rel=1e-6)
    assert v["alpha3_node4_2"] == pytest.approx(e["body_alpha3"]["coupler"], abs=1e-6)
    # the solver's node frame exp(theta~) R_body: its angle is the body angle + theta exactly
    for tag in ("node2_1", "node3_2", "node4_2", "node5_2"):
        assert v[f"alpha3_{tag}"] == pytest.approx(e[f"alpha3_{tag}_body_plus_theta"], abs=1e-12)


def test_printed_values_that_differ_are_explained():
    # C, node 4,2: the computed magnitude matches the table, the sign is the other one
    c = case("C")
    assert c.values["alpha3_node4_2"] == pytest.approx(-T3["C"]["alpha3_node4_2"], abs=1e-3)
    # ref, node 2,1: relative to crank2's chord -0.024 rad, relative to its root node frame the paper's -0.074
    r = case("ref")
    assert abs(r.values["theta3_node2_1"] - T3["ref"]["theta3_node2_1"]) > 0.04
    assert r.extra["theta3_node2_1_vs_crank_bracket"] == pytest.approx(T3["ref"]["theta3_node2_1"], abs=2e-3)


def test_linear_node_rotation_is_what_the_old_deviations_were():
    # node_rotation = "linear" (the Taylor AP0 + AP1 q, angle atan(theta)) puts model B 13-14 mrad off at
    # the coupler ends: the deviations of the earlier implementation
    c = case("B", node_rotation="linear")
    p = T3["B"]
    assert c.values["alpha3_node5_2"] - p["alpha3_node5_2"] < -0.010
    assert abs(case("B").values["alpha3_node5_2"] - p["alpha3_node5_2"]) < 1e-3


def test_rigid_limit_of_the_drive_torque():
    # E x 1e6: the root moment of a rigid crank carrying its weight and half the coupler's
    c = case("A", youngs_modulus=7.0e16)
    g, m1, m2 = 9.81, 0.6 * 6e-4 * 8400.0, 2.0 * 6e-4 * 8400.0
    expect = -(m1 * g * 0.3 + 0.5 * m2 * g * 0.6)
    assert c.values["Lb_node1_1"] == pytest.approx(expect, rel=1e-5)
    assert c.values["rho1_node6_3"] == pytest.approx(2.6, abs=1e-6)
    assert abs(c.values["theta3_node5_2"]) < 1e-5


def test_configuration_II_closes_the_loop():
    c = case("A", "II")
    v = c.values
    assert c.params["crank_angle"] == 1.0
    assert abs(c.extra["body_alpha3"]["crank"] - 1.0) < 1e-9
    # the crank tip lifted, below its rigid position (the crank sags), the slider moved in from 2.6 m
    assert 0.40 < v["rho2_node2_1"] < 0.6 * math.sin(1.0)
    assert 2.2 < v["rho1_node6_3"] < 2.5
    with pytest.raises(Exception, match="crank_angle"):
        ex.run_case("A", "II", {"crank_angle": 0.5})


def test_cli_json(tmp_path):
    from flexsid.cli import main

    out = tmp_path / "a.json"
    assert main(["paper", "example2", "--model", "A", "--config", "I", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert list(d) == list(ex.KEYS)
    assert d["Lb_node1_1"] == pytest.approx(T3["A"]["Lb_node1_1"], abs=0.5)
    # the SIDs are cached outside the data folder
    assert not list(ex.example_dir().rglob("*.h5"))


def test_cli_errors(capsys):
    from flexsid.cli import main

    assert main(["paper", "example2", "--model", "A", "--config", "I", "--param", "spring_stiffness=1"]) == 2
    assert main(["paper", "example2", "--model", "C7", "--config", "I"]) == 2
    assert "example2" in capsys.readouterr().err


def test_coupler_length_reaches_the_sids_and_the_guide():
    # rigid limit (E x 1e6) with a 2.2 m coupler: the slider at crank + coupler length, the drive torque of
    # the rigid crank and half the (heavier) coupler
    c = case("A", youngs_modulus=7.0e16, coupler_length=2.2)
    assert c.values["rho1_node6_3"] == pytest.approx(2.8, abs=1e-6)
    g, m1, m2 = 9.81, 0.6 * 6e-4 * 8400.0, 2.2 * 6e-4 * 8400.0
    assert c.values["Lb_node1_1"] == pytest.approx(-(m1 * g * 0.3 + 0.5 * m2 * g * 0.6), rel=1e-5)
    with pytest.raises(Exception, match="coupler_length"):
        ex.run_case("A", "I", {"coupler_length": 0.5})


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_motion_of_a_nearly_rigid_mechanism_against_closed_forms():
    """One crank revolution (spin-up in 2 s to 0.2 rad/s) with dry friction, beams 1000x stiffer: the slider
    follows the rigid slider-crank x = l1 cos b + sqrt(l2^2 - l1^2 sin^2 b) to the residual sag (0.1 mm); the
    driving torque is the quasi-static virtual-work torque (m1 + m2) g l1 cos(b) / 2 - f dx/db, f the friction
    force, within 0.5 N m (the inertia torques of the slow motion are below that); the friction force is
    nu |N| against the sliding velocity wherever |v| > 10 v_eps."""
    m = ex.run_motion("A", {"youngs_modulus": 7.0e13, "motion_step": 0.1})
    s = {k: np.asarray(v) for k, v in m.series.items()}
    b, l1, l2 = s["crank_angle"], 0.6, 2.0
    assert b[-1] == pytest.approx(2 * np.pi, abs=1e-9)
    root = np.sqrt(l2**2 - (l1 * np.sin(b)) ** 2)
    assert np.abs(s["slider_x"] - (l1 * np.cos(b) + root)).max() < 2e-4
    g, m1, m2 = 9.81, l1 * 6e-4 * 8400.0, l2 * 6e-4 * 8400.0
    dxdb = -l1 * np.sin(b) - l1**2 * np.sin(b) * np.cos(b) / root
    mu = 0.5 * (m1 + m2) * g * l1 * np.cos(b) - s["friction_force"] * dxdb
    assert np.abs(s["drive_torque"] - mu).max() < 0.5
    fast = np.abs(s["slider_velocity"]) > 1e-2
    assert fast.sum() > len(b) / 2
    assert np.abs(np.abs(s["friction_force"][fast]) / (0.05 * s["normal_force"][fast]) - 1).max() < 0.01
    assert np.all(np.sign(s["friction_force"][fast]) == -np.sign(s["slider_velocity"][fast]))


def test_motion_cli_writes_csv_json_png(tmp_path):
    from flexsid.cli import main

    out = tmp_path / "m.csv"
    js = tmp_path / "m.json"
    png = tmp_path / "m.png"
    assert main(["paper", "example2", "--model", "A", "--config", "motion", "--param", "youngs_modulus=7e13",
                 "--param", "motion_step=0.2", "--param", "crank_speed=2.0", "--param", "motion_ramp=0.5",
                 "--csv", str(out), "--json", str(js), "--plot", str(png)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == list(ex.MOTION_COLUMNS)
    assert len(lines) > 20
    d = json.loads(js.read_text())
    assert set(d["series"]) == set(ex.MOTION_COLUMNS)
    assert png.stat().st_size > 10_000
    assert main(["paper", "example2", "--model", "A", "--config", "I", "--csv", str(out)]) == 2


@pytest.mark.slow
def test_ref_motion_does_not_depend_on_the_friction_regularisation():
    """ref over one revolution with v_eps = 1e-3 and 1e-4 m/s: the slider position within 2 mm, the driving
    and bending torques within 1 % of their largest value, the friction force away from the reversals within 0.1 N;
    the friction force changes sign only where the sliding velocity does (no chattering)."""
    a = ex.run_motion("ref", {"friction_velocity_scale": 1e-3})
    b = ex.run_motion("ref", {"friction_velocity_scale": 1e-4})
    sa = {k: np.asarray(v) for k, v in a.series.items()}
    sb = {k: np.asarray(v) for k, v in b.series.items()}
    assert np.abs(sa["slider_x"] - sb["slider_x"]).max() < 2e-3
    for k in ("drive_torque", "Lb_node1_1", "Lb_node4_2"):  # measured: 0.5 % of the largest value
        assert np.abs(sa[k] - sb[k]).max() < 0.01 * np.abs(sa[k]).max(), k
    fast = np.abs(sa["slider_velocity"]) > 1e-2
    assert np.abs(sa["friction_force"] - sb["friction_force"])[fast].max() < 0.1
    for s in (sa, sb):
        flips = np.flatnonzero(np.sign(s["friction_force"][1:]) != np.sign(s["friction_force"][:-1]))
        vflips = np.flatnonzero(np.sign(s["slider_velocity"][1:]) != np.sign(s["slider_velocity"][:-1]))
        assert len(flips) == len(vflips) <= 4
        assert np.all(np.abs(flips - vflips) <= 1)
    # ref stays in the range of the linearised equations during the motion: |theta| is not in the series,
    # but the coupler's midpoint torque stays near its static value
    assert 15.0 < sa["Lb_node4_2"].min() and sa["Lb_node4_2"].max() < 30.0


@pytest.mark.slow
def test_model_A_reactions_feed_energy_through_the_stiffening_terms():
    # docs/example2.md: the reactions do positive work through Gf - G, more than the damping takes out
    w = ex.reaction_work("A", 6.0)
    assert w["reaction_work"] > 5.0 * w["damping_work"] > 0.0
