"""Flexible bodies from real SID files (made by the reducer) against independent values."""

import json

import numpy as np
import pytest
from mbs_helpers import crossing_times, fixture_text, run_file, sid_file, write_system

G = 9.81
BEAM_MASS = 2.0 * 6.0e-4 * 8400.0  # paper beam: L A rho = 10.08 kg

CANTILEVER = fixture_text("mbs_flexible_cantilever.toml")


BENDING3 = fixture_text("modeset_tangent_bending3.toml")


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_cantilever_free_vibration_at_first_sid_frequency():
    sid = sid_file(BENDING3)
    from flexsid.sid import read_sid_hdf5

    s = read_sid_hdf5(sid)
    kinds = s.mode_kinds
    k = kinds.index("bending")  # the first bending column
    f_sid = s.frequencies_hz[k]
    p = write_system(CANTILEVER, "cantilever")
    res = run_file(p, {"sid": str(sid)})
    # static tip deflection under 0.5 N against the closed form F L^3 / (3 EI)
    tip = res["loaded"]["final"]["outputs"]["tip"]
    assert tip[1] == pytest.approx(-0.5 * 2.0**3 / (3 * 7e10 * 4.5e-10), rel=2e-3)
    ts = res["release"]["time_series"]
    qk = np.array(ts["columns"][f"q.q{k + 1}"])
    tc = crossing_times(ts["t"], qk)
    f = 1.0 / np.mean(np.diff(tc))
    assert abs(f / f_sid - 1) < 1e-3, (f, f_sid)
    # the tip oscillates about the undeformed position at that frequency too
    ty = np.array(ts["columns"]["tip.y"])
    tct = crossing_times(ts["t"], -ty)
    assert abs(1.0 / np.mean(np.diff(tct)) / f_sid - 1) < 1e-2


HANGING = fixture_text("mbs_flexible_hanging.toml")


@pytest.mark.parametrize("modeset", ["C7", "T7"])
def test_hanging_beam_with_tip_mass_hand_statics(modeset):
    """A beam hanging from a pin under its weight and a tip mass: the reactions of hand statics
    (pin: total weight, no torque; bracket: the tip weight) to round-off, in body axes."""
    sid = sid_file(modeset)
    p = write_system(HANGING, "hanging")
    mt = 3.0
    res = run_file(p, {"sid": str(sid)})["hanging"]
    out = res["final"]["outputs"]
    W = (BEAM_MASS + mt) * G
    pin_beam = out["pin"]["j"]  # on the beam at node 1, beam axes (x down along the beam)
    assert pin_beam["F"][0] == pytest.approx(-W, rel=1e-12)
    assert abs(pin_beam["F"][1]) < 1e-10 * W and abs(pin_beam["L"][2]) < 1e-10 * W
    on_ground = out["pin"]["i"]["F_inertial"]
    assert on_ground[1] == pytest.approx(-W, rel=1e-12)
    tip = out["bracket"]["i"]  # on the beam at node 3: the weight pulls down the beam axis
    assert tip["F"][0] == pytest.approx(mt * G, rel=1e-12)
    assert abs(tip["F"][1]) < 1e-10 * W and abs(tip["L"][2]) < 1e-10 * W
    # sum of forces on the system: ground reaction on the structure + weights = 0
    total = np.array(out["pin"]["j"]["F_inertial"]) + np.array([0.0, -W, 0.0])
    assert np.abs(total).max() < 1e-9 * W
    # normal force from the modal stresses: N(0) near the total weight, N(l) near the tip weight
    fo = out["forces"]
    assert fo["F_n"][0] == pytest.approx(W, rel=0.1)
    if modeset == "C7":  # static modes for a tip force: exact boundary values
        assert fo["F_n"][-1] == pytest.approx(mt * G, rel=0.05)


EXAMPLE1 = "data/systems/paper_example1.toml"


def _paper():
    from pathlib import Path

    ref = Path(__file__).resolve().parents[2] / "shared" / "reference" / "paper_values.json"
    if not ref.is_file():
        ref = Path(__file__).resolve().parents[1] / "data" / "paper" / "paper_values.json"
    return json.loads(ref.read_text())["example1_rotating_beam"]


def test_paper_example1_configuration_I_C1_and_reaction_balance():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sid = sid_file("C1")
    res = run_file(root / EXAMPLE1, {"sid_file": str(sid)}, analysis="configuration_I")["configuration_I"]
    out = res["final"]["outputs"]
    tab = _paper()["table1"]["configuration_I"]["C1"]
    n2, n3 = out["nodes"]["beam.2"], out["nodes"]["beam.3"]
    got = {"rho1_node2": n2[0] * 1e3, "rho2_node2": n2[1] * 1e3, "rho1_node3": n3[0] * 1e3, "rho2_node3": n3[1] * 1e3,
           "alpha3_node1": out["alpha_node1"]["alpha3"] * 1e3, "alpha3_node3": out["alpha_node3"]["alpha3"] * 1e3}
    for key, val in got.items():
        assert abs(val - tab[key]) < 5.0, (key, val, tab[key])  # mm and mrad
    loads = _paper()["node_loads"]["eq8_C1_configuration_I"]
    assert out["reaction_A"]["j"]["F"][0] == pytest.approx(loads["F1_node1"], abs=0.5)
    assert out["reaction_B"]["i"]["F"][0] == pytest.approx(loads["F1_node3"], abs=0.5)
    assert out["reaction_B"]["i"]["L"][2] == pytest.approx(loads["L3_node3"], abs=0.5)
    # equilibrium of the whole structure: ground reactions + spring + weights balance, moments about A
    rx = res["final"]["reactions"]
    FA = -np.array(rx["A"]["i"]["F_inertial"])  # the ground's force on the beam
    spring_on_body = np.zeros(3)
    p_body2 = np.array(res["final"]["bodies"]["body2"]["position"])
    import mbs.rotations as rot

    R2 = rot.matrix_from_rotvec(res["final"]["bodies"]["body2"]["rotation_vector"])
    C = p_body2 + R2 @ np.array([0.4, 0.0, 0.0])
    D = np.array([2.0, 0.0, 0.0])
    e = (C - D) / np.linalg.norm(C - D)
    spring_on_body = -300.0 * (np.linalg.norm(C - D) - 0.1) * e
    W = np.array([0.0, -(BEAM_MASS + 6.0) * G, 0.0])
    total = FA + spring_on_body + W
    scale = np.abs(W).max()
    assert np.abs(total).max() < 1e-9 * scale
    # body 2 alone: bracket reaction + spring + weight, forces and moments about B balance
    rB = rx["B"]["j"]
    FB, LB, pB = (np.array(rB[k]) for k in ("F_inertial", "L_inertial", "point_inertial"))
    com2 = p_body2 + R2 @ np.array([0.2, 0.0, 0.0])
    W2 = np.array([0.0, -6.0 * G, 0.0])
    Fsum = FB + spring_on_body + W2
    Msum = LB + np.cross(C - pB, spring_on_body) + np.cross(com2 - pB, W2)
    assert np.abs(Fsum).max() < 1e-9 * 6.0 * G
    assert np.abs(Msum).max() < 1e-9 * 6.0 * G * 0.4


TIP_TORQUE = fixture_text("mbs_flexible_tip_torque.toml")

BRACKET_TORQUE = fixture_text("mbs_flexible_bracket_torque.toml")


@pytest.mark.parametrize("node_rotation", ["exponential", "linear"])
def test_torque_through_a_bracket_at_a_deformed_node(node_rotation):
    """A cantilever (tip-torque static mode: exact for an end moment) bent by a moment M applied to a
    rigid lever bracketed at its tip: theta(l) = M l / EI by hand statics, here 0.25 rad.

    The exponential node frame passes the lever's torque to theta with psi0^T L exactly, and the lever
    turns by theta. The linear Taylor frame (I + theta~, axes of length sqrt(1 + theta^2)) passes
    M / (1 + theta^2), so theta (1 + theta^2) = M l / EI and the lever turns by atan(theta)."""
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    sid = sid_file(TIP_TORQUE)
    EI = 7.0e10 * 4.5e-10
    M = 0.25 * EI / 2.0
    doc = load_system_file(write_system(BRACKET_TORQUE, "bracket_torque"), {"sid": str(sid), "moment": M},
                           node_rotation=node_rotation)
    out = run_analyses(doc, progress=False).analyses["loaded"].record["final"]["outputs"]
    th = out["tip"]["theta"][2]
    if node_rotation == "exponential":
        assert th == pytest.approx(0.25, rel=1e-9)
        assert out["lever"]["alpha3"] == pytest.approx(th, rel=1e-12)
    else:
        assert th * (1.0 + th**2) == pytest.approx(0.25, rel=1e-9)
        assert out["lever"]["alpha3"] == pytest.approx(np.arctan(th), rel=1e-12)
