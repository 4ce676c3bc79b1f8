"""A new user's first session, as one test, from a temporary folder outside the repository: the shipped
2D L-bracket mesh with two named interfaces -> modes with a plot that shows every mode -> a mode set
with static modes -> reduce -> validate -> a pendulum system of the bracket -> run, with the
stability of each equilibrium reported. The first command runs as the installed program does (a
subprocess without the repository on its path), the others in this process from the same folder.

Independent values: the bracket's mass is its area times thickness times density,
(0.3 x 0.05 + 0.05 x 0.15) m^2 x 5 mm x 7850 kg/m^3 = 0.883125 kg (exact for any mesh of the shape);
the hanging pendulum's equilibrium puts the centre of mass straight below the pin (to Newton's
residual); its tangent stiffness on the constraint manifold is the rigid pendulum's m g d
(d = distance pin - centre of mass; here the elastic deflection under its own weight changes it by
far less than the 1e-3 tolerance, ~1e-7 of d), negative when inverted.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexsid import console
from flexsid.cli import main

ROOT = Path(__file__).resolve().parents[1]
G = 9.81
MASS = (0.3 * 0.05 + 0.05 * 0.15) * 0.005 * 7850.0
# centre of mass of the two legs [m] (areas 0.015 and 0.0075 m^2 at (0.15, 0.025) and (0.275, 0.125))
COM = (0.015 * np.array([0.15, 0.025]) + 0.0075 * np.array([0.275, 0.125])) / 0.0225
ROOT_NODE = np.array([0.0, 0.025])  # the root interface's node: the centroid of the face x = 0

DATA = Path(__file__).parent / "data"  # the files the new user writes: a mode set and a system


def flexsid(cwd, *args, ok=True):
    """``flexsid ARGS`` as the installed command, run in ``cwd`` without the repository on PYTHONPATH."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", *map(str, args)], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=300)
    if ok:
        assert r.returncode == 0, f"flexsid {' '.join(map(str, args))}: {r.stderr}"
    return r


@pytest.fixture
def flexsid_here(monkeypatch, capsys):
    """``flexsid ARGS`` in this process (``flexsid.cli.main``) from ``cwd``: the steps after the first,
    without a second of interpreter start each; returns (returncode, stdout, stderr) as a subprocess."""

    def run(cwd, *args, ok=True):
        monkeypatch.chdir(cwd)
        capsys.readouterr()
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        console.configure(console.NORMAL)
        if ok:
            assert code == 0, f"flexsid {' '.join(map(str, args))}: {err}"
        return subprocess.CompletedProcess(args, code, out, err)

    return run


def _ink_per_panel(png: Path) -> list[float]:
    """Share of non-white pixels in each axes of a figure (read back from the PNG)."""
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    dark = (img < 0.9).any(axis=-1)
    h, w = dark.shape
    # the four mode panels are in one row (ncols 4): split the inner part of the image in quarters
    band = dark[int(0.15 * h):int(0.85 * h)]
    return [float(band[:, int(k * w / 4) + 5:int((k + 1) * w / 4) - 5].mean()) for k in range(4)]


def test_new_user_flow(tmp_path, flexsid_here):
    work = tmp_path / "my_project"
    work.mkdir()
    assert ROOT not in work.resolve().parents

    # 1. modes of the shipped bracket, by name, clamped at its root interface
    r = flexsid(work, "modes", "l_bracket", "--bc", "cantilever", "--count", "4", "--plot", "modes.png",
                "-o", "modes.json")
    assert "root: rigid tie to 17 mesh nodes" in r.stdout and "tip: rigid tie" in r.stdout
    assert "wrote" in r.stdout and "modes.png" in r.stdout
    assert "axial" not in r.stdout and "bending" not in r.stdout  # not a beam: no beam-like kinds
    ink = _ink_per_panel(work / "modes.png")
    assert min(ink) > 0.01, f"a mode panel is (nearly) empty: ink shares {ink}"
    modes = json.loads((work / "modes.json").read_text())
    assert len(modes["frequencies_hz"]) == 4 and modes["frequencies_hz"][0] > 0

    # 2. a mode set of the user's own: 4 eigenmodes + static modes at the tip interface
    shutil.copy(DATA / "bracket_set.toml", work)
    # 3. reduce and validate
    r = flexsid_here(work, "reduce", "l_bracket", "--modeset", "bracket_set.toml", "-o", "bracket.sid.h5")
    assert "7 elastic coordinates" in r.stdout and "wrote" in r.stdout
    r = flexsid_here(work, "validate", "bracket.sid.h5", "--json", "validate.json")
    checks = json.loads((work / "validate.json").read_text())
    assert r.returncode == 0 and "identities hold" in r.stdout
    assert checks and all(c["ok"] for c in checks["checks"])
    r = flexsid_here(work, "info", "bracket.sid.h5", "-o", "info.json")
    assert "mesh file" in r.stdout and "sha256" in r.stdout and "rigid tie" in r.stdout
    info = json.loads((work / "info.json").read_text())
    assert float(info["mass_kg"]) == pytest.approx(MASS, rel=1e-10)

    # 4. the bracket as a pendulum, run from the stable side and from the other one
    shutil.copy(DATA / "bracket_pendulum.toml", work / "pendulum.toml")
    r = flexsid_here(work, "run", "pendulum.toml", "-o", "hang.json", "--plot", "hang.png")
    assert "stable" in r.stdout and "UNSTABLE" not in r.stdout and "warning" not in r.stderr
    hang = json.loads((work / "hang.json").read_text())["analyses"]["hang"]
    assert hang["stable"] is True and hang["negative_eigenvalues"] == 0
    d = float(np.linalg.norm(COM - ROOT_NODE))
    assert hang["lowest_eigenvalue"] == pytest.approx(MASS * G * d, rel=1e-3)
    assert (work / "hang.png").stat().st_size > 0

    r = flexsid_here(work, "run", "pendulum.toml", "--param", "angle0_deg=80", "-o", "top.json")
    top = json.loads((work / "top.json").read_text())["analyses"]["hang"]
    assert top["stable"] is False and top["negative_eigenvalues"] == 1
    assert top["lowest_eigenvalue"] == pytest.approx(-MASS * G * d, rel=1e-3)
    assert "UNSTABLE" in r.stdout
    warn = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warn) == 1 and "unstable equilibrium" in warn[0] and "other side" in warn[0]

    # nothing was written into the source tree, and everything into the project folder
    assert sorted(p.name for p in work.iterdir()) == sorted(
        ["modes.png", "modes.json", "bracket_set.toml", "bracket.sid.h5", "validate.json", "info.json",
         "pendulum.toml", "hang.json", "hang.png", "top.json"])
