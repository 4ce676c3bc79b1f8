"""Geometric stiffening from the SID's first-order terms: Kane, Ryan and Banerjee's (1987) spin-up
of a cantilever beam. With the terms the tip deflection stays bounded; without them the beam,
spun faster than its first bending frequency, diverges (centrifugal softening only)."""

import numpy as np
import pytest

from mbs_helpers import KANE_MODEL, run_file, sid_file, write_system

KANE_BENDING = """
name = "kane_bending"
description = "tangent frame: 3 bending cantilever eigenmodes"
frame = "tangent"
[[eigenmodes]]
support = "cantilever"
direction = "bending"
count = 3
"""

SPINUP = """
[system]
gravity = [0.0, 0.0, 0.0]
[parameters]
sid = "x.sid.h5"
omega = 6.0
ramp = 15.0
t_end = 14.0
[[bodies]]
name = "beam"
type = "flexible"
sid = "$sid"
[ground]
markers = { O = { position = [0.0, 0.0, 0.0] } }
[[joints]]
name = "hub"
type = "revolute"
markers = ["ground.O", "beam.root"]
drive = { type = "spinup", omega = "$omega", ramp_time = "$ramp" }
[[outputs]]
name = "tip"
type = "deformation"
body = "beam"
node = "tip"
[[outputs]]
name = "hub"
type = "reaction"
joint = "hub"
[[analyses]]
name = "spinup"
type = "dynamic"
t_end = "$t_end"
output_step = 0.05
method = "Radau"
rtol = 1e-6
atol = 1e-7
"""


def _run(stiffening: bool, t_end: float):
    sid = sid_file(KANE_BENDING, model=KANE_MODEL)
    p = write_system(SPINUP, "spinup")
    return run_file(p, {"sid": str(sid), "t_end": t_end}, stiffening=stiffening)["spinup"]


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_spinup_bounded_with_stiffening_divergent_without():
    on = _run(True, 14.0)
    off = _run(False, 14.0)
    w_on = np.array(on["time_series"]["columns"]["tip.displacement.y"])
    w_off = np.array(off["time_series"]["columns"]["tip.displacement.y"])
    # Kane et al.: the tip lags by about half a metre during the spin-up, then recovers
    assert 0.2 < np.abs(w_on).max() < 1.0
    assert abs(w_on[-1]) < 0.5
    # without the first-order terms the deflection grows without bound once omega > 3.8 rad/s
    assert np.abs(w_off).max() > 20 * np.abs(w_on).max()
    assert abs(w_off[-1]) > abs(w_off[len(w_off) // 2]) * 10
