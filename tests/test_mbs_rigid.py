"""Rigid bodies against closed forms: pendulum period, energy conservation, heavy top precession,
reactions at rest, constraint drift."""

import numpy as np
import pytest
from mbs_helpers import crossing_times, fixture_text, run_file, write_system

G = 9.81

PENDULUM = fixture_text("mbs_rigid_pendulum.toml")


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_small_amplitude_period():
    m, l, th0 = 2.0, 1.0, 0.01
    d, I = l / 2, m * l**2 / 3
    T0 = 2 * np.pi * np.sqrt(I / (m * G * d))
    T_ref = T0 * (1 + th0**2 / 16 + 11 * th0**4 / 3072)  # amplitude correction of the period
    p = write_system(PENDULUM, "pendulum")
    res = run_file(p, {"angle0": -np.pi / 2 + th0, "t_end": 6.0})["swing"]
    ts = res["time_series"]
    alpha = np.array(ts["columns"]["angle.alpha3"]) + np.pi / 2
    tc = crossing_times(ts["t"], alpha)
    T = np.mean(np.diff(tc))
    assert len(tc) >= 3
    assert abs(T / T_ref - 1) < 2e-6, (T, T_ref)


def _energy_drift(periods: int):
    # released from horizontal: swing of +-90 deg; a period of about 1.9 s. Samples every 0.05 s: one
    # lands within 0.025 s of the far extreme, where alpha'' is about 14.7 rad/s^2, so within 5e-3 rad
    p = write_system(PENDULUM.replace("output_step = 0.002", "output_step = 0.05"), "pendulum")
    res = run_file(p, {"angle0": 0.0, "t_end": 1.95 * periods, "rtol": 1e-11})["swing"]
    ts = res["time_series"]
    E = np.array(ts["columns"]["energy.total"])
    scale = 2.0 * G * 0.5  # m g d: the energy exchanged between kinetic and potential
    drift = np.abs(E - E[0]).max() / scale
    alpha = np.array(ts["columns"]["angle.alpha3"])
    assert alpha.min() < -np.pi + 1e-2  # it does swing to the other side
    assert drift < 1e-6, drift
    assert max(ts["constraint_violation"]) < 1e-9
    return drift


@pytest.mark.slow
def test_energy_drift_large_swing_100_periods():
    assert _energy_drift(100) < 1e-6


def test_energy_drift_large_swing_4_periods():
    assert _energy_drift(4) < 1e-7


TOP = fixture_text("mbs_rigid_top.toml")


def test_heavy_top_steady_precession():
    """A symmetric top on a spherical joint, started on steady precession: the rate of the
    precession against the gyroscope formula Omega (I3 w3 - I1 Omega cos th) = m g d."""
    m, d, I1c, I3 = 1.5, 0.1, 4.0e-3, 6.0e-3
    I1 = I1c + m * d * d  # about the fixed point
    th, s = 0.5, 200.0
    # steady precession: solve I1 cos th Om^2 - I3 w3 Om + m g d = 0 with w3 = s (spin component)
    w3 = s
    disc = (I3 * w3) ** 2 - 4 * I1 * np.cos(th) * m * G * d
    Om = (I3 * w3 - np.sqrt(disc)) / (2 * I1 * np.cos(th))  # slow precession
    Om_gyro = m * G * d / (I3 * w3)  # the fast-top approximation
    # initial angular velocity (inertial): Om about z plus the spin along the body axis
    axis = np.array([0.0, -np.sin(th), np.cos(th)])  # body z after rotation by th about x
    w = Om * np.array([0.0, 0.0, 1.0]) + (w3 - Om * np.cos(th)) * axis
    text = TOP.replace('angular_velocity = [0.0, 0.0, 0.0]', f'angular_velocity = [{float(w[0])!r}, {float(w[1])!r}, {float(w[2])!r}]')
    text = text.replace('com = [0.0, 0.0, 0.1]', 'com = [0.0, 0.0, 0.1]\npoints = { c = [0.0, 0.0, 0.1] }')
    p = write_system(text, "top")
    res = run_file(p)["spin"]
    ts = res["time_series"]
    cx, cy, cz = (np.array(ts["columns"][f"com.{c}"]) for c in "xyz")
    phi = np.unwrap(np.arctan2(cy, cx))
    rate = np.polyfit(ts["t"], phi, 1)[0]
    assert abs(rate / Om - 1) < 1e-6, (rate, Om)
    assert abs(rate / Om_gyro - 1) < 0.03  # the fast-top approximation is close
    # steady: the tilt stays constant (no nutation)
    assert np.ptp(cz) < 1e-6 * d
    assert max(ts["constraint_violation"]) < 1e-9


def test_reactions_of_hanging_pendulum_and_drift():
    p = write_system(PENDULUM.replace('type = "dynamic"', 'type = "static"').replace("t_end = \"$t_end\"\n", "")
                     .replace("output_step = 0.002\nmethod = \"DOP853\"\nrtol = \"$rtol\"\natol = \"$rtol\"\n", ""),
                     "pendulum")
    res = run_file(p)["swing"]
    rx = res["final"]["reactions"]["pivot"]
    # on the ground: the rod's weight, downwards; on the rod (body axes, x down the rod): up
    assert np.allclose(rx["i"]["F_inertial"], [0.0, -2.0 * G, 0.0], rtol=0, atol=1e-12 * 2 * G)
    assert np.allclose(rx["j"]["F"], [-2.0 * G, 0.0, 0.0], rtol=0, atol=1e-12 * 2 * G)
    assert np.allclose(rx["j"]["L"], 0.0, atol=1e-12)
    assert res["final"]["bodies"]["rod"]["alpha3"] == pytest.approx(-np.pi / 2, abs=1e-12)


DOUBLE = fixture_text("mbs_rigid_double.toml")


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_constraint_drift_spatial_triple_pendulum():
    """A chaotic spatial chain (revolute + two spherical joints, out-of-plane start): the raw
    integrator state stays on the constraints at the projection tolerance over the whole run."""
    text = DOUBLE.replace('angle = 0.3\n', 'angle = 0.3\npoints = { tip = [1.0, 0.0, 0.0] }\n', 1)
    text = text.replace('end = { position = [0.0, 0.0, 0.0] }', 'end = { position = [0.0, 0.0, 0.0] }\ntip = { position = [1.0, 0.0, 0.0] }')
    p = write_system(text, "triple")
    res = run_file(p)["chaos"]
    ts = res["time_series"]
    viol = np.array(ts["constraint_violation"])
    assert viol.max() < 1e-9  # projection tolerance 0.1 atol = 1e-9
    E = np.array(ts["columns"]["energy.total"])
    assert np.abs(E - E[0]).max() < 1e-5 * 10.0
    zc = np.array([res["final"]["bodies"]["c"]["position"][2]])
    assert np.abs(zc).max() > 1e-3  # it did leave the plane
