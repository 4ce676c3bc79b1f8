"""A flexible spatial pendulum: the T-shaped space frame of tests/data/tee_frame3d.toml (frame3d, a
1 m stem and a 0.5 m crossbar, 6 cantilever eigenmodes, tangent frame) on a spherical joint under
gravity (tests/data/mbs_flexible_spherical_pendulum.toml).

- At rest under gravity and a side load at one end of the crossbar, the joint's force on the body
  balances the weight and the load (statics of the whole body: nothing else acts on it).
- Swinging in 3D, undamped, with generalized-alpha at spectral radius 1 (the trapezoidal limit, no
  numerical damping): the total energy is conserved up to the integrator's truncation error, which
  falls as h^2 (second-order method), and the positions stay on the joint to the Newton tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from mbs_helpers import DATA, fixture_text, run_file, sid_file

from flexsid.sid import read

SYSTEM = DATA / "mbs_flexible_spherical_pendulum.toml"
MODES = fixture_text("modeset_tee_pendulum.toml")
G = 9.81
SIDE_LOAD = np.array([2.0, 1.0, -3.0])  # N, at the crossbar's end "left"


@pytest.fixture(scope="module")
def sid():
    return sid_file(MODES, model=fixture_text("tee_frame3d.toml"))


def test_reaction_at_rest_balances_weight_and_side_load(sid):
    rec = run_file(SYSTEM, {"sid": str(sid)}, analysis="hanging")["hanging"]
    assert rec["stable"]
    m = read(sid).mass
    F = np.asarray(rec["final"]["outputs"]["pivot_reaction"]["F_base"], dtype=float)  # on the body, ground axes
    want = np.array([0.0, 0.0, m * G]) - SIDE_LOAD
    # Newton converges to 1e-10 of the largest force: the balance holds to 1e-9 of the weight
    assert np.abs(F - want).max() < 1e-9 * m * G
    # the side load bends the frame: elastic energy, not a rigid equilibrium
    assert rec["final"]["outputs"]["energy"]["elastic"] > 1e-6


def _energy(sid, t_end: float, step: float) -> tuple[np.ndarray, dict]:
    rec = run_file(SYSTEM, {"sid": str(sid), "t_end": t_end, "step": step}, analysis="swing")["swing"]
    return np.asarray(rec["time_series"]["columns"]["energy.total"]), rec


@pytest.mark.slow  # 10 s of a 6-mode flexible body at 2 ms steps plus two 1 s runs: about 60 s
def test_energy_of_the_3d_swing_is_conserved_to_the_integrator_truncation(sid):
    E, rec = _energy(sid, 10.0, 0.002)
    cols = rec["time_series"]["columns"]
    swing = np.ptp(cols["energy.gravity"])  # the energy exchanged between gravity and motion [J]
    assert swing > 5.0 and np.ptp(cols["tip.y"]) > 0.5  # a real 3D swing, not a small vibration
    # the positions are projected onto the joint at every step (Newton tolerance)
    assert rec["constraint_violation_max"] < 1e-10
    drift = np.abs(E - E[0]).max()
    print(f"energy drift {drift:.3g} J of {swing:.3g} J exchanged")
    # trapezoidal truncation at h = 2 ms: measured 1.1e-5 of the exchanged energy over 10 s (bounded,
    # not growing: the rule is symplectic-like for rho = 1)
    assert drift < 3e-5 * swing
    # the error is the integrator's: halving the step divides it by about 4 (second order)
    e1 = np.abs(_energy(sid, 1.0, 0.002)[0] - E[0]).max()
    e2 = np.abs(_energy(sid, 1.0, 0.001)[0] - E[0]).max()
    assert 2.5 < e1 / e2 < 6.0
