"""The run, paper, batch and demo commands' command line: -o alias, the --csv convention, --plot-outputs,
the stability line, the paper sub-commands and their help, where --all writes, help sentences."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import pytest
from mbs_helpers import fixture_text

from flexsid.errors import UsageError

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = (ROOT / "data" / "systems" / "pendulum_rigid.toml").read_text().replace("t_end = 5.0", "t_end = 0.1")
SECOND_SWING = fixture_text("cli_run_paper_second_swing.toml")


def _system(tmp_path, extra: str = "") -> Path:
    p = tmp_path / "pend.toml"
    p.write_text(PENDULUM + extra)
    return p


def _main(*argv) -> int:
    """flexsid's exit code for ``argv`` (argparse's usage errors exit at once: their code)."""
    from flexsid.cli import main

    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def test_output_alias_writes_the_json_and_no_csv_unless_asked(tmp_path, capsys):
    sysf = _system(tmp_path)
    assert _main("run", sysf, "-o", tmp_path / "a.json", "--no-progress") == 0
    assert _main("run", sysf, "--output", tmp_path / "b.json", "--no-progress") == 0
    assert _main("run", sysf, "--json", tmp_path / "c.json", "--no-progress") == 0
    out = capsys.readouterr().out
    for n in "abc":
        d = json.loads((tmp_path / f"{n}.json").read_text())
        assert d["analyses"]["hanging"]["final"]["outputs"]["tip"][1] == pytest.approx(-1.0, abs=1e-9)
        assert f"wrote results (JSON): {tmp_path / (n + '.json')}" in out
    assert not list(tmp_path.glob("*.csv"))
    assert "energy: {kinetic: 0 J" in out and "tip: [" in out and "] m" in out


def test_csv_one_dynamic_analysis_goes_to_the_path(tmp_path, capsys):
    assert _main("run", _system(tmp_path), "--csv", tmp_path / "series.csv", "--no-progress") == 0
    rows = list(csv.reader((tmp_path / "series.csv").open()))
    assert rows[0][:3] == ["t", "tip.x", "tip.y"] and len(rows) == 1 + 11  # 0.1 s every 0.01 s
    assert [p.name for p in tmp_path.glob("*.csv")] == ["series.csv"]
    assert f"wrote time series of swing (CSV): {tmp_path / 'series.csv'}" in capsys.readouterr().out


def test_csv_several_dynamic_analyses_go_beside_the_path(tmp_path):
    assert _main("run", _system(tmp_path, SECOND_SWING), "--csv", tmp_path / "series.csv", "--no-progress") == 0
    assert sorted(p.name for p in tmp_path.glob("*.csv")) == ["series_swing.csv", "series_swing2.csv"]
    rows = list(csv.reader((tmp_path / "series_swing2.csv").open()))
    assert len(rows) == 1 + 6 and float(rows[1][0]) == pytest.approx(0.0)


def test_csv_paths_convention():
    from flexsid.commands.run import csv_paths

    assert csv_paths("out/r.csv", ["a"]) == {"a": Path("out/r.csv")}
    assert csv_paths("out/r.csv", ["a", "b"]) == {"a": Path("out/r_a.csv"), "b": Path("out/r_b.csv")}
    assert csv_paths("r", ["a", "b"]) == {"a": Path("r_a.csv"), "b": Path("r_b.csv")}
    assert csv_paths("r.csv", []) == {}


def test_plot_outputs(tmp_path, capsys):
    sysf = _system(tmp_path)
    assert _main("run", sysf, "--plot-outputs", "tip") == 2  # needs --plot
    assert _main("run", sysf, "--plot", tmp_path / "p.png", "--plot-outputs", "tip,nosuch") == 2
    assert "names no output 'nosuch'" in capsys.readouterr().err
    assert _main("run", sysf, "--plot", tmp_path / "p.png", "--plot-outputs", "tip,rod_angle", "--no-progress") == 0
    out = capsys.readouterr().out
    assert f"wrote time histories (PNG): {tmp_path / 'p_history.png'}" in out
    import matplotlib.image as mpimg

    img = mpimg.imread(tmp_path / "p_history.png")
    assert img.shape[0] > 100 and (img[..., :3] < 0.5).any()  # something drawn, not a blank page


def test_plot_outputs_reach_plot_histories(tmp_path, monkeypatch):
    """The chosen outputs reach mbs.plots.plot_histories as outputs=[...], with the system's name as title."""
    import mbs.plots

    seen = {}

    def fake(results, path, outputs=None, title=""):
        seen["outputs"], seen["title"] = outputs, title
        return False

    monkeypatch.setattr(mbs.plots, "plot_histories", fake)
    monkeypatch.setattr(mbs.plots, "plot_configurations", lambda *a, **k: None)
    assert _main("run", _system(tmp_path), "--plot", tmp_path / "p.png", "--plot-outputs", "tip, energy",
                 "--no-progress") == 0
    assert seen["outputs"] == ["tip", "energy"] and seen["title"]


def test_stability_text():
    from flexsid.commands.run import stability_text

    assert stability_text({"type": "static"}) is None
    assert stability_text({"stable": True, "negative_eigenvalues": 0}) == "stable"
    assert stability_text({"stable": False, "negative_eigenvalues": 1}) == \
        "UNSTABLE: 1 negative eigenvalue of the tangent stiffness"
    assert stability_text({"stability": {"stable": False, "negative_eigenvalues": [-2.0, -1.0]}}) == \
        "UNSTABLE: 2 negative eigenvalues of the tangent stiffness"
    assert stability_text({"stable": True, "negative_eigenvalues": 0, "lowest_eigenvalue": 31.5,
                           "lowest_eigenvalue_unit": "N m/rad"}) == \
        "stable (lowest eigenvalue of the tangent stiffness 31.5 N m/rad)"


def test_stability_line_printed(tmp_path, capsys, monkeypatch):
    """A static result with the stability keys prints them (whether or not mbs adds them yet)."""
    import mbs.runner

    real = mbs.runner.run_analyses

    def with_stability(*a, on_done=None, **kw):
        def done(name, r):
            if r["type"] == "static":
                r.update(stable=False, negative_eigenvalues=1)
            on_done(name, r)

        return real(*a, on_done=done, **kw)

    monkeypatch.setattr(mbs.runner, "run_analyses", with_stability)
    assert _main("run", _system(tmp_path), "--analysis", "hanging") == 0
    out = capsys.readouterr().out
    assert "hanging (static" in out and "UNSTABLE: 1 negative eigenvalue of the tangent stiffness" in out


def test_quiet_hides_wrote_lines(tmp_path, capsys):
    assert _main("run", _system(tmp_path), "-q", "-o", tmp_path / "a.json", "--analysis", "hanging") == 0
    assert "wrote" not in capsys.readouterr().out and (tmp_path / "a.json").is_file()


# ---------------------------------------------------------------------------------------------- paper


def _help(*argv) -> str:
    from flexsid.cli import build_parser

    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([*argv, "--help"])
    assert exc.value.code == 0
    return ""


def test_paper_subcommand_help_lists_only_their_options(capsys):
    _help("paper", "example1")
    h1 = capsys.readouterr().out
    _help("paper", "example2")
    h2 = capsys.readouterr().out
    _help("paper")
    h0 = capsys.readouterr().out
    assert "usage: flexsid paper example1" in h1 and "--route" in h1 and "--csv" not in h1
    assert "C1..C7, T2, T7, B2, B7, B8 or ref" in h1 and "A, B, C, D or ref" not in h1
    assert "usage: flexsid paper example2" in h2 and "--csv" in h2 and "--route" not in h2 and "motion" in h2
    assert "example1" in h0 and "example2" in h0 and "--model" not in h0
    for h in (h1, h2):
        assert "-o PATH, --output PATH" in h and "--json" in h and "--all" in h and "-q, --quiet" in h


def test_paper_subcommand_errors_are_usage_errors(capsys):
    assert _main("paper") == 2
    assert _main("paper", "example2", "--route", "static") == 2  # an example-1 option
    assert _main("paper", "example1", "--model", "C7") == 2  # no --config
    assert _main("paper", "example1", "--model", "Q9", "--config", "I") == 2
    assert _main("paper", "example1", "--doc", "x.md", "--model", "C7", "--config", "I") == 2
    assert _main("paper", "example2", "--all", "--model", "A") == 2
    err = capsys.readouterr().err
    assert "--doc belongs to --all" in err and "leave out --model" in err


def _ns(**kw):
    base = {"output": None, "doc": None, "figures": None, "no_figures": False}
    return argparse.Namespace(**{**base, **kw})


def test_all_writes_into_the_current_folder_or_output(tmp_path, monkeypatch):
    from flexsid.commands.paper import all_locations

    monkeypatch.chdir(tmp_path)
    assert all_locations(_ns(), "example1.md") == (tmp_path / "example1.md", tmp_path / "figures")
    assert all_locations(_ns(output="res"), "example2.md") == (Path("res/example2.md"), Path("res/figures"))
    assert all_locations(_ns(output="res", doc="d/x.md", figures="f"), "example1.md") == (Path("d/x.md"), Path("f"))
    assert all_locations(_ns(no_figures=True), "example1.md") == (tmp_path / "example1.md", None)
    (tmp_path / "afile").write_text("")
    with pytest.raises(UsageError, match="names a folder with --all"):
        all_locations(_ns(output="afile"), "example1.md")
    # the source tree's docs/ is reached only when named
    doc, _ = all_locations(_ns(), "example1.md")
    assert ROOT / "docs" not in doc.parents and ROOT not in doc.parents


def test_all_document_links_its_figures_relative(tmp_path, monkeypatch, capsys):
    from flexsid.commands.paper import _doc_and_figures

    monkeypatch.chdir(tmp_path)

    def make(figdir):
        figdir.mkdir(parents=True, exist_ok=True)
        (figdir / "f.png").write_bytes(b"png")
        return {"fig5": figdir / "f.png"}

    doc, figs = _doc_and_figures(_ns(output="res"), "example1.md", make)
    assert doc == Path("res/example1.md") and figs == {"fig5": "figures/f.png"}
    assert (tmp_path / "res" / "figures" / "f.png").is_file()
    assert "wrote figure fig5 (PNG): res/figures/f.png" in capsys.readouterr().out
    doc, figs = _doc_and_figures(_ns(doc=str(tmp_path / "d" / "x.md"), figures=str(tmp_path / "elsewhere")),
                                 "example1.md", make)
    assert figs == {"fig5": str((tmp_path / "elsewhere" / "f.png").resolve())}  # not below the document: absolute


def test_paper_example1_single_case_with_output_alias(tmp_path, capsys):
    assert _main("paper", "example1", "--model", "C1", "--config", "I", "-o", tmp_path / "c1.json") == 0
    d = json.loads((tmp_path / "c1.json").read_text())
    assert d and np.isfinite(list(d.values())).all()
    assert all(k.startswith(("rho", "alpha", "F", "L")) for k in d), list(d)
    out = capsys.readouterr().out
    assert f"wrote quantities (JSON): {tmp_path / 'c1.json'}" in out and " m\n" in out and " rad\n" in out


# ---------------------------------------------------------------------------------------------- help texts


@pytest.mark.parametrize("argv", [["run"], ["batch"], ["demo"], ["paper"], ["paper", "example1"],
                                  ["paper", "example2"]])
def test_help_texts_are_sentences(argv):
    from flexsid.cli import build_parser

    p = build_parser()
    for name in argv:
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        p = sub.choices[name]
    own = [a for a in p._actions if a.help not in (None, argparse.SUPPRESS) and a.dest != "help"
           and a.dest not in ("quiet", "verbose", "traceback") and not isinstance(a, argparse._SubParsersAction)]
    assert own or argv == ["paper"]
    for a in own:
        assert a.help[0].isupper() and a.help.rstrip().endswith("."), (argv, a.dest, a.help)
    for sp in (next((a for a in p._actions if isinstance(a, argparse._SubParsersAction)), None) or
               argparse.Namespace(_choices_actions=[]))._choices_actions:
        assert sp.help.endswith("."), sp.help
