"""The integrator contract (mbs.integrator_base, mbs.integrators): a method added by registering one class.

- a symplectic Euler written here, registered, runs the rigid pendulum from a system file
  (``method = "symplectic-euler"``): its small-amplitude half period is the closed form of the
  scheme (below);
- every registered method reports the same statistics keys;
- an option the method does not take is refused in one line naming the field, by the method;
- scipy's BDF, Radau, DOP853 and RK45 still have the internals the projection edits.
"""

import logging

import numpy as np
import pytest
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau

from flexsid.errors import InputError
from mbs.integrator_base import STATS_KEYS, Integrator, Option, positive
from mbs.integrator_scipy import missing_internals
from mbs.integrators import METHODS, make_integrator, register_integrator
from mbs.runner import run_analyses
from mbs.statics import assemble
from mbs.system_file import build_system, load_system_file
from mbs_helpers import DATA, fixture_text

PENDULUM = fixture_text("mbs_rigid_pendulum.toml")
G = 9.81


def _pendulum_path():
    return DATA / "mbs_rigid_pendulum.toml"


class SymplecticEuler(Integrator):
    """u_{n+1} = u_n + h u_dot(x_n, u_n), x_{n+1} = x_n (+) h u_{n+1}: the index-1 accelerations, the
    Lie-group update of ``System.retract``, a fixed step, no projection."""

    name = "symplectic-euler"
    OPTIONS = {"step": Option(0.01, positive, "fixed step [s]")}

    def __init__(self, system, t0, x0, u0, t_end, **options):
        super().__init__(system, t0, x0, u0, t_end, **options)
        self.t, self.x, self.u = float(t0), np.asarray(x0, float), np.asarray(u0, float)
        self.n, self.last = 0, None

    def _step_impl(self):
        s, h = self.system, min(self.options["step"], self.t_bound - self.t)
        u = self.u + h * s.accelerations(self.t, self.x, self.u)[0]
        self.last = (self.t, self.x)
        self.t, self.x, self.u, self.n = self.t + h, s.normalize(s.retract(self.x, h * u)), u, self.n + 1
        return None

    def state(self):
        return self.x.copy(), self.u.copy()

    def dense_output(self):  # positions along the step's increment, its velocity u_{n+1}
        (t0, x0), u = self.last, self.u.copy()
        return lambda t: (self.system.retract(x0, (t - t0) * u), u)

    def _stats(self):
        return {"integrator": "symplectic Euler (tests/test_integrators.py)", "steps": self.n,
                "rhs_evaluations": self.n, "step_size": self.options["step"]}


@pytest.fixture
def euler():
    register_integrator(SymplecticEuler)
    yield SymplecticEuler
    METHODS.pop(SymplecticEuler.name)


def _pendulum_file(tmp_path, analysis_lines: str, output_step: float = 0.002):
    """The fixture pendulum with its dynamic analysis's method lines replaced by ``analysis_lines``."""
    text = PENDULUM.replace('method = "DOP853"\nrtol = "$rtol"\natol = "$rtol"', analysis_lines)
    assert text != PENDULUM
    text = text.replace("output_step = 0.002", f"output_step = {output_step!r}")
    p = tmp_path / "pendulum.toml"
    p.write_text(text.replace("rtol = 1e-10\n", ""))
    return p


def _crossings(t, y):
    """Times where y changes sign (linear interpolation between samples)."""
    k = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def test_a_registered_method_runs_a_system_file_with_the_period_of_its_scheme(tmp_path, euler):
    """Linearised, theta'' = -w0^2 theta with w0^2 = m g d / I (rod about its end: d = l/2, I = m l^2/3);
    symplectic Euler maps (theta, omega) by a matrix of trace 2 - (w0 h)^2 and determinant 1, so the
    discrete solution is a sinusoid of phase Phi per step, cos Phi = 1 - (w0 h)^2 / 2 (Hairer, Lubich &
    Wanner, Geometric Numerical Integration, ch. I.1: the same characteristic polynomial as
    Stoermer-Verlet), half period pi h / Phi, i.e. (w0 h)^2 / 24 = 1.0e-3 shorter than pi / w0 at
    h = T0 / 40; the amplitude th0 = 0.01 adds th0^2 / 16. The rest is below 2e-5: a zero crossing
    interpolated linearly between samples h/2 apart errs by at most w0^2 (h/2)^3 / 62 = 2e-6 s (2.5e-6
    of the half period; two crossings), the amplitude-step cross term is (w0 h th0)^2 ~ 1e-6."""
    m, l, th0 = 2.0, 1.0, 0.01
    w0 = np.sqrt(m * G * (l / 2) / (m * l**2 / 3))
    T0 = 2 * np.pi / w0
    h = float(T0 / 40)
    p = _pendulum_file(tmp_path, f'method = "symplectic-euler"\nstep = {h!r}', output_step=h / 2)
    run = run_analyses(load_system_file(p, {"angle0": -np.pi / 2 + th0, "t_end": 0.86 * T0}), progress=False)
    res = run.analyses["swing"].record
    assert res["integrator"]["integrator"].startswith("symplectic Euler") and res["integrator"]["steps"] == 35
    ts = res["time_series"]
    tc = _crossings(np.array(ts["t"]), np.array(ts["columns"]["angle.alpha3"]) + np.pi / 2)
    assert len(tc) == 2
    phi = np.arccos(1 - (w0 * h) ** 2 / 2)
    half = np.pi * h / phi * (1 + th0**2 / 16)
    assert (np.pi * h / phi) / (np.pi / w0) - 1 == pytest.approx(-(w0 * h) ** 2 / 24, rel=0.01)  # Phi > w0 h
    assert abs((tc[1] - tc[0]) / half - 1) < 2e-5, (tc[1] - tc[0], half)  # measured 2.2e-6


def test_every_method_reports_the_same_statistics_keys(euler):
    sysm = build_system(load_system_file(_pendulum_path())).system
    x, u = assemble(sysm, 0.0)
    keys = {}
    for name in METHODS:
        integ = make_integrator(sysm, name, 0.0, x, u, 0.01)
        assert integ.status == "running" and integ.t_bound == 0.01
        assert integ.step() is None, name
        f = integ.dense_output()
        xs, us = f(integ.t)
        assert xs.shape == x.shape and us.shape == u.shape
        keys[name] = list(integ.stats())
    assert {tuple(sorted(k)) for k in keys.values()} == {tuple(sorted(STATS_KEYS))}, keys


def test_an_option_the_method_does_not_take_is_refused_in_one_line(tmp_path, euler):
    sysm = build_system(load_system_file(_pendulum_path())).system
    x, u = assemble(sysm, 0.0)
    for method, opts, words in [("BDF", {"spectral_radius": 0.5}, ('spectral_radius belongs to method = "generalized-alpha"',)),
                                ("generalized-alpha", {"spectral_radius": 1.5}, ("spectral_radius must lie in [0, 1], got 1.5",)),
                                ("BDF", {"bogus": 1}, ('bogus is not an option of method = "BDF"', "rtol, atol")),
                                ("symplectic-euler", {"step": -1.0}, ("step must be a number > 0",))]:
        with pytest.raises(InputError) as exc:
            make_integrator(sysm, method, 0.0, x, u, 1.0, opts)
        msg = str(exc.value)
        assert "\n" not in msg and all(w in msg for w in words), msg
    # through a system file: the field is the analysis's, the method the registered one
    p = _pendulum_file(tmp_path, 'method = "symplectic-euler"\nrtol = 1e-6')
    with pytest.raises(InputError, match=r'analyses\[0\]\.rtol belongs to method = "BDF", "Radau", .* \(relative tol'):
        load_system_file(p)
    with pytest.raises(InputError, match="unknown integrator 'nope'"):
        make_integrator(sysm, "nope", 0.0, x, u, 1.0)


def test_a_taken_name_cannot_be_registered_twice(euler):
    class Other(SymplecticEuler):
        pass

    with pytest.raises(ValueError, match="taken"):
        register_integrator(Other)
    assert register_integrator(SymplecticEuler) is SymplecticEuler  # the same class again: no change


@pytest.mark.parametrize("cls", [BDF, Radau, DOP853, RK45])
def test_scipy_still_has_the_internals_the_projection_edits(cls):
    """mbs.integrator_scipy.put_state edits BDF's D and the others' f: if a scipy release renames or
    reshapes them, this fails (and the integrator falls back to projecting the reported state only)."""
    s = cls(lambda t, y: np.array([y[1], -y[0]]), 0.0, np.array([1.0, 0.0]), 1.0)
    for _ in range(3):
        assert missing_internals(s) is None
        if cls is BDF:
            assert s.D.shape[1] == 2 and np.array_equal(s.D[0], s.y)
        else:
            assert np.array_equal(s.f, s.fun(s.t, s.y))
        s.step()
    assert missing_internals(LSODA(lambda t, y: -y, 0.0, np.ones(2), 1.0)) is None  # never edited


def test_without_the_internals_the_run_goes_on_with_one_warning(monkeypatch, caplog):
    import mbs.integrator_scipy as isc

    sysm = build_system(load_system_file(_pendulum_path())).system
    x, u = assemble(sysm, 0.0)
    monkeypatch.setattr(isc, "missing_internals", lambda s: "BDF.D, a test")
    monkeypatch.setattr(isc, "_warned", set())
    with caplog.at_level(logging.WARNING, logger="mbs.integrator_scipy"):
        for _ in range(2):
            integ = make_integrator(sysm, "BDF", 0.0, x, u, 0.01)
    assert not integ.history and integ.step() is None
    assert len([r for r in caplog.records if "BDF.D, a test" in r.getMessage()]) == 1
