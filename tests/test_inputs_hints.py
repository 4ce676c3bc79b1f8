"""Input hints: a typo of a required key is named as such (the key that is missing and the one that
looks like it), in model and load-case files, as a typo of an optional key is; curved quadratic
meshes are refused with the fix."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pytest

from flexsid.cli import main
from flexsid.errors import InputError
from flexsid.paths import data_dir
from flexsid.schema import Table
from preprocess.model_file import load_model, read_model_spec
from reducer.loadcase import read_loadcase

DATA = Path(__file__).parent / "data"


def shipped_model(name: str) -> str:
    return (data_dir() / "models" / f"{name}.toml").read_text()


def typo(tmp_path, text: str, old: str, new: str, name: str = "beam.toml"):
    assert text.count(old) >= 1, old
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


def message(exc) -> str:
    s = str(exc.value)
    assert "\n" not in s
    return s


@pytest.mark.parametrize("old, new, want", [
    ("youngs_modulus =", "youngs_modulos =",
     ("beam.toml: material.youngs_modulus is required but missing ('youngs_modulos' looks like it: "
      "did you mean 'youngs_modulus'?)")),
    ("izz =", "Izz =", "beam.toml: section.izz is required but missing ('Izz' looks like it: did you mean 'izz'?)"),
    ("density =", "densty =", "beam.toml: material.density is required but missing ('densty' looks like it"),
    ("[material]", "[materials]", "beam.toml: material is required but missing ('materials' looks like it"),
    ("length =", "lenght =", "beam.toml: geometry.length is required but missing ('lenght' looks like it"),
])
def test_model_required_key_typo_gets_a_hint(tmp_path, old, new, want):
    p = typo(tmp_path, shipped_model("paper_beam"), old, new)
    with pytest.raises(InputError) as exc:
        read_model_spec(p)
    assert message(exc).startswith(want)


def test_plane2d_height_typo_gets_a_hint(tmp_path):
    p = typo(tmp_path, shipped_model("paper_beam_2d"), "height = 0.003", "hieght = 0.003", "strip.toml")
    with pytest.raises(InputError) as exc:
        read_model_spec(p)
    assert message(exc) == ("strip.toml: section.height is required for a plane2d model but missing ('hieght' "
                            "looks like it: did you mean 'height'?)")


def test_optional_key_typo_still_reads_as_unknown_key(tmp_path):
    p = typo(tmp_path, shipped_model("paper_beam"), "poisson_ratio =", "Poisson_ratio =")
    with pytest.raises(InputError, match=r"material\.Poisson_ratio is not a known key \(did you mean "
                                         r"'poisson_ratio'\?\)"):
        read_model_spec(p)


def test_no_hint_without_a_lookalike_and_none_from_a_declared_key():
    with pytest.raises(InputError) as exc:
        Table({"colour": "red"}, "m.toml", "material").number("density")
    assert message(exc) == "m.toml: material.density is required"
    t = Table({"izzy": 1.0}, "m.toml", "section")
    t.allow("izzy")  # a valid key read later is no typo
    with pytest.raises(InputError) as exc:
        t.number("izz")
    assert message(exc) == "m.toml: section.izz is required"


def test_cli_prints_the_hint_on_one_line(tmp_path, capsys):
    p = typo(tmp_path, shipped_model("paper_beam"), "youngs_modulus =", "youngs_modulos =")
    assert main(["modes", str(p), "--bc", "free"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "beam.toml: material.youngs_modulus is required but missing ('youngs_modulos' looks like it" in err[0]


LOAD = (DATA / "loadcase_every_kind.toml").read_text()


@pytest.mark.parametrize("old, new, want", [
    ("mz =", "Mz =", "load.toml: node_torque[0].mz is required but missing ('Mz' looks like it: did you mean 'mz'?)"),
    ('node = "1"', 'nod = "1"', "load.toml: node_force[0].node is required but missing ('nod' looks like it"),
    ("q0 =", "q_0 =", "load.toml: line_load[0].q0 is required but missing ('q_0' looks like it"),
    ("g = [", "gg = [", "load.toml: gravity.g is required but missing ('gg' looks like it"),
    ("normal_force =", "normalforce =",
     "load.toml: prestress.normal_force is required but missing ('normalforce' looks like it"),
])
def test_loadcase_required_key_typo_gets_a_hint(tmp_path, old, new, want):
    p = typo(tmp_path, LOAD, old, new, "load.toml")
    with pytest.raises(InputError) as exc:
        read_loadcase(p)
    assert message(exc).startswith(want)


def test_loadcase_optional_key_typo_is_an_unknown_key(tmp_path):
    p = typo(tmp_path, LOAD, "fx =", "Fx =", "load.toml")
    with pytest.raises(InputError, match=r"load.toml: node_force\[0\]\.Fx is not a known key \(did you mean 'fx'\?\)"):
        read_loadcase(p)


# -- curved quadratic meshes ------------------------------------------------------------------------

MESH_MODEL = (DATA / "mesh_strip_template.toml").read_text()  # {file}


def quadratic_strip(cell: str, nx: int = 4, length: float = 2.0, height: float = 0.4) -> meshio.Mesh:
    """A 1-element-high strip of quad9 or triangle6 cells with straight edges (midside nodes at the midpoints)."""
    xs, ys = np.linspace(0, length, 2 * nx + 1), np.linspace(0, height, 3)
    pts = np.array([[x, y, 0.0] for y in ys for x in xs])
    def n(i, j):
        return j * (2 * nx + 1) + i

    cells = []
    for e in range(nx):
        i = 2 * e
        if cell == "quad9":
            cells.append([n(i, 0), n(i + 2, 0), n(i + 2, 2), n(i, 2), n(i + 1, 0), n(i + 2, 1), n(i + 1, 2), n(i, 1),
                          n(i + 1, 1)])
        else:  # two triangle6 per square: corners, then midsides 0-1, 1-2, 2-0
            cells.append([n(i, 0), n(i + 2, 0), n(i + 2, 2), n(i + 1, 0), n(i + 2, 1), n(i + 1, 1)])
            cells.append([n(i, 0), n(i + 2, 2), n(i, 2), n(i + 1, 1), n(i + 1, 2), n(i, 1)])
    return meshio.Mesh(pts, [(cell, np.array(cells))])


def write_strip(tmp_path, mesh: meshio.Mesh, name: str):
    meshio.write(tmp_path / name, mesh, file_format="gmsh22", binary=False)
    p = tmp_path / "strip.toml"
    p.write_text(MESH_MODEL.format(file=name))
    return p


@pytest.mark.parametrize("cell, element, local, edge", [("quad9", 1, 6, "edge 2-3"), ("triangle6", 2, 4, "edge 1-2")])
def test_curved_quadratic_mesh_refused_with_the_fix(tmp_path, cell, element, local, edge):
    m = quadratic_strip(cell)
    node = m.cells[0].data[element, local]
    m.points[node, 1] += 0.05  # a midside node 5 cm off its straight edge (an arched side)
    with pytest.raises(InputError) as exc:
        load_model(write_strip(tmp_path, m, "curved.msh"))
    text = message(exc)
    assert text.startswith(f"curved.msh: mesh.file element {element} (0-based) is curved: its node {local} lies "
                           f"0.05 m off the midpoint of {edge}")
    assert "first-order elements" in text and "Mesh.SecondOrderLinear = 1" in text


def test_straight_quadratic_mesh_is_accepted(tmp_path):
    model = load_model(write_strip(tmp_path, quadratic_strip("quad9"), "straight.msh"))
    assert model.meta["cell_type"] == "quad9" and model.length == pytest.approx(2.0)
