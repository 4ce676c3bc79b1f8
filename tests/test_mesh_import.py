"""Mesh import (preprocess/mesh_import.py): meshio files as plane-stress models, named sets,
round trips through Gmsh .msh and Abaqus .inp, and the input errors."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pytest

from flexsid.errors import InputError
from flexsid.paths import data_dir
from preprocess.eigen import solve_modes
from preprocess.mesh_import import to_meshio
from preprocess.model_file import load_model

SUPPORTS = ("cantilever", "simply-supported", "free")

MODEL = (Path(__file__).parent / "data" / "mesh_model_template.toml").read_text()  # {file}, {left}, {extra}


def write_model(tmp_path: Path, file, left="left", extra="", nodes=None) -> Path:
    text = MODEL.format(file=file, left=left, extra=extra)
    if nodes is not None:
        text = text[: text.index("[nodes]")] + "[nodes]\n" + nodes
    p = tmp_path / "imported.toml"
    p.write_text(text)
    return p


def strip(element="quad9", nx=10, ny=2, h=0.4):
    """The generated plane2d reference model: L = 2 m, thickness 0.2 m."""
    return load_model("stocky_beam_2d", {
        "discretisation.elements_x": nx, "discretisation.elements_y": ny, "discretisation.element": element,
        "section.height": h, "section.area": 0.2 * h, "section.izz": 0.2 * h**3 / 12,
    })


def frequencies(model, support, n=6):
    return solve_modes(model, support, count=n).frequencies_hz


def assert_same_model(imported, reference, tol=1e-8):
    assert imported.ndof == reference.ndof
    assert imported.mass == pytest.approx(reference.mass, rel=1e-12)
    for label, node in reference.named_nodes.items():
        assert np.allclose(imported.named_nodes[label].position, node.position, atol=1e-12)
        assert imported.named_nodes[label].interface == node.interface
    for s in SUPPORTS:
        fi, fr = frequencies(imported, s), frequencies(reference, s)
        assert np.all(np.abs(fi / fr - 1) < tol), (s, fi / fr - 1)


@pytest.mark.parametrize("fmt, name, kw", [
    ("gmsh22", "strip22.msh", {"binary": False}),
    ("gmsh", "strip41.msh", {"binary": False}),
    ("gmsh", "strip41b.msh", {"binary": True}),
    ("abaqus", "strip.inp", {}),
])
def test_round_trip_same_frequencies(tmp_path, fmt, name, kw):
    ref = strip()
    meshio.write(tmp_path / name, to_meshio(ref, {"left": 0.0, "right": 2.0}), file_format=fmt, **kw)
    model = load_model(write_model(tmp_path, name))
    assert model.meta["cell_type"] == "quad9" and {"left", "right"} <= set(model.meta["mesh_sets"])
    assert_same_model(model, ref)


def test_round_trip_abaqus_node_sets_only_tri6(tmp_path):
    ref = strip("tri6")
    meshio.write(tmp_path / "tri.inp", to_meshio(ref, {"left": 0.0, "right": 2.0}, line_cells=False),
                 file_format="abaqus")
    model = load_model(write_model(tmp_path, "tri.inp"))
    assert "triangle6" in model.mesh_cells
    assert_same_model(model, ref)


@pytest.mark.parametrize("mesh_file, element", [
    ("stocky_strip_quad9.msh", "quad9"),
    ("stocky_strip_tri6.inp", "tri6"),
])
def test_shipped_meshes_match_generated_models(tmp_path, mesh_file, element):
    path = data_dir() / "meshes" / mesh_file
    assert path.stat().st_size < 200_000
    model = load_model(write_model(tmp_path, path.as_posix()))
    assert_same_model(model, strip(element, nx=20, ny=4))


def test_linear_cells_get_quadratic_fields_by_default(tmp_path):
    ref = strip("quad9")
    conn = ref.mesh_cells["quad9"][:, :4]
    used, inv = np.unique(conn, return_inverse=True)
    pts = np.column_stack([ref.mesh_points[used], np.zeros(used.size)])
    sets = {k: np.flatnonzero(np.isclose(pts[:, 0], x)) for k, x in (("left", 0.0), ("right", 2.0))}
    mesh = meshio.Mesh(pts, [("quad", inv.reshape(conn.shape))], point_sets=sets)
    meshio.write(tmp_path / "q4.inp", mesh, file_format="abaqus")
    model = load_model(write_model(tmp_path, "q4.inp"))
    assert model.meta["element"] == "quad9"
    assert_same_model(model, ref)
    linear = load_model(write_model(tmp_path, "q4.inp", extra='element = "quad4"'))
    assert linear.meta["element"] == "quad4"
    assert frequencies(linear, "cantilever", 1)[0] > frequencies(ref, "cantilever", 1)[0]  # locking


def test_vtu_with_section_cuts(tmp_path):
    ref = strip("quad9")
    meshio.write(tmp_path / "s.vtu", to_meshio(ref, line_cells=False))
    nodes = '"1" = { x = 0.0 }\n"2" = { x = 1.0 }\n"3" = { x = 2.0 }\n'
    model = load_model(write_model(tmp_path, "s.vtu", nodes=nodes))
    assert_same_model(model, ref)


def test_set_node_sits_at_the_set_centroid(tmp_path):
    ref = strip("quad9")
    m = to_meshio(ref, {"left": 0.0, "right": 2.0})
    top = np.flatnonzero(np.isclose(m.points[:, 1], 0.2) & (m.points[:, 0] > 0.45) & (m.points[:, 0] < 0.85))
    m.point_sets["top"] = top
    meshio.write(tmp_path / "t.inp", m, file_format="abaqus")
    nodes = '"1" = { set = "left" }\n"4" = { set = "top" }\n"3" = { set = "right" }\n'
    model = load_model(write_model(tmp_path, "t.inp", nodes=nodes))
    n4 = model.named_nodes["4"]
    assert np.allclose(n4.position, m.points[top, :2].mean(axis=0))
    assert n4.interface == "averaging"
    assert np.abs(model.constraints @ model.rigid_fields((0.1, 0.2))).max() < 1e-9


# -- errors --------------------------------------------------------------------------------------

def _write(tmp_path, name, points, cells, **kw):
    pts = np.column_stack([np.asarray(points, float), np.zeros(len(points))])
    meshio.write(tmp_path / name, meshio.Mesh(pts, cells, **kw), **({"file_format": "gmsh22", "binary": False}
                                                                     if name.endswith(".msh") else {}))


def test_error_unsupported_cell_type(tmp_path):
    pts = np.random.default_rng(0).random((10, 2))
    _write(tmp_path, "t10.msh", pts, [("triangle10", np.arange(10)[None, :])])
    with pytest.raises(InputError) as exc:
        load_model(write_model(tmp_path, "t10.msh"))
    msg = str(exc.value)
    assert "t10.msh" in msg and "triangle10" in msg and "quad9" in msg and "triangle6" in msg


def test_error_missing_set(tmp_path):
    ref = strip()
    meshio.write(tmp_path / "s.msh", to_meshio(ref, {"left": 0.0, "right": 2.0}), file_format="gmsh22", binary=False)
    with pytest.raises(InputError) as exc:
        load_model(write_model(tmp_path, "s.msh", left="lft"))
    e = exc.value
    assert e.field == "nodes.1.set" and e.file.endswith("imported.toml")
    assert "'lft'" in str(e) and "s.msh" in str(e) and "left" in str(e) and "right" in str(e)


def test_error_inverted_element(tmp_path):
    ref = strip()
    m = to_meshio(ref, {"left": 0.0, "right": 2.0})
    q = m.cells[0].data
    q[3] = q[3][[0, 3, 2, 1, 7, 6, 5, 4, 8]]  # clockwise
    meshio.write(tmp_path / "inv.msh", m, file_format="gmsh22", binary=False)
    with pytest.raises(InputError) as exc:
        load_model(write_model(tmp_path, "inv.msh"))
    assert "inv.msh" in str(exc.value) and "element 3 " in str(exc.value) and "inverted" in str(exc.value)


def test_error_zero_area_element(tmp_path):
    pts = [[0, 0], [1, 0], [2, 0], [0, 1]]
    _write(tmp_path, "flat.inp", pts, [("triangle", np.array([[0, 1, 3], [0, 1, 2]]))],
           point_sets={"left": np.array([0, 3]), "right": np.array([2])})
    with pytest.raises(InputError) as exc:
        load_model(write_model(tmp_path, "flat.inp"))
    assert "flat.inp" in str(exc.value) and "element 1 " in str(exc.value) and "zero area" in str(exc.value)


def test_error_no_2d_elements(tmp_path):
    _write(tmp_path, "lines.msh", [[0, 0], [1, 0], [2, 0]], [("line", np.array([[0, 1], [1, 2]]))])
    with pytest.raises(InputError) as exc:
        load_model(write_model(tmp_path, "lines.msh"))
    assert "lines.msh" in str(exc.value) and "no 2D elements" in str(exc.value) and exc.value.field == "mesh.file"


def test_error_curved_midside_node(tmp_path):
    ref = strip()
    m = to_meshio(ref, {"left": 0.0, "right": 2.0})
    m.points[m.cells[0].data[2, 5], 0] += 0.01
    meshio.write(tmp_path / "curved.msh", m, file_format="gmsh22", binary=False)
    with pytest.raises(InputError, match="curved.msh: mesh.file element 2 .*curved"):
        load_model(write_model(tmp_path, "curved.msh"))


def test_error_element_override_and_missing_file(tmp_path):
    ref = strip()
    meshio.write(tmp_path / "s.msh", to_meshio(ref, {"left": 0.0, "right": 2.0}), file_format="gmsh22", binary=False)
    with pytest.raises(InputError, match="mesh.element .*'tri6'.*quad9"):
        load_model(write_model(tmp_path, "s.msh", extra='element = "tri6"'))
    with pytest.raises(InputError, match="imported.toml: mesh.file mesh file not found"):
        load_model(write_model(tmp_path, "nothere.msh"))
    with pytest.raises(InputError, match="mesh.thikness is not a known key"):
        load_model(write_model(tmp_path, "s.msh", extra="thikness = 1.0"))


def test_error_unreadable_file(tmp_path):
    (tmp_path / "junk.msh").write_text("this is not a mesh\n")
    with pytest.raises(InputError, match="junk.msh: could not be read by meshio"):
        load_model(write_model(tmp_path, "junk.msh"))
