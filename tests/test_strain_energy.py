"""Stiffness products from the strains (preprocess.strain_energy).

1. They equal the assembled U^T K V on random fields for every plane-stress element and 3D cell
   (tolerance: 1e-12 of |U|^T |K| |V|, the assembled product's own round-off bound times 1e4).
2. They are taken only where the model's K is the one its family assembled.
3. They keep a thin strip's bending frequency where the assembled product loses it: a 2 m x 1 mm
   strip of 400 x 4 quad9 cells (14 427 DOFs) has eps (L / h)^2 (L / h_e)^2 = 1.4e-2, and its
   lowest frequency by the assembled Rayleigh quotient is 1e-2 off, as the 1e5-DOF benchmark
   strip of 3 mm was (3e-3). The independent value is the Euler-Bernoulli cantilever,
   (beta_1 L)^2 = 3.5160 (Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1a).
"""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from preprocess.eigen import solve_modes
from preprocess.mesh3d import solid_model_from_mesh
from preprocess.model_file import load_model
from preprocess.strain_energy import stiffness_gram, strain_route

sys.path.insert(0, str(Path(__file__).parent))
from solid_meshes import box_bar  # noqa: E402

BETA1_L = 1.8751040687119611  # first root of cos(x) cosh(x) = -1


def _plane(element):
    return load_model("paper_beam_2d", {"discretisation.element": element, "discretisation.elements_x": 30})


def _solid(cell, integration="full"):
    return solid_model_from_mesh(box_bar(cell, 0.5, 0.05, 0.04, 5, 2, 2, jitter=0.15, seed=2), 2.1e11, 0.3, 7850.0,
                                 integration=integration)


MODELS = {
    "quad9": lambda: _plane("quad9"), "quad8": lambda: _plane("quad8"), "tri6": lambda: _plane("tri6"),
    "imported l_bracket": lambda: load_model("l_bracket"),
    **{c: (lambda c=c: _solid(c)) for c in ("hexahedron", "hexahedron20", "hexahedron27", "tetra", "tetra10", "wedge")},
    "hexahedron20 reduced": lambda: _solid("hexahedron20", "reduced"),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_strain_route_equals_the_assembled_product(name):
    model = MODELS[name]()
    assert strain_route(model)
    rng = np.random.default_rng(7)
    U = rng.standard_normal((model.ndof, 5))
    V = rng.standard_normal((model.ndof, 3))
    absK = abs(model.K)
    for A, B, got in ((U, U, stiffness_gram(model, U)), (U, V, stiffness_gram(model, U, V))):
        bound = 1e-12 * (abs(A).T @ (absK @ abs(B)))
        assert np.all(np.abs(got - A.T @ (model.K @ B)) <= bound)
    d = stiffness_gram(model, U, diagonal=True)
    assert np.all(np.abs(d - np.einsum("ij,ij->j", U, model.K @ U)) <= 1e-12 * np.einsum("ij,ij->j", abs(U), absK @ abs(U)))


def test_assembled_product_where_K_is_not_the_family_s():
    model = _plane("quad9")
    U = np.random.default_rng(1).standard_normal((model.ndof, 3))
    other = dataclasses.replace(model, K=(2.0 * model.K).tocsr())  # e.g. K plus a geometric stiffness
    assert strain_route(model) and not strain_route(other)
    np.testing.assert_allclose(stiffness_gram(other, U), 2.0 * stiffness_gram(model, U), rtol=1e-12)
    frame = load_model("paper_beam")  # no strain route: the beam's own DOFs are well conditioned
    assert not strain_route(frame)
    W = np.random.default_rng(2).standard_normal((frame.ndof, 2))
    np.testing.assert_array_equal(stiffness_gram(frame, W), 0.5 * (W.T @ (frame.K @ W) + (W.T @ (frame.K @ W)).T))
    with pytest.raises(ValueError):
        stiffness_gram(model, U, U, diagonal=True)


def _thin_strip(ny):
    h = 1e-3
    return load_model("paper_beam_2d", {"discretisation.elements_x": 400, "discretisation.elements_y": ny,
                                        "section.height": h, "section.area": 0.2 * h, "section.izz": 0.2 * h**3 / 12})


def _f_euler_bernoulli(model):
    s, mat, L = model.section, model.material, model.length
    return BETA1_L**2 / (2 * np.pi) * np.sqrt(mat.youngs_modulus * s.izz / (mat.density * s.area * L**4))


@pytest.mark.parametrize("ny", [2, 4])
def test_thin_strip_keeps_its_bending_frequency(ny):
    """The FE eigen solve's lowest frequency within 2e-4 of Euler-Bernoulli (measured 1.2e-4 and
    5.9e-5: the x discretisation and the clamped root face, whose difference to the beam converges
    to about 1.5e-5 on the 3 mm strip), where the assembled Rayleigh quotient of the same
    eigenvector is off by more than 1e-3 (measured -3.6e-3 and +1.0e-2: the round-off this
    route avoids)."""
    model = _thin_strip(ny)
    modes = solve_modes(model, "cantilever", 2)
    f_eb = _f_euler_bernoulli(model)
    assert abs(modes.frequencies_hz[0] / f_eb - 1) < 2e-4
    x = modes.shapes[:, 0]
    f_assembled = np.sqrt(abs(x @ (model.K @ x)) / (x @ (model.M @ x))) / (2 * np.pi)
    assert abs(f_assembled / f_eb - 1) > 1e-3


def test_thin_strip_sid_frequency(tmp_path):
    """The complete reduction keeps it: the SID's lowest Ritz frequency of 6 eigenmodes + the tip's
    static modes within 2e-4 of Euler-Bernoulli."""
    from reducer.reduce import reduce

    model = _thin_strip(4)
    ms = tmp_path / "ms.toml"
    ms.write_text('name = "thin"\nframe = "tangent"\northonormalise = true\n'
                  '[[eigenmodes]]\nsupport = "cantilever"\ndirection = "any"\ncount = 6\n'
                  '[[static]]\nname = "tip"\nsupport = "cantilever"\nload = "node_force"\nnode = "3"\ndirection = "*"\n')
    sid = reduce(model, ms)
    f = np.sort(np.asarray(sid.frequencies_hz, dtype=float))
    assert abs(f[0] / _f_euler_bernoulli(model) - 1) < 2e-4
