"""`flexsid modes` and `flexsid demo` as a user runs them: JSON keys, PNG, VTU, exit codes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from flexsid.cli import main
from preprocess.closed_form import bending_frequencies


def test_modes_json_plot_vtu(tmp_path):
    out, png, vtu = tmp_path / "m.json", tmp_path / "m.png", tmp_path / "m.vtu"
    rc = main(["modes", "paper_beam", "--bc", "cantilever", "--count", "4", "--json", str(out),
               "--plot", str(png), "--vtu", str(vtu)])
    assert rc == 0
    data = json.loads(out.read_text())
    f = np.array(data["frequencies_hz"])
    assert f.size == 4 and np.all(np.diff(f) > 0)
    assert np.allclose(f, bending_frequencies("cantilever", 4, 2.0, 7e10, 4.5e-10, 8400.0, 6e-4), rtol=1e-4)
    assert data["kinds"] == ["bending"] * 4
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import meshio

    mesh = meshio.read(vtu)
    assert {"mode_1", "mode_4"} <= set(mesh.point_data)
    assert mesh.point_data["mode_1"].shape == (41, 3)


def test_free_modes_exclude_rigid(tmp_path):
    out = tmp_path / "f.json"
    assert main(["modes", "paper_beam", "--bc", "free", "--count", "3", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data["rigid_modes_removed"]) == 3
    assert abs(data["frequencies_hz"][0] / bending_frequencies("free", 1, 2.0, 7e10, 4.5e-10, 8400.0, 6e-4)[0] - 1) < 1e-4


def test_bad_model_exits_1_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[model]\nfamily = 'frame1d'\n[material]\nyoungs_modulus = -1\ndensity = 1\n")
    assert main(["modes", str(bad), "--bc", "free"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml: material.youngs_modulus must be > 0" in err[0]


def test_usage_error_exits_2():
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", "modes", "paper_beam", "--bc", "clamped"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "invalid choice" in r.stderr


@pytest.mark.slow  # over 10 s on the 2-core machine; runs with -m slow
def test_demo_runs(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "cantilever" in out and "largest bending deviation" in out
