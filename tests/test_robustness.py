"""Failures that say what is wrong and lose nothing: exit codes, numerical failures, atomic outputs."""

import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from flexsid.atomic import atomic_path, write_text
from flexsid.cli import main
from flexsid.errors import NumericalError

ROOT = Path(__file__).resolve().parent.parent


def cli(*args):
    return subprocess.run([sys.executable, "-m", "flexsid.cli", *args], capture_output=True, text=True)


def two_part_model(d: Path) -> Path:
    def strip(x0, nx=8, ny=2, L=1.0, h=0.1):
        xs, ys = np.linspace(x0, x0 + L, nx + 1), np.linspace(-h / 2, h / 2, ny + 1)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        idx = np.arange(X.size).reshape(nx + 1, ny + 1)
        cells = np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                                 idx[:-1, 1:].ravel()])
        return np.column_stack([X.ravel(), Y.ravel()]), cells

    p1, c1 = strip(0.0)
    p2, c2 = strip(2.0)
    pts = np.vstack([p1, p2])
    meshio.write(d / "two.vtu", meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]),
                                            [("quad", np.vstack([c1, c2 + len(p1)]))]))
    (d / "two.toml").write_text('[model]\nfamily = "mesh"\n[material]\nyoungs_modulus = 7e10\ndensity = 8400.0\n'
                                '[mesh]\nfile = "two.vtu"\nthickness = 0.2\n[nodes]\n"1" = { x = 0.0 }\n'
                                '"3" = { x = 3.0 }\n')
    return d / "two.toml"


def test_exit_codes(tmp_path):
    assert cli("modes", "paper_beam", "--bc", "free", "--count", "2").returncode == 0
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "data/models/paper_beam.toml").read_text().replace("density = 8400.0", "density = -1"))
    r = cli("modes", str(bad), "--bc", "free")
    assert r.returncode == 1 and "bad.toml: material.density must" in r.stderr
    r = cli("modes", "paper_beam")  # --bc missing
    assert r.returncode == 2
    r = cli("nonsense-command")
    assert r.returncode == 2
    r = cli("modes", str(two_part_model(tmp_path)), "--bc", "cantilever")
    assert r.returncode == 3 and "falls apart into 2 parts" in r.stderr and "Traceback" not in r.stderr
    r = cli("validate", str(tmp_path / "missing.sid.h5"))
    assert r.returncode == 1 and "missing.sid.h5" in r.stderr


@pytest.mark.parametrize("count", ["-5", "0", "100000"])
def test_demo_count_out_of_range_is_a_usage_error(count, capsys):
    from flexsid.cli import main

    assert main(["demo", "--count", count, "--no-example"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flexsid demo: error: --count must be an integer from 1 to 20, got {count}"]


def test_disconnected_mesh_names_the_loose_part(tmp_path):
    from preprocess.model_file import load_model
    from preprocess.statics import StaticSolver

    model = load_model(two_part_model(tmp_path))
    with pytest.raises(NumericalError, match=r"DOFs around \(2\.5\d*, ") as exc:
        StaticSolver(model, "cantilever")
    assert "rigid-body motions" in str(exc.value)


def test_atomic_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.json"
    write_text(target, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half written")
            raise RuntimeError("crash in the middle")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]  # no temporary file left


def test_failed_reduction_leaves_previous_output(tmp_path):
    out = tmp_path / "b.sid.h5"
    assert main(["reduce", "paper_beam", "--modeset", "C1", "-o", str(out)]) == 0
    before = out.read_bytes()
    bad = tmp_path / "bad_ms.toml"
    bad.write_text((ROOT / "data/modesets/C7.toml").read_text().replace('node = "3"', 'node = "9"'))
    assert main(["reduce", "paper_beam", "--modeset", str(bad), "-o", str(out)]) == 1
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.sid.h5", "bad_ms.toml"]


def test_no_code_execution_on_inputs(tmp_path):
    """Inputs are parsed as data only: ruff's bandit rules (eval S307, exec S102, pickle S301, yaml.load
    S506, shell=True S602/S604, ...; configured in pyproject.toml) find nothing in the project, and no
    numpy load allows pickles (which no lint rule covers)."""
    import shutil

    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    r = subprocess.run([ruff, "check", "--no-cache", str(ROOT)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]
    # the same configuration flags what it is there for
    bad = tmp_path / "bad.py"
    bad.write_text("import pickle\n\n\ndef f(text, blob):\n    return eval(text), pickle.loads(blob)\n")
    r = subprocess.run([ruff, "check", "--no-cache", "--config", str(ROOT / "pyproject.toml"), str(bad)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1 and "S307" in r.stdout and "S301" in r.stdout, r.stdout
    hits = [f"{f.relative_to(ROOT)}:{i}" for pkg in ("flexsid", "preprocess", "reducer", "mbs")
            for f in (ROOT / pkg).rglob("*.py")
            for i, line in enumerate(f.read_text().splitlines(), 1) if "allow_pickle=True" in line.split("#")[0]]
    assert not hits, hits
