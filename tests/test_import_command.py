"""flexsid import DECK -o MODEL.toml: a model file for a CalculiX deck, its node sets as named nodes.

Independent values: CalculiX 2.20's own *FREQUENCY results on the same decks
(tests/data/ccx/ccx_reference.json, ROOT held in ux, uy, uz: the rigid tie of ROOT to a clamped node).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main
from flexsid.sid import check_identities, read
from preprocess.eigen import solve_modes
from preprocess.model_file import load_model
from preprocess.supports import make_support
from reducer.reduce import reduce_to_file

CCX = Path(__file__).resolve().parent / "data" / "ccx"
REFERENCE = json.loads((CCX / "ccx_reference.json").read_text())["cases"]


MODESET = Path(__file__).parent / "data" / "buckens_interfaces_raw.toml"  # 6 free + unit loads at every node


def _import(tmp_path, case: str, capsys) -> Path:
    out = tmp_path / f"{case}.toml"
    assert main(["import", str(CCX / f"{case}_mesh.inp"), "-o", str(out)]) == 0
    assert "wrote model file" in capsys.readouterr().out
    return out


@pytest.mark.parametrize("case, extra", [("hex20", ""), ("tet10", 'mass_rule = "ccx"\n')])
def test_imported_deck_against_calculix(tmp_path, capsys, case, extra):
    out = _import(tmp_path, case, capsys)
    doc = tomllib.loads(out.read_text())
    assert doc["model"]["family"] == "mesh" and "material" not in doc  # the deck's *MATERIAL is used
    assert {k: (v["set"], v["interface"]) for k, v in doc["nodes"].items()} == {"root": ("ROOT", "averaging"),
                                                                                 "tip": ("TIP", "averaging")}
    # the user's edit: the root face clamped rigidly, as ccx's *BOUNDARY ROOT, 1, 3 holds it (the
    # averaging tie at the free tip adds no stiffness)
    text = out.read_text().replace('{ set = "ROOT", interface = "averaging" }', '{ set = "ROOT", interface = "rigid" }')
    if extra:  # CalculiX's C3D10 mass rule (docs/calculix-reference.md)
        text = text.replace("[mesh]\n", "[mesh]\n" + extra)
    out.write_text(text)
    model = load_model(str(out))
    f = solve_modes(model, make_support(model, "cantilever", root="root"), count=12).frequencies_hz
    ref = np.asarray(REFERENCE[case]["clamped_hz"])
    # the same deck assembled by flexsid and by ccx: 1e-4 asked; measured 2e-7 (hex20) and 4e-7 (tet10)
    assert np.abs(f / ref - 1).max() < 1e-5


def test_imported_deck_reduces_with_static_modes_at_both_interfaces(tmp_path, capsys):
    out = _import(tmp_path, "hex20", capsys)
    ms = MODESET
    reduce_to_file(load_model(str(out)), ms, tmp_path / "deck.sid.h5")
    sid = read(tmp_path / "deck.sid.h5")
    names = sid.mode_names
    # inertia-relief forces and torques about three axes at each of the two named nodes
    for node in ("root", "tip"):
        assert sum(node in n and n.startswith("static") for n in names) == 6, names
    bad = [(n, d) for n, ok, d in check_identities(sid) if not ok]
    assert not bad
    assert set(sid.frames) == {"root", "tip"}


def test_a_file_that_is_no_deck_is_one_line(tmp_path, capsys):
    p = tmp_path / "x.txt"
    p.write_text("nothing\n")
    assert main(["import", str(p), "-o", str(tmp_path / "m.toml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a deck flexsid imports" in err[0] and "Abaqus/CalculiX (.inp)" in err[0]
    assert not (tmp_path / "m.toml").exists()


def test_import_of_a_nastran_solid_deck_names_its_sets(tmp_path, capsys):
    out = tmp_path / "n.toml"
    assert main(["import", str(Path(__file__).resolve().parent / "data" / "nastran" / "hex20_small.bdf"),
                 "-o", str(out)]) == 0
    doc = tomllib.loads(out.read_text())
    assert {k: v["set"] for k, v in doc["nodes"].items()} == {"set1_2": "SET1_2", "spc_1": "SPC_1"}
    model = load_model(str(out))
    assert model.meta["material_source"].startswith("deck MAT1")
    assert set(model.named_nodes) == {"set1_2", "spc_1"}


def test_import_of_a_bar_deck_names_its_set_grids(tmp_path, capsys):
    """A CBEAM deck: the grids of its SPC1 / SET1 sets become named nodes directly (set = "GRID_<id>",
    no tie); more in tests/test_deck_rigid_ties.py."""
    deck = Path(__file__).resolve().parent / "data" / "nastran" / "frame_pbeam.bdf"
    assert main(["import", str(deck), "-o", str(tmp_path / "f.toml")]) == 0
    doc = tomllib.loads((tmp_path / "f.toml").read_text())
    assert doc["nodes"] and all(v["set"].startswith("GRID_") and "interface" not in v for v in doc["nodes"].values())
    assert load_model(str(tmp_path / "f.toml")).family == "frame3d"
