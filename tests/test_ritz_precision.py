"""The Ritz step of a mode set keeps its precision when a static mode is nearly in the span of the
eigenmodes: the condition that made the 1e6-DOF strip's mdCM non-finite, built small.

Column 6 = phi_1 + eps phi_hf (eps a few 1e-9, phi_hf a high eigenmode of the same strip): its part
beside the first five columns is eps phi_hf, of kinetic energy eps^2 ~ 1e-17 of the column's own,
below the round-off of Gm = X^T M X. Its Ritz value must be phi_hf's eigenvalue omega_hf^2 (the
span holds phi_hf exactly, up to the cancellation in forming eps phi_hf from the columns:
relative error ~ 1e-16 / eps ~ 1e-7 in the vector, so 1e-3 in the eigenvalue is a safe bound).
Formed as Z^T Gm Z, the kinetic energy of that direction came out negative: NaN shapes."""

import numpy as np
import pytest

import reducer.basis as rb
from preprocess.eigen import solve_modes
from preprocess.model_file import load_model


@pytest.fixture(scope="module")
def strip():
    model = load_model("paper_beam_2d", {"discretisation.elements_x": 40, "discretisation.elements_y": 2})
    return model, solve_modes(model, "cantilever", count=60)


@pytest.mark.parametrize("eps,hf", [(5e-9, -1), (4e-9, -2), (3e-9, -5), (2e-9, -2)])
def test_a_nearly_dependent_static_column_keeps_its_ritz_value(strip, eps, hf):
    model, modes = strip
    P = modes.shapes
    X = np.column_stack([P[:, :5], P[:, 0] + eps * P[:, hf]])
    Gm = X.T @ (model.M @ X)
    Gk = X.T @ (model.K @ X)
    Gm, Gk = 0.5 * (Gm + Gm.T), 0.5 * (Gk + Gk.T)
    s = rb._metric_shift(Gk, Gm, [str(i) for i in range(6)], "test")
    assert len(rb._independent(Gk + s * Gm)) == 6  # kept: its new part is above the dependence floor
    lam, V, lost, _ = rb._ritz(X, model, Gk, Gm, s)
    assert lost == 0 and np.all(np.isfinite(V))
    # the strip's own floor: a Rayleigh quotient of this thin strip in double is uncertain by
    # eps |phi|^T |K| |phi| / (phi^T K phi) (cancellation in K phi; about 1e-4 here for mode 1)
    absK = abs(model.K)
    floor = np.array([np.finfo(float).eps * (abs(p) @ (absK @ abs(p))) / (p @ (model.K @ p)) for p in P[:, :5].T])
    assert np.all(np.abs(np.sort(lam)[:5] / modes.omega2[:5] - 1) <= 10 * floor)
    assert lam.max() == pytest.approx(modes.omega2[hf], rel=1e-3)
    Y = X @ V
    assert np.allclose(Y.T @ (model.M @ Y), np.eye(6), atol=1e-6)


def test_indefinite_gram_matrix_is_one_line():
    G = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-17]])
    with pytest.raises(rb.InputError, match="linearly dependent to round-off"):
        rb._orthonormal(G, "ms.toml")
