"""Geometric stiffening from the SID's first-order terms: Kane, Ryan and Banerjee's (1987) spin-up
of a cantilever beam. With the terms the tip deflection stays bounded; without them the beam,
spun faster than its first bending frequency, diverges (centrifugal softening only)."""

import numpy as np
import pytest
from mbs_helpers import KANE_MODEL, fixture_text, run_file, sid_file, write_system

KANE_BENDING = fixture_text("mbs_stiffening_kane_bending.toml")

SPINUP = fixture_text("mbs_stiffening_spinup.toml")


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
