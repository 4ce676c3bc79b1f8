"""`flexsid modes | reduce | info | validate | export` show what was assumed: interface ties, the mesh
file and its digest, mode kinds that fit the body; JSON records of info and validate; usage errors;
'wrote' lines (and none with -q); stage timings with -v."""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from flexsid import console
from flexsid.cli import build_parser, main
from flexsid.paths import data_dir
from flexsid.sid import read_sid_hdf5, write_sid_hdf5

MESH = data_dir() / "meshes" / "stocky_strip_quad9.msh"
MESH_MODEL = (Path(__file__).parent / "data" / "mesh_model_template.toml").read_text()  # {file}, {left}, {extra}
ANY2 = 'frame = "tangent"\n[[eigenmodes]]\nsupport = "cantilever"\ncount = 2\n'
AXIAL1 = 'frame = "tangent"\n[[eigenmodes]]\nsupport = "cantilever"\ndirection = "axial"\ncount = 1\n'
BEAM_KINDS = {"axial", "bending", "other"}
NEUTRAL_KINDS = {"x-dominant", "y-dominant", "mixed"}
MINE = ("modes", "reduce", "info", "validate", "export")


@pytest.fixture(autouse=True)
def _restore_console():
    yield
    console.configure(console.NORMAL)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sidcmd")
    (d / "mesh_model.toml").write_text(MESH_MODEL.format(file=MESH.as_posix(), left="left", extra=""))
    (d / "any2.toml").write_text(ANY2)
    (d / "axial1.toml").write_text(AXIAL1)
    return d


@pytest.fixture(scope="module")
def mesh_sid(work) -> Path:
    out = work / "mesh.sid.h5"
    assert main(["-q", "reduce", str(work / "mesh_model.toml"), "--modeset", str(work / "any2.toml"),
                 "-o", str(out), "--no-fields"]) == 0
    return out


@pytest.fixture(scope="module")
def c1_sid(work) -> Path:
    out = work / "c1.sid.h5"
    assert main(["-q", "reduce", "paper_beam", "--modeset", "C1", "-o", str(out), "--no-fields"]) == 0
    return out


def bracket(folder: Path) -> Path:
    """An L-shaped plate (2 m x 1 m less its upper right quarter, 10 mm thick), linear quads in a
    VTU file, tied at its left edge x = 0 and its right edge x = 2 m: a 2D part that is no beam."""
    h = 0.25
    xs, ys = np.arange(0, 2 + 1e-9, h), np.arange(0, 1 + 1e-9, h)
    nx = xs.size
    pts = np.array([[x, y] for y in ys for x in xs])
    cells = [[j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i]
             for j in range(ys.size - 1) for i in range(nx - 1)
             if not (xs[i] + h / 2 > 1 and ys[j] + h / 2 > 0.5)]
    used, inv = np.unique(np.array(cells), return_inverse=True)
    meshio.write(folder / "bracket.vtu", meshio.Mesh(np.column_stack([pts[used], np.zeros(used.size)]),
                                                     [("quad", inv.reshape(-1, 4))]))
    p = folder / "bracket.toml"
    p.write_text('[model]\nname = "bracket"\nfamily = "mesh"\n[material]\nyoungs_modulus = 7.0e10\n'
                 'density = 2700.0\npoisson_ratio = 0.3\n[mesh]\nfile = "bracket.vtu"\nthickness = 0.01\n'
                 '[nodes]\n"1" = { x = 0.0 }\n"2" = { x = 2.0 }\n')
    return p


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --- ties and the mesh digest, printed and recorded ----------------------------------------------

def test_modes_prints_ties_and_mesh_digest(work, capsys):
    out = work / "modes.json"
    assert main(["modes", str(work / "mesh_model.toml"), "--bc", "cantilever", "--count", "2", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"mesh file: {MESH.as_posix()} (sha256 {digest(MESH)})" in text
    assert "1: rigid tie to 9 mesh nodes at x = 0 m, y -0.2..0.2 m; node at (0, 0) m" in text
    assert "2: averaging tie to 9 mesh nodes at x = 1 m, y -0.2..0.2 m; node at (1, 0) m" in text
    assert "3: rigid tie to 9 mesh nodes at x = 2 m" in text
    data = json.loads(out.read_text())
    assert data["mesh"] == {"mesh_file": str(MESH), "mesh_sha256": digest(MESH)}
    assert [(r["node"], r["tie"], r["mesh_nodes"]) for r in data["interfaces"]] == [
        ("1", "rigid", 9), ("2", "averaging", 9), ("3", "rigid", 9)]
    assert data["interfaces"][1]["section_y_m"] == pytest.approx([-0.2, 0.2])
    assert data["kind_scheme"] == "beam" and set(data["kinds"]) <= BEAM_KINDS


def test_frame_model_says_no_tie(capsys):
    assert main(["modes", "paper_beam", "--bc", "cantilever", "--count", "1"]) == 0
    text = capsys.readouterr().out
    assert "interfaces: none needed: nodes 1, 2, 3 are nodes of the frame mesh" in text
    assert "mesh: generated from the model file (no mesh file)" in text


def test_generated_2d_model_prints_its_ties(capsys):
    assert main(["modes", "stocky_beam_2d", "--bc", "free", "--count", "1"]) == 0
    text = capsys.readouterr().out
    assert "1: rigid tie to 17 mesh nodes at x = 0 m" in text and "2: averaging tie to 17 mesh nodes" in text


def test_sid_provenance_records_mesh_and_ties(mesh_sid):
    prov = read_sid_hdf5(mesh_sid).provenance
    assert prov["mesh_file"] == str(MESH) and prov["mesh_sha256"] == digest(MESH)
    ties = json.loads(prov["interface_ties"])
    assert [(t["node"], t["tie"]) for t in ties] == [("1", "rigid"), ("2", "averaging"), ("3", "rigid")]
    assert all(t["mesh_nodes"] == 9 for t in ties)


def test_info_prints_provenance_units_and_frames(mesh_sid, capsys):
    assert main(["info", str(mesh_sid)]) == 0
    text = capsys.readouterr().out
    assert f"mesh file: {MESH.as_posix()} (sha256 {digest(MESH)})" in text
    assert "1: rigid tie to 9 mesh nodes" in text and "2: averaging tie to 9 mesh nodes" in text
    assert "mass 1344 kg; mdCM (1344, " in text and "m in the body frame" in text
    assert "J about the body-frame origin, body axes [kg m^2]: " in text
    assert "node origins [m, body frame]: 1 at (0, 0, 0)" in text and "f [Hz]" in text
    assert "mode kinds: beam along x" in text


def test_info_json_holds_every_number(mesh_sid, work, capsys):
    out = work / "info.json"
    assert main(["info", str(mesh_sid), "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip().endswith(f"wrote JSON: {out}")
    rec = json.loads(out.read_text())
    sid = read_sid_hdf5(mesh_sid)
    assert rec["mass_kg"] == pytest.approx(1344.0)
    assert np.allclose(rec["J_kg_m2"], sid.J.M0) and np.allclose(rec["mdCM_kg_m"], sid.mdCM.M0[:, 0])
    assert rec["centre_of_mass_m"] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    assert [m["frequency_hz"] for m in rec["modes"]] == pytest.approx(list(sid.frequencies_hz))
    assert rec["modes"][0]["kind"] == "bending" and rec["modes"][0]["type"] == "eigen"
    assert rec["nodes"]["3"]["origin_m"] == pytest.approx([2.0, 0.0, 0.0], abs=1e-12)
    assert rec["mesh_file"] == {"file": str(MESH), "sha256": digest(MESH)}
    assert [t["tie"] for t in rec["interfaces"]] == ["rigid", "averaging", "rigid"]
    assert rec["first_order"]["body"]["Me"] == {"order": 0, "max_abs_M1": None}
    assert rec["first_order"]["nodes"]["1"]["origin"]["max_abs_M1"] == 0.0
    assert "body frame" in rec["units"]["mdCM_kg_m"] and "body-frame origin" in rec["units"]["J_kg_m2"]
    assert rec["not_recorded"] == [] and rec["frame"]["type"] == "tangent"
    assert main(["info", str(mesh_sid), "--json", str(work / "info2.json")]) == 0  # the same option
    assert json.loads((work / "info2.json").read_text())["modes"] == rec["modes"]


def test_older_file_says_not_recorded(c1_sid, tmp_path, capsys):
    sid = read_sid_hdf5(c1_sid)
    for key in ("mesh_file", "mesh_sha256", "interface_ties"):
        sid.provenance.pop(key)
    sid.conventions.pop("mode_kinds")
    old = tmp_path / "old.sid.h5"
    write_sid_hdf5(sid, old)
    out = tmp_path / "old.json"
    assert main(["info", str(old), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mesh file: not recorded" in text and "interfaces: not recorded" in text
    assert "mode kinds: rule not recorded" in text
    rec = json.loads(out.read_text())
    assert rec["mesh_file"] is None and rec["interfaces"] is None
    assert rec["not_recorded"] == ["mesh_file", "interfaces", "mode_kinds"]


def test_frame_sid_records_no_mesh_file(c1_sid, capsys):
    assert main(["info", str(c1_sid)]) == 0
    text = capsys.readouterr().out
    assert "mesh file: none (the model file generates its mesh)" in text
    assert "interfaces: none needed: nodes 1, 2, 3 are nodes of the frame mesh" in text


# --- validate --json -------------------------------------------------------------------------

def test_validate_json_ok_and_failing(c1_sid, tmp_path, capsys):
    import h5py

    out = tmp_path / "v.json"
    assert main(["validate", str(c1_sid), "-o", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["ok"] is True and rec["schema"]["ok"] is True and rec["rtol"] == 1e-8
    assert rec["checks"][0]["name"] == "checksum" and all(set(c) == {"name", "ok", "detail"} for c in rec["checks"])
    assert rec["identities"] == len(rec["checks"]) - 1 == rec["identities_hold"]
    assert any(c["name"] == "Me symmetric" and c["ok"] for c in rec["checks"])

    bad = tmp_path / "bad.sid.h5"
    bad.write_bytes(c1_sid.read_bytes())
    with h5py.File(bad, "a") as f:
        f["Gr/M0"][2, 0] += 0.5
    assert main(["validate", str(bad), "--json", str(out)]) == 1  # exit code unchanged by the JSON
    rec = json.loads(out.read_text())
    failed = {c["name"] for c in rec["checks"] if not c["ok"]}
    assert rec["ok"] is False and {"checksum", "Gr_k + Gr_k^T = 2 J.M1_k"} <= failed
    assert rec["identities_hold"] == rec["identities"] - len(failed - {"checksum"})


def test_validate_json_of_a_refused_file(c1_sid, tmp_path, capsys):
    cut, out = tmp_path / "cut.sid.h5", tmp_path / "cut.json"
    cut.write_bytes(c1_sid.read_bytes()[:4000])
    assert main(["validate", str(cut), "-o", str(out)]) == 1
    cap = capsys.readouterr()
    assert len(cap.err.strip().splitlines()) == 1 and f"wrote JSON: {out}" in cap.out
    rec = json.loads(out.read_text())
    assert rec["ok"] is False and rec["schema"]["ok"] is False and "cut.sid.h5" in rec["schema"]["detail"]
    assert rec["checks"] == []


# --- modes: usage --------------------------------------------------------------------------------

def test_count_with_fmax_is_a_usage_error(capsys):
    assert main(["modes", "paper_beam", "--bc", "free", "--count", "3", "--fmax", "10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--count and --fmax exclude each other" in err[0]


def test_modes_output_and_json_are_one_option(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["modes", "paper_beam", "--bc", "cantilever", "--count", "2", "-o", str(a)]) == 0
    assert main(["modes", "paper_beam", "--bc", "cantilever", "--count", "2", "--json", str(b)]) == 0
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    assert da["frequencies_hz"] == db["frequencies_hz"] and da["kinds"] == ["bending", "bending"]


# --- mode kinds fit the body ---------------------------------------------------------------------

def test_kinds_of_a_non_beam_part_are_neutral(tmp_path, capsys):
    model = bracket(tmp_path)
    out = tmp_path / "b.json"
    assert main(["modes", str(model), "--bc", "cantilever", "--count", "5", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["kind_scheme"] == "neutral" and data["beam"]["is_beam"] is False
    assert "75 %" in data["beam"]["reason"] and "not a beam" in text
    assert set(data["kinds"]) <= NEUTRAL_KINDS and not set(data["kinds"]) & {"axial", "bending"}
    share = np.array(data["energy_share_x"])
    want = np.where(share > 0.8, "x-dominant", np.where(share < 0.2, "y-dominant", "mixed"))
    assert data["kinds"] == want.tolist()
    assert "axial" not in text and "bending" not in text


def test_non_beam_refuses_beam_directions_and_reduces_with_any(tmp_path, work, capsys):
    model = bracket(tmp_path)
    out = tmp_path / "b.sid.h5"
    assert main(["reduce", str(model), "--modeset", str(work / "axial1.toml"), "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "eigenmodes[1].direction is 'axial', a beam mode kind, but bracket is not a beam" in err[0]
    assert 'use direction = "any"' in err[0] and not out.exists()
    assert main(["-q", "reduce", str(model), "--modeset", str(work / "any2.toml"), "-o", str(out), "--no-fields"]) == 0
    sid = read_sid_hdf5(out)
    assert set(sid.mode_kinds) <= NEUTRAL_KINDS and "not a beam" in sid.conventions["mode_kinds"]
    assert sid.provenance["mesh_sha256"] == digest(tmp_path / "bracket.vtu")
    assert all("axial" not in n and "bending" not in n for n in sid.refmod.ielastq)


def test_beam_check():
    from preprocess.eigen import beam_check
    from preprocess.model_file import load_model

    assert beam_check(load_model("paper_beam"))[0] and beam_check(load_model("stocky_beam_2d"))[0]
    square = load_model("stocky_beam_2d", {"section.height": 2.0, "section.area": 0.4,
                                           "section.izz": 0.2 * 2.0**3 / 12, "discretisation.elements_x": 8})
    ok, why = beam_check(square)
    assert not ok and "length/height 1 < 2" in why


def test_beam_mode_sets_unchanged(c1_sid):
    """The paper's C1 on the frame beam: one axial and one bending mode, the paper's frequencies."""
    sid = read_sid_hdf5(c1_sid)
    assert sid.mode_kinds == ["axial", "bending"]
    assert sid.frequencies_hz == pytest.approx([360.867105, 0.981748], rel=1e-6)


# --- wrote lines, -q, -v -------------------------------------------------------------------------

WROTE_RUNS = {
    "reduce": (["reduce", "paper_beam", "--modeset", "C1", "-o", "{d}/r.sid.h5", "--no-fields"],
               ["wrote SID: {d}/r.sid.h5"]),
    "modes": (["modes", "paper_beam", "--bc", "free", "--count", "1", "-o", "{d}/m.json", "--vtu", "{d}/m.vtu"],
              ["wrote JSON: {d}/m.json", "wrote VTU: {d}/m.vtu"]),
    "info": (["info", "{sid}", "-o", "{d}/i.json"], ["wrote JSON: {d}/i.json"]),
    "validate": (["validate", "{sid}", "-o", "{d}/v.json"], ["wrote JSON: {d}/v.json"]),
    "export": (["export", "{sid}", "--format", "sid_fem", "-o", "{d}/c1.SID_FEM"], ["wrote SID_FEM text: {d}/c1.SID_FEM"]),
}


@pytest.mark.parametrize("command", sorted(WROTE_RUNS))
def test_wrote_lines_and_quiet(command, c1_sid, tmp_path, capsys):
    argv, lines = WROTE_RUNS[command]
    argv = [a.format(d=tmp_path, sid=c1_sid) for a in argv]
    lines = [line.format(d=tmp_path) for line in lines]
    assert main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert all(line in out for line in lines), out
    assert main(["-q", *argv]) == 0
    cap = capsys.readouterr()
    assert not any(line.startswith("wrote ") for line in cap.out.splitlines()) and cap.err == ""


def test_stage_times_with_verbose(tmp_path, capsys):
    out = tmp_path / "v.sid.h5"
    assert main(["-v", "reduce", "paper_beam", "--modeset", "C1", "-o", str(out), "--no-fields"]) == 0
    err = capsys.readouterr().err
    for stage in ("assembly", "eigen", "static modes", "stiffening", "stresses", "write"):
        assert f"flexsid: reduce: {stage} took " in err, stage
    assert main(["reduce", "paper_beam", "--modeset", "C1", "-o", str(out), "--no-fields"]) == 0
    assert "took" not in capsys.readouterr().err


def test_help_texts_of_these_commands_are_sentences():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    bad = [f"{name} {a.option_strings or a.dest}: {a.help!r}" for name in MINE for a in sub.choices[name]._actions
           if a.help not in (None, argparse.SUPPRESS) and not isinstance(a, argparse._HelpAction)
           and not a.help.rstrip().endswith((".", ".)"))]
    assert not bad, bad


def test_no_wrote_line_inside_json_on_stdout(c1_sid, capfd):
    assert main(["validate", str(c1_sid), "-o", "/dev/stdout"]) == 0
    out = capfd.readouterr().out
    rec = json.loads(out[out.index("{"):])  # the JSON is the end of stdout: no 'wrote' line after it
    assert rec["ok"] is True and "wrote" not in out
