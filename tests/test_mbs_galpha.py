"""The generalized-alpha integrator (mbs.integrator_galpha) against closed forms and a reference run.

- small-amplitude pendulum period: the undamped scheme (rho = 1) has the relative period error
  (omega h)^2 / 12 of the trapezoidal rule; measured at two steps, it must be that size and fall by 4
  when h halves (second order);
- energy of an undamped large swing: bounded, no drift;
- flexible cantilever (SID): free vibration at the SID's first frequency (0.1 %);
- step control: a large swing against the DOP853 run at rtol 1e-11;
- positions on the constraints at every sample; bad settings are errors naming the field.
"""

import numpy as np
import pytest

from mbs_helpers import crossing_times, fixture_text, run_file, sid_file, write_system

PENDULUM = fixture_text("mbs_rigid_pendulum.toml")
CANTILEVER = fixture_text("mbs_flexible_cantilever.toml")
BENDING3 = fixture_text("modeset_tangent_bending3.toml")

G = 9.81


def _galpha(text: str, **fields) -> str:
    """The system text with its dynamic analysis switched to generalized-alpha (+ fields)."""
    out = text.replace('method = "DOP853"', 'method = "generalized-alpha"').replace(
        'method = "Radau"', 'method = "generalized-alpha"')
    extra = "".join(f"{k} = {v}\n" for k, v in fields.items())
    return out.rstrip("\n") + "\n" + extra


def _period(step: float) -> float:
    th0 = 0.01
    p = write_system(_galpha(PENDULUM, step=step, spectral_radius=1.0), "galpha_pendulum")
    res = run_file(p, {"angle0": -np.pi / 2 + th0, "t_end": 6.0, "rtol": 1e-8})["swing"]
    ts = res["time_series"]
    alpha = np.array(ts["columns"]["angle.alpha3"]) + np.pi / 2
    tc = crossing_times(ts["t"], alpha)
    assert len(tc) >= 3
    return float(np.mean(np.diff(tc)))


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_period_error_is_second_order_and_of_the_trapezoidal_size():
    m, l, th0 = 2.0, 1.0, 0.01
    T0 = 2 * np.pi * np.sqrt((m * l**2 / 3) / (m * G * l / 2))
    T_ref = T0 * (1 + th0**2 / 16)
    errs = []
    for n in (100, 200):
        h = T0 / n
        e = _period(h) / T_ref - 1
        predicted = (2 * np.pi / n) ** 2 / 12
        assert e == pytest.approx(predicted, rel=0.15), (n, e, predicted)
        errs.append(e)
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.1)


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_energy_of_an_undamped_large_swing_is_bounded():
    text = _galpha(PENDULUM, step=2e-3, spectral_radius=1.0).replace("output_step = 0.002", "output_step = 0.02")
    p = write_system(text, "galpha_swing")
    res = run_file(p, {"angle0": 0.0, "t_end": 19.5})["swing"]  # 10 periods of the +-90 deg swing
    E = np.array(res["time_series"]["columns"]["energy.total"])
    scale = 2.0 * G * 0.5
    err = np.abs(E - E[0]) / scale
    assert err.max() < 2e-5, err.max()  # measured 4.9e-6
    half = len(err) // 2
    assert err[half:].max() < 3.0 * err[:half].max() + 1e-9  # no secular growth
    assert res["constraint_violation_max"] < 1e-8


def test_flexible_cantilever_frequency():
    sid = sid_file(BENDING3)
    from flexsid.sid import read_sid_hdf5

    s = read_sid_hdf5(sid)
    k = s.mode_kinds.index("bending")
    f_sid = s.frequencies_hz[k]
    # 200 steps a period, no numerical damping: the scheme's period error, (w h)^2 / 12 = 8.2e-5 (measured
    # -7.9e-5), is well inside the 1e-3 tolerance; samples every 0.05 s (57 a period) for the crossings
    text = _galpha(CANTILEVER, step=1.0 / (f_sid * 200), spectral_radius=1.0)
    assert "output_step = 0.01" in text
    p = write_system(text.replace("output_step = 0.01", "output_step = 0.05"), "galpha_cantilever")
    res = run_file(p, {"sid": str(sid)})["release"]
    ts = res["time_series"]
    tc = crossing_times(ts["t"], np.array(ts["columns"][f"q.q{k + 1}"]))
    f = 1.0 / np.mean(np.diff(tc))
    assert abs(f / f_sid - 1) < 1e-3, (f, f_sid)
    assert "generalized-alpha" in res["integrator"]["integrator"]


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_step_control_matches_a_tight_reference():
    ref = run_file(write_system(PENDULUM, "dop_swing"), {"angle0": 0.0, "t_end": 4.0, "rtol": 1e-11})["swing"]
    ga = run_file(write_system(_galpha(PENDULUM), "galpha_ctrl"), {"angle0": 0.0, "t_end": 4.0, "rtol": 1e-7})["swing"]
    a_ref = np.array(ref["time_series"]["columns"]["angle.alpha3"])
    a_ga = np.array(ga["time_series"]["columns"]["angle.alpha3"])
    assert np.allclose(ref["time_series"]["t"], ga["time_series"]["t"])
    assert np.abs(np.unwrap(a_ga) - np.unwrap(a_ref)).max() < 1e-3
    st = ga["integrator"]
    assert "step control" in st["integrator"] and st["steps"] > 10


@pytest.mark.parametrize("edit, field", [('step = 0.001', "step"), ('spectral_radius = 0.5', "spectral_radius")])
def test_galpha_settings_with_another_method_are_errors(edit, field):
    from flexsid.errors import InputError
    from mbs.system_file import load_system_file

    p = write_system(PENDULUM.rstrip("\n") + "\n" + edit + "\n", "galpha_bad")
    with pytest.raises(InputError, match=rf'analyses\[0\]\.{field} belongs to method = "generalized-alpha"'):
        load_system_file(p)


def test_spectral_radius_out_of_range():
    from flexsid.errors import InputError
    from mbs.system_file import load_system_file

    p = write_system(_galpha(PENDULUM, spectral_radius=1.5), "galpha_rho")
    with pytest.raises(InputError, match=r"analyses\[0\]\.spectral_radius must lie in \[0, 1\], got 1\.5"):
        load_system_file(p)


def test_velocity_constraints_from_G_and_g_t_equal_the_jets():
    """gdot = G u + g_t (what the integrator forms for its velocity projection) against the jets pass,
    for a driven joint (g_t = -omega) at an arbitrary state."""
    from mbs.statics import assemble
    from mbs.system_file import build_system, load_system_file

    text = PENDULUM.replace('markers = ["ground.O", "rod.origin"]',
                            'markers = ["ground.O", "rod.origin"]\ndrive = { type = "angular_velocity", omega = 0.7 }')
    doc = load_system_file(write_system(text, "driven"))
    sysm = build_system(doc).system
    x, _ = assemble(sysm, 0.3)
    u = np.random.default_rng(3).normal(size=sysm.nv)
    ev = sysm.evaluate(0.3, x, u)
    gdot = ev["G"] @ u + sysm.joints.g_t(0.3)[sysm.active]
    assert np.abs(gdot - ev["gdot"]).max() < 1e-12
    assert np.abs(sysm.joints.g_t(0.3)).max() == pytest.approx(0.7)
