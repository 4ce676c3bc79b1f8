"""Assembled matrices with the deck they came from (``[matrices] deck``): flexsid's own model of
the deck gives the geometric stiffness, so the SID has first-order (stiffening) terms.

Fixtures (tests/data/matrices/with_deck/): flexsid's K, M of the hex20 bar as Matrix Market with
the CalculiX deck of the same mesh (tests/data/matrices/ccx_hex20_mesh.inp, written by
make_matrices.py), CalculiX 2.20's MATRIXSTORAGE of that deck clamped at ROOT with the deck, and
the deck alone as a model. The independent reference: the SID of the deck alone, reduced with the
same mode set (its first-order terms from its own K_G).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexsid.errors import InputError
from flexsid.sid import GROUP_STIFFENING
from preprocess.matrices import DECK_K_RTOL
from preprocess.model_file import load_model
from reducer.reduce import reduce

from mode_signs import align, mode_signs  # noqa: E402

DATA = Path(__file__).parent / "data" / "matrices" / "with_deck"
MATRICES = DATA.parent
MODESET = Path(__file__).parent / "data" / "matrices" / "buckens_tip.toml"


@pytest.fixture(scope="module")
def sids(tmp_path_factory):
    ms = MODESET
    return {name: reduce(load_model(f), ms) for name, f in (("deck", DATA / "hex20_deck.toml"),
                                                            ("with_deck", DATA / "hex20_mm_deck.toml"),
                                                            ("without", MATRICES / "hex20_mm.toml"))}


def test_first_order_terms_equal_the_deck_sid(sids):
    a, b = sids["deck"], sids["with_deck"]
    s = mode_signs(a, b)
    assert not b.conventions["geometric_stiffening"].startswith("none:")
    assert b.conventions["geometric_stiffening"] == a.conventions["geometric_stiffening"]
    m, L = a.mass, 0.5
    # the stiffening parts and the whole first-order objects: 1e-8 of each object's scale (measured 3e-11:
    # K, M written with 17 digits, the same K_G of the same static solutions)
    for key, scale in (("Ct", m**0.5), ("Cr", m**0.5 * L), ("Oe", m**0.5 * L)):
        A, B = getattr(a, key).M1, align(getattr(b, key).M1, s)
        assert np.allclose(B, A, rtol=0, atol=1e-8 * max(abs(A).max(), scale)), key
    for key in ("Cr", "Oe"):
        A, B = np.asarray(a.groups[GROUP_STIFFENING][key]), align(b.groups[GROUP_STIFFENING][key], s)
        assert np.allclose(B, A, rtol=0, atol=1e-8 * abs(getattr(a, key).M1).max()), key
    assert np.any(a.groups[GROUP_STIFFENING]["Oe"])  # the check can fail: the deck's SID has them
    for k in ("phi", "psi"):
        A, B = getattr(a.frames["tip"], k).M1, align(getattr(b.frames["tip"], k).M1, s)
        assert np.any(A) and np.allclose(B, A, rtol=0, atol=1e-8 * abs(A).max()), k


def test_without_the_deck_none_as_today(sids):
    b = sids["without"]
    assert b.conventions["geometric_stiffening"].startswith("none:")
    assert not np.any(b.groups[GROUP_STIFFENING]["Oe"]) and not np.any(b.frames["tip"].phi.M1)




@pytest.mark.parametrize("name, warns", [("without", True), ("with_deck", False)])
def test_run_warns_only_without_the_deck(sids, tmp_path, caplog, name, warns):
    from test_matrices_family import no_stiffness_warnings

    hits = no_stiffness_warnings(sids[name], tmp_path, caplog)
    assert len(hits) == (1 if warns else 0), hits


def test_calculix_matrices_equal_the_deck_k():
    m = load_model(DATA / "ccx_deck.toml")
    # ccx writes 14 significant digits and carries its Gauss abscissae to 15: measured 7e-15 of max |K|,
    # far inside DECK_K_RTOL = 1e-6 (what single-precision files, 7 digits, would still pass)
    assert m.meta["deck_k_deviation"] < 1e-12 < DECK_K_RTOL
    assert m.meta["geometric_stiffness"] is True and "ccx_hex20_mesh.inp" in m.meta["geometric_stiffness_source"]
    n0 = m.ndof - 6
    u = np.zeros(m.ndof)
    u[:n0] = np.random.default_rng(1).standard_normal(n0) * 1e-6
    KG = m.geometric_stiffness(u=u)
    assert KG.shape == (m.ndof, m.ndof) and abs(KG - KG.T).max() <= 1e-12 * abs(KG).max()
    assert not np.any(KG[n0:].toarray())  # the master DOFs of the tie carry none


def _copy_case(tmp_path, deck_edit=None, matrices_extra=""):
    deck = (MATRICES / "ccx_hex20_mesh.inp").read_text()
    (tmp_path / "deck.inp").write_text(deck_edit(deck) if deck_edit else deck)
    body = (DATA / "hex20_mm_deck.toml").read_text().replace('deck = "../ccx_hex20_mesh.inp"', 'deck = "deck.inp"')
    body = body.replace('"../', f'"{MATRICES.as_posix()}/').replace("[nodes]", matrices_extra + "[nodes]")
    (tmp_path / "m.toml").write_text(body)
    return tmp_path / "m.toml"


@pytest.mark.parametrize("deck_edit, extra, pattern", [
    (lambda s: s.replace("\n2, 0.0, 0.0, 0.015\n", "\n2, 0.0, 0.0, 0.016\n"), "",
     r"places node 2 0.001 m from the matrices' node file"),
    (lambda s: s.replace("\n56, ", "\n956, ").replace(", 56,", ", 956,").replace(", 56\n", ", 956\n"), "",
     "without node 56"),
    (None, "", None),
])
def test_deck_nodes_must_match(tmp_path, deck_edit, extra, pattern):
    f = _copy_case(tmp_path, deck_edit, extra)
    if pattern is None:
        assert load_model(f).meta["geometric_stiffness"] is True
        return
    with pytest.raises(InputError, match=pattern) as e:
        load_model(f)
    assert "\n" not in str(e.value)


def test_deck_of_another_material_is_refused(tmp_path):
    f = _copy_case(tmp_path, lambda s: s.replace("210000000000.0", "200000000000.0"))
    with pytest.raises(InputError, match=r"model's K differs from the matrices' K by 0.0476 of max \|K\|") as e:
        load_model(f)
    assert "\n" not in str(e.value)


def test_geometric_stiffness_without_deck_still_refused():
    m = load_model(MATRICES / "hex20_mm.toml")
    with pytest.raises(InputError, match="deck = the mesh they came from"):
        m.geometric_stiffness(u=np.zeros(m.ndof))


def test_ansys_full_with_its_archive(tmp_path):
    """The package's file.full (HexBeam clamped at z = 0) with HexBeam.cdb as the deck and file.rst's
    material (tests/test_deck_ansys.py pairs them): the archive's model (SOLID186, 2 x 2 x 2 reduced
    rule, Ansys's default) has the .full's K to round-off (measured 2.5e-13 of max |K|)."""
    import os

    pr = pytest.importorskip("ansys.mapdl.reader")
    ex = Path(os.path.dirname(pr.__file__)) / "examples"
    mat = pr.read_binary(str(ex / "file.rst")).materials[1]
    f = tmp_path / "full.toml"
    f.write_text(f'[model]\nfamily = "matrices"\n[matrices]\nstiffness = "{(ex / "file.full").as_posix()}"\n'
                 f'deck = "{(ex / "HexBeam.cdb").as_posix()}"\n[material]\nyoungs_modulus = {float(mat["EX"])!r}\n'
                 f'poisson_ratio = {float(mat["NUXY"])!r}\ndensity = {float(mat["DENS"])!r}\n')
    m = load_model(f)
    assert m.meta["geometric_stiffness"] is True and m.meta["deck_k_deviation"] < 1e-11
