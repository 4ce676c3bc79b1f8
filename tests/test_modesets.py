"""Mode-set files: the paper's C1..B8 as section 2.2 defines them, the shapes against closed forms,
and every kind of bad input ending in one error naming file and field."""

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

from flexsid.errors import InputError
from reducer.basis import BasisWarning, build_basis
from reducer.modeset import load_modeset
from reducer.reduce import reduce

L, E, A, I = 2.0, 7e10, 6e-4, 4.5e-10
PAPER = {  # name: (frame, number of shape functions, eigen groups (support, direction, count), static count)
    "C1": ("chord", 2, [("simply-supported", "axial", 1), ("simply-supported", "bending", 1)], 0),
    "C2": ("chord", 6, [("simply-supported", "axial", 3), ("simply-supported", "bending", 3)], 0),
    "C3": ("chord", 15, [("simply-supported", "axial", 5), ("simply-supported", "bending", 10)], 0),
    "C4": ("chord", 6, [("pinned", "axial", 3), ("pinned", "bending", 3)], 0),
    "C5": ("chord", 2, [], 2),
    "C6": ("chord", 4, [("simply-supported", "axial", 1), ("simply-supported", "bending", 1)], 2),
    "C7": ("chord", 8, [("simply-supported", "axial", 3), ("simply-supported", "bending", 3)], 2),
    "T2": ("tangent", 6, [("cantilever", "axial", 3), ("cantilever", "bending", 3)], 0),
    "T7": ("tangent", 8, [("cantilever", "axial", 3), ("cantilever", "bending", 3)], 2),
    "B2": ("buckens", 6, [("free", "axial", 3), ("free", "bending", 3)], 0),
    "B7": ("buckens", 8, [("free", "axial", 3), ("free", "bending", 3)], 2),
    "B8": ("buckens", 9, [("free", "axial", 3), ("free", "bending", 3)], 3),
}


def _write(tmp_path, text, name="ms.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", list(PAPER))
def test_paper_modesets_as_defined(paper_beam, name):
    frame, n, eigen, nstatic = PAPER[name]
    ms = load_modeset(name)
    assert ms.frame == frame and ms.orthonormalise is None and ms.damping.kind == "none"
    assert [(g.support, g.direction, g.count) for g in ms.eigen] == eigen
    assert len(ms.static) == nstatic
    b = build_basis(paper_beam, ms)
    assert b.count == n
    want_kinds = sum(([d] * c for _, d, c in eigen), [])
    assert b.kinds[: len(want_kinds)] == want_kinds
    nd = paper_beam.named_nodes
    X = b.shapes
    held = {"chord": [nd["1"].dofs[0], nd["1"].dofs[1], nd["3"].dofs[1]], "tangent": list(nd["1"].dofs), "buckens": []}
    assert np.abs(X[held[frame]]).max(initial=0.0) < 1e-12
    assert np.allclose(np.einsum("ij,ij->j", X, paper_beam.M @ X), 1.0)  # unit modal mass


def test_static_modes_of_C5_and_B8(paper_beam):
    """Simply supported beam: tip force x gives u = F x / EA; tip torque M gives
    v = M x (x^2 - L^2) / (6 EI L); a uniform axial line load q gives u = q (L x - x^2 / 2) / EA."""
    x = paper_beam.fe.stations()
    b = build_basis(paper_beam, load_modeset("B8"))
    u_force, v_torque, u_line = b.shapes[0::3, 6], b.shapes[1::3, 7], b.shapes[0::3, 8]
    for fe, exact in ((u_force, x), (v_torque, x * (x**2 - L**2)), (u_line, L * x - x**2 / 2)):
        c = (fe @ exact) / (exact @ exact)
        assert np.allclose(fe, c * exact, atol=1e-9 * np.abs(fe).max())
    assert np.sign(u_force[-1]) > 0 and np.sign(v_torque[20]) < 0  # signs of the unit loads


def test_C4_chord_corrected_pinned_free_modes(paper_beam):
    """C4 bending: pinned-free modes W = sin(b x) + (sin bL / sinh bL) sinh(b x), tan bL = tanh bL,
    transformed to W(x) - (x / L) W(L)."""
    x = paper_beam.fe.stations()
    b = build_basis(paper_beam, load_modeset("C4"))
    for j in range(3):
        bl = brentq(lambda t: np.tan(t) - np.tanh(t), (j + 1) * np.pi + 0.1, (j + 1) * np.pi + 1.5)
        beta = bl / L

        def W(s):
            return np.sin(beta * s) + np.sin(bl) / np.sinh(bl) * np.sinh(beta * s)

        exact = W(x) - x / L * W(L)
        fe = b.shapes[1::3, 3 + j]
        c = (fe @ exact) / (exact @ exact)
        assert np.abs(fe - c * exact).max() < 2e-4 * np.abs(fe).max()
        assert abs(fe[-1]) < 1e-12 * np.abs(fe).max()


def test_interface_modesets_expand_and_drop_supported_loads(paper_beam):
    b = build_basis(paper_beam, load_modeset("tangent_n_plus_interface"))
    assert b.count == 6 + 2 * 2 + 2  # forces x, y at nodes 2, 3; torques at 2, 3 (root: clamped)
    assert any("taken by the cantilever support" in n for n in b.notes)
    b = build_basis(paper_beam, load_modeset("chord_n_plus_interface"))
    assert b.count == 6 + 3 + 3  # force x, y at 2, force x at 3; torques at 1, 2, 3


def test_orthonormalise_same_span(paper_beam, tmp_path):
    b0 = build_basis(paper_beam, load_modeset("C7"))
    b1 = build_basis(paper_beam, load_modeset("C7_orthonormal"))
    M = paper_beam.M
    assert np.allclose(b1.shapes.T @ (M @ b1.shapes), np.eye(8), atol=1e-13)
    # every C7 shape lies in the span of the orthonormal basis: its M-projection reproduces it
    P = b1.shapes @ (b1.shapes.T @ (M @ b0.shapes))
    assert np.abs(P - b0.shapes).max() < 1e-9 * np.abs(b0.shapes).max()
    assert b1.types == ["ritz"] * 8 and np.all(np.diff([float(n.split()[-2]) for n in b1.names]) > 0)


def test_dependent_shapes(paper_beam, tmp_path):
    text = ('frame = "chord"\n[[static]]\nname = "a"\nsupport = "simply-supported"\nload = "node_force"\nnode = "3"\n'
            'direction = "x"\n[[static]]\nname = "b"\nsupport = "simply-supported"\nload = "node_force"\nnode = "3"\n'
            'direction = "x"\nvalue = 2.0\n')
    with pytest.raises(InputError, match="linearly dependent.*orthonormalise") as e:
        build_basis(paper_beam, load_modeset(_write(tmp_path, text)))
    assert "ms.toml" in str(e.value)
    with pytest.warns(BasisWarning, match="dropped 1 dependent"):
        b = build_basis(paper_beam, load_modeset(_write(tmp_path, "orthonormalise = true\n" + text, "o.toml")))
    assert b.count == 1


def test_damping(paper_beam, tmp_path):
    base = 'frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = 4\n'
    s = reduce(paper_beam, _write(tmp_path, base + "[damping]\nkind = \"rayleigh\"\nalpha = 0.1\nbeta = 0.001\n"),
               fields=False)
    assert np.allclose(s.De.M0, 0.1 * s.Me.M0 + 0.001 * s.Ke.M0)
    assert "alpha=0.1" in s.conventions["damping"]
    s = reduce(paper_beam, _write(tmp_path, base + "[damping]\nkind = \"modal\"\nratios = [0.01, 0.02, 0.03, 0.04]\n",
                                  "m.toml"), fields=False)
    w = 2 * np.pi * s.frequencies_hz
    assert np.allclose(s.De.M0, np.diag(2 * np.array([0.01, 0.02, 0.03, 0.04]) * w), atol=1e-9)
    assert not np.any(reduce(paper_beam, "C1", fields=False).De.M0)


BAD = [
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\nconut = 3\n', "eigenmodes[1].conut",
     "did you mean 'count'"),
    ('frame = "cord"\n[[eigenmodes]]\nsupport = "free"\ncount = 1\n', "frame", "did you mean 'chord'"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ndirection = "lateral"\ncount = 1\n',
     "eigenmodes[1].direction", "must be one of"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = 0\n', "eigenmodes[1].count", "> 0"),
    ('frame = "chord"\n[[static]]\nsupport = "simply-supported"\nload = "node_force"\nnode = "9"\n',
     "static[1].node", "unknown node '9'"),
    ('frame = "chord"\n[[static]]\nsupport = "simply-supported"\nload = "node_force"\nnode = "1"\ndirection = "x"\n',
     "static[1]", "taken by the support"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "cantilever"\ncount = 2\n', "frame", "chord frame conditions"),
    ('frame = "tangent"\n[[eigenmodes]]\nsupport = "pinned"\ncount = 2\n[[transform]]\nkind = "chord_correction"\n',
     "transform[1].kind", "frame is 'tangent'"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ndirection = "axial"\ncount = 500\n',
     "eigenmodes[1].count", "asks for 500 axial"),
    ('frame = "chord"\n', None, "defines no shape functions"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = 2\n[damping]\nkind = "modal"\n'
     'ratios = [0.1, 0.2, 0.3]\n', "damping.ratios", "3 ratios for 2 modes"),
    ('orthonormalise = "yes"\nframe = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = 2\n',
     "orthonormalise", "must be true"),
    ('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = 2\northonormalise = true\n',
     "eigenmodes[1].orthonormalise", "not a known key"),
    ('frame = "chord"\n[[eigenmodes\nsupport = 1\n', None, "not valid TOML"),
]


@pytest.mark.parametrize("text,field,message", BAD)
def test_bad_modesets_name_file_and_field(paper_beam, tmp_path, text, field, message):
    with pytest.raises(InputError) as e:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            reduce(paper_beam, _write(tmp_path, text), fields=False)
    msg = str(e.value)
    assert msg.startswith("ms.toml: ") and message in msg and "\n" not in msg
    if field:
        assert e.value.field == field


def test_unknown_modeset_name_lists_the_shipped_ones():
    with pytest.raises(InputError, match="C7") as e:
        load_modeset("C77")
    assert str(e.value).startswith("C77: is neither a mode-set file nor a shipped mode set (B2, B7")
