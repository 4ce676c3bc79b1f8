"""Numerical failures of the multibody solver say what happened, and keep what was computed."""

import json
import subprocess
import sys
from pathlib import Path

from mbs_helpers import fixture_text

ROOT = Path(__file__).resolve().parent.parent

ROD = fixture_text("mbs_failures_rod.toml")


def run(tmp_path, text, *args):
    p = tmp_path / "sys.toml"
    p.write_text(text)
    import os

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "flexsid.cli", "run", str(p), "--no-progress", *args],
                          capture_output=True, text=True, cwd=tmp_path, env=env)


def test_static_without_equilibrium_reports_load_step_and_residual(tmp_path):
    # a free rod under gravity: no joint, no equilibrium
    text = ROD.format(name="falling", extra='[[analyses]]\nname = "eq"\ntype = "static"\nload_steps = 2\n')
    r = run(tmp_path, text)
    assert r.returncode == 3, r.stderr
    msg = r.stderr.strip().splitlines()[-1]
    assert "no equilibrium found" in msg and "load factor" in msg and "residual" in msg, msg
    assert "Traceback" not in r.stderr


def test_dynamic_blow_up_stops_with_time_state_and_keeps_samples(tmp_path):
    extra = """
[[joints]]
name = "pivot"
type = "revolute"
markers = ["ground.O", "rod.origin"]

[[forces]]
name = "spring"
type = "spring_damper"
markers = ["ground.P", "rod.tip"]
stiffness = 1.0e30
length = 0.0

[[outputs]]
name = "energy"
type = "energy"

[[analyses]]
name = "swing"
type = "dynamic"
t_end = 1.0
output_step = 0.01
method = "generalized-alpha"
"""
    r = run(tmp_path, ROD.format(name="blowup", extra=extra), "--json", str(tmp_path / "out.json"),
            "--csv", str(tmp_path / "out.csv"))
    assert r.returncode == 3
    msg = r.stderr.strip().splitlines()[-1]
    assert "integration failed at t =" in msg and "state there" in msg and "samples" in msg, msg
    out = json.loads((tmp_path / "out.json").read_text())
    a = out["analyses"]["swing"]
    assert a["status"] == "failed" and "integration failed" in a["error"] and out["status"] == "failed"
    assert len(a["time_series"]["t"]) >= 1
    assert (tmp_path / "out.csv").is_file()  # one dynamic analysis: the --csv file itself
