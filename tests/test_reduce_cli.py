"""`flexsid reduce | info | validate | export` as a user runs them: files, output, exit codes."""

import h5py
import meshio
import numpy as np
import pytest

from flexsid.cli import main
from flexsid.sid import read_sid_hdf5
from flexsid.sid_fem import read_sid_fem


@pytest.fixture(scope="module")
def c7_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "c7.sid.h5"
    assert main(["reduce", "paper_beam", "--modeset", "C7", "-o", str(out)]) == 0
    return out


def test_reduce_writes_a_valid_sid(c7_file, capsys):
    sid = read_sid_hdf5(c7_file)
    assert sid.nq == 8 and sid.frame_type == "chord" and sid.mass == pytest.approx(10.08)


def test_reduce_with_params_and_file_modeset(tmp_path, capsys):
    ms = tmp_path / "mine.toml"
    ms.write_text('frame = "tangent"\n[[eigenmodes]]\nsupport = "cantilever"\ncount = 3\n')
    out = tmp_path / "m.sid.h5"
    assert main(["reduce", "paper_beam", "--modeset", str(ms), "-o", str(out), "--param",
                 "discretisation.elements=20", "--no-fields"]) == 0
    sid = read_sid_hdf5(out)
    assert sid.mesh is None and int(sid.provenance["model_ndof"]) == 63
    assert "discretisation.elements" in sid.provenance["model_overrides"]
    assert "3 elastic coordinates" in capsys.readouterr().out


def test_info(c7_file, capsys):
    assert main(["info", str(c7_file)]) == 0
    out = capsys.readouterr().out
    assert "paper_beam / C7: chord frame, 8 elastic coordinates" in out
    assert "mass 10.08 kg" in out and "zz 13.44" in out
    assert "0.981748  bending" in out and "397.887  axial" in out
    assert "Ct: " in out and "Me: order 0" in out and "psi: zero" in out


def test_validate_ok_and_failing(c7_file, tmp_path, capsys):
    assert main(["validate", str(c7_file)]) == 0
    assert "identities hold" in capsys.readouterr().out
    bad = tmp_path / "bad.sid.h5"
    bad.write_bytes(c7_file.read_bytes())
    with h5py.File(bad, "a") as f:
        f["Gr/M0"][2, 0] += 0.5
        f["frame/3/origin/M1"][1, 0, 3] += 1.0
    assert main(["validate", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "FAIL  Gr_k + Gr_k^T = 2 J.M1_k" in out and "FAIL  frame 3: origin.M1 = phi.M0" in out


def test_validate_damaged_file_one_line(c7_file, tmp_path, capsys):
    bad = tmp_path / "cut.sid.h5"
    bad.write_bytes(c7_file.read_bytes()[:5000])
    assert main(["validate", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexsid validate: error: cut.sid.h5: ") and "\n" not in err


def test_export_sid_fem_and_vtu(c7_file, tmp_path, capsys):
    txt, vtu = tmp_path / "c7.SID_FEM", tmp_path / "c7.vtu"
    assert main(["export", str(c7_file), "--format", "sid_fem", "-o", str(txt)]) == 0
    s = read_sid_fem(txt)
    assert np.array_equal(s.Ke.M0, read_sid_hdf5(c7_file).Ke.M0)
    assert main(["export", str(c7_file), "--format", "vtu", "-o", str(vtu)]) == 0
    mesh = meshio.read(vtu)
    assert mesh.point_data["mode_1"].shape == (41, 3) and "mode_8_theta" in mesh.point_data
    sid = read_sid_hdf5(c7_file)
    assert np.array_equal(mesh.point_data["mode_4"], sid.fields["displacement"][3])


def test_export_vtu_needs_fields(tmp_path, capsys):
    out = tmp_path / "nf.sid.h5"
    assert main(["reduce", "paper_beam", "--modeset", "C1", "-o", str(out), "--no-fields"]) == 0
    assert main(["export", str(out), "--format", "vtu", "-o", str(tmp_path / "x.vtu")]) == 1
    assert "nf.sid.h5: mesh holds no mesh" in capsys.readouterr().err


@pytest.mark.parametrize("args,fragment", [
    (["reduce", "paper_beam", "--modeset", "C9", "-o", "X"], "C9: is neither a mode-set file nor a shipped mode set"),
    (["reduce", "no_such_model", "--modeset", "C7", "-o", "X"], "no_such_model"),
])
def test_bad_input_one_line(tmp_path, capsys, args, fragment):
    args = [a if a != "X" else str(tmp_path / "x.sid.h5") for a in args]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert fragment in err and "\n" not in err and err.startswith("flexsid reduce: error: ")
    assert not (tmp_path / "x.sid.h5").exists()


def test_bad_modeset_field_one_line(tmp_path, capsys):
    ms = tmp_path / "typo.toml"
    ms.write_text('frame = "chord"\n[[static]]\nsupport = "simply-supported"\nload = "node_force"\nnode = "3"\n'
                  'directon = "x"\n')
    assert main(["reduce", "paper_beam", "--modeset", str(ms), "-o", str(tmp_path / "x.sid.h5")]) == 1
    err = capsys.readouterr().err.strip()
    assert err == ("flexsid reduce: error: typo.toml: static[1].directon is not a known key "
                   "(did you mean 'direction'?)")


def test_reduce_2d_model(tmp_path, capsys):
    from flexsid.paths import data_dir

    if not (data_dir() / "models" / "paper_beam_2d.toml").is_file():
        pytest.skip("data/models/paper_beam_2d.toml not present")
    out = tmp_path / "b2.sid.h5"
    assert main(["reduce", "paper_beam_2d", "--modeset", "T7", "-o", str(out)]) == 0
    assert main(["validate", str(out)]) == 0
    vtu = tmp_path / "b2.vtu"
    assert main(["export", str(out), "--format", "vtu", "-o", str(vtu)]) == 0
    mesh = meshio.read(vtu)
    assert "quad9" in mesh.cells_dict and mesh.point_data["mode_1_stress"].shape[1] == 3
