"""Stability of a static equilibrium: the eigenvalues of the tangent stiffness on the constraint manifold
(mbs.statics.stability), the result keys, the warning, and the dynamic route to the stable side."""

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mbs_helpers import fixture_text

ROOT = Path(__file__).resolve().parent.parent
PENDULUM = ROOT / "data" / "systems" / "pendulum_rigid.toml"
G = 9.81
KEYS = ("stable", "negative_eigenvalues", "zero_eigenvalues", "lowest_eigenvalue", "lowest_eigenvalue_unit",
        "tangent_dimension")


def _run(path, overrides=None, analysis=None):
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    return run_analyses(load_system_file(path, overrides or {}), analysis, progress=False).records()


@pytest.mark.parametrize("mass, length", [(2.0, 1.0), (3.0, 0.8)])
def test_rigid_pendulum_inverted_is_unstable_and_hanging_stable(mass, length, caplog):
    """Started 10 deg below the top, Newton finds the inverted equilibrium: one negative eigenvalue,
    K_T = -m g (l / 2) sin(theta) [N m/rad] (theta from the x axis, the coordinate is the rotation about z)
    = -m g l / 2 at theta = 90 deg; started at -60 deg, the hanging one with +m g l / 2. Relative 1e-8
    (central differences with a 1e-5 rad step: about 3e-11)."""
    mgd = mass * G * length / 2
    params = {"mass": mass, "length": length}
    with caplog.at_level(logging.WARNING, logger="mbs"):
        top = _run(PENDULUM, {**params, "angle0_deg": 80.0}, "hanging")["hanging"]
    assert top["final"]["outputs"]["rod_angle"]["alpha3"] == pytest.approx(np.pi / 2, abs=1e-10)
    assert top["stable"] is False and top["negative_eigenvalues"] == 1 and top["zero_eigenvalues"] == 0
    assert top["tangent_dimension"] == 1
    assert top["lowest_eigenvalue"] == pytest.approx(-mgd, rel=1e-8)
    assert top["lowest_eigenvalue_unit"] == "N m/rad"
    warn = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warn) == 1 and "\n" not in warn[0], warn
    assert "static analysis 'hanging'" in warn[0] and "1 negative eigenvalue " in warn[0]
    assert "other side" in warn[0] and "until_rest" in warn[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="mbs"):
        down = _run(PENDULUM, {**params, "angle0_deg": -60.0}, "hanging")["hanging"]
    assert down["final"]["outputs"]["rod_angle"]["alpha3"] == pytest.approx(-np.pi / 2, abs=1e-10)
    assert down["stable"] is True and down["negative_eigenvalues"] == 0 and down["zero_eigenvalues"] == 0
    assert down["lowest_eigenvalue"] == pytest.approx(mgd, rel=1e-8)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


OFF_ORIGIN = fixture_text("statics_stability_off_origin.toml")


@pytest.mark.parametrize("angle, sign", [(80.0, -1), (-80.0, 1)])
def test_pivot_off_the_body_origin_needs_the_multipliers_part(tmp_path, angle, sign):
    """Body origin at the centre of mass, the pivot a point 0.5 m from it: gravity alone gives no stiffness
    (a constant force at the origin); all of K_T comes from the multipliers times the constraint Hessian.
    The free motion is omega_z with v = omega x (origin - pivot), |(v, omega)|^2 = omega^2 (1 + d^2) in the
    solver's coordinates (m, rad), so the eigenvalue is -+m g d / (1 + d^2); the unit is a mix."""
    p = tmp_path / "off.toml"
    p.write_text(OFF_ORIGIN.format(angle=angle))
    r = _run(p)["eq"]
    m, d = 2.0, 0.5
    assert r["tangent_dimension"] == 1
    assert r["lowest_eigenvalue"] == pytest.approx(sign * m * G * d / (1 + d**2), rel=1e-8)
    assert r["stable"] is (sign > 0) and r["negative_eigenvalues"] == (1 if sign < 0 else 0)
    assert "mixed" in r["lowest_eigenvalue_unit"]


def test_free_rotation_is_a_zero_eigenvalue(tmp_path, caplog):
    """Gravity along the hinge axis: every angle is an equilibrium, K_T = 0: counted as zero, not negative;
    the equilibrium is stable (indifferent) and Newton accepts the balanced start (0 iterations)."""
    p = tmp_path / "free.toml"
    p.write_text(PENDULUM.read_text().replace("gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, 0.0, -9.81]"))
    with caplog.at_level(logging.WARNING, logger="mbs"):
        r = _run(p, {"angle0_deg": 30.0}, "hanging")["hanging"]
    assert r["zero_eigenvalues"] == 1 and r["negative_eigenvalues"] == 0 and r["stable"] is True
    assert abs(r["lowest_eigenvalue"]) < 1e-12
    assert r["newton"]["iterations"] == 0
    assert r["final"]["outputs"]["rod_angle"]["alpha3"] == pytest.approx(np.radians(30.0), abs=1e-12)
    assert not [rec for rec in caplog.records if rec.levelno >= logging.WARNING]


FLEXIBLE = fixture_text("statics_stability_flexible.toml")


@pytest.fixture(scope="module")
def t2_sid(tmp_path_factory):
    """The paper beam (2 m steel, 10.08 kg) with the shipped mode set T2 (tangent frame: 3 axial and
    3 bending cantilever modes, clamped at node 1)."""
    from preprocess.model_file import load_model
    from reducer.reduce import reduce_to_file

    out = tmp_path_factory.mktemp("sid") / "paper_beam_T2.sid.h5"
    reduce_to_file(load_model("paper_beam"), "T2", out)
    return out


def _manifold_hessian(system, x, h=1e-4):
    """The Hessian of the potential energy (System.energy: elastic + gravity) by second differences in
    the manifold coordinates of a tangent-frame beam on a pin at its node 1 (which its modes do not move):
    the rotation about z [rad] and the modal coordinates as displacements of their modes [m]."""
    from mbs.integrator_scipy import coordinate_scales

    _, su = coordinate_scales(system)
    nv = system.nv
    idx = [5] + list(range(6, nv))
    n = len(idx)

    def V(ds):
        d = np.zeros(nv)
        d[idx] = ds * su[idx]
        e = system.energy(0.0, system.retract(x, d), np.zeros(nv))
        return e["elastic"] + e["gravity"] + e["springs"]

    H = np.zeros((n, n))
    E = np.eye(n) * h
    for i in range(n):
        for j in range(i, n):
            H[i, j] = H[j, i] = (V(E[i] + E[j]) - V(E[i] - E[j]) - V(E[j] - E[i]) + V(-E[i] - E[j])) / (4 * h * h)
    return H


@pytest.mark.parametrize("angle, negative", [(80.0, 1), (-80.0, 0)])
def test_flexible_beam_on_a_pin_against_the_energy_hessian(tmp_path, t2_sid, angle, negative):
    """The projection with elastic coordinates: the 7 eigenvalues of K_T (1 rotation + 6 modes; the pin's
    5 rows removed) equal those of the Hessian of the potential energy along the manifold, an independent
    route (energies, not forces and multipliers), to 1e-6 relative; the inverted beam has one negative one
    (-114: its mode mostly the rotation, mixed with bending; beyond the rigid -m g l / 2 = -98.9 N m/rad, the
    beam bends as it tips), the
    hanging one none. The bending modes are softened by the compression when inverted."""
    from mbs.statics import StaticSolver, assemble
    from mbs.system_file import build_system, load_system_file

    p = tmp_path / "beam.toml"
    p.write_text(FLEXIBLE.format(sid=t2_sid.as_posix(), angle=angle))
    res = _run(p)["eq"]
    assert res["negative_eigenvalues"] == negative and res["stable"] is (negative == 0)
    assert res["zero_eigenvalues"] == 0 and res["tangent_dimension"] == 7
    sysm = build_system(load_system_file(p)).system
    x, _ = assemble(sysm, 0.0)
    sr = StaticSolver(sysm, 0.0).solve(x)
    H = _manifold_hessian(sysm, sr.x)
    ev_h = np.linalg.eigvalsh(H)
    np.testing.assert_allclose(sr.stability.eigenvalues, ev_h, rtol=1e-6)
    assert sr.stability.eigenvalues[0] == pytest.approx(res["lowest_eigenvalue"], rel=1e-12)
    rigid = 10.08 * G * 1.0
    if negative:
        assert -1.3 * rigid < res["lowest_eigenvalue"] < -rigid
    else:
        assert 0 < res["lowest_eigenvalue"] < rigid


DAMPED = PENDULUM.read_text().split("[[analyses]]")[0] + """
[[forces]]
name = "hinge_damper"
type = "rotational_spring_damper"
joint = "pivot"
damping = 2.0

[[analyses]]
name = "settle"
type = "dynamic"
t_end = 30.0
output_step = 0.5
method = "DOP853"
until_rest = 1e-6
final_static = true

[[analyses]]
name = "hanging"
type = "static"

[[analyses]]
name = "rest"
type = "static"
from = "settle"

[[analyses]]
name = "moved"
type = "static"
set = {"bodies.rod.angle_deg" = -80.0}
"""


def test_the_other_side_by_damped_dynamics_or_by_the_initial_angle(tmp_path):
    """From 80 deg (where the static analysis finds the top), a damped swing settles at the bottom: its
    final static and a static analysis 'from' it are stable; so is a static one whose initial angle is set
    to -80 deg. The keys reach the JSON records (RunResult.records)."""
    p = tmp_path / "damped.toml"
    p.write_text(DAMPED)
    res = _run(p, {"angle0_deg": 80.0})
    assert res["hanging"]["stable"] is False
    fs = res["settle"]["final_static"]
    assert fs["stable"] is True and fs["negative_eigenvalues"] == 0 and fs["lowest_eigenvalue"] > 0
    for name in ("rest", "moved"):
        assert res[name]["stable"] is True, name
        assert res[name]["final"]["outputs"]["rod_angle"]["alpha3"] == pytest.approx(-np.pi / 2, abs=1e-8)
    out = json.loads(json.dumps(res))
    for k in KEYS:
        assert k in out["hanging"] and k in out["rest"] and k in out["settle"]["final_static"], k
    assert out["hanging"]["negative_eigenvalues"] == 1 and out["rest"]["negative_eigenvalues"] == 0
    assert "stable" not in out["settle"]  # a dynamic analysis reports it for its final static only


def test_command_line_warns_in_one_line_and_writes_the_keys(tmp_path):
    out = tmp_path / "out.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", "run", str(PENDULUM), "--analysis", "hanging",
                        "--param", "angle0_deg=80", "--json", str(out)],
                       check=False, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "unstable equilibrium" in ln]
    assert len(lines) == 1 and lines[0].startswith("flexsid: warning: static analysis 'hanging'"), r.stderr
    a = json.loads(out.read_text())["analyses"]["hanging"]
    assert a["stable"] is False and a["negative_eigenvalues"] == 1 and a["lowest_eigenvalue_unit"] == "N m/rad"


def test_dynamic_progress_bar_through_the_console(monkeypatch, capsys):
    """simulate's bar: forced on by FLEXSID_PROGRESS=1 (progress=None), never with progress=False."""
    from mbs.dynamics import Sampling, simulate
    from mbs.statics import assemble
    from mbs.system_file import build_system, load_system_file

    sysm = build_system(load_system_file(PENDULUM)).system
    x, u = assemble(sysm, 0.0)
    monkeypatch.setenv("FLEXSID_PROGRESS", "1")
    simulate(sysm, 0.2, x0=x, u0=u, method="DOP853", sampling=Sampling(step=0.1, progress=None))
    err = capsys.readouterr().err
    assert "pendulum_rigid" in err and "s(sim)" not in err and "/0.2 s" in err, err
    simulate(sysm, 0.2, x0=x, u0=u, method="DOP853", sampling=Sampling(step=0.1, progress=False))
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("FLEXSID_PROGRESS", "0")
    simulate(sysm, 0.2, x0=x, u0=u, method="DOP853", sampling=Sampling(step=0.1, progress=None))
    assert capsys.readouterr().err == ""
