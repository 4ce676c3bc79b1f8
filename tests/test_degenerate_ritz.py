"""A symmetric body's degenerate Ritz pairs (the y and z bending of a square tube) get a basis
that does not depend on round-off (reducer.basis._canonical_degenerate).

Without it, the eigen decomposition of Ke picks any rotation within a pair, so a change in the
last digits of Ke (another summation order) flipped or mixed the pair's columns: J1, Cr, Ge and
the section forces of such a SID changed by O(1). Here every symmetric matrix the basis
decomposes is perturbed by 1e-12 of its entries' scale sqrt(|A_ii A_jj|) (the pairs stay within
DEGENERATE_RTOL), and every SID object must stay within 1e-6 of its largest entry (plus 1e-9 of
the body's mass for objects that vanish by symmetry).
"""

from __future__ import annotations

import numpy as np
import pytest

import reducer.basis as rb
from flexsid.paths import data_dir
from flexsid.sid import BODY_OBJECTS
from preprocess.model_file import load_model
from reducer.reduce import reduce


def _objects(sid):
    out = {}
    for name in BODY_OBJECTS:
        t = getattr(sid, name)
        out[name + ".M0"] = np.asarray(t.M0, float)
        if t.M1 is not None:
            out[name + ".M1"] = np.asarray(t.M1, float)
    return out


@pytest.mark.parametrize("modeset", ["blade3d_tangent", "buckens_3d_interface"])
def test_degenerate_pairs_do_not_follow_round_off(monkeypatch, modeset):
    model_file = data_dir() / "models" / "square_tube_frame3d.toml"
    ms = data_dir() / "modesets" / f"{modeset}.toml"
    ref = reduce(load_model(model_file), ms)
    f = np.asarray(ref.frequencies_hz)
    assert np.any(np.abs(np.diff(f)) <= 1e-9 * f[1:])  # the model has degenerate pairs

    eigh = np.linalg.eigh
    rng = np.random.default_rng(1)

    def perturbed(A, *a, **k):  # the last digits of each entry changed, symmetric
        A = np.asarray(A, dtype=float)
        if A.ndim == 2 and A.shape[0] == A.shape[1] and A.shape[0] > 3:
            d = np.sqrt(np.abs(np.diag(A)))
            E = rng.standard_normal(A.shape) * 1e-12 * np.outer(d, d)
            A = A + 0.5 * (E + E.T)
        return eigh(A, *a, **k)

    monkeypatch.setattr(rb.np.linalg, "eigh", perturbed)
    got = reduce(load_model(model_file), ms)
    monkeypatch.setattr(rb.np.linalg, "eigh", eigh)
    a, b = _objects(ref), _objects(got)
    floor = 1e-9 * ref.refmod.mass  # objects zero by symmetry (mdCM of the tube: 3e-12 kg m) are round-off
    for key in a:
        scale = np.abs(a[key]).max()
        assert np.abs(a[key] - b[key]).max() <= 1e-6 * scale + floor, key
