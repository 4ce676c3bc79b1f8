"""Hostile system files and interrupted runs, tried as an attacker would, through ``flexsid run``.

Every case starts from a shipped system file (data/systems/pendulum_rigid.toml, with its dynamic
analysis cut to 0.02 s, or cantilever_flexible.toml with a SID made by the reducer), applies one
hostile edit and runs the command in a subprocess: exit 1 (2 for a bad command line), one line on
stderr that names the file (and the field), no traceback, nothing written outside tmp_path.
A Ctrl-C or a numerical failure in a later analysis keeps the analyses that finished.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PENDULUM = (ROOT / "data" / "systems" / "pendulum_rigid.toml").read_text().replace("t_end = 5.0", "t_end = 0.02")
CANTILEVER = (ROOT / "data" / "systems" / "cantilever_flexible.toml").read_text().replace("t_end = 6.0", "t_end = 0.01")
FILE = "attack.toml"


def _popen(tmp_path, text, *args, env=None, name=FILE):
    p = tmp_path / name
    p.write_text(text)
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1", **(env or {})}
    return subprocess.Popen([sys.executable, "-m", "flexsid.cli", "run", str(p), "--no-progress", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=full_env)


def run_cli(tmp_path, text, *args, env=None, timeout=60):
    """(returncode, stdout, stderr) of ``flexsid run`` on ``text``; the process is killed in any case."""
    proc = _popen(tmp_path, text, *args, env=env)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def _edit(text, edits):
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


MASS = 'mass = "$mass"'
INERTIA = 'inertia = [1.0e-6, "${mass * length**2 / 12}", "${mass * length**2 / 12}"]'
ANGLE = 'angle_deg = "$angle0_deg"'
POINTS = 'points = { tip = ["$length", 0.0, 0.0] }'
GRAVITY = "gravity = [0.0, -9.81, 0.0]"
T_END = "t_end = 0.02"
STEP = "output_step = 0.01"
BODY = 'name = "rod"'
SPRING = '\n[[forces]]\nname = "k"\ntype = "spring_damper"\nmarkers = ["ground.O", "rod.tip"]\n'


def _bodies(n):
    return "".join(f'\n[[bodies]]\nname = "b{k}"\ntype = "rigid"\nmass = 1.0\ninertia = [1.0, 1.0, 1.0]\n'
                   for k in range(n))


# id, edits [(old, new)], extra command-line arguments, exit code, fragment of the message
CASES = [
    # parameters and expressions
    ("expr_exp_overflow", [(MASS, 'mass = "${exp(1000)}"')], [], 1, "bodies[0].mass"),
    ("expr_2000_terms", [(MASS, 'mass = "${' + "+".join(["1"] * 2000) + '}"')], [], 1, "bodies[0].mass"),
    ("expr_deep_unary", [(MASS, 'mass = "${' + "-" * 600 + '1}"')], [], 1, "bodies[0].mass"),
    ("expr_nested_parentheses", [(MASS, 'mass = "${' + "(" * 300 + "1" + ")" * 300 + '}"')], [], 1, "bodies[0].mass"),
    ("expr_power_tower", [(MASS, 'mass = "${9**9**9}"')], [], 1, "bodies[0].mass"),
    ("expr_integer_overflow", [(MASS, 'mass = "${' + "9" * 400 + " * " + "9" * 400 + '}"')], [], 1,
     "bodies[0].mass"),
    ("expr_long_integer", [(MASS, 'mass = "${1' + "0" * 5000 + '}"')], [], 1, "bodies[0].mass"),
    ("expr_inf_literal", [(MASS, 'mass = "${1e999 - 1e999 + 1}"')], [], 1, "bodies[0].mass"),
    ("expr_product_overflow", [(MASS, 'mass = "${1e300 * 1e300}"')], [], 1, "bodies[0].mass"),
    ("expr_division_by_zero", [(MASS, 'mass = "${1 / (length - 1)}"')], [], 1, "bodies[0].mass"),
    ("expr_modulo_zero", [(MASS, 'mass = "${1 % 0}"')], [], 1, "bodies[0].mass"),
    ("expr_zero_negative_power", [(MASS, 'mass = "${0 ** -1}"')], [], 1, "bodies[0].mass"),
    ("expr_sqrt_negative", [(MASS, 'mass = "${sqrt(-1)}"')], [], 1, "bodies[0].mass"),
    ("expr_fractional_power_negative", [(MASS, 'mass = "${(-8) ** 0.5}"')], [], 1, "bodies[0].mass"),
    ("expr_wrong_arity", [(MASS, 'mass = "${atan2(1)}"')], [], 1, "bodies[0].mass"),
    ("expr_python_attribute", [(MASS, 'mass = "${().__class__}"')], [], 1, "bodies[0].mass"),
    ("expr_string_repeat", [(MASS, "mass = \"${'a' * 99999999}\"")], [], 1, "bodies[0].mass"),
    ("expr_lambda", [(MASS, 'mass = "${(lambda: 1)()}"')], [], 1, "bodies[0].mass"),
    ("param_expression_overflow", [("length = 1.0", 'length = "${exp(710)}"')], [], 1, "parameters.length"),
    ("param_expression_2000_terms", [("length = 1.0", 'length = "${' + "*".join(["1"] * 2000) + '}"')], [], 1,
     "parameters.length"),
    ("param_nan_override", [], ["--param", "mass=nan"], 1, "bodies[0]"),
    ("param_inf_into_expression", [], ["--param", "length=inf"], 1, "bodies[0].com[0]"),
    ("param_huge_into_expression", [], ["--param", "length=1e200"], 1, "bodies[0].inertia[1]"),
    ("param_5000_digits", [], ["--param", "mass=" + "9" * 5000], 2, "--param mass"),
    ("param_deep_list", [], ["--param", "mass=" + "[" * 3000 + "]" * 3000], 2, "--param mass"),
    # numbers of the bodies
    ("mass_nan", [(MASS, "mass = nan")], [], 1, "bodies[0].mass"),
    ("mass_inf", [(MASS, "mass = inf")], [], 1, "bodies[0].mass"),
    ("mass_string", [(MASS, 'mass = "heavy"')], [], 1, "bodies[0].mass"),
    ("mass_list", [(MASS, "mass = [2.0]")], [], 1, "bodies[0].mass"),
    ("mass_huge_weight_overflows", [(MASS, "mass = 1e308")], [], 1, "bodies[0]"),
    ("inertia_nan", [(INERTIA, "inertia = [nan, 1.0, 1.0]")], [], 1, "bodies[0].inertia"),
    ("inertia_inf", [(INERTIA, "inertia = [1.0, inf, 1.0]")], [], 1, "bodies[0].inertia"),
    ("inertia_string", [(INERTIA, 'inertia = "round"')], [], 1, "bodies[0].inertia"),
    ("inertia_string_entry", [(INERTIA, 'inertia = ["a", 1.0, 1.0]')], [], 1, "bodies[0].inertia"),
    ("inertia_bool_entry", [(INERTIA, "inertia = [true, 1.0, 1.0]")], [], 1, "bodies[0].inertia"),
    ("inertia_ragged", [(INERTIA, "inertia = [[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]]")], [], 1,
     "bodies[0].inertia"),
    ("inertia_four_values", [(INERTIA, "inertia = [1.0, 1.0, 1.0, 1.0]")], [], 1, "bodies[0].inertia"),
    ("inertia_negative", [(INERTIA, "inertia = [-1.0, 1.0, 1.0]")], [], 1, "bodies[0].inertia"),
    ("com_huge_overflows", [(MASS, MASS + "\ncom = [1e200, 0.0, 0.0]"), ('com = ["${length / 2}", 0.0, 0.0]', "")],
     [], 1, "bodies[0]"),
    ("rotation_nan", [(ANGLE, "rotation = [nan, 0.0, 0.0]")], [], 1, "bodies[0].rotation"),
    ("rotation_string_entry", [(ANGLE, 'rotation = ["x", 0.0, 0.0]')], [], 1, "bodies[0].rotation"),
    ("rotation_ragged", [(ANGLE, "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0]]")], [], 1,
     "bodies[0].rotation"),
    ("rotation_matrix_nan", [(ANGLE, "rotation = [[nan, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]")], [], 1,
     "bodies[0].rotation"),
    ("rotation_huge_vector", [(ANGLE, "rotation = [1e308, 1e308, 0.0]")], [], 1, "bodies[0].rotation"),
    ("rotation_two_values", [(ANGLE, "rotation = [0.0, 0.0]")], [], 1, "bodies[0].rotation"),
    ("angle_inf", [(ANGLE, "angle_deg = inf")], [], 1, "bodies[0].angle_deg"),
    ("points_nan", [(POINTS, "points = { tip = [nan, 0.0, 0.0] }")], [], 1, "bodies[0].points.tip"),
    ("points_string_entry", [(POINTS, 'points = { tip = ["far", 0.0, 0.0] }')], [], 1, "bodies[0].points.tip"),
    ("points_two_values", [(POINTS, "points = { tip = [1.0, 0.0] }")], [], 1, "bodies[0].points.tip"),
    ("points_huge_position_overflows", [(POINTS, "points = { tip = [1.7e308, 1.7e308, 0.0] }")], [], 1,
     "bodies[0].points.tip"),
    ("position_nan", [(ANGLE, ANGLE + "\nposition = [nan, 0.0, 0.0]")], [], 1, "bodies[0].position"),
    ("velocity_string", [(ANGLE, ANGLE + '\nvelocity = [0.0, "fast", 0.0]')], [], 1, "bodies[0].velocity"),
    ("angular_velocity_four", [(ANGLE, ANGLE + "\nangular_velocity = [0.0, 0.0, 1.0, 0.0]")], [], 1,
     "bodies[0].angular_velocity"),
    ("angular_velocity_huge_energy", [(ANGLE, ANGLE + "\nangular_velocity = [0.0, 0.0, 1e200]")], [], 1,
     "bodies[0]"),
    ("gravity_nan", [(GRAVITY, "gravity = [0.0, nan, 0.0]")], [], 1, "system.gravity"),
    ("gravity_strings", [(GRAVITY, 'gravity = "down"')], [], 1, "system.gravity"),
    ("gravity_two_values", [(GRAVITY, "gravity = [0.0, -9.81]")], [], 1, "system.gravity"),
    ("gravity_huge_overflows", [(GRAVITY, "gravity = [0.0, -1e308, 0.0]")], [], 1, ("system.gravity", "bodies[0]")),
    # force elements and joints
    ("stiffness_nan", [], [], 1, "forces[0].stiffness", SPRING + "stiffness = nan\n"),
    ("stiffness_string", [], [], 1, "forces[0].stiffness", SPRING + 'stiffness = "stiff"\n'),
    ("damping_inf", [], [], 1, "forces[0].damping", SPRING + "damping = inf\n"),
    ("spring_length_list", [], [], 1, "forces[0].length", SPRING + "length = [1.0]\n"),
    ("spring_force_overflows", [], [], 1, "forces", SPRING + "stiffness = 1e308\nlength = 1e308\n"),
    ("joint_axis_nan", [('type = "revolute"', 'type = "revolute"\naxis = [0.0, nan, 1.0]')], [], 1,
     "joints[0].axis"),
    ("joint_axis_huge", [('type = "revolute"', 'type = "revolute"\naxis = [1e308, 1e308, 0.0]')], [], 1,
     "joints[0].axis"),
    # names and labels
    ("label_slash", [(POINTS, 'points = { "a/b" = [1.0, 0.0, 0.0] }'), ("rod.tip", "rod.a/b")], [], 1,
     "bodies[0].points"),
    ("label_dot", [(POINTS, 'points = { "a.b" = [1.0, 0.0, 0.0] }')], [], 1, "bodies[0].points"),
    ("label_empty", [(POINTS, 'points = { "" = [1.0, 0.0, 0.0] }')], [], 1, "bodies[0].points"),
    ("label_nul", [(POINTS, 'points = { "a\\u0000b" = [1.0, 0.0, 0.0] }')], [], 1, "bodies[0].points"),
    ("ground_marker_slash", [("markers = { O = {", 'markers = { "O/x" = {')], [], 1, "ground.markers"),
    ("body_name_dot", [(BODY, 'name = "rod.x"')], [], 1, "bodies[0].name"),
    ("body_name_empty", [(BODY, 'name = ""')], [], 1, "bodies[0].name"),
    ("analysis_name_path", [('name = "swing"', 'name = "../../escape"')], ["--csv", "out"], 1, "analyses[0].name"),
    ("system_name_path", [('name = "pendulum_rigid"', 'name = "../escape"')], [], 1, "system.name"),
    ("output_name_escape", [('name = "tip"', 'name = "tip\\u001b[2J"')], [], 1, "outputs[0].name"),
    ("output_name_huge", [('name = "tip"', 'name = "' + "t" * 5000 + '"')], [], 1, "outputs[0].name"),
    ("points_too_many", [(POINTS, "points = { " + ", ".join(f"p{k} = [1.0, 0.0, 0.0]" for k in range(3)) + " }")],
     [], 1, "bodies[0].points", "", {"FLEXSID_MAX_NODES": "2"}),
    # sizes
    ("samples_huge", [(T_END, "t_end = 1e6"), (STEP, "output_step = 1e-6")], [], 1, "output samples"),
    ("samples_infinite", [(T_END, "t_end = 1e308"), (STEP, "output_step = 1e-308")], [], 1,
     ("output samples", "analyses[0].t_end")),
    ("samples_memory", [(T_END, "t_end = 10.0"), (STEP, "output_step = 1e-4")], [], 1, "would need about", "",
     {"FLEXSID_MAX_MEMORY": "1M"}),
    ("t_end_subnormal", [(T_END, "t_end = 5e-324"), (STEP, "")], [], 1, "analyses[0].t_end"),
    ("output_step_nan", [(STEP, "output_step = nan")], [], 1, "analyses[0].output_step"),
    ("load_steps_huge", [('type = "static"', 'type = "static"\nload_steps = 1000000000')], [], 1,
     "analyses[1].load_steps"),
    ("maxiter_huge", [('type = "static"', 'type = "static"\nmaxiter = 1000000000')], [], 1, "analyses[1].maxiter"),
    ("bodies_too_many", [], [], 1, "bodies", _bodies(1001)),
    ("analyses_too_many", [], [], 1, "analyses has 201 entries",
     "".join(f'\n[[analyses]]\nname = "s{k}"\ntype = "static"\n' for k in range(199))),
    ("max_step_tiny", [(STEP, STEP + "\nmax_step = 1e-300")], [], 1, "analyses[0].max_step"),
    ("fixed_step_tiny", [('method = "DOP853"', 'method = "generalized-alpha"\nstep = 1e-300'),
                         ("rtol = 1e-9\natol = 1e-10", "")], [], 1, "analyses[0].step"),
    # outputs
    ("output_markers_int", [('marker = "rod.tip"', "markers = 5")], [], 1, "outputs[0].markers"),
    ("output_joint_list", [('joint = "pivot"', 'joint = ["pivot"]')], [], 1, "outputs[2].joint"),
    ("output_joint_unknown", [('joint = "pivot"', 'joint = "nope"')], [], 1, "outputs[2].joint"),
    ("output_angle_no_marker", [('type = "angle"\nmarker = "rod.origin"', 'type = "angle"')], [], 1,
     "outputs[1].marker"),
]


# one of each class through a subprocess by default; the rest of the table with -m slow
FAST = {"expr_exp_overflow", "expr_2000_terms", "param_5000_digits", "inertia_ragged", "rotation_matrix_nan",
        "label_nul", "analysis_name_path", "samples_memory"}
OVERFLOWS = {"mass_huge_weight_overflows", "points_huge_position_overflows", "angular_velocity_huge_energy",
             "gravity_huge_overflows", "spring_force_overflows"}


def _unpack(case):
    cid, edits, args, code, fragment = case[:5]
    extra = case[5] if len(case) > 5 else ""
    env = case[6] if len(case) > 6 else None
    return _edit(PENDULUM, edits) + extra, args, code, (fragment,) if isinstance(fragment, str) else fragment, env


def _check(rc, err, code, fragments):
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err[-3000:]
    assert rc == code, (rc, err[-2000:])
    assert len(lines) == 1, err[-2000:]
    msg = lines[0]
    assert msg.startswith("flexsid run: error: "), msg
    if code == 1:
        assert f"{FILE}:" in msg, msg
    assert any(f in msg for f in fragments), msg
    assert len(msg) < 600 and msg.isprintable(), msg


def _in_process(tmp_path, monkeypatch, capsys, text, args, env):
    from flexsid.cli import main

    for k, v in (env or {}).items():
        monkeypatch.setenv(k, v)
    monkeypatch.chdir(tmp_path)
    p = tmp_path / FILE
    p.write_text(text)
    rc = main(["run", str(p), "--no-progress", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_system_file_in_process(tmp_path, monkeypatch, capsys, case):
    """Every case through ``flexsid.cli.main``: any exception other than a flexsid error fails here."""
    text, args, code, fragments, env = _unpack(case)
    rc, out, err = _in_process(tmp_path, monkeypatch, capsys, text, args, env)
    _check(rc, err, code, fragments)
    assert not list(tmp_path.rglob("*.csv")) and not list(tmp_path.rglob("*.json"))


@pytest.mark.parametrize("case", [pytest.param(c, id=c[0], marks=() if c[0] in FAST else pytest.mark.slow)
                                  for c in CASES])
def test_hostile_system_file(tmp_path, case):
    """As an attacker would: the command in a subprocess, nothing written beside tmp_path."""
    text, args, code, fragments, env = _unpack(case)
    before = set(tmp_path.parent.iterdir())
    rc, out, err = run_cli(tmp_path, text, *args, env=env)
    _check(rc, err, code, fragments)
    assert set(tmp_path.parent.iterdir()) == before
    assert not list(tmp_path.rglob("*.csv")) and not list(tmp_path.rglob("*.json"))


@pytest.mark.parametrize("cid", sorted(OVERFLOWS))
def test_overflowing_products_found_at_the_start(tmp_path, monkeypatch, capsys, cid):
    """With the magnitude bound of the schema lifted, numbers whose products overflow are still refused
    before anything runs: the initial state's masses, forces, positions and energy must be finite."""
    import flexsid.schema
    import mbs.system_values

    monkeypatch.setattr(flexsid.schema, "MAX_ABS", float("inf"), raising=False)
    monkeypatch.setattr(mbs.system_values, "MAX_ABS", float("inf"))
    text, args, code, fragments, env = _unpack(next(c for c in CASES if c[0] == cid))
    rc, out, err = _in_process(tmp_path, monkeypatch, capsys, text, args, env)
    _check(rc, err, 1, ("not finite",))


@pytest.fixture(scope="module")
def cantilever_sid():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mbs_helpers import sid_file

    return sid_file("T2")


FLEX = [
    ("q_wrong_length", [('damping_ratio = "$damping_ratio"', 'damping_ratio = "$damping_ratio"\nq = [0.0, 0.0]')],
     "bodies[0].q"),
    ("qdot_nan", [('damping_ratio = "$damping_ratio"',
                   'damping_ratio = "$damping_ratio"\nqdot = [nan, 0, 0, 0, 0, 0]')],
     "bodies[0].qdot"),
    ("damping_ratio_string", [('damping_ratio = 0.0', 'damping_ratio = "some"')], "bodies[0].damping_ratio"),
    ("rayleigh_inf", [('damping_ratio = "$damping_ratio"', 'rayleigh = [0.0, inf]')], "bodies[0].rayleigh"),
    ("node_label_nul", [('"beam.3"', '"beam.3\\u0000"')], "forces[0].marker"),
    ("node_label_empty", [('marker = "beam.3"', 'marker = "beam."')], "forces[0].marker"),
    ("tip_force_overflows", [("tip_force = -0.5", "tip_force = -1e308")], "forces"),
]


@pytest.mark.parametrize("case", FLEX, ids=[c[0] for c in FLEX])
def test_hostile_flexible_system_file(tmp_path, monkeypatch, capsys, cantilever_sid, case):
    cid, edits, fragment = case
    args = ["--param", f'sid_file="{cantilever_sid}"']
    rc, out, err = _in_process(tmp_path, monkeypatch, capsys, _edit(CANTILEVER, edits), args, None)
    _check(rc, err, 1, (fragment,))


def test_hostile_flexible_system_file_subprocess(tmp_path, cantilever_sid):
    text = _edit(CANTILEVER, FLEX[4][1])
    rc, out, err = run_cli(tmp_path, text, "--param", f'sid_file="{cantilever_sid}"')
    _check(rc, err, 1, ("forces[0].marker",))


# --------------------------------------------------------------------------------------------
# finished work is kept

HEAD = PENDULUM[: PENDULUM.index("[[analyses]]")]
SPRING_1E30 = '\n[[forces]]\nname = "k"\ntype = "spring_damper"\nmarkers = ["ground.P", "rod.tip"]\nstiffness = 1e30\n'


def _strict_json(path):
    def no_constant(name):
        raise AssertionError(f"{path.name} holds {name}, which is no JSON")

    return json.loads(path.read_text(), parse_constant=no_constant)


@pytest.mark.parametrize("sig, code, line", [(signal.SIGINT, 130, "flexsid run: interrupted"),
                                             (signal.SIGTERM, 143, "flexsid run: terminated by SIGTERM")])
def test_ctrl_c_keeps_finished_analyses(tmp_path, sig, code, line):
    """SIGINT (Ctrl-C) or SIGTERM while a long second analysis runs: exit 130 / 143, the first
    analysis's results and the samples of the interrupted one in the JSON and CSV files."""
    text = HEAD + """
[[analyses]]
name = "hanging"
type = "static"

[[analyses]]
name = "long_swing"
type = "dynamic"
t_end = 1000.0
output_step = 0.01
method = "DOP853"
"""
    out_txt = tmp_path / "stdout.txt"
    (tmp_path / FILE).write_text(text)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    with open(out_txt, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "flexsid.cli", "run", str(tmp_path / FILE), "--no-progress",
                                 "--json", str(tmp_path / "out.json"), "--csv", str(tmp_path / "out.csv")], stdout=fh, stderr=subprocess.PIPE, text=True,
                                cwd=tmp_path, env=env,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            deadline = time.monotonic() + 60
            while "hanging (static" not in out_txt.read_text() and proc.poll() is None:
                assert time.monotonic() < deadline, "the first analysis did not finish in 60 s"
                time.sleep(0.1)
            time.sleep(1.0)  # some samples of the second one
            assert proc.poll() is None, proc.stderr.read()
            proc.send_signal(sig)
            err = proc.communicate(timeout=60)[1]
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert proc.returncode == code, err
    assert len(err.strip().splitlines()) == 1 and err.startswith(line), err
    d = _strict_json(tmp_path / "out.json")
    assert d["status"] == "interrupted" and d["not_run"] == []
    hang = d["analyses"]["hanging"]
    assert hang["status"] == "finished"
    assert hang["final"]["outputs"]["tip"][1] == pytest.approx(-1.0, abs=1e-9)
    swing = d["analyses"]["long_swing"]
    assert swing["status"] == "interrupted" and signal.Signals(sig).name in swing["error"]
    n = len(swing["time_series"]["t"])
    assert n >= 1 and swing["samples"] == n and swing["time_series"]["t"][-1] < 1000.0
    rows = list(csv.reader((tmp_path / "out.csv").open()))  # one dynamic analysis: the --csv file itself
    assert rows[0][0] == "t" and len(rows) == n + 1
    assert "INTERRUPTED" in out_txt.read_text()
    assert not [f for f in tmp_path.iterdir() if ".part" in f.name or f.name.startswith(".")]


LATER_FAILURES = {
    "static_without_equilibrium": ("""
[[analyses]]
name = "hanging"
type = "static"

[[analyses]]
name = "free"
type = "static"
remove = ["pivot"]
""", "hanging", "free", "no equilibrium"),
    "dynamic_blow_up": (SPRING_1E30 + """
[[analyses]]
name = "swing"
type = "dynamic"
remove = ["k"]
t_end = 0.05
output_step = 0.01
method = "DOP853"

[[analyses]]
name = "stiff"
type = "dynamic"
t_end = 0.05
method = "generalized-alpha"

[[analyses]]
name = "after"
type = "static"
""", "swing", "stiff", "integration failed"),
}


@pytest.mark.parametrize("cid", sorted(LATER_FAILURES))
def test_numerical_failure_in_a_later_analysis_keeps_the_first(tmp_path, cid):
    extra, first, second, what = LATER_FAILURES[cid]
    head = HEAD.replace("markers = { O = { position = [0.0, 0.0, 0.0] } }",
                        "markers = { O = { position = [0.0, 0.0, 0.0] }, P = { position = [1.0, 0.0, 0.0] } }")
    rc, out, err = run_cli(tmp_path, head + extra, "--json", str(tmp_path / "out.json"), "--csv", str(tmp_path / "out.csv"))
    assert rc == 3 and "Traceback" not in err, err
    assert what in err.strip().splitlines()[-1]
    d = _strict_json(tmp_path / "out.json")
    assert d["status"] == "failed"
    assert d["analyses"][first]["status"] == "finished" and "final" in d["analyses"][first]
    assert d["analyses"][second]["status"] == "failed" and what in d["analyses"][second]["error"]
    assert list(d["analyses"]) == [first, second]
    assert d["not_run"] == (["after"] if cid == "dynamic_blow_up" else [])
    if cid == "dynamic_blow_up":
        assert (tmp_path / "out_swing.csv").is_file() and len(d["analyses"]["swing"]["time_series"]["t"]) == 6
        assert (tmp_path / "out_stiff.csv").is_file()
    assert f"{second} (" in out and "FAILED" in out


def test_csv_names_with_commas_and_quotes_are_quoted(tmp_path):
    text = _edit(PENDULUM, [('name = "tip"', 'name = "tip, \\"x\\""')])
    rc, out, err = run_cli(tmp_path, text, "--json", str(tmp_path / "out.json"), "--csv", str(tmp_path / "out.csv"))
    assert rc == 0, err
    rows = list(csv.reader((tmp_path / "out.csv").open()))
    assert rows[0][:4] == ["t", 'tip, "x".x', 'tip, "x".y', 'tip, "x".z']
    assert all(len(r) == len(rows[0]) for r in rows) and len(rows) == 4
    d = _strict_json(tmp_path / "out.json")
    assert all(a["status"] == "finished" for a in d["analyses"].values()) and d["status"] == "finished"


def test_csv_writer_quotes_newlines(tmp_path):
    from flexsid.commands.run import _write_csv

    _write_csv(tmp_path / "a.csv", {"t": [0.0, 0.5], "columns": {"a\nb": [1.0, 2.0], "c,d": [3.0, float("nan")]}})
    rows = list(csv.reader((tmp_path / "a.csv").open(newline="")))
    assert rows[0] == ["t", "a\nb", "c,d"] and rows[1] == ["0.0", "1.0", "3.0"] and len(rows) == 3


# --------------------------------------------------------------------------------------------
# fuzzing with hostile values: any line's value swapped, loaded, built and checked before running

HOSTILE = ["nan", "inf", "-inf", "1e308", "-1e308", "5e-324", "0", "-1", '"x"', '""', '"a/b"', '"a.b"', '"\\u0000"',
           '"' + "n" * 300 + '"', "[]", "{}", "[nan, 0.0, 0.0]", "[1e308, 1e308, 1e308]", "[[1.0, 0.0], [0.0]]",
           "[true, 1.0, 1.0]", '"${exp(1000)}"', '"${1e300 * 1e300}"', '"${' + "+".join(["1"] * 600) + '}"',
           '"$nosuch"', '"${1 / 0}"', "99999999999999999999999", "[" * 20 + "]" * 20]


def test_fuzzed_hostile_values_give_one_line_errors(tmp_path):
    """Any value of the pendulum swapped for a hostile one: loading, building and the checks before
    running either pass or raise a one-line flexsid error naming the file."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from flexsid.errors import FlexsidError
    from mbs.runner import _plan, analyses_to_run
    from mbs.system_file import load_system_file

    import re

    kv = re.compile(r"^(\s*[\"A-Za-z0-9_.]+\s*=\s*)(.+)$")
    lines = PENDULUM.splitlines()
    slots = [i for i, ln in enumerate(lines) if kv.match(ln)]

    @settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(st.lists(st.tuples(st.sampled_from(slots), st.sampled_from(HOSTILE)), min_size=1, max_size=3))
    def one(swaps):
        out = list(lines)
        for i, val in swaps:
            out[i] = kv.match(out[i]).group(1) + val
        p = tmp_path / "fuzz_attack.toml"
        p.write_text("\n".join(out) + "\n")
        try:
            doc = load_system_file(p, {})
            _plan(doc, analyses_to_run(doc))
        except FlexsidError as exc:
            msg = str(exc)
            assert msg.startswith("fuzz_attack.toml") and "\n" not in msg and len(msg) < 600, msg

    one()
