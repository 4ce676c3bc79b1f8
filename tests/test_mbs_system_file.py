"""System files: parameters, validation messages naming file and field, the run command's outputs."""

import json

import pytest

from flexsid.errors import InputError, UsageError
from mbs_helpers import fixture_text, tmp_dir, write_system

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
PENDULUM = ROOT / "data" / "systems" / "pendulum_rigid.toml"


def _load(path, overrides=None):
    from mbs.system_file import load_system_file

    return load_system_file(path, overrides or {})


def test_parameters_and_expressions_and_override():
    doc = _load(PENDULUM, {"mass": 3.0})
    body = doc.data["bodies"][0]
    assert body["mass"] == 3.0
    assert body["inertia"][1] == pytest.approx(3.0 * 1.0 / 12)
    assert body["com"][0] == pytest.approx(0.5)


@pytest.mark.parametrize("edit, where", [
    (("type = \"revolute\"", "type = \"revolut\""), "joints[0].type"),
    (("mass = \"$mass\"", "mass = \"$mas\""), "bodies[0].mass"),
    (("mass = \"$mass\"", "mass = -1.0"), "bodies[0].mass"),
    (("name = \"pivot\"", "name = \"pivot\"\ndamping = 3"), "joints[0].damping"),
    (("markers = [\"ground.O\", \"rod.origin\"]", "markers = [\"ground.X\", \"rod.origin\"]"), "joints[0].markers[0]"),
    (("com = [\"${length / 2}\", 0.0, 0.0]", "com = [\"${length / }\", 0.0, 0.0]"), "bodies[0].com[0]"),
])
def test_errors_name_file_and_field(edit, where):
    from mbs.system_file import build_system

    text = PENDULUM.read_text().replace(*edit)
    p = write_system(text, "bad")
    with pytest.raises(InputError) as exc:
        build_system(_load(p))
    msg = str(exc.value)
    assert msg.startswith(p.name + ": " + where), msg


def test_unknown_param_override_is_an_error():
    with pytest.raises(InputError, match="--param masss is not a parameter.*did you mean 'mass'"):
        _load(PENDULUM, {"masss": 1.0})
    from mbs.parameters import parse_overrides

    assert parse_overrides(["k=300", "flag=true", "v=[0, 1]", "s=abc"]) == {"k": 300, "flag": True, "v": [0, 1], "s": "abc"}
    with pytest.raises(UsageError):
        parse_overrides(["novalue"])


def test_missing_sid_file_named():
    text = """
[system]
[[bodies]]
name = "beam"
type = "flexible"
sid = "nowhere.sid.h5"
"""
    from mbs.system_file import build_system

    p = write_system(text, "nosid")
    with pytest.raises(InputError, match=r"bodies\[0\].sid SID file not found"):
        build_system(_load(p))


def test_run_command_writes_json_csv_png(capsys):
    from flexsid.cli import main

    out = tmp_dir() / "cli"
    out.mkdir(exist_ok=True)
    rc = main(["run", str(PENDULUM), "--param", "angle0_deg=-80", "--json", str(out / "p.json"),
               "--csv", str(out / "p.csv"), "--plot", str(out / "p.png"), "--no-progress"])
    assert rc == 0
    d = json.loads((out / "p.json").read_text())
    assert d["parameters"]["angle0_deg"] == -80
    hang = d["analyses"]["hanging"]["final"]
    assert hang["outputs"]["tip"][1] == pytest.approx(-1.0, abs=1e-12)
    swing = d["analyses"]["swing"]
    assert len(swing["time_series"]["t"]) == 501
    csv = (out / "p.csv").read_text().splitlines()  # one dynamic analysis: the --csv file itself
    assert csv[0].startswith("t,tip.x,tip.y") and len(csv) == 502
    assert (out / "p.png").stat().st_size > 1000 and (out / "p_history.png").stat().st_size > 1000
    assert "hanging (static" in capsys.readouterr().out


def test_run_command_bad_input_exit_code(capsys):
    from flexsid.cli import main

    rc = main(["run", str(PENDULUM), "--param", "nosuch=1"])
    assert rc == 1
    assert "nosuch is not a parameter" in capsys.readouterr().err


def test_redundant_planar_loop_rows_detected():
    """A planar four-bar of spatial revolute joints has redundant out-of-plane rows: they are
    found and switched off, and the static equilibrium is still found."""
    text = fixture_text("mbs_system_file_fourbar.toml")
    from mbs_helpers import run_file

    p = write_system(text, "fourbar")
    res = run_file(p)["eq"]
    assert len(res["redundant_constraints"]) == 3
    rx = res["final"]["reactions"]
    Fy = rx["A"]["i"]["F_inertial"][1] + rx["D"]["i"]["F_inertial"][1]
    assert Fy == pytest.approx(-3.0 * 9.81, rel=1e-10)


def test_run_result_holds_the_objects_behind_each_record():
    """run_analyses gives a RunResult: per analysis its record, the system it ran on, the samples of a
    dynamic run and the final state; records() adds the state to each record, as the JSON has it."""
    import numpy as np

    from mbs.run_result import FinalState, RunResult
    from mbs.runner import run_analyses

    doc = _load(ROOT / "tests" / "data" / "mbs_rigid_pendulum.toml", {"t_end": 0.02, "rtol": 1e-6})
    run = run_analyses(doc, progress=False)
    assert isinstance(run, RunResult) and list(run.analyses) == ["swing"]
    ar = run.analyses["swing"]
    assert ar.record["status"] == "finished" and not any(k.startswith("_") for k in ar.record)
    assert isinstance(ar.state, FinalState) and ar.state.t == ar.dynamic.t[-1] == ar.record["t"]
    assert np.array_equal(ar.state.x, ar.dynamic.x[-1]) and ar.built.system.nx == len(ar.state.x)
    rec = run.records()["swing"]
    assert list(rec)[-1] == "state" and rec["state"]["x"] == ar.state.x.tolist()
    assert "state" not in ar.record  # the record itself stays as the analysis left it


def test_only_the_sid_adapter_reads_the_sids_side_groups():
    """The SID's side groups, mesh and fields are read in mbs/sid_adapter.py alone (into BodyData)."""
    import re

    pattern = re.compile(r"groups\[|groups\.get|\.mesh\b|\.fields\b|\.sid\b")
    hits = [f"{p.name}:{i}: {line.strip()}" for p in sorted((ROOT / "mbs").glob("*.py")) if p.name != "sid_adapter.py"
            for i, line in enumerate(p.read_text().splitlines(), 1)
            if pattern.search(line) and not line.lstrip().startswith(("from ", "import ", "#", '"""'))]
    assert hits == []
