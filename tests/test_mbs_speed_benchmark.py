"""benchmarks/mbs_speed.py --peer exudyn and benchmarks/mbs_refinement.py, on short runs.

The peer run builds one solid (hexahedron20) flexible pendulum, 2 m x 0.02 m x 0.02 m, pinned at
its rigidly tied root face, in flexsid's mbs and in Exudyn's ObjectFFRFreducedOrder from the same
SID and Exudyn export; both integrate with generalized-alpha at the same fixed step and spectral
radius. In-process (``main(argv)``, JSON lines on stdout).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))

PEER_KEYS = {"case", "step", "bodies", "modes_per_body", "mesh_nodes", "flexsid_cpu_per_simulated_s",
             "exudyn_cpu_per_simulated_s", "ratio", "flexsid_newton_iterations_per_step",
             "exudyn_newton_iterations_per_step", "tip_flexsid", "tip_exudyn", "tip_distance_m",
             "energy_drift_flexsid_J", "energy_drift_exudyn_J", "repeats", "flexsid_cpu_s", "exudyn_cpu_s",
             "flexsid_kernel", "tip_converged_flexsid", "tip_converged_exudyn", "tip_to_converged_flexsid_m",
             "tip_to_converged_exudyn_m", "build_cpu_s"}
RUN_KEYS = {"stiffening", "h", "tip_x", "tip_y", "d_next_finer_m", "observed_order", "energy_drift_J",
            "newton_iterations_per_step", "failure", "cpu_s"}


def _lines(capsys) -> list[dict]:
    return [json.loads(s) for s in capsys.readouterr().out.splitlines() if s.strip()]


def test_peer_exudyn_pendulum_short(capsys):
    """0.02 s of the solid pendulum at h = 5 ms (4 steps), spectral radius 0.9, one repeat: every
    key is there and the two codes' tips agree to 1e-6 m (measured 1.3e-9 m; their converged runs
    at h = 0.25 ms 1.5e-9 m). The codes share the model's matrices, the scheme, h and rho and differ
    by their Newton tests (Exudyn: modified Newton to a relative residual 1e-8; flexsid: 1e-8 m), the
    rotation coordinates (Euler parameters, Lie group increments) and the gravity torque Exudyn
    leaves out ((mPhitTPsi q) x g, q small this early): each well below 1e-7 m here. The bound is 1/60
    of each code's own discretisation error at this step (measured 6.6e-5 m to its converged run),
    so a difference in the formulation of the size of the integrator's error fails it. The tip has
    fallen 1.8 mm (less than the 2.9 mm of the rigid bar, 3 g t^2 / 4: the bending lets the tip lag;
    the lower bound 1 mm only catches a run that did not fall); each energy stays within
    1e-4 J of its start (of m g L / 2 = 66 J; measured 1.2e-6 J, 1.7e-6 J)."""
    pytest.importorskip("exudyn")
    from mbs_speed import main

    main(["--peer", "exudyn", "--cases", "pendulum", "--t-end", "0.02", "--repeats", "1", "--step", "5e-3"])
    (r,) = _lines(capsys)
    assert PEER_KEYS <= set(r), PEER_KEYS - set(r)
    assert r["case"] == "flexible_pendulum" and r["step"] == 5e-3 and r["bodies"] == 1
    assert r["modes_per_body"] == 8 and r["mesh_nodes"] == 248 and r["repeats"] == 1
    assert r["flexsid_cpu_per_simulated_s"] > 0 and r["exudyn_cpu_per_simulated_s"] > 0
    assert r["flexsid_newton_iterations_per_step"] >= 1 and r["exudyn_newton_iterations_per_step"] >= 1
    assert r["tip_distance_m"] < 1e-6, r
    assert math.dist(r["tip_converged_flexsid"], r["tip_converged_exudyn"]) < 1e-6, r
    assert r["converged_tip_distance_gravity_torque_m"] < 1e-6, r
    assert r["tip_to_converged_flexsid_m"] > 60 * r["tip_distance_m"], r
    assert -2.95e-3 < r["tip_flexsid"][1] < -1e-3, r
    assert r["energy_drift_flexsid_J"] < 1e-4 and r["energy_drift_exudyn_J"] < 1e-4, r


def test_exudyn_energy_over_samples_equals_the_loop(tmp_path):
    """The benchmark's vectorised Exudyn energy equals tests/test_exudyn_export.py's per-sample loop
    on random states of a small exported bar, to 1e-12 relative."""
    pytest.importorskip("exudyn")
    from mbs_speed import exudyn_energy, solid_body
    from scipy.spatial.transform import Rotation
    from test_exudyn_export import exudyn_energy as loop_energy

    from flexsid.sid_exudyn import load_arrays

    d = load_arrays(solid_body("bar", 0.2, 2, True, tmp_path)["npz"])
    nq, n = d["modeBasis"].shape[1], 5
    rng = np.random.default_rng(3)
    s = {"r": rng.normal(size=(n, 3)), "v": rng.normal(size=(n, 3)), "w": rng.normal(size=(n, 3)),
         "A": Rotation.random(n, random_state=4).as_matrix().reshape(n, 9), "q": 1e-3 * rng.normal(size=(n, nq)),
         "qd": 0.1 * rng.normal(size=(n, nq))}
    g = np.array([0.0, -9.81, 0.0])
    ours = exudyn_energy(d, s["r"], s["v"], s["A"], s["w"], s["q"], s["qd"], g)
    assert ours == pytest.approx(loop_energy(d, s, g), rel=1e-12, abs=1e-12)


def test_observed_order_of_a_power_law():
    """d(h) = C h^p (1 - r^-p) with the steps 5, 2, 1 ms (ratios 2.5 and 2): the order p comes back."""
    from mbs_refinement import observed_order

    hs, p = [5e-3, 2e-3, 1e-3], 1.7
    d = [h ** p * (1 - (h / hn) ** -p) for h, hn in zip(hs, hs[1:])]
    assert observed_order(d[0], d[1], 2.5, 2.0) == pytest.approx(p, rel=1e-9)
    assert observed_order(4.0, 1.0, 2.0, 2.0) == pytest.approx(2.0)
    assert observed_order(0.0, 1.0, 2.0, 2.0) is None


def test_refinement_two_coarse_steps(capsys):
    """The frame pendulum at h = 5 and 2 ms over 0.05 s, with and without stiffening: one line per
    run with every key, then a summary; no failure; the tip has fallen (y < 0) and the two steps
    agree to 1 mm (measured 1.5e-4 m at 0.2 s)."""
    from mbs_refinement import main

    main(["--steps", "5e-3,2e-3", "--t-end", "0.05"])
    lines = _lines(capsys)
    runs = [x for x in lines if not x.get("summary")]
    sums = [x for x in lines if x.get("summary")]
    assert len(runs) == 4 and len(sums) == 2
    for r in runs:
        assert RUN_KEYS <= set(r), RUN_KEYS - set(r)
        assert r["failure"] is None and r["tip_y"] < 0 and r["newton_iterations_per_step"] >= 1
    for r in runs[0::2]:
        assert 0 < r["d_next_finer_m"] < 1e-3
    assert {s["stiffening"] for s in sums} == {True, False}
    assert all(s["failures"] == [] and s["monotone"] for s in sums)
