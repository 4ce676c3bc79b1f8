"""Hostile input files and options, tried as an attacker would, through the command line.

Each case builds its files in tmp_path and runs ``flexsid`` (its ``main``, and in a subprocess for
one case of each class; every case in a subprocess with ``-m slow``). Every one must end with the
documented exit code (1 input, 2 usage), exactly one line on stderr that names the file (and the
field where there is one), no traceback, and quickly (< 2 s): a refused huge model is refused
before anything is allocated.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
BEAM = (ROOT / "data/models/paper_beam.toml").read_text()
BEAM2D = (ROOT / "data/models/paper_beam_2d.toml").read_text()
LOAD = (ROOT / "data/loadcases/paper_config2.toml").read_text()
FAST_S = 2.0  # wall time of one refused case [s], interpreter start included


def sub(text, old, new):
    assert old in text, old
    return text.replace(old, new)


def write(d: Path, name: str, text: str | bytes) -> str:
    p = d / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(p)


# -- builders: tmp_path -> (argv, env) -------------------------------------------------------------
def model_case(text, name="beam.toml", env=None):
    def build(d):
        return ["modes", write(d, name, text), "--bc", "free", "--count", "2"], env
    return build


def modeset_case(text):
    def build(d):
        return ["compare", "paper_beam", "--modesets", write(d, "set.toml", text)], None
    return build


def loadcase_case(text):
    def build(d):
        return ["compare", "paper_beam", "--modesets", "C2", "--load", write(d, "load.toml", text)], None
    return build


def strip_mesh(nx=4, ny=2, L=1.0, h=0.1):
    """A small quad strip [0, L] x [-h/2, h/2]: points (n, 3), cells (nel, 4)."""
    xs, ys = np.linspace(0, L, nx + 1), np.linspace(-h / 2, h / 2, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    i = np.arange(X.size).reshape(nx + 1, ny + 1)
    cells = np.column_stack([i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()])
    return np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)]), cells


MESH_MODEL = ('[model]\nfamily = "mesh"\n[material]\nyoungs_modulus = 7e10\ndensity = 8400.0\n'
              '[mesh]\nfile = "{file}"\nthickness = 0.2\n[nodes]\n"1" = {{ x = 0.0 }}\n"3" = {{ x = 1.0 }}\n')


def mesh_case(damage=None, file=None, env=None):
    """A mesh model on strip.vtu (``damage(points, cells)`` edits the arrays) or on ``file``."""
    def build(d):
        target = file
        if target is None:
            pts, cells = strip_mesh()
            if damage:
                damage(pts, cells)
            meshio.write(d / "strip.vtu", meshio.Mesh(pts, [("quad", cells)]))
            target = "strip.vtu"
        elif target == "<dir>":
            (d / "meshdir.vtu").mkdir()
            target = "meshdir.vtu"
        return ["modes", write(d, "m.toml", MESH_MODEL.format(file=target)), "--bc", "free", "--count", "2"], env
    return build


def nan_point(p, c):
    p[3, 1] = np.nan


def far_point(p, c):
    p[3, 0] = 1e300


def bad_index(p, c):
    c[2, 1] = len(p) + 7


def negative_index(p, c):
    c[0, 0] = -3


def cli_case(*argv, env=None):
    def build(d):
        return [a.replace("{tmp}", str(d)) for a in argv], env
    return build


def big_file(d):
    p = d / "big.toml"
    with open(p, "wb") as fh:  # sparse: 17 MiB of NUL bytes, refused on its size before reading
        fh.truncate(17 * 2**20)
    return ["modes", str(p), "--bc", "free"], None


def deep(n, o="[", c="]"):
    return BEAM + "\nx = " + o * n + c * n + "\n"


def deep_tables(n):
    return BEAM + "\nx = " + "{a = " * n + "1" + " }" * n + "\n"


# (id, builder, exit code, strings the one line must hold)
CASES = [
    # TOML parsing
    ("int-5000-digits", model_case(sub(BEAM, "elements = 40", "elements = " + "9" * 5000)), 1,
     ["beam.toml", "integer with too many digits", "line 24"]),
    ("nesting-5000-arrays", model_case(deep(5000)), 1, ["beam.toml", "nests tables or arrays", "line 32"]),
    ("nesting-5000-tables", model_case(deep_tables(5000)), 1, ["beam.toml", "nests tables or arrays"]),
    ("nesting-100-arrays", model_case(deep(100)), 1, ["beam.toml", "nests tables or arrays"]),
    ("file-17MiB", big_file, 1, ["big.toml", "above the limit", "FLEXSID_MAX_TOML_BYTES"]),
    ("file-above-set-limit", model_case(BEAM, env={"FLEXSID_MAX_TOML_BYTES": "100"}), 1,
     ["beam.toml", "above the limit of 100"]),
    ("not-utf8", model_case(BEAM.encode() + b"# \xff\xfe\n"), 1, ["beam.toml", "not a UTF-8", "line 31"]),
    ("nul-byte", model_case(sub(BEAM, "elements = 40", "elements = 4\x000")), 1,
     ["beam.toml", "NUL byte", "line 24"]),
    ("binary-garbage", model_case(bytes(range(256)) * 4), 1, ["beam.toml", "UTF-8"]),
    ("syntax", model_case(BEAM + "\n[broken\n"), 1, ["beam.toml", "is not valid TOML", "line"]),
    ("model-is-directory", cli_case("modes", "{tmp}", "--bc", "free"), 1, ["is a directory"]),
    ("model-is-dev-zero", cli_case("modes", "/dev/zero", "--bc", "free"), 1, ["zero", "character device"]),
    # schema numbers
    ("area-1e300", model_case(sub(BEAM, "area = 6.0e-4", "area = 1e300")), 1,
     ["beam.toml", "section.area", "must lie in", "m^2"]),
    ("area-tiny", model_case(sub(BEAM, "area = 6.0e-4", "area = 1e-300")), 1, ["section.area", "must lie in"]),
    ("E-I-overflow", model_case(sub(sub(BEAM, "youngs_modulus = 7.0e10", "youngs_modulus = 1e300"),
                                    "izz = 4.5e-10", "izz = 1e300")), 1,
     ["beam.toml", "material.youngs_modulus", "must lie in"]),
    ("izz-1e300", model_case(sub(BEAM, "izz = 4.5e-10", "izz = 1e300")), 1, ["section.izz", "must lie in"]),
    ("length-1e300", model_case(sub(BEAM, "length = 2.0 ", "length = 1e300 ")), 1,
     ["geometry.length", "must lie in"]),
    ("length-inf", model_case(sub(BEAM, "length = 2.0 ", "length = inf ")), 1, ["geometry.length", "finite"]),
    ("area-nan", model_case(sub(BEAM, "area = 6.0e-4", "area = nan")), 1, ["section.area", "finite"]),
    ("density-string", model_case(sub(BEAM, "density = 8400.0", 'density = "heavy"')), 1,
     ["material.density", "must be a number"]),
    ("height-huge-int", model_case(sub(BEAM, "height = 0.003", "height = " + "9" * 4000)), 1,
     ["section.height", "4000 digits"]),
    ("node-x-nan", model_case(sub(BEAM, '"2" = { x = 1.0 }', '"2" = { x = nan }')), 1, ["nodes.2.x", "finite"]),
    ("node-label-slash", model_case(sub(BEAM, '"2" = {', '"a/b" = {')), 1, ["nodes.a/b", "node label"]),
    ("node-label-dot", model_case(sub(BEAM, '"2" = {', '"a.b" = {')), 1, ["nodes.a.b", "node label"]),
    ("node-label-empty", model_case(sub(BEAM, '"2" = {', '"" = {')), 1, ["nodes.", "node label"]),
    ("node-label-nul", model_case(sub(BEAM, '"2" = {', '"a\\u0000b" = {')), 1, ["nodes.a\\x00b", "node label"]),
    ("node-label-newline", model_case(sub(BEAM, '"2" = {', '"a\\nb" = {')), 1, ["nodes.a\\nb"]),
    # sizes before allocation
    ("elements-1e12", model_case(sub(BEAM, "elements = 40", "elements = 1000000000000")), 1,
     ["discretisation.elements", "1e+12 elements", "FLEXSID_MAX_ELEMENTS"]),
    ("elements-above-set-cap", model_case(BEAM, env={"FLEXSID_MAX_ELEMENTS": "10"}), 1,
     ["discretisation.elements", "above the limit of 10"]),
    ("named-nodes-cap", model_case(BEAM, env={"FLEXSID_MAX_NODES": "2"}), 1,
     ["beam.toml", "nodes asks for 3 nodes", "FLEXSID_MAX_NODES"]),
    ("plane2d-elements", model_case(sub(sub(BEAM2D, "elements_x = 200", "elements_x = 1000000000"),
                                        "elements_y = 2 ", "elements_y = 1000000 ")), 1,
     ["discretisation.elements_x", "elements", "FLEXSID_MAX_ELEMENTS"]),
    ("plane2d-memory", model_case(sub(sub(BEAM2D, "elements_x = 200", "elements_x = 100000"),
                                      "elements_y = 2 ", "elements_y = 18 ")), 1,
     ["discretisation.elements_x", "would need about", "FLEXSID_MAX_MEMORY"]),
    # mode sets
    ("modeset-count-nan", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "simply-supported"\ncount = nan\n'),
     1, ["set.toml", "eigenmodes[1].count", "integer"]),
    ("modeset-count-string", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncount = "3"\n'),
     1, ["set.toml", "eigenmodes[1].count", "integer"]),
    ("modeset-count-1e9", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncount = 1000000000\n'),
     1, ["set.toml", "eigenmodes[1].count", "FLEXSID_MAX_MODES"]),
    ("modeset-many-groups", modeset_case('frame = "chord"\n' + '[[eigenmodes]]\nsupport = "free"\ncount = 1000\n' * 3),
     1, ["set.toml", "eigenmodes and static asks for 3000 modes", "FLEXSID_MAX_MODES"]),
    ("modeset-count-above-dofs", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncount = 500\n'),
     1, ["set.toml", "eigenmodes[1].count", "only 123 DOFs"]),
    ("modeset-count-huge-int", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncount = '
                                            + "7" * 4200 + "\n"), 1, ["set.toml", "eigenmodes[1].count"]),
    ("modeset-damping-inf", modeset_case('frame = "chord"\n[damping]\nkind = "rayleigh"\nalpha = inf\n'
                                         '[[eigenmodes]]\nsupport = "free"\ncount = 2\n'), 1,
     ["set.toml", "damping.alpha", "finite"]),
    ("modeset-damping-huge", modeset_case('frame = "chord"\n[damping]\nkind = "rayleigh"\nbeta = 1e200\n'
                                          '[[eigenmodes]]\nsupport = "free"\ncount = 2\n'), 1,
     ["set.toml", "damping.beta"]),
    ("modeset-static-value-1e300", modeset_case('frame = "chord"\n[[static]]\nsupport = "simply-supported"\n'
                                                'load = "node_force"\nnode = "2"\nvalue = 1e300\n'), 1,
     ["set.toml", "static[1].value", "magnitude"]),
    ("modeset-omega-nan", modeset_case('frame = "chord"\n[[static]]\nsupport = "simply-supported"\n'
                                       'load = "centrifugal"\nomega = [0, 0, nan]\n'), 1,
     ["set.toml", "static[1].omega", "finite"]),
    ("modeset-wrong-support", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "clamped"\ncount = 2\n'),
     1, ["set.toml", "eigenmodes[1].support", "must be one of"]),
    ("modeset-wrong-key", modeset_case('frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncout = 2\n'), 1,
     ["set.toml", "eigenmodes[1].cout", "did you mean 'count'"]),
    ("modeset-label-nul", modeset_case('frame = "chord"\n[[static]]\nsupport = "simply-supported"\n'
                                       'load = "node_force"\nnode = "2\\u0000"\n'), 1,
     ["set.toml", "static[1].node", "node label"]),
    ("modeset-name-newline", modeset_case('name = "a\\nb"\nframe = "chord"\n[[eigenmodes]]\nsupport = "free"\n'
                                          'count = 2\n'), 1, ["set.toml", "name", "printable"]),
    ("modeset-unknown-node", modeset_case('frame = "chord"\n[[static]]\nsupport = "simply-supported"\n'
                                          'load = "node_force"\nnode = "9"\n'), 1,
     ["set.toml", "static[1].node", "unknown node '9'"]),
    ("modeset-deep", modeset_case('frame = "chord"\nx = ' + "[" * 5000 + "]" * 5000 + "\n"), 1,
     ["set.toml", "nests"]),
    # load cases
    ("load-fx-nan", loadcase_case(sub(LOAD, "fx = -157.3795", "fx = nan")), 1,
     ["load.toml", "node_force[0].fx", "finite"]),
    ("load-fy-1e300", loadcase_case(sub(LOAD, "fy = 4.0032", "fy = 1e300")), 1,
     ["load.toml", "node_force[1].fy", "magnitude"]),
    ("load-mz-string", loadcase_case(sub(LOAD, "mz = -11.44", 'mz = "big"')), 1,
     ["load.toml", "node_torque[0].mz", "must be a number"]),
    ("load-gravity-inf", loadcase_case(sub(LOAD, "g = [9.78728, 0.66720]", "g = [inf, 0.0]")), 1,
     ["load.toml", "gravity.g", "finite"]),
    ("load-prestress-nan", loadcase_case(sub(LOAD, 'normal_force = "self"', "normal_force = [nan, 0.0]")), 1,
     ["load.toml", "prestress.normal_force", "finite"]),
    ("load-wrong-table", loadcase_case(sub(LOAD, "[[node_torque]]", "[[node_torques]]")), 1,
     ["load.toml", "node_torques", "did you mean 'node_torque'"]),
    ("load-node-empty", loadcase_case(sub(LOAD, 'node = "1"', 'node = ""')), 1,
     ["load.toml", "node_force[0].node", "node label"]),
    ("load-unknown-node", loadcase_case(sub(LOAD, 'node = "1"', 'node = "7"')), 1,
     ["load.toml", "node_force[0].node", "unknown node '7'"]),
    ("load-int-5000", loadcase_case(sub(LOAD, "fx = -157.3795", "fx = " + "1" * 5000)), 1,
     ["load.toml", "too many digits"]),
    # meshes
    ("mesh-nan-point", mesh_case(nan_point), 1, ["strip.vtu", "mesh.file", "point 3", "not finite"]),
    ("mesh-far-point", mesh_case(far_point), 1, ["strip.vtu", "mesh.file", "point 3"]),
    ("mesh-index-out-of-range", mesh_case(bad_index), 1, ["strip.vtu", "mesh.file", "element 2", "refers to point"]),
    ("mesh-index-negative", mesh_case(negative_index), 1, ["strip.vtu", "element 0", "refers to point -3"]),
    ("mesh-is-directory", mesh_case(file="<dir>"), 1, ["meshdir.vtu", "is a directory"]),
    ("mesh-is-dev-zero", mesh_case(file="/dev/zero"), 1, ["zero", "character device"]),
    ("mesh-name-nul", mesh_case(file="strip\\u0000.vtu"), 1, ["m.toml", "mesh.file", "NUL"]),
    ("mesh-missing", mesh_case(file="nowhere.vtu"), 1, ["m.toml", "mesh.file", "not found"]),
    ("mesh-elements-cap", mesh_case(env={"FLEXSID_MAX_ELEMENTS": "3"}), 1,
     ["strip.vtu", "mesh.file", "8 elements", "FLEXSID_MAX_ELEMENTS"]),
    ("mesh-read-memory", mesh_case(env={"FLEXSID_MAX_MEMORY": "1K"}), 1,
     ["strip.vtu", "would need about", "FLEXSID_MAX_MEMORY"]),
    # options
    ("stations-negative", cli_case("compare", "paper_beam", "--modesets", "C2", "--stations", "-5"), 2,
     ["--stations", "positive integer"]),
    ("stations-zero", cli_case("compare", "paper_beam", "--modesets", "C2", "--stations", "0"), 2,
     ["--stations", "positive integer"]),
    ("stations-text", cli_case("compare", "paper_beam", "--modesets", "C2", "--stations", "1e3"), 2,
     ["--stations"]),
    ("stations-1e9", cli_case("compare", "paper_beam", "--modesets", "C2", "--stations", "1000000000"), 1,
     ["--stations", "FLEXSID_MAX_STATIONS"]),
    ("count-1e9", cli_case("modes", "paper_beam", "--bc", "free", "--count", "1000000000"), 1,
     ["--count", "FLEXSID_MAX_MODES"]),
    ("count-above-dofs", cli_case("modes", "paper_beam", "--bc", "free", "--count", "500"), 2,
     ["--count", "only 123 DOFs"]),
    ("count-memory", cli_case("modes", "paper_beam", "--bc", "free", "--count", "100",
                              env={"FLEXSID_MAX_MEMORY": "300K"}), 1, ["--count", "would need about"]),
    ("fmax-inf", cli_case("modes", "paper_beam", "--bc", "free", "--fmax", "inf"), 2, ["--fmax", "finite"]),
    ("fmax-nan", cli_case("modes", "paper_beam", "--bc", "free", "--fmax", "nan"), 2, ["--fmax", "finite"]),
    ("param-int-5000", cli_case("reduce", "paper_beam", "--modeset", "C2", "-o", "{tmp}/x.sid.h5", "--param",
                                "discretisation.elements=" + "9" * 5000), 2, ["--param", "discretisation.elements"]),
    ("param-inf", cli_case("reduce", "paper_beam", "--modeset", "C2", "-o", "{tmp}/x.sid.h5", "--param",
                           "discretisation.elements=1e400"), 1, ["paper_beam.toml", "discretisation.elements"]),
    ("reduce-modeset-above-dofs", lambda d: (["reduce", "paper_beam", "--modeset", write(
        d, "set.toml", 'frame = "chord"\n[[eigenmodes]]\nsupport = "free"\ncount = 999\n'), "-o",
        str(d / "x.sid.h5")], None), 1, ["set.toml", "eigenmodes[1].count", "only 123 DOFs"]),
]


LIMIT_ENV = ("FLEXSID_MAX_MEMORY", "FLEXSID_MAX_ELEMENTS", "FLEXSID_MAX_TOML_BYTES", "FLEXSID_MAX_MODES",
             "FLEXSID_MAX_STATIONS", "FLEXSID_MAX_NODES")


def run_cli(argv, env=None):
    """``python -m flexsid.cli argv`` in a subprocess: (CompletedProcess, wall time [s])."""
    e = {k: v for k, v in os.environ.items() if k not in LIMIT_ENV}
    e.update(env or {})
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", *argv], capture_output=True, text=True, env=e,
                       timeout=60)
    return r, time.perf_counter() - t0


def run_main(argv, env, capsys, monkeypatch):
    """``flexsid.cli.main(argv)`` in this process: (return code, stderr, wall time [s])."""
    from flexsid.cli import main

    for k in LIMIT_ENV:
        monkeypatch.delenv(k, raising=False)
    for k, v in (env or {}).items():
        monkeypatch.setenv(k, v)
    capsys.readouterr()
    t0 = time.perf_counter()
    code = main(argv)
    wall = time.perf_counter() - t0
    return code, capsys.readouterr().err, wall


def check(tmp_path, code, err, wall, want_code, expect, fast=FAST_S):
    assert "Traceback" not in err, err[-2000:]
    assert code == want_code, (code, err[-2000:])
    err = err.strip()
    assert err.count("\n") == 0, err
    assert len(err) < 400, err
    for s in expect:
        assert s in err, (s, err)
    assert wall < fast, f"{wall:.2f} s"
    assert not list(tmp_path.glob("*.sid.h5*")), "nothing is written for refused input"


@pytest.mark.parametrize("build,code,expect", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_input_gets_one_line(tmp_path, capsys, monkeypatch, build, code, expect):
    argv, env = build(tmp_path)
    got, err, wall = run_main(argv, env, capsys, monkeypatch)
    check(tmp_path, got, err, wall, code, expect)


# one case of each class through a fresh interpreter (all of them with -m slow)
SUBPROCESS = ("nesting-5000-arrays", "area-1e300", "elements-1e12", "modeset-count-above-dofs",
              "mesh-index-out-of-range", "stations-negative")


_STARTUP = []


def _startup_s():
    """Wall time [s] of starting an interpreter that imports what the CLI imports (measured once)."""
    if not _STARTUP:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import flexsid.cli, numpy, scipy.sparse"], capture_output=True)
        _STARTUP.append(time.perf_counter() - t0)
    return _STARTUP[0]


def _subprocess_case(tmp_path, build, code, expect):
    argv, env = build(tmp_path)
    r, wall = run_cli(argv, env)
    # fast: the refusal itself under 2 s beyond three interpreter starts (measured here: a loaded machine,
    # or one running the tests on every core, starts slowly and runs slowly alike); a refusal that
    # allocated or solved what the input asks for would take minutes
    check(tmp_path, r.returncode, r.stderr, wall, code, expect, fast=FAST_S + 3 * _startup_s())


@pytest.mark.parametrize("build,code,expect", [c[1:] for c in CASES if c[0] in SUBPROCESS],
                         ids=[c[0] for c in CASES if c[0] in SUBPROCESS])
def test_hostile_input_in_subprocess(tmp_path, build, code, expect):
    _subprocess_case(tmp_path, build, code, expect)


@pytest.mark.slow
@pytest.mark.parametrize("build,code,expect", [c[1:] for c in CASES if c[0] not in SUBPROCESS],
                         ids=[c[0] for c in CASES if c[0] not in SUBPROCESS])
def test_every_hostile_input_in_subprocess(tmp_path, build, code, expect):
    _subprocess_case(tmp_path, build, code, expect)


def test_valid_inputs_still_pass(tmp_path):
    """The controls: the same commands on the undamaged files succeed."""
    pts, cells = strip_mesh()
    meshio.write(tmp_path / "strip.vtu", meshio.Mesh(pts, [("quad", cells)]))
    runs = [
        ["modes", write(tmp_path, "beam.toml", BEAM), "--bc", "free", "--count", "2"],
        ["modes", write(tmp_path, "m.toml", MESH_MODEL.format(file="strip.vtu")), "--bc", "free", "--count", "2"],
        ["compare", "paper_beam", "--modesets", "C2", "--load", write(tmp_path, "load.toml", LOAD),
         "--stations", "1"],
    ]
    for argv in runs:
        r, _ = run_cli(argv)
        assert r.returncode == 0, r.stderr[-2000:]
        assert r.stderr.strip() == "", r.stderr


def test_toml_reader_limits(tmp_path):
    """The reader's limits, in process: depth 32 passes, 33 is refused; a FIFO is refused without blocking."""
    from flexsid.errors import InputError
    from flexsid.schema import MAX_DEPTH, load_toml

    ok = tmp_path / "ok.toml"
    ok.write_text("x = " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1) + "\n")
    assert load_toml(ok)["x"] is not None
    ok.write_text("x = " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1) + "\n")
    with pytest.raises(InputError, match=r"ok.toml: nests tables or arrays more than 32 deep \(line 1\)"):
        load_toml(ok)
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="pipe.toml: file is a FIFO, not a regular file"):
        load_toml(fifo)
