"""The command line's manners: global flags anywhere on the line, -V, help texts in full sentences,
one-line logging with third-party loggers kept quiet, nothing POSIX-only imported at module level."""

from __future__ import annotations

import argparse
import io
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexsid import __version__, console
from flexsid.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _restore_console():
    yield
    console.configure(console.NORMAL)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Every (sub-)command's parser by its full name, nested ones (``paper example1``) included."""
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sp in action.choices.items():
                full = f"{parser.prog.split(' ', 1)[-1]} {name}".strip() if parser.prog != "flexsid" else name
                out[full] = sp
                out.update({k: v for k, v in _subparsers(sp).items()})
    return out


def test_version_flag():
    for flag in ("-V", "--version"):
        r = subprocess.run([sys.executable, "-m", "flexsid.cli", flag], capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 0 and r.stdout.strip() == f"flexsid {__version__}", r


def test_every_command_is_registered_and_has_help():
    subs = _subparsers(build_parser())
    assert set(COMMANDS) <= set(subs)


def test_help_texts_are_full_sentences():
    """Every argument's help ends in a full stop (a sentence), and so does every command's summary."""
    bad = []
    for name, (_, summary) in COMMANDS.items():
        if not summary.rstrip().endswith("."):
            bad.append(f"{name}: summary {summary!r}")
    for name, sp in _subparsers(build_parser()).items():
        for a in sp._actions:
            if a.help in (None, argparse.SUPPRESS) or isinstance(a, argparse._HelpAction):
                continue
            text = a.help.rstrip()
            if not text.endswith((".", ".)")):
                bad.append(f"{name} {'/'.join(a.option_strings) or a.dest}: {a.help!r}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("argv", [
    ["-q", "validate", "{sid}"], ["validate", "{sid}", "-q"], ["validate", "-q", "{sid}"],
])
def test_quiet_anywhere(argv, c1_sid, capsys):
    rc = main([a.format(sid=c1_sid) for a in argv])
    out = capsys.readouterr()
    assert rc == 0 and "identities hold" in out.out and "ok  " not in out.out and out.err == ""


@pytest.mark.parametrize("argv", [["-v", "validate", "{sid}"], ["validate", "{sid}", "-v"]])
def test_verbose_anywhere(argv, c1_sid, capsys):
    rc = main([a.format(sid=c1_sid) for a in argv])
    out = capsys.readouterr().out
    assert rc == 0 and "ok    Me symmetric" in out  # passing checks listed only when verbose


def test_quiet_and_verbose_exclude_each_other(c1_sid, capsys):
    with pytest.raises(SystemExit) as e:
        main(["validate", str(c1_sid), "-q", "-v"])
    assert e.value.code == 2 and "exclude each other" in capsys.readouterr().err


def test_traceback_after_the_command(tmp_path):
    bad = tmp_path / "missing.sid.h5"
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", "info", str(bad)], capture_output=True, text=True)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", "info", str(bad), "--traceback"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "Traceback" in r.stderr


def _noncontiguous_mesh():
    """A scikit-fem mesh built from Fortran-ordered arrays of > 1000 elements: scikit-fem logs
    'Transforming over 1000 elements to C_CONTIGUOUS.' at WARNING level."""
    from skfem import MeshTri

    m = MeshTri.init_tensor(np.linspace(0, 1, 30), np.linspace(0, 1, 30))
    return MeshTri(np.asfortranarray(m.p), np.asfortranarray(m.t))


def test_third_party_log_lines_do_not_leak():
    buf = io.StringIO()
    console.configure(console.NORMAL, stream=buf)
    _noncontiguous_mesh()
    logging.getLogger("preprocess.x").warning("a warning of our own\nwith a second line")
    text = buf.getvalue()
    assert "Transforming" not in text
    assert text == "flexsid: warning: a warning of our own\n"  # one line, the second line dropped
    buf = io.StringIO()
    console.configure(console.DEBUG, stream=buf)  # -vv shows them
    _noncontiguous_mesh()
    assert "Transforming over 1000" in buf.getvalue()


def test_quiet_silences_warnings_and_notes(capsys):
    buf = io.StringIO()
    console.configure(console.QUIET, stream=buf)
    logging.getLogger("reducer.y").warning("hidden")
    console.note("hidden note")
    console.wrote("x.json", "JSON")
    assert buf.getvalue() == "" and capsys.readouterr() == ("", "")
    assert not console.progress_enabled()


def test_python_warnings_become_one_line():
    import warnings

    buf = io.StringIO()
    console.configure(console.NORMAL, stream=buf)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = console._show_warning
        warnings.warn("mode 3 nearly repeated\ndetails", UserWarning)
    assert buf.getvalue() == "flexsid: warning: mode 3 nearly repeated\n"


def test_nothing_posix_only_at_module_level():
    """Every module imports with fcntl, termios, resource, pwd and grp missing (as on Windows)."""
    code = (
        "import sys, pkgutil, importlib\n"
        "for m in ('fcntl', 'termios', 'resource', 'pwd', 'grp'):\n"
        "    sys.modules[m] = None\n"
        "bad = []\n"
        "for pkg in ('flexsid', 'preprocess', 'reducer', 'mbs'):\n"
        "    p = importlib.import_module(pkg)\n"
        "    for info in pkgutil.walk_packages(p.__path__, pkg + '.'):\n"
        "        try:\n"
        "            importlib.import_module(info.name)\n"
        "        except ImportError as e:\n"
        "            bad.append(f'{info.name}: {e}')\n"
        "print('\\n'.join(bad))\n"
        "sys.exit(1 if bad else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_batch_lock_uses_a_portable_library():
    src = (ROOT / "reducer" / "manifest.py").read_text()
    assert "fcntl" not in src and "filelock" in src


def test_cache_folder_comes_from_platformdirs(monkeypatch, tmp_path, capsys):
    from flexsid import cache

    monkeypatch.delenv(cache.ENV_CACHE, raising=False)
    monkeypatch.setattr(cache, "_announced", set())
    import platformdirs

    monkeypatch.setattr(platformdirs, "user_cache_dir", lambda *a, **k: str(tmp_path / "pd-cache"))
    d = cache.cache_dir("systems")
    assert d == tmp_path / "pd-cache" / "systems" and d.is_dir()
    assert str(tmp_path / "pd-cache") in capsys.readouterr().err  # printed when used
    monkeypatch.setenv(cache.ENV_CACHE, str(tmp_path / "mine"))
    assert cache.cache_dir("x") == tmp_path / "mine" / "x"


@pytest.fixture(scope="module")
def c1_sid(tmp_path_factory):
    out = tmp_path_factory.mktemp("sid") / "c1.sid.h5"
    assert main(["-q", "reduce", "paper_beam", "--modeset", "C1", "-o", str(out)]) == 0
    return out


def test_repository_is_self_contained():
    """No file of the project names the development workspace's folders or its issue tracker
    (users have neither): code, docs, data, tests and benchmarks, every text file."""
    needles = ("shared" + "/", "the " + "issue")  # split, so that this file does not match itself
    hits = []
    for top in ("README.md", "pyproject.toml", "flexsid", "preprocess", "reducer", "mbs", "data", "docs", "tests",
                "benchmarks"):
        base = ROOT / top
        for p in ([base] if base.is_file() else base.rglob("*")):
            if not p.is_file() or p.suffix not in (".py", ".md", ".toml", ".txt", ".json", ".inp", ".cfg"):
                continue
            for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                if any(s in line for s in needles):
                    hits.append(f"{p.relative_to(ROOT)}:{n}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits)


@pytest.mark.parametrize("argv", [["run", "pendulum_rigid", "--analysis", "hanging", "-o", "/dev/stdout"],
                                  ["modes", "paper_beam", "--bc", "free", "--count", "2", "-o", "/dev/stdout"]])
def test_data_to_stdout_is_data_alone(argv, tmp_path):
    """With -o /dev/stdout the JSON record is all that stdout carries; the report goes to stderr."""
    import json

    r = subprocess.run([sys.executable, "-m", "flexsid.cli", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert isinstance(json.loads(r.stdout), dict)
    assert r.stderr.strip() and "wrote" not in r.stderr  # the report, without a 'wrote' line for stdout
